//! `[[breakage]]` tables: a replacement model for one material (a material without one breaks
//! by its bonds, if it has any). Every key is checked; errors name `breakage[k].key`.

use super::BreakageLaw;
use super::ab_t10::AbT10;
use super::drop_weight::{DropWeight, DropWeightLaw};
use super::tavares::Tavares;
use super::tfamily::{Row, TFamily, TFamilyError};
use crate::config::ConfigError;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct BreakageCfg {
    pub material: String,
    /// `ab_t10`, `tavares` or `drop_weight`.
    pub model: String,
    /// The model's own keys.
    #[serde(flatten)]
    pub params: toml::Table,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TavaresCfg {
    e_inf: f64,
    d0: f64,
    phi: f64,
    sigma: f64,
    e_max_ratio: f64,
    gamma: f64,
    a: f64,
    b_prime: f64,
    t_family: Vec<Row>,
    min_size: f64,
    max_overlap: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AbT10Cfg {
    a: f64,
    b: f64,
    selection: f64,
    t_family: Vec<Row>,
    min_size: f64,
    max_overlap: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DropWeightCfg {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    /// Ab–t10 A (%) and b (t/kWh) for the progeny of a break.
    t10_a: f64,
    t10_b: f64,
    t_family: Vec<Row>,
    min_size: f64,
    max_overlap: Option<f64>,
}

/// What a loading's energy is (DESIGN §4.9).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadingEnergy {
    /// The larger of the energy a particle absorbed from the contacts that began this step
    /// (its share of ½ m* v_n², forces.rs) and the contact energy it holds: an impact is
    /// judged on its kinetic energy as in the drop-weight tests the models were fitted to,
    /// whatever the restitution; a slow squeeze by the energy it builds up.
    Impact,
    /// The contact energy held at the loading's peak only: at a restitution of 0.5 that is
    /// ≈ 55 % of an impact's energy (the rest is damped on the way in).
    Stored,
}

#[derive(Clone, Debug)]
pub struct MaterialBreakage {
    pub law: std::sync::Arc<dyn BreakageLaw>,
    pub loading_energy: LoadingEnergy,
    pub t_family: TFamily,
    /// Progeny finer than this are accounted fines, m.
    pub min_size: f64,
    /// Bound on the overlap between placed progeny, fraction of the smaller radius.
    pub max_overlap: f64,
}

impl MaterialBreakage {
    pub fn name(&self) -> &'static str {
        self.law.name()
    }
}

pub fn parse(cfg: &BreakageCfg, k: usize, file: &Path) -> Result<MaterialBreakage, ConfigError> {
    let key = |n: &str| format!("breakage[{k}].{n}");
    let bad = |n: &str, m: String| ConfigError::invalid(file, key(n), m);
    let mut params = cfg.params.clone();
    let loading_energy = match params.remove("loading_energy") {
        None => LoadingEnergy::Impact,
        Some(toml::Value::String(v)) if v == "impact" => LoadingEnergy::Impact,
        Some(toml::Value::String(v)) if v == "stored" => LoadingEnergy::Stored,
        Some(v) => return Err(bad("loading_energy", format!("must be \"impact\" or \"stored\" (got {v})"))),
    };
    let table = toml::Value::Table(params);
    let typed = |e: toml::de::Error| ConfigError::invalid(file, format!("breakage[{k}]"), format!("{} model: {}", cfg.model, e.to_string().trim_end()));
    let positive = |n: &str, v: f64| if v > 0.0 && v.is_finite() { Ok(()) } else { Err(bad(n, format!("must be positive (got {v})"))) };
    let percent = |n: &str, v: f64| if v > 0.0 && v <= 100.0 { Ok(()) } else { Err(bad(n, format!("must be in (0, 100] % (got {v})"))) };
    let family = |rows: &[Row]| {
        TFamily::new(rows).map_err(|e| match e {
            TFamilyError::Row { index, message } => bad(&format!("t_family[{index}]"), message),
            TFamilyError::Table(m) => bad("t_family", m),
        })
    };
    let overlap = |v: Option<f64>| {
        let v = v.unwrap_or(0.5);
        if (0.0..1.0).contains(&v) { Ok(v) } else { Err(bad("max_overlap", format!("must be in [0, 1) of the smaller radius (got {v})"))) }
    };
    // The registry of laws: one arm per model.
    let (law, rows, min_size, max_overlap): (std::sync::Arc<dyn BreakageLaw>, _, _, _) = match cfg.model.as_str() {
        "tavares" => {
            let c: TavaresCfg = table.try_into().map_err(typed)?;
            for (n, v) in [("e_inf", c.e_inf), ("d0", c.d0), ("phi", c.phi), ("sigma", c.sigma), ("gamma", c.gamma), ("b_prime", c.b_prime)] {
                positive(n, v)?;
            }
            percent("a", c.a)?;
            if !(c.e_max_ratio > 1.0 && c.e_max_ratio.is_finite()) {
                return Err(bad("e_max_ratio", format!("Emax/E50 must be > 1 (got {})", c.e_max_ratio)));
            }
            let m = Tavares { e_inf: c.e_inf, d0: c.d0, phi: c.phi, sigma: c.sigma, e_max_ratio: c.e_max_ratio, gamma: c.gamma, a: c.a, b_prime: c.b_prime };
            (std::sync::Arc::new(m), c.t_family, c.min_size, c.max_overlap)
        }
        "ab_t10" => {
            let c: AbT10Cfg = table.try_into().map_err(typed)?;
            percent("a", c.a)?;
            positive("b", c.b)?;
            positive("selection", c.selection)?;
            (std::sync::Arc::new(AbT10 { a: c.a, b: c.b, selection: c.selection }), c.t_family, c.min_size, c.max_overlap)
        }
        "drop_weight" => {
            let c: DropWeightCfg = table.try_into().map_err(typed)?;
            for (n, v) in [("a", c.a), ("b", c.b), ("c", c.c), ("d", c.d), ("t10_b", c.t10_b)] {
                positive(n, v)?;
            }
            percent("t10_a", c.t10_a)?;
            let law = DropWeightLaw { weight: DropWeight { a: c.a, b: c.b, c: c.c, d: c.d }, sizes: AbT10 { a: c.t10_a, b: c.t10_b, selection: 1.0 } };
            (std::sync::Arc::new(law), c.t_family, c.min_size, c.max_overlap)
        }
        other => return Err(bad("model", format!("unknown model \"{other}\"; allowed: ab_t10, tavares, drop_weight (bonded breakage needs no [[breakage]] table)"))),
    };
    positive("min_size", min_size)?;
    Ok(MaterialBreakage { law, loading_energy, t_family: family(&rows)?, min_size, max_overlap: overlap(max_overlap)? })
}
