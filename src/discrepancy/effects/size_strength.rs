//! Size-dependent bond strength: every bond of a cluster (specimen, rock) has its strengths
//! scaled by the cluster's size, `(D/D_ref)^−α` (Weibull's weakest link, 1939). The twin's
//! truth uses Bažant's size effect law √((1 + D_ref/D₀)/(1 + D/D₀)) (Bažant 1984, J. Eng.
//! Mech. 110, 518–535) instead. Physics in `bond/laws.rs`.

use super::{Effect, EffectParam, EquivCtx, Kind, each_bond, line_fit};
use crate::discrepancy::observable::Observable;

pub struct SizeStrength;

const PARAMS: &[EffectParam] = &[EffectParam { name: "exponent", unit: "1", lower: -0.5, upper: 1.0, null: 0.0, typical: 0.2 }];

impl Effect for SizeStrength {
    fn name(&self) -> &'static str {
        "size_strength"
    }
    fn summary(&self) -> &'static str {
        "bond strengths fall with the size D of the bonded body: σ̄c·(D/D_ref)^−α"
    }
    fn citation(&self) -> &'static str {
        "Weibull (1939), Ing. Vetensk. Akad. Handl. 151 (weakest link, α = 3/m); Bažant (1984), J. Eng. Mech. 110, 518–535 (twin form)"
    }
    fn kind(&self) -> Kind {
        Kind::Physics
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn settings(&self) -> &'static [(&'static str, f64, &'static str)] {
        &[("reference_size", 0.005, "D_ref, m: where the base σ̄c holds"), ("transition_size", 0.003, "D₀ of the twin's Bažant law, m")]
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::TensileStrength, Observable::UcsStrength, Observable::T10, Observable::Power, Observable::MassFlow, Observable::P80, Observable::PsdPassing]
    }
    fn edit(&self, doc: &mut toml::Table, phi: &[f64], settings: &dyn Fn(&str) -> f64, truth: bool) -> Result<bool, String> {
        let mut law = toml::Table::new();
        law.insert("reference_size".into(), toml::Value::Float(settings("reference_size")));
        if truth {
            // The hidden value is α of the equivalent power law at D_ref; D₀ sets the shape:
            // Bažant's local log-slope at D is −½ D/(D + D₀), so D₀ = D_ref (1 − 2α)/(2α).
            law.insert("form".into(), toml::Value::String("bazant".into()));
            law.insert("transition_size".into(), toml::Value::Float(bazant_d0(phi[0], settings("reference_size"), settings("transition_size"))));
        } else {
            law.insert("form".into(), toml::Value::String("power".into()));
            law.insert("exponent".into(), toml::Value::Float(phi[0]));
        }
        Ok(each_bond(doc, |b| {
            b.insert("size_strength".into(), toml::Value::Table(law.clone()));
        }))
    }
    fn truth_form(&self) -> &'static str {
        "Bažant's size effect law with the local log-slope −α at D_ref"
    }
    /// Least-squares log-log slope of the truth's Bažant factor over the bodies' sizes.
    fn equivalent(&self, value: &[f64], ctx: &EquivCtx, settings: &dyn Fn(&str) -> f64) -> Vec<f64> {
        let d0 = bazant_d0(value[0], settings("reference_size"), settings("transition_size"));
        let law = crate::bond::SizeStrength::Bazant { transition_size: d0, reference_size: settings("reference_size") };
        let pts: Vec<(f64, f64)> = ctx.cluster_diameters.iter().map(|d| (d.ln(), law.factor(*d).ln())).collect();
        if pts.len() < 2 || value[0] == 0.0 {
            return value.to_vec();
        }
        vec![-line_fit(&pts).1]
    }
}

/// D₀ of the Bažant law whose log-slope at D_ref is −α (0 < α < ½); outside that range the
/// law cannot reach the slope, and the setting `transition_size` is used.
fn bazant_d0(alpha: f64, d_ref: f64, fallback: f64) -> f64 {
    if alpha > 0.0 && alpha < 0.5 { d_ref * (1.0 - 2.0 * alpha) / (2.0 * alpha) } else { fallback }
}
