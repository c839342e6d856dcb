//! Hertz–Mindlin (no slip) contact with EDEM-style damping.
//!
//! References: Hertz (1882); Mindlin (1949); Tsuji, Tanaka & Ishida (1992) for the damping
//! form; the EDEM Theory Reference Guide. Equations as in DESIGN §4.1:
//! - `Fn = 4/3 E* √R* δn^{3/2}`                      (Hertz)
//! - `Sn = 2 E* √(R* δn)`, `β = ln e / √(ln² e + π²)`
//! - `Fn_d = −2 √(5/6) β √(Sn m*) vn`                (vn: approach speed, so Fn_d resists approach)
//! - `St = 8 G* √(R* δn)`, `Ft = −St δt`, `Ft_d = 2 √(5/6) β √(St m*) vt`, `|Ft| ≤ μs Fn`

use super::{ContactGeometry, ContactLaw, ContactOutput, ContactState, tangential_spring};

#[derive(Clone, Debug, PartialEq)]
pub struct HertzMindlin {
    /// Effective Young's modulus E*, Pa.
    pub eff_youngs: f64,
    /// Effective shear modulus G*, Pa.
    pub eff_shear: f64,
    /// β from the restitution coefficient.
    pub beta: f64,
    pub friction: f64,
    pub rolling_friction: f64,
    /// `√(St/Sn) = √(4 G*/E*)`: the tangential dashpot is the normal one times this (both
    /// scale with √(R* δn)), which saves a square root per contact.
    pub(crate) tangential_over_normal: f64,
}

pub(crate) const SQRT_5_6: f64 = 0.912_870_929_175_276_9;

impl HertzMindlin {
    pub fn new(eff_youngs: f64, eff_shear: f64, restitution: f64, friction: f64, rolling_friction: f64) -> Self {
        HertzMindlin { eff_youngs, eff_shear, beta: super::damping_beta(restitution), friction, rolling_friction, tangential_over_normal: (4.0 * eff_shear / eff_youngs).sqrt() }
    }
}

impl ContactLaw for HertzMindlin {
    #[inline]
    fn compute(&self, g: &ContactGeometry, state: &mut ContactState, dt: f64) -> ContactOutput {
        let root = (g.eff_radius * g.overlap).sqrt();
        let sn = 2.0 * self.eff_youngs * root;
        let f_elastic = 2.0 / 3.0 * sn * g.overlap; // = 4/3 E* √R* δ^{3/2}
        let cn = -2.0 * SQRT_5_6 * self.beta * (sn * g.eff_mass).sqrt();
        let f_normal = f_elastic + cn * g.normal_speed;

        let st = 8.0 * self.eff_shear * root;
        let ct = cn * self.tangential_over_normal; // = −2 √(5/6) β √(St m*)
        // Stiffness change at fixed displacement (state.overlap holds the previous St).
        let stiffness_work = 0.5 * (st - state.overlap) * state.tangential.norm_squared();
        state.overlap = st;
        let (ft, spring_energy, t_loss) = tangential_spring(g, state, dt, st, ct, self.friction, f_normal);
        let normal_loss = cn * g.normal_speed * g.normal_speed * dt;
        ContactOutput {
            force: -g.normal * f_normal + ft,
            normal_force: f_normal.max(0.0),
            elastic_energy: 0.4 * f_elastic * g.overlap + spring_energy,
            dissipated: normal_loss + t_loss,
            dissipated_tangential: t_loss,
            stiffness_work,
            conservative_normal: f_elastic,
        }
    }
    fn rolling_friction(&self) -> f64 {
        self.rolling_friction
    }
    /// The Rayleigh time π R √(ρ/G) / (0.1631 ν + 0.8766) (Li et al. 2005, as EDEM and
    /// LIGGGHTS estimate it).
    fn critical_time_step(&self, s: &super::Sphere) -> Option<f64> {
        Some(std::f64::consts::PI * s.radius * (s.density / s.shear_modulus).sqrt() / (0.1631 * s.poisson_ratio + 0.8766))
    }
}
