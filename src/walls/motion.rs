//! Rigid wall kinematics. A wall's body-frame geometry maps to the world by
//! `x_world = R(t) x_body + c(t)`; its velocity field is `v(x) = ċ + ω × (x − c)`, exact for
//! every motion here (power is computed from it).

use crate::math::{Mat3, Vec3};
use nalgebra::{Rotation3, Unit};
use std::sync::Arc;

/// A general time-dependent rigid motion (the cone crusher's nutation plugs in here).
pub trait RigidMotion: Send + Sync + std::fmt::Debug {
    /// Rotation R(t) and translation c(t).
    fn pose(&self, t: f64) -> (Mat3, Vec3);
    /// Angular velocity ω(t) (world frame) and ċ(t). The default differentiates `pose`
    /// numerically; implementors with a closed form should override it.
    fn twist(&self, t: f64) -> (Vec3, Vec3) {
        let h = 1e-7;
        let (r0, c0) = self.pose(t - h);
        let (r1, c1) = self.pose(t + h);
        let rdot = (r1 - r0) / (2.0 * h);
        let (r, _) = self.pose(t);
        let w = rdot * r.transpose(); // skew-symmetric [ω]×
        (Vec3::new(w[(2, 1)] - w[(1, 2)], w[(0, 2)] - w[(2, 0)], w[(1, 0)] - w[(0, 1)]) * 0.5, (c1 - c0) / (2.0 * h))
    }
}

#[derive(Clone, Debug)]
pub enum Motion {
    Fixed,
    /// Constant velocity translation, m/s.
    Translate {
        velocity: Vec3,
    },
    /// Rotation at a constant rate (rad/s) about the axis through `point` along `axis`.
    Rotate {
        point: Vec3,
        axis: Vec3,
        rate: f64,
    },
    /// Sinusoidal translation `c(t) = amplitude · sin(2π f t)`.
    Oscillate {
        amplitude: Vec3,
        frequency: f64,
    },
    Custom(Arc<dyn RigidMotion>),
}

impl Motion {
    pub fn pose(&self, t: f64) -> (Mat3, Vec3) {
        match self {
            Motion::Fixed => (Mat3::identity(), Vec3::zeros()),
            Motion::Translate { velocity } => (Mat3::identity(), velocity * t),
            Motion::Rotate { point, axis, rate } => {
                let r = Rotation3::from_axis_angle(&Unit::new_normalize(*axis), rate * t).into_inner();
                (r, point - r * point)
            }
            Motion::Oscillate { amplitude, frequency } => (Mat3::identity(), amplitude * (2.0 * std::f64::consts::PI * frequency * t).sin()),
            Motion::Custom(m) => m.pose(t),
        }
    }

    pub fn twist(&self, t: f64) -> (Vec3, Vec3) {
        match self {
            Motion::Fixed => (Vec3::zeros(), Vec3::zeros()),
            Motion::Translate { velocity } => (Vec3::zeros(), *velocity),
            Motion::Rotate { point, axis, rate } => {
                let w = axis.normalize() * *rate;
                let (_, c) = self.pose(t);
                (w, w.cross(&(c - point)))
            }
            Motion::Oscillate { amplitude, frequency } => {
                let om = 2.0 * std::f64::consts::PI * frequency;
                (Vec3::zeros(), amplitude * om * (om * t).cos())
            }
            Motion::Custom(m) => m.twist(t),
        }
    }

    pub fn is_fixed(&self) -> bool {
        matches!(self, Motion::Fixed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct Spin(Motion);
    impl RigidMotion for Spin {
        fn pose(&self, t: f64) -> (Mat3, Vec3) {
            self.0.pose(t)
        }
    }

    #[test]
    fn rotation_velocity_matches_finite_difference() {
        let m = Motion::Rotate { point: Vec3::new(0.1, 0.0, 0.0), axis: Vec3::new(0.0, 1.0, 1.0), rate: 3.0 };
        let (w, cdot) = m.twist(0.4);
        let (wn, cn) = Spin(m.clone()).twist(0.4);
        assert!((w - wn).norm() < 1e-6 * w.norm());
        assert!((cdot - cn).norm() < 1e-6);
    }
}
