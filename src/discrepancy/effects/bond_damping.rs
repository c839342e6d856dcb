//! Bond damping: dashpots beside the bond springs dissipate the vibration of intact material,
//! including the elastic waves a failure releases — the heat loss at breakage seed 004 §4–5
//! finds missing ("all stored elastic energy is released into kinetic energy"). Viscous
//! element of Cundall & Strack (1979) applied to the bond; physics and energy booking in
//! `bond/laws.rs`, `bond/force.rs`.

use super::{Effect, EffectParam, Kind, each_bond};
use crate::discrepancy::observable::Observable;

pub struct BondDamping;

const PARAMS: &[EffectParam] = &[EffectParam { name: "damping_ratio", unit: "1 (of critical)", lower: 0.0, upper: 2.0, null: 0.0, typical: 0.3 }];

impl Effect for BondDamping {
    fn name(&self) -> &'static str {
        "bond_damping"
    }
    fn summary(&self) -> &'static str {
        "dashpots in the bonds dissipate vibration and the energy released at failure (heat loss)"
    }
    fn citation(&self) -> &'static str {
        "Cundall & Strack (1979), Géotechnique 29, 47–65, eq. 3 (dashpot); seed 004 §4–5 (missing heat loss at bond failure)"
    }
    fn kind(&self) -> Kind {
        Kind::Physics
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::YoungsModulus, Observable::TensileStrength, Observable::UcsStrength, Observable::T10, Observable::Power, Observable::MassFlow, Observable::P80, Observable::PsdPassing]
    }
    fn edit(&self, doc: &mut toml::Table, phi: &[f64], _: &dyn Fn(&str) -> f64, _truth: bool) -> Result<bool, String> {
        Ok(each_bond(doc, |b| {
            b.insert("damping_ratio".into(), toml::Value::Float(phi[0]));
        }))
    }
}
