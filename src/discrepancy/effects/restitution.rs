//! Restitution of unbonded rock contacts: the scenario's coefficient e of every rock–rock
//! interaction shifted by Δe (kept within [0.05, 0.95]); the dashpot then follows
//! β = ln e/√(ln²e + π²) (DESIGN §4.1, Tsuji et al. 1992, Powder Technol. 71, 239–250).

use super::{Effect, EffectParam, Kind, each_rock_interaction, float};
use crate::discrepancy::observable::Observable;

pub struct Restitution;

const PARAMS: &[EffectParam] = &[EffectParam { name: "shift", unit: "1 (Δe)", lower: -0.4, upper: 0.4, null: 0.0, typical: 0.2 }];

impl Effect for Restitution {
    fn name(&self) -> &'static str {
        "restitution"
    }
    fn summary(&self) -> &'static str {
        "restitution of unbonded rock–rock contacts shifted by Δe"
    }
    fn citation(&self) -> &'static str {
        "Tsuji, Tanaka & Ishida (1992), Powder Technol. 71, 239–250 (restitution-damping relation)"
    }
    fn kind(&self) -> Kind {
        Kind::Physics
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::Power, Observable::MassFlow, Observable::P80, Observable::PsdPassing, Observable::T10]
    }
    fn edit(&self, doc: &mut toml::Table, phi: &[f64], _: &dyn Fn(&str) -> f64, _truth: bool) -> Result<bool, String> {
        Ok(each_rock_interaction(doc, |t| {
            if let Some(e) = float(t, "restitution") {
                t.insert("restitution".into(), toml::Value::Float((e + phi[0]).clamp(0.05, 0.95)));
            }
        }))
    }
}
