//! Contact laws between unbonded spheres and between spheres and walls (DESIGN §4.1).
//!
//! The contact geometry (normal, overlap, effective radius and mass, relative velocities) is
//! computed once by the caller ([`ContactGeometry`]); every law only reads it and updates its
//! per-contact [`ContactState`]. Laws are small types behind [`ContactLaw`]; the list of
//! selectable laws lives in one place, [`ContactModel`], which a scenario names per material pair.
//! The same law serves particle–particle and particle–wall contacts (a wall has R → ∞, m → ∞).

pub mod hertz_mindlin;
pub mod hysteretic;
pub mod linear;
pub mod params;
pub mod rolling;

pub use hertz_mindlin::HertzMindlin;
pub use hysteretic::WaltonBraun;
pub use linear::LinearSpringDashpot;

use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// Geometry of one contact, shared by all laws.
#[derive(Clone, Copy, Debug)]
pub struct ContactGeometry {
    /// Unit normal from body i (always a particle) towards body j (particle or wall).
    pub normal: Vec3,
    /// Overlap δn > 0, m.
    pub overlap: f64,
    /// Effective radius R*, m (R* = R for a wall).
    pub eff_radius: f64,
    /// Effective mass m*, kg (m* = m for a wall).
    pub eff_mass: f64,
    /// Approach speed (v_i − v_j)·n at the contact point, m/s; positive when approaching.
    pub normal_speed: f64,
    /// Tangential part of the velocity of i's contact point relative to j's, m/s.
    pub tangential_velocity: Vec3,
    /// Radii of the two bodies (a wall's is ∞), m; used by size-dependent stiffness laws.
    pub radius_i: f64,
    pub radius_j: f64,
}

/// History kept per contact between steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactState {
    /// Accumulated tangential spring displacement δt, m, kept in the current contact plane.
    pub tangential: Vec3,
    /// Previous elastic–plastic normal force, N (hysteretic law).
    pub normal_force: f64,
    /// Previous overlap, m (hysteretic law); previous tangential stiffness St, N/m
    /// (Hertz–Mindlin, for the stiffness-work term).
    pub overlap: f64,
    /// Overlap a contact of a newborn sphere (replacement progeny, placed inside its parent)
    /// started with: the law sees only the overlap beyond it; it shrinks to the current
    /// overlap as the pair separates, so progeny start unloaded. 0 for every other contact.
    #[serde(default)]
    pub offset: f64,
}

impl ContactState {
    /// No history yet: a contact that has not been evaluated since the pair last separated.
    #[inline]
    pub fn is_untouched(&self) -> bool {
        self.tangential == Vec3::zeros() && self.normal_force == 0.0 && self.overlap == 0.0 && self.offset == 0.0
    }

    /// Rotates the stored tangential displacement into the plane normal to `n`, keeping its
    /// magnitude (so a rigidly rotating pair keeps its spring, see the objectivity test).
    #[inline]
    pub fn rotate_into_plane(&mut self, n: &Vec3) {
        let t = self.tangential;
        let mag2 = t.norm_squared();
        if mag2 == 0.0 {
            return;
        }
        // 1/|t|² depends on the stored spring only, so it is computed while the contact normal
        // is still being found (off the critical path of the pair).
        let inv_mag2 = 1.0 / mag2;
        let along = n.dot(&t);
        let projected = t - n * along;
        // Rescale by √(|t|² / |t − n(n·t)|²) = (1 − a)^(−1/2), a = (n·t)²/|t|². The normal turns
        // little in one step (a ~ (ω Δt)²), so a short series replaces the root there
        // (truncation below 1e-20 for a ≤ 1e-4).
        let a = along * along * inv_mag2;
        self.tangential = if a <= 1e-4 {
            projected * (1.0 + a * (0.5 + a * (0.375 + a * (0.3125 + a * 0.2734375))))
        } else {
            let p2 = projected.norm_squared();
            if p2 > 0.0 { projected * (mag2 / p2).sqrt() } else { Vec3::zeros() }
        };
    }

    /// Turns the tangential displacement about `n` by the pair's mean spin about the normal,
    /// `θ = ½(ω_i + ω_j)·n Δt`, so that a rigidly rotating pair carries its spring along also
    /// when the rotation has a component along the contact normal.
    #[inline]
    pub fn twist_with(&mut self, n: &Vec3, mean_spin: &Vec3, dt: f64) {
        let theta = mean_spin.dot(n) * dt;
        if theta == 0.0 || self.tangential.norm_squared() == 0.0 {
            return;
        }
        let (s, c) = crate::math::sin_cos_small(theta);
        self.tangential = self.tangential * c + n.cross(&self.tangential) * s;
    }
}

/// What a law returns for one contact in one step.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactOutput {
    /// Total force on body i, N (body j feels the opposite).
    pub force: Vec3,
    /// Repulsive normal force magnitude (≥ 0), N; drives friction and rolling resistance.
    pub normal_force: f64,
    /// Elastic energy stored in the contact after the step, J.
    pub elastic_energy: f64,
    /// Energy dissipated in the step by dashpots and sliding friction, J.
    pub dissipated: f64,
    /// Of `dissipated`: in the contact plane (sliding friction and the tangential dashpot), J —
    /// the "shear" energy of seed 000 (the rest is the "impact", normal, part).
    pub dissipated_tangential: f64,
    /// Energy the law itself put into the contact in the step by changing a spring's stiffness
    /// at fixed displacement, J (Mindlin's `St ∝ √δn`: `½ ΔSt |δt|²`). Not work of any force: a
    /// known non-conservative trait of the model, booked so that the energy balance closes.
    pub stiffness_work: f64,
    /// The part of the normal force that is a function of the overlap alone and whose energy
    /// is booked from positions (Hertz and linear springs; the whole hysteretic force, booked
    /// by its overlap increments), N; the force part is −n × this. The rest (dashpots, the
    /// tangential spring integrated from half-step velocities, friction) is path-dependent:
    /// see `EnergyLedger::half_step_correction`.
    pub conservative_normal: f64,
}

/// One contact law: reads the shared geometry, updates the contact's history.
pub trait ContactLaw {
    fn compute(&self, g: &ContactGeometry, state: &mut ContactState, dt: f64) -> ContactOutput;
    /// Rolling friction coefficient μr (EDEM type C).
    fn rolling_friction(&self) -> f64;
    /// This law's critical time-step estimate for the smallest sphere of a material (before the
    /// safety factor): `√(m/k)` of the stiffest spring a spring law gives it, the Rayleigh
    /// time of an elastic law (None: no limit).
    fn critical_time_step(&self, sphere: &Sphere) -> Option<f64>;
}

/// The smallest sphere of a material, as a law's time-step estimate sees it.
#[derive(Clone, Copy, Debug)]
pub struct Sphere {
    pub radius: f64,
    pub mass: f64,
    pub density: f64,
    pub shear_modulus: f64,
    pub poisson_ratio: f64,
}

/// Restitution-derived damping ratio β = ln e / √(ln² e + π²) (β < 0 for e < 1).
pub fn damping_beta(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
}

/// Coulomb limit shared by all laws: caps the trial tangential force at μ·Fn. On sliding, the
/// spring displacement is rescaled so the spring alone holds the limit. Returns the force and
/// whether the contact slides.
#[inline]
pub fn coulomb_limit(trial_force: Vec3, spring_stiffness: f64, friction: f64, normal_force: f64, state: &mut ContactState) -> (Vec3, bool) {
    let limit = friction * normal_force.max(0.0);
    let mag2 = trial_force.norm_squared();
    if mag2 <= limit * limit {
        return (trial_force, false);
    }
    let force = trial_force * (limit / mag2.sqrt());
    state.tangential = force * (-1.0 / spring_stiffness);
    (force, true)
}

/// Tangential spring–dashpot with the Coulomb limit, shared by all laws: advances δt by vt Δt,
/// forms the trial force `−kt δt − ct vt`, caps it at μ Fn. Returns the force, the energy the
/// spring stores afterwards and the energy dissipated in the step.
#[inline]
pub fn tangential_spring(g: &ContactGeometry, state: &mut ContactState, dt: f64, kt: f64, ct: f64, friction: f64, normal_force: f64) -> (Vec3, f64, f64) {
    let old = state.tangential;
    state.tangential += g.tangential_velocity * dt;
    let trial = -state.tangential * kt - g.tangential_velocity * ct;
    let (ft, _) = coulomb_limit(trial, kt, friction, normal_force, state);
    let loss = tangential_loss(&ft, &g.tangential_velocity, dt, kt, &old, &state.tangential);
    (ft, 0.5 * kt * state.tangential.norm_squared(), loss)
}

/// Energy dissipated in the tangential direction over one step: the work the tangential force
/// takes from the relative motion, `−Ft·vt Δt`, less what the spring stored,
/// `½ kt (|δt_new|² − |δt_old|²)` (at the current kt). Covers dashpot and sliding losses alike.
#[inline]
pub fn tangential_loss(force: &Vec3, tangential_velocity: &Vec3, dt: f64, stiffness: f64, old: &Vec3, new: &Vec3) -> f64 {
    -force.dot(tangential_velocity) * dt - 0.5 * stiffness * (new.norm_squared() - old.norm_squared())
}

/// The selectable contact laws (one registry). `None` marks an undefined pair in the dense table.
#[derive(Clone, Debug)]
pub enum ContactModel {
    None,
    HertzMindlin(HertzMindlin),
    Linear(LinearSpringDashpot),
    Hysteretic(WaltonBraun),
}

impl ContactModel {
    #[inline]
    pub fn law(&self) -> &dyn ContactLaw {
        match self {
            ContactModel::HertzMindlin(m) => m,
            ContactModel::Linear(m) => m,
            ContactModel::Hysteretic(m) => m,
            ContactModel::None => &NoLaw,
        }
    }

    /// Static dispatch for the hot loop.
    #[inline]
    pub fn compute(&self, g: &ContactGeometry, state: &mut ContactState, dt: f64) -> ContactOutput {
        match self {
            ContactModel::HertzMindlin(m) => m.compute(g, state, dt),
            ContactModel::Linear(m) => m.compute(g, state, dt),
            ContactModel::Hysteretic(m) => m.compute(g, state, dt),
            ContactModel::None => ContactOutput::default(),
        }
    }

    /// The same law with bodies i and j exchanged: a law with a property per side (Walton–Braun's
    /// two moduli, seed 001 eq. A3) swaps them; the others are symmetric.
    pub fn seen_from_j(&self) -> ContactModel {
        match self {
            ContactModel::Hysteretic(m) => ContactModel::Hysteretic(WaltonBraun { youngs_i: m.youngs_j, youngs_j: m.youngs_i, ..m.clone() }),
            other => other.clone(),
        }
    }

    /// Rolling friction coefficient μr (static dispatch for the hot loop).
    #[inline]
    pub fn rolling_friction(&self) -> f64 {
        match self {
            ContactModel::HertzMindlin(m) => m.rolling_friction,
            ContactModel::Linear(m) => m.rolling_friction,
            ContactModel::Hysteretic(m) => m.rolling_friction,
            ContactModel::None => 0.0,
        }
    }
}

struct NoLaw;
impl ContactLaw for NoLaw {
    fn compute(&self, _: &ContactGeometry, _: &mut ContactState, _: f64) -> ContactOutput {
        ContactOutput::default()
    }
    fn rolling_friction(&self) -> f64 {
        0.0
    }
    fn critical_time_step(&self, _: &Sphere) -> Option<f64> {
        None
    }
}

impl ContactModel {
    /// Hertz–Mindlin between two materials (E*, G* from DESIGN §4.1).
    pub fn hertz_mindlin(a: &crate::material::Material, b: &crate::material::Material, restitution: f64, friction: f64, rolling_friction: f64) -> ContactModel {
        ContactModel::HertzMindlin(HertzMindlin::new(crate::material::effective_youngs(a, b), crate::material::effective_shear(a, b), restitution, friction, rolling_friction))
    }

    /// Walton–Braun hysteretic spring between two materials (seed 001 eq. A1–A4).
    pub fn hysteretic(a: &crate::material::Material, b: &crate::material::Material, restitution: f64, tangential_stiffness_ratio: f64, friction: f64, rolling_friction: f64) -> ContactModel {
        ContactModel::Hysteretic(WaltonBraun { youngs_i: a.youngs_modulus, youngs_j: b.youngs_modulus, restitution, tangential_stiffness_ratio, friction, rolling_friction })
    }
}
