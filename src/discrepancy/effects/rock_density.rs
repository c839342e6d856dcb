//! Rock density: the meta-particles' mass corrected for their packing density (seed 004 §4:
//! "the meta-particles have an initial packing density of around 0.8", which skews the mass
//! flow). Every rock material's density × (1 + δ).

use super::{Effect, EffectParam, Kind, float, rock_materials};
use crate::discrepancy::observable::Observable;

pub struct RockDensity;

const PARAMS: &[EffectParam] = &[EffectParam { name: "increase", unit: "1 (δ: ρ × (1 + δ))", lower: -0.4, upper: 1.0, null: 0.0, typical: 0.2 }];

impl Effect for RockDensity {
    fn name(&self) -> &'static str {
        "rock_density"
    }
    fn summary(&self) -> &'static str {
        "rock (meta-particle) density × (1 + δ): the packing-density correction of the mass"
    }
    fn citation(&self) -> &'static str {
        "seed 004 (Johansson et al. 2016, Miner. Eng.) §4: packing density of the meta-particles skews the mass flow"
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
        let rocks = rock_materials(doc);
        let Some(toml::Value::Array(ms)) = doc.get_mut("material") else { return Ok(false) };
        let mut any = false;
        for m in ms.iter_mut() {
            let toml::Value::Table(t) = m else { continue };
            if t.get("name").and_then(|n| n.as_str()).is_some_and(|n| rocks.iter().any(|r| r == n))
                && let Some(d) = float(t, "density")
            {
                t.insert("density".into(), toml::Value::Float(d * (1.0 + phi[0])));
                any = true;
            }
        }
        Ok(any)
    }
}
