//! Rate-dependent bond strength: σ̄c and τ̄c rise with the bond's strain rate,
//! `1 + C ln(ε̇/ε̇₀)` (Johnson & Cook 1983 eq. 1's rate term; rock DIF data, Zhang & Zhao 2014
//! §5). The twin's truth uses the power law `(ε̇/ε̇₀)ⁿ` (CEB-FIP Model Code 1990)
//! instead, so that the library never fits the very form that made the data. Physics in
//! `bond/laws.rs`.

use super::{Effect, EffectParam, EquivCtx, Kind, each_bond};
use crate::discrepancy::observable::Observable;

pub struct RateStrength;

const PARAMS: &[EffectParam] = &[EffectParam { name: "coefficient", unit: "1 (per ln of strain rate)", lower: 0.0, upper: 0.5, null: 0.0, typical: 0.05 }];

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
        &[
            ("reference_rate", 10.0, "ε̇₀, 1/s: where the base σ̄c holds"),
            ("filter_time", 1e-5, "time constant of the bonds' strain-rate filter, s (a fraction of the loading time sees the loading rate, not the crack-tip transient)"),
        ]
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::TensileStrength, Observable::UcsStrength, Observable::T10, Observable::Power, Observable::MassFlow, Observable::P80, Observable::PsdPassing]
    }
    fn edit(&self, doc: &mut toml::Table, phi: &[f64], settings: &dyn Fn(&str) -> f64, truth: bool) -> Result<bool, String> {
        let mut law = toml::Table::new();
        law.insert("form".into(), toml::Value::String(if truth { "power" } else { "log_linear" }.into()));
        law.insert("coefficient".into(), toml::Value::Float(phi[0]));
        law.insert("reference_rate".into(), toml::Value::Float(settings("reference_rate")));
        law.insert("filter_time".into(), toml::Value::Float(settings("filter_time")));
        Ok(each_bond(doc, |b| {
            b.insert("rate_strength".into(), toml::Value::Table(law.clone()));
        }))
    }
    fn truth_form(&self) -> &'static str {
        "power law (ε̇/ε̇₀)ⁿ with n = the hidden value"
    }
    /// The log-linear law tangent to the truth's xⁿ at the reference rate ε̇₀ (x = 1), where
    /// both give the base σ̄c: C = n. (Set ε̇₀ near the bonds' loading rates; the median
    /// failure rates are in truth.json.)
    fn equivalent(&self, value: &[f64], _ctx: &EquivCtx, _settings: &dyn Fn(&str) -> f64) -> Vec<f64> {
        value.to_vec()
    }
}
