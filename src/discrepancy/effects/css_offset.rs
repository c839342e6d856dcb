//! CSS offset: the real closed-side setting differs from the nominal one (liner wear, the
//! setting's calibration; seed 004 §3: "the variance from calibrating and measuring the CSS").
//! `crusher.css` + Δ, in the crusher table's length unit (mm in the shipped scenarios).

use super::{Effect, EffectParam, Kind, float};
use crate::discrepancy::observable::Observable;

pub struct CssOffset;

const PARAMS: &[EffectParam] = &[EffectParam { name: "offset", unit: "crusher length unit (mm)", lower: -1.0, upper: 1.0, null: 0.0, typical: 0.3 }];

impl Effect for CssOffset {
    fn name(&self) -> &'static str {
        "css_offset"
    }
    fn summary(&self) -> &'static str {
        "closed-side setting off its nominal value by Δ (wear, setting calibration)"
    }
    fn citation(&self) -> &'static str {
        "seed 004 (Johansson et al. 2016, Miner. Eng.) §3: variance from calibrating and measuring the CSS"
    }
    fn kind(&self) -> Kind {
        Kind::Physics
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::Power, Observable::MassFlow, Observable::P80, Observable::PsdPassing]
    }
    fn edit(&self, doc: &mut toml::Table, phi: &[f64], _: &dyn Fn(&str) -> f64, _truth: bool) -> Result<bool, String> {
        let Some(toml::Value::Table(c)) = doc.get_mut("crusher") else { return Ok(false) };
        let Some(css) = float(c, "css") else { return Ok(false) };
        c.insert("css".into(), toml::Value::Float(css + phi[0]));
        Ok(true)
    }
}
