//! Mantle kinematics of a cone crusher (DESIGN §4.7): the mantle axis passes through a pivot P
//! on the crusher axis, tilted by γ, and precesses at the eccentric speed ω without turning
//! with it,
//!
//! `R(t) = Rz(α) · Rx(γ) · Rz(−α) · Rz(φ)`,  `α = ωt + α0`,
//!
//! where φ is the head spin about the mantle's own axis (none, a prescribed rolling ratio, or
//! free rotation driven by the particles' torque; seed 001 §4.1, seed 004 §2.2). Material
//! points move as `x(t) = R(t)(x_body − P) + P`, so the velocity field is exactly
//! `ω_vec × (x − P)` with `ω_vec = ω (ẑ − m̂) + φ̇ m̂`, m̂ = R ẑ the mantle axis. (Differentiating
//! `N = Rz(α)Rx(γ)Rz(−α)` gives `Ṅ Nᵀ = ω [ẑ − N ẑ]×`.) The nutation alone turns material
//! points about m̂ at −ω(1 − cos γ) but returns them after every cycle: no net head spin.

use crate::math::{Mat3, Vec3};
use crate::walls::RigidMotion;
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};

/// How the mantle turns about its own axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum HeadSpin {
    None,
    /// φ̇ = ratio · ω (negative: counter-rotation, rolling on the bed).
    Ratio(f64),
    /// I φ̈ = T_axis − T_bearing, with a Coulomb bearing torque `friction_torque` (N·m) and a
    /// viscous one `viscous · φ̇` (N·m·s).
    Free {
        inertia: f64,
        friction_torque: f64,
        viscous: f64,
    },
}

/// φ(t) = angle + rate · (t − since).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SpinState {
    pub since: f64,
    pub angle: f64,
    pub rate: f64,
}

impl SpinState {
    pub fn angle_at(&self, t: f64) -> f64 {
        self.angle + self.rate * (t - self.since)
    }
}

#[derive(Debug)]
pub struct Nutation {
    pub pivot: Vec3,
    /// Tilt of the mantle axis, rad.
    pub gamma: f64,
    /// Eccentric speed, rad/s.
    pub omega: f64,
    /// α0: azimuth phase at t = 0, rad.
    pub phase: f64,
    pub spin_mode: HeadSpin,
    spin: Mutex<SpinState>,
}

fn rz(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

fn rx(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    Mat3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

impl Nutation {
    pub fn new(pivot: Vec3, gamma: f64, omega: f64, phase: f64, spin_mode: HeadSpin) -> Arc<Nutation> {
        let rate = match spin_mode {
            HeadSpin::Ratio(k) => k * omega,
            _ => 0.0,
        };
        Arc::new(Nutation { pivot, gamma, omega, phase, spin_mode, spin: Mutex::new(SpinState { since: 0.0, angle: 0.0, rate }) })
    }

    /// Rotation without head spin, N(t) = Rz(α) Rx(γ) Rz(−α).
    pub fn nutation(&self, t: f64) -> Mat3 {
        let a = self.omega * t + self.phase;
        rz(a) * rx(self.gamma) * rz(-a)
    }

    /// Mantle axis m̂(t) (unit).
    pub fn axis(&self, t: f64) -> Vec3 {
        self.nutation(t).column(2).into()
    }

    /// Azimuth of the closed side at time t: where the mantle's lower part is displaced to.
    pub fn closed_side_azimuth(&self, t: f64) -> f64 {
        let m = self.axis(t);
        // Below the pivot the axis points along −m̂, displaced horizontally opposite to m̂.
        (-m.y).atan2(-m.x)
    }

    pub fn spin_state(&self) -> SpinState {
        *self.spin.lock().expect("spin lock")
    }

    pub fn set_spin_state(&self, s: SpinState) {
        *self.spin.lock().expect("spin lock") = s;
    }

    /// Rotation and translation for a given head-spin angle.
    pub fn pose_with_spin(&self, t: f64, phi: f64) -> (Mat3, Vec3) {
        let r = self.nutation(t) * rz(phi);
        (r, self.pivot - r * self.pivot)
    }

    /// Power the eccentric drive delivers, `P = −ω T_z`, T the full torque of the particles on
    /// the mantle about the pivot (all force components; the radial ones only give seed 001's
    /// eq. 4). About the fixed vertical axis the drive's torque is the only one balancing the
    /// particles', so this is what the motor supplies. The mantle turns at
    /// w = ω (ẑ − m̂) + φ̇ m̂, so the work done on the particles is
    /// Σ F·v = −w·T = −ω T_z + (ω − φ̇) T·m̂: the two agree only when the particles exert no
    /// torque about the mantle's own axis (a freely spinning mantle on a frictionless
    /// bushing); otherwise the difference is what the shaft–eccentric bushing dissipates
    /// (spin held) or the prescribed spin's own work (`Ratio`), which no eccentric delivers.
    pub fn eccentric_power(&self, torque_about_pivot: &Vec3) -> f64 {
        -self.omega * torque_about_pivot.z
    }

    /// Free head spin: advance φ̇ over `dt` from the axial torque the particles exert on the
    /// mantle (`torque_axis`, N·m) at time `t` (semi-implicit Euler; the bearing's Coulomb
    /// torque holds the mantle while |T| is below it).
    pub fn advance_free_spin(&self, t: f64, dt: f64, torque_axis: f64) {
        let HeadSpin::Free { inertia, friction_torque, viscous } = self.spin_mode else { return };
        let mut s = self.spin.lock().expect("spin lock");
        let angle = s.angle_at(t);
        let mut rate = s.rate;
        if rate == 0.0 && torque_axis.abs() <= friction_torque {
            // Static: the bearing holds.
        } else {
            let sign = if rate != 0.0 { rate.signum() } else { torque_axis.signum() };
            let new = rate + dt * (torque_axis - friction_torque * sign - viscous * rate) / inertia;
            // Friction stops the mantle rather than reversing it.
            rate = if rate != 0.0 && new.signum() != rate.signum() { 0.0 } else { new };
        }
        *s = SpinState { since: t, angle, rate };
    }
}

impl RigidMotion for Nutation {
    fn pose(&self, t: f64) -> (Mat3, Vec3) {
        let phi = self.spin_state().angle_at(t);
        self.pose_with_spin(t, phi)
    }

    fn twist(&self, t: f64) -> (Vec3, Vec3) {
        let m = self.axis(t);
        let rate = self.spin_state().rate;
        let w = (Vec3::z() - m) * self.omega + m * rate;
        let (_, c) = self.pose(t);
        (w, w.cross(&(c - self.pivot)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct Numeric(Arc<Nutation>);
    impl RigidMotion for Numeric {
        fn pose(&self, t: f64) -> (Mat3, Vec3) {
            self.0.pose(t)
        }
    }

    #[test]
    fn exact_twist_matches_numerical_derivative() {
        for spin in [HeadSpin::None, HeadSpin::Ratio(-0.05)] {
            let n = Nutation::new(Vec3::new(0.0, 0.0, 0.15), 0.015, 2.0 * std::f64::consts::PI * 20.0, 0.3, spin);
            let (w, c) = n.twist(0.0123);
            let (wn, cn) = Numeric(n.clone()).twist(0.0123);
            assert!((w - wn).norm() < 1e-6 * w.norm(), "{w:?} vs {wn:?}");
            assert!((c - cn).norm() < 1e-6 * c.norm().max(1e-12));
        }
    }
}
