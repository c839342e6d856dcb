//! Bond-strength scatter: σ̄c and τ̄c drawn per bond from a Weibull distribution of the given
//! coefficient of variation (weakest-link heterogeneity; Potyondy & Cundall 2004 scatter
//! strengths, Weibull 1939 the distribution). The twin's truth draws from a normal
//! distribution of the same coefficient of variation instead.

use super::{Effect, EffectParam, Kind, each_bond};
use crate::discrepancy::observable::Observable;

pub struct StrengthScatter;

const PARAMS: &[EffectParam] = &[EffectParam { name: "cov", unit: "1", lower: 0.0, upper: 0.6, null: 0.0, typical: 0.2 }];

impl Effect for StrengthScatter {
    fn name(&self) -> &'static str {
        "strength_scatter"
    }
    fn summary(&self) -> &'static str {
        "bond strengths scattered per bond (Weibull of this coefficient of variation)"
    }
    fn citation(&self) -> &'static str {
        "Potyondy & Cundall (2004), Int. J. Rock Mech. Min. Sci. 41, 1329–1364; Weibull (1939), Ing. Vetensk. Akad. Handl. 151"
    }
    fn kind(&self) -> Kind {
        Kind::Physics
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::TensileStrength, Observable::UcsStrength, Observable::YoungsModulus, Observable::T10, Observable::Power, Observable::MassFlow, Observable::P80, Observable::PsdPassing]
    }
    fn edit(&self, doc: &mut toml::Table, phi: &[f64], _: &dyn Fn(&str) -> f64, truth: bool) -> Result<bool, String> {
        let cov = phi[0];
        Ok(each_bond(doc, |b| {
            b.remove("strength_cov");
            b.remove("weibull_modulus");
            if cov <= 0.0 {
                b.insert("strength_scatter".into(), toml::Value::String("none".into()));
            } else if truth {
                b.insert("strength_scatter".into(), toml::Value::String("normal".into()));
                b.insert("strength_cov".into(), toml::Value::Float(cov));
            } else {
                b.insert("strength_scatter".into(), toml::Value::String("weibull".into()));
                b.insert("weibull_modulus".into(), toml::Value::Float(weibull_modulus(cov)));
            }
        }))
    }
    fn truth_form(&self) -> &'static str {
        "normal scatter of the same coefficient of variation"
    }
}

/// The Weibull modulus m whose coefficient of variation √(Γ(1+2/m)/Γ(1+1/m)² − 1) is `cov`.
pub fn weibull_modulus(cov: f64) -> f64 {
    use statrs::function::gamma::gamma;
    let cv = |m: f64| (gamma(1.0 + 2.0 / m) / gamma(1.0 + 1.0 / m).powi(2) - 1.0).sqrt();
    // cv falls monotonically with m; bisect in ln m over [0.5, 100].
    let (mut lo, mut hi) = (0.5f64.ln(), 100f64.ln());
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if cv(mid.exp()) > cov { lo = mid } else { hi = mid }
    }
    (0.5 * (lo + hi)).exp()
}

#[cfg(test)]
mod tests {
    #[test]
    fn weibull_modulus_gives_the_coefficient_of_variation() {
        // m = 5.79 has a coefficient of variation of about 0.2 (tabulated).
        let m = super::weibull_modulus(0.2);
        assert!((m - 5.79).abs() < 0.02, "{m}");
    }
}
