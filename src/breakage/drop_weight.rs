//! Drop-weight breakage probability (Bwalya & Chimwani; seed 002 eq. 2–3): a threshold energy
//! `Ex0 = a · m^b` (m in grams, Ex0 in J, seed 002 table 3) below which an impact never damages
//! a particle, and above it a probability that grows with the number n of such impacts and with
//! the excess energy: `P = 1 − exp(−c · n^d · (E − Ex0)/Ex0)`. (Eq. 2 in the seed's text lost
//! its layout; this is its reading with c and d the deterioration parameters the text names.)

#[derive(Clone, Debug, PartialEq)]
pub struct DropWeight {
    /// a, J/g^b; b.
    pub a: f64,
    pub b: f64,
    /// c, d: deterioration with the impact count.
    pub c: f64,
    pub d: f64,
}

/// Seed 002 table 3: silica (SG 2.65) and dolomite (SG 2.85), Ex0 = a m^b with m in g.
pub const SILICA: (f64, f64) = (0.3, 0.99);
pub const DOLOMITE: (f64, f64) = (0.33, 0.37);

impl DropWeight {
    /// Threshold energy (J) of a particle of mass `mass` (kg).
    pub fn threshold(&self, mass: f64) -> f64 {
        self.a * (mass * 1e3).powf(self.b)
    }

    /// Probability of breaking at the n-th impact above the threshold, impact energy `e` (J).
    pub fn probability(&self, mass: f64, e: f64, n: u32) -> f64 {
        let x0 = self.threshold(mass);
        if e <= x0 {
            return 0.0;
        }
        1.0 - (-self.c * (n as f64).powf(self.d) * (e - x0) / x0).exp()
    }

    /// The impact energy (J) at which the n-th impact above the threshold breaks the particle,
    /// for a uniform u ∈ [0, 1): the inverse of P(n, E) (eq. 2).
    pub fn breaking_energy(&self, mass: f64, n: u32, u: f64) -> f64 {
        let x0 = self.threshold(mass);
        x0 * (1.0 - (1.0 - u).ln() / (self.c * (n as f64).powf(self.d)))
    }

    /// One impact of energy `e` (J); `count` is the particle's number of impacts above the
    /// threshold so far, incremented here. The progeny's t10 comes from the Ab–t10 form with
    /// the specific energy (the drop-weight model itself says only whether it breaks).
    pub fn impact(&self, mass: f64, e: f64, count: &mut u32, u: f64) -> bool {
        if e <= self.threshold(mass) {
            return false;
        }
        *count += 1;
        u < self.probability(mass, e, *count)
    }
}

/// The drop-weight law as a replacement model: the threshold and impact-count probability
/// decide whether a particle breaks, the Ab–t10 law `sizes` how finely (its selection unused).
#[derive(Clone, Debug, PartialEq)]
pub struct DropWeightLaw {
    pub weight: DropWeight,
    pub sizes: super::ab_t10::AbT10,
}

/// Breaks the moment the loading's energy reaches the breaking energy drawn for this loading
/// (its probability after the impacts above the threshold so far); a loading above the
/// threshold that did not break it counts.
impl super::BreakageLaw for DropWeightLaw {
    fn name(&self) -> &'static str {
        "drop_weight"
    }
    fn during(&self, memory: &mut super::Loading, spec: f64, mass: f64, _d: f64, u: &mut dyn FnMut() -> f64) -> Option<f64> {
        let n = memory.count + 1;
        let thr = *memory.threshold.get_or_insert_with(|| self.weight.breaking_energy(mass, n, u()) / mass);
        (spec >= thr).then(|| self.sizes.t10(spec))
    }
    fn at_end(&self, memory: &mut super::Loading, peak: f64, mass: f64, _d: f64) -> Option<f64> {
        if peak * mass > self.weight.threshold(mass) {
            memory.count += 1;
        }
        None
    }
    fn t10(&self, e: f64, _d: f64) -> f64 {
        self.sizes.t10(e)
    }
}
