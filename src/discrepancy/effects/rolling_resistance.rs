//! Rolling resistance between unbonded rock spheres (grain interlock once bonds have broken):
//! EDEM's type C constant directional torque, τr = −μr |Fn| R ω̂ (Ai et al. 2011, Powder
//! Technol. 206, 269–282, model A), on every rock–rock interaction.

use super::{Effect, EffectParam, Kind, each_rock_interaction};
use crate::discrepancy::observable::Observable;

pub struct RollingResistance;

const PARAMS: &[EffectParam] = &[EffectParam { name: "rolling_friction", unit: "1", lower: 0.0, upper: 0.3, null: 0.0, typical: 0.05 }];

impl Effect for RollingResistance {
    fn name(&self) -> &'static str {
        "rolling_resistance"
    }
    fn summary(&self) -> &'static str {
        "rolling resistance μr of unbonded rock–rock contacts (interlock of broken grains)"
    }
    fn citation(&self) -> &'static str {
        "Ai, Chen, Rotter & Ooi (2011), Powder Technol. 206, 269–282 (model A, EDEM type C)"
    }
    fn kind(&self) -> Kind {
        Kind::Physics
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::UcsStrength, Observable::TensileStrength, Observable::Power, Observable::MassFlow, Observable::P80, Observable::PsdPassing]
    }
    fn edit(&self, doc: &mut toml::Table, phi: &[f64], _: &dyn Fn(&str) -> f64, _truth: bool) -> Result<bool, String> {
        Ok(each_rock_interaction(doc, |t| {
            t.insert("rolling_friction".into(), toml::Value::Float(phi[0]));
        }))
    }
}
