//! Particle-replacement breakage models (DESIGN §4.9), the alternative to bonded clusters that
//! Rocky and EDEM users know: a sphere that receives enough specific energy in a contact is
//! replaced by smaller spheres whose sizes follow the model's fragment distribution.
//!
//! - [`ab_t10`]: Ab–t10 with an energy selection function (seed 000, JKMRC form),
//! - [`tavares`]: Tavares' upper-truncated log-normal fracture energy, damage and
//!   incomplete-beta t-family (seed 001 appendix A.2, eq. A5–A11),
//! - [`drop_weight`]: Bwalya–Chimwani threshold and impact-count probability (seed 002 eq. 2–3),
//! - [`tfamily`]: t_n(t10) by regularised incomplete beta functions (eq. A11) and the passing
//!   curve it implies,
//! - [`progeny`]: fragment sizes with exact mass balance (unresolved mass kept as fines) and
//!   their placement inside the parent with momentum conserved.

pub mod ab_t10;
pub mod config;
pub mod drop_weight;
pub mod progeny;
pub mod replace;
pub mod tavares;
pub mod tfamily;

/// What a law remembers of one particle between steps.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Loading {
    /// Tavares: the particle's fracture energy, drawn when it is first loaded.
    pub strength: Option<tavares::Strength>,
    /// Ab–t10 and drop-weight: the specific energy at which the current loading breaks the
    /// particle, drawn when the loading starts (J/kg).
    pub threshold: Option<f64>,
    /// Drop-weight: loadings above its threshold energy so far.
    pub count: u32,
}

/// A replacement-breakage law (DESIGN §4.9): how the loadings of one particle are judged. The
/// replacement step ([`replace`]) tracks each loading episode (its energy now and its peak) and
/// asks the law twice — while the energy rises, and when the episode ends. A new law is one
/// file with this trait and one line in [`config::parse`].
pub trait BreakageLaw: std::fmt::Debug + Send + Sync {
    /// The `model` name of its `[[breakage]]` table.
    fn name(&self) -> &'static str;
    /// During a loading whose specific energy is now `spec` (J/kg), of a particle of `mass`
    /// (kg) and diameter `d` (m): the t10 (%) of a break now, if it breaks. `u` draws a
    /// uniform number when the law needs one.
    fn during(&self, memory: &mut Loading, spec: f64, mass: f64, d: f64, u: &mut dyn FnMut() -> f64) -> Option<f64>;
    /// When the loading has ended at `peak` (J/kg): the t10 of a break, if it broke.
    fn at_end(&self, memory: &mut Loading, peak: f64, mass: f64, d: f64) -> Option<f64>;
    /// The t10 (%) of a break at specific energy `e` (J/kg) of a particle of diameter `d`.
    fn t10(&self, e: f64, d: f64) -> f64;
}

/// A model's verdict on one impact of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// Survives; its state (e.g. damage) may have changed.
    Survives,
    /// Breaks with this t10 (percent passing 1/10 of the parent size).
    Breaks { t10: f64 },
}
