//! Hysteretic linear spring of Walton & Braun (1986), as implemented in Rocky DEM
//! (seed 001, eq. 12–14 and appendix A.1).
//!
//! - Loading/unloading (eq. 12): for Δs ≥ 0, `F = min(Knl s, F_prev + Knu Δs)`; for Δs < 0,
//!   `F = max(F_prev + Knu Δs, λ Knl s)`, λ = 0.001.
//! - Stiffness (eq. A1, A3): `1/Knl = 1/(E_i d_i) + 1/(E_j d_j)`, d the particle size (a wall
//!   takes the particle's size).
//! - Unloading stiffness: eq. A2 prints `Knu = Knl/e`, but the restitution of this law is
//!   `e = √(Knl/Knu)`; we use `Knu = Knl/e²` so that the configured e is the one measured
//!   (checked by the bounce test, tests/hertz_impact_and_restitution.rs).
//! - Tangential (eq. 13–14): linear spring `Kτ = kk Knl` with the Coulomb limit.

use super::{ContactGeometry, ContactLaw, ContactOutput, ContactState, tangential_spring};

/// Rocky's stabilisation constant λ (seed 001, after eq. 12).
pub const LAMBDA: f64 = 0.001;

#[derive(Clone, Debug, PartialEq)]
pub struct WaltonBraun {
    /// Young's moduli of the two materials, Pa (eq. A3).
    pub youngs_i: f64,
    pub youngs_j: f64,
    pub restitution: f64,
    /// kk = Kτ / Knl (eq. A4).
    pub tangential_stiffness_ratio: f64,
    pub friction: f64,
    pub rolling_friction: f64,
}

impl WaltonBraun {
    /// Loading stiffness Knl for the two radii (eq. A1, A3); a wall (R = ∞) uses body i's size.
    #[inline]
    pub fn loading_stiffness(&self, radius_i: f64, radius_j: f64) -> f64 {
        let di = 2.0 * radius_i;
        let dj = if radius_j.is_finite() { 2.0 * radius_j } else { di };
        1.0 / (1.0 / (self.youngs_i * di) + 1.0 / (self.youngs_j * dj))
    }
}

impl ContactLaw for WaltonBraun {
    #[inline]
    fn compute(&self, g: &ContactGeometry, state: &mut ContactState, dt: f64) -> ContactOutput {
        let knl = self.loading_stiffness(g.radius_i, g.radius_j);
        let knu = knl / (self.restitution * self.restitution);
        let s = g.overlap;
        let ds = s - state.overlap;
        let f_prev = state.normal_force;
        let f = if ds >= 0.0 { (knl * s).min(f_prev + knu * ds) } else { (f_prev + knu * ds).max(LAMBDA * knl * s) };
        // Energy: work put in over the step minus the change of recoverable energy F²/(2Knu).
        let work = 0.5 * (f_prev + f) * ds;
        let normal_loss = work - (f * f - f_prev * f_prev) / (2.0 * knu);
        state.overlap = s;
        state.normal_force = f;

        let kt = self.tangential_stiffness_ratio * knl;
        let (ft, spring_energy, t_loss) = tangential_spring(g, state, dt, kt, 0.0, self.friction, f);
        ContactOutput {
            force: -g.normal * f + ft,
            normal_force: f,
            elastic_energy: f * f / (2.0 * knu) + spring_energy,
            dissipated: normal_loss + t_loss,
            dissipated_tangential: t_loss,
            stiffness_work: 0.0,
            conservative_normal: f,
        }
    }
    fn rolling_friction(&self) -> f64 {
        self.rolling_friction
    }
    fn critical_time_step(&self, s: &super::Sphere) -> Option<f64> {
        let knu = self.loading_stiffness(s.radius, s.radius) / (self.restitution * self.restitution);
        Some((s.mass / knu).sqrt())
    }
}
