//! Optional physics of a bond family beyond the elastic-brittle parallel bond: viscous bond
//! damping, a strain-rate-dependent strength and a size-dependent strength. Each is a
//! `[[bond]]` key whose TOML table *is* the parameter struct below; all are off by default,
//! and a family without them behaves exactly as the plain parallel bond.
//!
//! - **Bond damping** (`damping_ratio = ζ̄`): a dashpot in parallel with each of the bond's four
//!   springs, `c = 2ζ̄√(m* k)` with k = k̄nA, k̄sA, k̄sJ, k̄nI and m* the reduced mass (inertia
//!   for the moments), the viscous element of Cundall & Strack (1979), *Géotechnique* 29,
//!   47–65, eq. 3, applied to the bond. It dissipates the vibration of intact material,
//!   including the elastic waves a failure releases: the heat loss at breakage that seed 004
//!   §4–5 finds missing. Failure is still judged on the springs' loads (damping dissipates, it
//!   does not strengthen). The dissipated energy is booked in the ledger.
//! - **Rate-dependent strength** (`rate_strength`): σ̄c and τ̄c scaled by a dynamic increase
//!   factor of the bond's strain rate ε̇ = |v_rel| / d (relative velocity at the contact point
//!   over the centre distance, low-pass filtered over `filter_time`):
//!   `log_linear`: 1 + C ln(ε̇/ε̇₀), the strain-rate term of Johnson & Cook (1983), *Proc. 7th
//!   Int. Symp. Ballistics*, 541–547, eq. 1, the form rock DIF data are usually fitted with
//!   (Zhang & Zhao 2014, *Rock Mech. Rock Eng.* 47, 1411–1478, §5);
//!   `power`: (ε̇/ε̇₀)ⁿ, the CEB-FIP Model Code 1990 form. Below `static_rate` the
//!   factor stays at its static value; it never falls below 0.05.
//! - **Size-dependent strength** (`size_strength`): σ̄c and τ̄c of every bond of a cluster scaled
//!   by the cluster's size D (equivalent diameter of its spheres' volume, `(6V/π)^⅓`) when the
//!   bonds are created: `power`: (D/D_ref)^−α, Weibull's weakest-link size effect (Weibull
//!   1939, *Ing. Vetensk. Akad. Handl.* 151; α = 3/m for modulus m); `bazant`:
//!   √((1 + D_ref/D₀)/(1 + D/D₀)), Bažant's size effect law (Bažant 1984, *J. Eng. Mech.* 110,
//!   518–535), normalised to 1 at D_ref.

use serde::{Deserialize, Serialize};

/// Smallest factor a rate law may give (a strength never vanishes).
pub const MIN_RATE_FACTOR: f64 = 0.05;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RateForm {
    /// 1 + C ln(ε̇/ε̇₀)
    #[default]
    LogLinear,
    /// (ε̇/ε̇₀)^C
    Power,
}

/// `rate_strength = { form = "log_linear", coefficient = 0.05, reference_rate = 10.0 }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateStrength {
    #[serde(default)]
    pub form: RateForm,
    /// C of the log-linear law, or the exponent n of the power law.
    pub coefficient: f64,
    /// ε̇₀, 1/s: the rate at which σ̄c and τ̄c are the `[[bond]]` values.
    pub reference_rate: f64,
    /// Below this rate (1/s) the factor no longer changes (default ε̇₀ / 1000).
    pub static_rate: Option<f64>,
    /// Time constant of the strain-rate filter, s (default 1e-5: many bond vibration periods,
    /// shorter than any loading the machines apply).
    #[serde(default = "default_filter_time")]
    pub filter_time: f64,
}

fn default_filter_time() -> f64 {
    1e-5
}

impl RateStrength {
    pub fn static_rate(&self) -> f64 {
        self.static_rate.unwrap_or(1e-3 * self.reference_rate)
    }

    /// The dynamic increase factor at strain rate `rate` (1/s).
    pub fn factor(&self, rate: f64) -> f64 {
        let x = rate.max(self.static_rate()) / self.reference_rate;
        let f = match self.form {
            RateForm::LogLinear => 1.0 + self.coefficient * x.ln(),
            RateForm::Power => x.powf(self.coefficient),
        };
        f.max(MIN_RATE_FACTOR)
    }

    /// Checks the ranges; `key` prefixes the key names in the message.
    pub fn check(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, m: String| Err((k.to_string(), m));
        if !(self.coefficient.is_finite() && (0.0..=1.0).contains(&self.coefficient)) {
            return bad("coefficient", format!("must be in [0, 1] (got {})", self.coefficient));
        }
        if !(self.reference_rate > 0.0 && self.reference_rate.is_finite()) {
            return bad("reference_rate", format!("must be a positive strain rate, 1/s (got {})", self.reference_rate));
        }
        if let Some(s) = self.static_rate
            && !(s > 0.0 && s < self.reference_rate)
        {
            return bad("static_rate", format!("must be in (0, reference_rate = {}) (got {s})", self.reference_rate));
        }
        if !(self.filter_time > 0.0 && self.filter_time.is_finite()) {
            return bad("filter_time", format!("must be a positive time, s (got {})", self.filter_time));
        }
        Ok(())
    }
}

/// `size_strength = { form = "power", exponent = 0.2, reference_size = 0.005 }` or
/// `{ form = "bazant", transition_size = 0.002, reference_size = 0.005 }` (sizes in m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "snake_case", deny_unknown_fields)]
pub enum SizeStrength {
    Power { exponent: f64, reference_size: f64 },
    Bazant { transition_size: f64, reference_size: f64 },
}

impl SizeStrength {
    /// Strength factor of a cluster of equivalent diameter `d` (m).
    pub fn factor(&self, d: f64) -> f64 {
        match *self {
            SizeStrength::Power { exponent, reference_size } => (d / reference_size).powf(-exponent),
            SizeStrength::Bazant { transition_size, reference_size } => ((1.0 + reference_size / transition_size) / (1.0 + d / transition_size)).sqrt(),
        }
    }

    pub fn check(&self) -> Result<(), (String, String)> {
        let (name, v, r) = match *self {
            SizeStrength::Power { exponent, reference_size } => {
                if !(exponent.is_finite() && (-1.0..=1.0).contains(&exponent)) {
                    return Err(("exponent".into(), format!("must be in [-1, 1] (got {exponent})")));
                }
                ("reference_size", reference_size, reference_size)
            }
            SizeStrength::Bazant { transition_size, reference_size } => ("transition_size", transition_size, reference_size),
        };
        if !(v > 0.0 && v.is_finite()) {
            return Err((name.into(), format!("must be a positive length, m (got {v})")));
        }
        if !(r > 0.0 && r.is_finite()) {
            return Err(("reference_size".into(), format!("must be a positive length, m (got {r})")));
        }
        Ok(())
    }
}

/// What a bond family does besides the plain parallel bond (shared by all its bonds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BondLaw {
    /// ζ̄, fraction of critical damping of each bond spring (0: none).
    pub damping_ratio: f64,
    pub rate: Option<RateStrength>,
    /// The bond model and its own parameters (`[[bond]] model = "…"`; `model.rs`).
    #[serde(flatten)]
    pub model: super::ModelLaw,
}

/// Equivalent diameter `(6V/π)^⅓` of the spheres' total volume.
pub fn equivalent_diameter(volume: f64) -> f64 {
    (6.0 * volume / std::f64::consts::PI).cbrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_laws_are_one_at_the_reference_and_floor_below_the_static_rate() {
        for form in [RateForm::LogLinear, RateForm::Power] {
            let r = RateStrength { form, coefficient: 0.1, reference_rate: 10.0, static_rate: None, filter_time: 1e-5 };
            assert!((r.factor(10.0) - 1.0).abs() < 1e-15);
            assert_eq!(r.factor(1e-6), r.factor(1e-2));
            assert!(r.factor(100.0) > 1.2);
        }
        let r = RateStrength { form: RateForm::LogLinear, coefficient: 0.1, reference_rate: 10.0, static_rate: None, filter_time: 1e-5 };
        assert!((r.factor(10.0 * std::f64::consts::E) - 1.1).abs() < 1e-12);
    }

    #[test]
    fn size_laws_are_one_at_the_reference_size() {
        let p = SizeStrength::Power { exponent: 0.3, reference_size: 5e-3 };
        let b = SizeStrength::Bazant { transition_size: 2e-3, reference_size: 5e-3 };
        for s in [p, b] {
            assert!((s.factor(5e-3) - 1.0).abs() < 1e-15);
            assert!(s.factor(10e-3) < 1.0 && s.factor(2e-3) > 1.0);
        }
        assert!((p.factor(10e-3) - 2f64.powf(-0.3)).abs() < 1e-14);
    }
}
