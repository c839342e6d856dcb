//! Rate-dependent bond strength: σ̄c and τ̄c rise with the bond's strain rate,
//! `1 + C ln(ε̇/ε̇₀)` (Johnson & Cook 1983 eq. 1's rate term; rock DIF data, Zhang & Zhao 2014
//! §5). The twin's truth uses the power law `(ε̇/ε̇₀)ⁿ` (CEB-FIP Model Code 1990)
//! instead, so that the library never fits the very form that made the data. Physics in
//! `bond/laws.rs`.

use super::{each_bond, Effect, EffectParam, EquivCtx, Kind};
use crate::discrepancy::observable::Observable;

pub struct RateStrength;

const PARAMS: &[EffectParam] = &[EffectParam { name: "coefficient", unit: "1 (per ln of strain rate)", lower: 0.0, upper: 0.3, null: 0.0, typical: 0.05 }];

impl Effect for RateStrength {
    fn name(&self) -> &'static str {
        "rate_strength"
    }
    fn summary(&self) -> &'static str {
        "bond strengths rise with the bond strain rate: σ̄c·(1 + C ln(ε̇/ε̇₀))"
    }
    fn citation(&self) -> &'static str {
        "Johnson & Cook (1983), Proc. 7th Int. Symp. Ballistics, 541–547, eq. 1; Zhang & Zhao (2014), Rock Mech. Rock Eng. 47, 1411–1478, §5"
    }
    fn kind(&self) -> Kind {
        Kind::Physics
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn settings(&self) -> &'static [(&'static str, f64, &'static str)] {
        &[("reference_rate", 10.0, "ε̇₀, 1/s: where the base σ̄c holds")]
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::TensileStrength, Observable::UcsStrength, Observable::T10, Observable::Power, Observable::MassFlow, Observable::P80, Observable::PsdPassing]
    }
    fn edit(&self, doc: &mut toml::Table, phi: &[f64], settings: &dyn Fn(&str) -> f64, truth: bool) -> Result<bool, String> {
        let mut law = toml::Table::new();
        law.insert("form".into(), toml::Value::String(if truth { "power" } else { "log_linear" }.into()));
        law.insert("coefficient".into(), toml::Value::Float(phi[0]));
        law.insert("reference_rate".into(), toml::Value::Float(settings("reference_rate")));
        Ok(each_bond(doc, |b| {
            b.insert("rate_strength".into(), toml::Value::Table(law.clone()));
        }))
    }
    fn truth_form(&self) -> &'static str {
        "power law (ε̇/ε̇₀)ⁿ with n = the hidden value"
    }
    /// The log-linear law k(1 + C ln x) closest (least squares in ln) to the truth's xⁿ over
    /// the strain rates at which the truth's bonds failed (x = ε̇/ε̇₀): k absorbs the level (as
    /// σ̄c does in the fit), C is the equivalent.
    fn equivalent(&self, value: &[f64], ctx: &EquivCtx, settings: &dyn Fn(&str) -> f64) -> Vec<f64> {
        let n = value[0];
        let xs: Vec<f64> = ctx.failure_rates.iter().filter(|r| **r > 0.0).map(|r| r / settings("reference_rate")).collect();
        if xs.len() < 2 || n == 0.0 {
            return vec![n];
        }
        let misfit = |c: f64| {
            let d: Vec<f64> = xs.iter().map(|x| n * x.ln() - (1.0 + c * x.ln()).max(1e-9).ln()).collect();
            let m = d.iter().sum::<f64>() / d.len() as f64;
            d.iter().map(|v| (v - m).powi(2)).sum::<f64>()
        };
        let (mut lo, mut hi) = (0.0, 2.0);
        for _ in 0..200 {
            let (a, b) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if misfit(a) < misfit(b) { hi = b } else { lo = a }
        }
        vec![0.5 * (lo + hi)]
    }
}
