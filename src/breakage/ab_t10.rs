//! Ab–t10 breakage (JKMRC; seed 000 runs it in Rocky): `t10 = A (1 − exp(−b · Ecs))` with Ecs
//! the specific impact energy in kWh/t, a selection function `P = 1 − exp(−s · Ecs)` with the
//! coefficient s in kg/J (seed 000 table 4: 0.002 kg/J) and Ecs in J/kg, and a minimum
//! fragment size below which progeny mass is kept as fines (seed 000: 0.3 mm).

#[derive(Clone, Debug, PartialEq)]
pub struct AbT10 {
    /// A, percent (0, 100].
    pub a: f64,
    /// b, t/kWh.
    pub b: f64,
    /// Selection-function coefficient s, kg/J.
    pub selection: f64,
}

/// Breaks the moment the loading's energy reaches a threshold drawn from the selection
/// function when the loading starts (for one impact: with probability P(E_peak)).
impl super::BreakageLaw for AbT10 {
    fn name(&self) -> &'static str {
        "ab_t10"
    }
    fn during(&self, memory: &mut super::Loading, spec: f64, _mass: f64, _d: f64, u: &mut dyn FnMut() -> f64) -> Option<f64> {
        let thr = *memory.threshold.get_or_insert_with(|| self.threshold(u()));
        (spec >= thr).then(|| AbT10::t10(self, spec))
    }
    fn at_end(&self, _: &mut super::Loading, _peak: f64, _mass: f64, _d: f64) -> Option<f64> {
        None
    }
    fn t10(&self, e: f64, _d: f64) -> f64 {
        AbT10::t10(self, e)
    }
}

/// J/kg per kWh/t.
pub const J_PER_KG_PER_KWH_PER_T: f64 = 3600.0;

impl AbT10 {
    /// t10 in percent for a specific energy in J/kg.
    pub fn t10(&self, ecs: f64) -> f64 {
        self.a * (1.0 - (-self.b * ecs / J_PER_KG_PER_KWH_PER_T).exp())
    }

    /// Probability that an impact of specific energy `ecs` (J/kg) breaks the particle.
    pub fn probability(&self, ecs: f64) -> f64 {
        1.0 - (-self.selection * ecs.max(0.0)).exp()
    }

    /// The specific energy at which a particle breaks in its current loading, for a uniform
    /// u ∈ [0, 1): P(threshold ≤ E) = 1 − exp(−s E), the selection function, so breaking when
    /// the held energy reaches it is the same as breaking with probability P(E_peak).
    pub fn threshold(&self, u: f64) -> f64 {
        -(1.0 - u).ln() / self.selection
    }
}
