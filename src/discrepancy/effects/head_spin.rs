//! Head spin: the mantle's rolling on the bed, prescribed as φ̇ = ratio × ω (seed 004 §2.2's
//! counter-rotation; DESIGN §4.7). The base scenario's own head-spin mode is replaced.

use super::{Effect, EffectParam, Kind};
use crate::discrepancy::observable::Observable;

pub struct HeadSpin;

const PARAMS: &[EffectParam] = &[EffectParam { name: "ratio", unit: "1 (φ̇/ω)", lower: -0.05, upper: 0.05, null: 0.0, typical: -0.01 }];

impl Effect for HeadSpin {
    fn name(&self) -> &'static str {
        "head_spin"
    }
    fn summary(&self) -> &'static str {
        "mantle counter-rotation φ̇ = ratio·ω (rolling on the bed)"
    }
    fn citation(&self) -> &'static str {
        "seed 004 (Johansson et al. 2016, Miner. Eng.) §2.2: counter-rotation for the mantle's rolling motion"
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
        let mut spin = toml::Table::new();
        if phi[0] == 0.0 {
            spin.insert("mode".into(), toml::Value::String("none".into()));
        } else {
            spin.insert("mode".into(), toml::Value::String("ratio".into()));
            spin.insert("ratio".into(), toml::Value::Float(phi[0]));
        }
        c.insert("head_spin".into(), toml::Value::Table(spin));
        Ok(true)
    }
}
