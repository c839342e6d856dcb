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

/// A model's verdict on one impact of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// Survives; its state (e.g. damage) may have changed.
    Survives,
    /// Breaks with this t10 (percent passing 1/10 of the parent size).
    Breaks { t10: f64 },
}
