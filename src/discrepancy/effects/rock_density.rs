//! Rock density: the meta-particles' mass corrected for their packing density (seed 004 §4:
//! "the meta-particles have an initial packing density of around 0.8", which skews the mass
//! flow). Every rock material's density × (1 + δ); a crusher's regulated feed (`hold_up`, kg)
//! with it, since the hold-up stands for the rock a choke-fed chamber holds — a volume, whose
//! mass the density scales (without it a denser rock would mean fewer rocks in the chamber).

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
        if any
            && let Some(toml::Value::Table(c)) = doc.get_mut("crusher")
            && let Some(toml::Value::Table(f)) = c.get_mut("feed")
            && let Some(toml::Value::Table(q)) = f.get_mut("continuous")
            && let Some(h) = float(q, "hold_up")
        {
            q.insert("hold_up".into(), toml::Value::Float(h * (1.0 + phi[0])));
        }
        Ok(any)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edited(text: &str, delta: f64) -> toml::Table {
        let mut doc: toml::Table = text.parse().unwrap();
        assert!(RockDensity.edit(&mut doc, &[delta], &|_| 0.0, false).unwrap());
        doc
    }

    #[test]
    fn density_and_a_regulated_hold_up_scale_together() {
        let text = r#"
[[material]]
name = "granite"
density = 2650.0
[[material]]
name = "steel"
density = 7800.0
[crusher]
mantle_material = "steel"
[crusher.feed]
material = "granite"
[crusher.feed.continuous]
level_height = 32.0
hold_up = 4.0e-3
"#;
        let doc = edited(text, 0.3);
        let ms = doc["material"].as_array().unwrap();
        let density = |k: usize| ms[k]["density"].as_float().unwrap();
        assert!((density(0) - 2650.0 * 1.3).abs() < 1e-9, "rock density {}", density(0));
        assert_eq!(density(1), 7800.0, "the steel is not rock");
        let hold_up = doc["crusher"]["feed"]["continuous"]["hold_up"].as_float().unwrap();
        assert!((hold_up - 4.0e-3 * 1.3).abs() < 1e-15, "hold-up {hold_up}");
        // A level-regulated (or batch) feed has no mass to scale.
        let level = edited(&text.replace("hold_up = 4.0e-3\n", ""), 0.3);
        assert!(level["crusher"]["feed"]["continuous"].get("hold_up").is_none());
    }
}
