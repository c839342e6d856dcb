//! Linear spring–dashpot with a Coulomb-limited incremental tangential spring (PFC; seed 002).
//!
//! `Fn = kn δn + cn vn`, `cn = −2 β √(kn m*)`, `Ft = −kt δt − ct vt`, `ct = −2 β √(kt m*)`,
//! `|Ft| ≤ μs Fn`, with β = ln e / √(ln² e + π²) so that a free collision restitutes exactly e.

use super::{ContactGeometry, ContactLaw, ContactOutput, ContactState, tangential_spring};

#[derive(Clone, Debug, PartialEq)]
pub struct LinearSpringDashpot {
    /// Normal stiffness kn, N/m.
    pub normal_stiffness: f64,
    /// Tangential stiffness kt, N/m.
    pub tangential_stiffness: f64,
    pub beta: f64,
    pub friction: f64,
    pub rolling_friction: f64,
}

impl LinearSpringDashpot {
    pub fn new(kn: f64, kt: f64, restitution: f64, friction: f64, rolling_friction: f64) -> Self {
        LinearSpringDashpot { normal_stiffness: kn, tangential_stiffness: kt, beta: super::damping_beta(restitution), friction, rolling_friction }
    }
}

impl ContactLaw for LinearSpringDashpot {
    #[inline]
    fn compute(&self, g: &ContactGeometry, state: &mut ContactState, dt: f64) -> ContactOutput {
        let kn = self.normal_stiffness;
        let kt = self.tangential_stiffness;
        let cn = -2.0 * self.beta * (kn * g.eff_mass).sqrt();
        let ct = -2.0 * self.beta * (kt * g.eff_mass).sqrt();
        let f_elastic = kn * g.overlap;
        let f_normal = f_elastic + cn * g.normal_speed;
        let (ft, spring_energy, t_loss) = tangential_spring(g, state, dt, kt, ct, self.friction, f_normal);
        let normal_loss = cn * g.normal_speed * g.normal_speed * dt;
        ContactOutput {
            force: -g.normal * f_normal + ft,
            normal_force: f_normal.max(0.0),
            elastic_energy: 0.5 * f_elastic * g.overlap + spring_energy,
            dissipated: normal_loss + t_loss,
            dissipated_tangential: t_loss,
            stiffness_work: 0.0,
            conservative_normal: f_elastic,
        }
    }
    fn rolling_friction(&self) -> f64 {
        self.rolling_friction
    }
    fn critical_time_step(&self, s: &super::Sphere) -> Option<f64> {
        Some((s.mass / self.normal_stiffness.max(self.tangential_stiffness)).sqrt())
    }
}
