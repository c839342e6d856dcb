//! The calibration file (`calibration/NAME.toml`): the specimen tests, the targets with their
//! uncertainties, the free micro-parameters with bounds, and the driver. Every error names the
//! file, the key and what is allowed.

use crate::config::ConfigError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    pub calibration: Meta,
    #[serde(rename = "test", default)]
    pub tests: Vec<TestCfg>,
    #[serde(rename = "target", default)]
    pub targets: Vec<TargetCfg>,
    #[serde(rename = "parameter", default)]
    pub parameters: Vec<ParameterCfg>,
    /// Fixed values of micro-parameters (same names as [[parameter]]) applied to every test,
    /// e.g. a published set to evaluate as it is.
    #[serde(default)]
    pub set: std::collections::BTreeMap<String, f64>,
    #[serde(default)]
    pub driver: DriverCfg,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    pub name: String,
    /// Seeds the design of experiments and the particle swarm.
    #[serde(default = "one")]
    pub seed: u64,
    /// Simulations run at once (default: all cores); each runs on one thread.
    pub parallel: Option<usize>,
    /// Where the source of the targets is cited (free text, copied into the report).
    pub source: Option<String>,
}

fn one() -> u64 {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestCfg {
    /// What a discrepancy study calls this test (default: its machine, `brazilian` or `ucs`).
    pub name: Option<String>,
    /// A `bpm run` scenario with a `[brazilian]` or `[ucs]` table (a discrepancy study's base
    /// model may also name a `[crusher]` scenario).
    pub scenario: String,
    /// Replicate packings of the same specimen (different packing seeds), replacing the
    /// scenario's first `[[particles_csv]]` file; default: the scenario's own packing.
    pub packings: Option<Vec<String>>,
    /// σ3 of a `[triaxial]` test's series, Pa (at least two): the friction angle, cohesion
    /// and Hoek–Brown mᵢ are fitted to its peaks, one fit per replicate packing.
    pub confining: Option<Vec<f64>>,
    /// The bond set this test starts from (a `calibrated.toml`, relative to this file), in
    /// place of the one its scenario's `[[bond]] include` names (every `[[bond]]` with an
    /// include takes it): a stage of a calibration stays reproducible after its scenario's
    /// shipped set has moved on.
    pub bonds: Option<String>,
    /// Scenario keys this test sets, as dotted paths to values (`set = {
    /// "brazilian.strength_at" = "peak" }`, each key quoted), applied after the bond set is
    /// resolved and before the free parameters (which win on the same key): like `bonds`, it
    /// keeps a stage reproducible after its scenario has moved on.
    #[serde(default)]
    pub set: toml::Table,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Property {
    /// σt from the Brazilian test, Pa.
    TensileStrength,
    /// σc from the UCS test, Pa.
    Ucs,
    /// E from the UCS test (25–50 % secant), Pa.
    YoungsModulus,
    /// ν from the UCS test.
    PoissonRatio,
    /// Mohr–Coulomb friction angle φ fitted to a triaxial series' peaks, degrees.
    FrictionAngle,
    /// Mohr–Coulomb cohesion c of the same fit, Pa.
    Cohesion,
    /// Hoek–Brown mᵢ fitted to a triaxial series' peaks (intact rock, s = 1, a = ½).
    HoekBrownMi,
}

impl Property {
    pub const ALL: [Property; 7] = [Property::TensileStrength, Property::Ucs, Property::YoungsModulus, Property::PoissonRatio, Property::FrictionAngle, Property::Cohesion, Property::HoekBrownMi];

    pub fn name(self) -> &'static str {
        match self {
            Property::TensileStrength => "tensile_strength",
            Property::Ucs => "ucs",
            Property::YoungsModulus => "youngs_modulus",
            Property::PoissonRatio => "poisson_ratio",
            Property::FrictionAngle => "friction_angle",
            Property::Cohesion => "cohesion",
            Property::HoekBrownMi => "hoek_brown_mi",
        }
    }

    /// The machine that measures it and the key of its summary section (empty for the
    /// envelope's fitted properties: a triaxial test's runs are read as a series, never
    /// property by property).
    pub fn source(self) -> (&'static str, &'static str) {
        match self {
            Property::TensileStrength => ("brazilian", "tensile_strength_pa"),
            Property::Ucs => ("ucs", "ucs_pa"),
            Property::YoungsModulus => ("ucs", "youngs_modulus_pa"),
            Property::PoissonRatio => ("ucs", "poisson_ratio"),
            Property::FrictionAngle | Property::Cohesion | Property::HoekBrownMi => ("triaxial", ""),
        }
    }

    pub fn unit(self) -> (&'static str, f64) {
        match self {
            Property::PoissonRatio | Property::HoekBrownMi => ("", 1.0),
            Property::FrictionAngle => ("°", 1.0),
            Property::YoungsModulus => ("GPa", 1e-9),
            _ => ("MPa", 1e-6),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetCfg {
    pub property: Property,
    pub value: f64,
    /// One standard uncertainty in the unit of `value` (required: it weights the objective).
    pub uncertainty: Option<f64>,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    #[default]
    Log,
    Linear,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterCfg {
    pub name: String,
    pub lower: f64,
    pub upper: f64,
    /// `log` (default; bounds must be positive) or `linear`.
    #[serde(default)]
    pub scale: Scale,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriverCfg {
    pub doe: Option<DoeCfg>,
    pub optimiser: Option<OptimiserCfg>,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Design {
    LatinHypercube,
    Factorial,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DoeCfg {
    pub design: Design,
    /// Latin hypercube: number of samples.
    pub samples: Option<usize>,
    /// Factorial: levels per parameter (≥ 2).
    pub levels: Option<usize>,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    NelderMead,
    ParticleSwarm,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimiserCfg {
    pub method: Method,
    /// Budget of parameter-set evaluations for this stage.
    pub max_evaluations: usize,
    /// Particle swarm: swarm size (default 2 × parameters + 2).
    pub particles: Option<usize>,
}

/// Prefix of a parameter that is any numeric key of the tests' scenarios, by its dotted path
/// (`scenario:breakage.granite.e_inf`; see `config::edit`): set wherever the key exists.
pub const SCENARIO_KEY: &str = "scenario:";

/// The micro-parameters every bond model has that a calibration may free (DESIGN §4.2
/// names), besides `scenario:` keys and the models' own (`model_parameters`).
pub const COMMON_PARAMETERS: [(&str, &str); 7] = [
    ("bond.normal_stiffness", "k̄n, N/m³ (k̄s follows at the scenario's k̄s/k̄n unless bond.stiffness_ratio is free)"),
    ("bond.stiffness_ratio", "k̄s/k̄n"),
    ("bond.tensile_strength", "σ̄c, Pa (τ̄c follows at the scenario's τ̄c/σ̄c unless bond.shear_strength or bond.strength_ratio is free)"),
    ("bond.shear_strength", "τ̄c, Pa"),
    ("bond.strength_ratio", "τ̄c/σ̄c"),
    ("bond.radius_multiplier", "λ̄"),
    ("contact.friction", "friction coefficient of the bonded material's own unbonded contacts"),
];

/// The bond models' own keys a calibration may free (`bond.<key>`, set as they are), from
/// the bond registry.
pub fn model_parameters() -> impl Iterator<Item = &'static crate::bond::ModelKey> {
    crate::bond::ModelLaw::all_keys().map(|(_, k)| k).filter(|k| k.free)
}

/// Every parameter name a calibration may free, with what it sets (besides `scenario:` keys).
pub fn parameters() -> Vec<(String, &'static str)> {
    COMMON_PARAMETERS.iter().map(|(n, a)| (n.to_string(), *a)).chain(model_parameters().map(|k| (format!("bond.{}", k.name), k.about))).collect()
}

/// A checked calibration: paths resolved, targets and bounds valid.
#[derive(Debug)]
pub struct Calibration {
    pub file: PathBuf,
    pub name: String,
    pub seed: u64,
    pub parallel: usize,
    pub source: Option<String>,
    pub tests: Vec<Test>,
    pub targets: Vec<Target>,
    pub parameters: Vec<Parameter>,
    pub fixed: Vec<(String, f64)>,
    pub doe: Option<DoeCfg>,
    pub optimiser: Option<OptimiserCfg>,
}

#[derive(Clone, Debug)]
pub struct Test {
    pub name: String,
    pub scenario: PathBuf,
    pub machine: &'static str,
    pub packings: Vec<Option<PathBuf>>,
    /// σ3 of each run of a triaxial series, Pa (empty for the other tests).
    pub confining: Vec<f64>,
    /// The bond set replacing the scenario's `[[bond]] include` (absolute path), if any.
    pub bonds: Option<PathBuf>,
    /// Scenario keys the test sets (quoted dotted path = value), after the bond set.
    pub set: toml::Table,
}

impl Test {
    /// The scenario as a TOML table with its `[[bond]] include`s resolved (the test's own
    /// bond set in their place when it names one).
    pub fn resolved_doc(&self, text: &str) -> Result<toml::Table, ConfigError> {
        let mut doc: toml::Table = text.parse().map_err(|e| ConfigError::Parse { file: self.scenario.clone(), message: format!("{e}") })?;
        if let Some(set) = &self.bonds {
            if !redirect_bond_includes(&mut doc, set) {
                return Err(ConfigError::invalid(&self.scenario, "bond.include", "missing: this scenario has no `[[bond]] include` for the test's bond set to replace"));
            }
        }
        crate::config::resolve_bond_includes(&mut doc, &self.scenario)?;
        for (path, value) in &self.set {
            crate::config::edit::set_value(&mut doc, path, value.clone()).map_err(|e| ConfigError::invalid(&self.scenario, path.as_str(), e))?;
        }
        Ok(doc)
    }
}

/// Points every `[[bond]] include` of a scenario at `set`; false when none has one.
fn redirect_bond_includes(doc: &mut toml::Table, set: &Path) -> bool {
    let Some(toml::Value::Array(bonds)) = doc.get_mut("bond") else { return false };
    let mut any = false;
    for b in bonds.iter_mut() {
        if let toml::Value::Table(b) = b {
            if let Some(inc) = b.get_mut("include") {
                *inc = toml::Value::String(set.to_string_lossy().into_owned());
                any = true;
            }
        }
    }
    any
}

#[derive(Clone, Copy, Debug)]
pub struct Target {
    pub property: Property,
    pub value: f64,
    pub uncertainty: f64,
}

#[derive(Clone, Debug)]
pub struct Parameter {
    pub name: String,
    pub lower: f64,
    pub upper: f64,
    pub scale: Scale,
}

impl Parameter {
    /// Physical value at the normalised coordinate u ∈ [0, 1].
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self.scale {
            Scale::Log => self.lower * (self.upper / self.lower).powf(u),
            Scale::Linear => self.lower + u * (self.upper - self.lower),
        }
    }

    /// d ln(value) / du: turns sensitivities in u into elasticities.
    pub fn dln_du(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Log => (self.upper / self.lower).ln(),
            Scale::Linear => (self.upper - self.lower) / self.value(u),
        }
    }
}

pub fn load(file: &Path) -> Result<Calibration, ConfigError> {
    let (raw, base) = load_base(file, Machines::LabOnly)?;
    let BaseModel { tests, parameters, fixed, .. } = base;
    let bad = |key: String, msg: String| ConfigError::invalid(file, key, msg);
    let mut targets = Vec::new();
    for (k, t) in raw.targets.iter().enumerate() {
        let unc = t.uncertainty.ok_or_else(|| {
            bad(format!("target[{k}].uncertainty"), format!("missing: each target needs its standard uncertainty (same unit as value) to weight the objective; {} has none", t.property.name()))
        })?;
        if !(unc > 0.0 && unc.is_finite()) {
            return Err(bad(format!("target[{k}].uncertainty"), format!("must be positive (got {unc})")));
        }
        if !t.value.is_finite() || (t.property != Property::PoissonRatio && t.value <= 0.0) {
            return Err(bad(format!("target[{k}].value"), format!("must be a positive number (got {})", t.value)));
        }
        let (machine, _) = t.property.source();
        if !tests.iter().any(|x| x.machine == machine) {
            return Err(bad(format!("target[{k}].property"), format!("{} is measured by a {machine} test, and no [[test]] is one", t.property.name())));
        }
        if targets.iter().any(|x: &Target| x.property == t.property) {
            return Err(bad(format!("target[{k}].property"), format!("{} is targeted twice", t.property.name())));
        }
        targets.push(Target { property: t.property, value: t.value, uncertainty: unc });
    }
    if targets.is_empty() {
        return Err(bad("target".into(), "at least one [[target]] is needed".into()));
    }
    if parameters.is_empty() && (raw.driver.doe.is_some() || raw.driver.optimiser.is_some()) {
        return Err(bad("parameter".into(), "a driver needs at least one [[parameter]]".into()));
    }
    if let Some(d) = &raw.driver.doe {
        match d.design {
            Design::LatinHypercube => match d.samples {
                Some(s) if s >= parameters.len() + 2 => {}
                other => return Err(bad("driver.doe.samples".into(), format!("a Latin hypercube needs samples ≥ parameters + 2 = {} (got {other:?})", parameters.len() + 2))),
            },
            Design::Factorial => match d.levels {
                Some(l) if (2..=9).contains(&l) => {}
                other => return Err(bad("driver.doe.levels".into(), format!("a factorial design needs 2 to 9 levels (got {other:?})"))),
            },
        }
    }
    if let Some(o) = &raw.driver.optimiser {
        if o.max_evaluations < parameters.len() + 2 {
            return Err(bad("driver.optimiser.max_evaluations".into(), format!("must be at least parameters + 2 = {} (got {})", parameters.len() + 2, o.max_evaluations)));
        }
        if let Some(p) = o.particles
            && p < 2
        {
            return Err(bad("driver.optimiser.particles".into(), format!("a swarm needs at least 2 particles (got {p})")));
        }
    }
    Ok(Calibration {
        file: file.to_path_buf(),
        name: base.name,
        seed: base.seed,
        parallel: base.parallel,
        source: base.source,
        tests,
        targets,
        parameters,
        fixed,
        doe: raw.driver.doe,
        optimiser: raw.driver.optimiser,
    })
}

/// Which machines a file's tests may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Machines {
    /// `bpm calibrate`: Brazilian and UCS tests of bonded specimens.
    LabOnly,
    /// A discrepancy study's base model: any machine that reports observables.
    Any,
}

/// What a calibration file says about the model, apart from targets and driver: the tests
/// and the free and fixed parameters (a discrepancy study's base model).
#[derive(Debug)]
pub struct BaseModel {
    pub name: String,
    pub seed: u64,
    pub parallel: usize,
    pub source: Option<String>,
    pub tests: Vec<Test>,
    pub parameters: Vec<Parameter>,
    pub fixed: Vec<(String, f64)>,
}

/// Reads the file and checks its tests and parameters.
pub fn load_base(file: &Path, machines: Machines) -> Result<(CalibrationFile, BaseModel), ConfigError> {
    let text = std::fs::read_to_string(file).map_err(|e| ConfigError::Io { file: file.to_path_buf(), message: e.to_string() })?;
    let raw: CalibrationFile = toml::from_str(&text).map_err(|e| ConfigError::Parse { file: file.to_path_buf(), message: e.to_string().trim_end().to_string() })?;
    let bad = |key: String, msg: String| ConfigError::invalid(file, key, msg);
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut tests: Vec<Test> = Vec::new();
    let mut docs = Vec::new();
    for (k, t) in raw.tests.iter().enumerate() {
        let scenario = dir.join(&t.scenario);
        // Read once: parsed here, and again as a table below, where a test's own bond set
        // replaces the include before the include is resolved.
        let raw_text = std::fs::read_to_string(&scenario).map_err(|e| bad(format!("test[{k}].scenario"), ConfigError::Io { file: scenario.clone(), message: e.to_string() }.to_string()))?;
        let loaded = crate::config::parse(&raw_text, &scenario).map_err(|e| bad(format!("test[{k}].scenario"), e.to_string()))?;
        let sc = &loaded.scenario;
        // The machine registry says which tables a calibration (or a study's base model) runs.
        use crate::machine::CalibrationUse;
        let usable = crate::machine::tables(sc).into_iter().find(|t| match t.calibration_use() {
            CalibrationUse::LabTest => true,
            CalibrationUse::Observables => machines == Machines::Any,
            CalibrationUse::None => false,
        });
        let machine = match usable {
            Some(t) => t.section(),
            None => {
                let allowed = if machines == Machines::Any { "a [brazilian], [ucs], [triaxial] or [crusher] table" } else { "a [brazilian], [ucs] or [triaxial] table" };
                return Err(bad(format!("test[{k}].scenario"), format!("{} has neither {allowed}", scenario.display())));
            }
        };
        let confining = match (&t.confining, machine) {
            (None, "triaxial") => return Err(bad(format!("test[{k}].confining"), "missing: a [triaxial] test runs a series; give at least two σ3 in Pa, e.g. [0.0, 10.0e6, 20.0e6]".into())),
            (None, _) => Vec::new(),
            (Some(_), m) if m != "triaxial" => return Err(bad(format!("test[{k}].confining"), format!("only a [triaxial] test takes confining stresses; this is a {m} test"))),
            (Some(list), _) => {
                if list.len() < 2 || list.iter().any(|s| !(*s >= 0.0 && s.is_finite())) || (1..list.len()).any(|i| list[..i].contains(&list[i])) {
                    return Err(bad(format!("test[{k}].confining"), format!("give at least two different σ3 ≥ 0 in Pa (got {list:?})")));
                }
                list.clone()
            }
        };
        if machines == Machines::LabOnly && loaded.scenario.bonds.is_empty() {
            return Err(bad(format!("test[{k}].scenario"), format!("{} has no [[bond]] to calibrate", scenario.display())));
        }
        let packings = match &t.packings {
            None => vec![None],
            Some(list) if list.is_empty() => return Err(bad(format!("test[{k}].packings"), "give at least one packing file, or leave the key out".into())),
            Some(list) => {
                if loaded.scenario.csv.is_empty() {
                    return Err(bad(format!("test[{k}].packings"), "the scenario has no [[particles_csv]] to replace".into()));
                }
                let mut v = Vec::new();
                for (j, p) in list.iter().enumerate() {
                    let path = dir.join(p);
                    if !path.is_file() {
                        return Err(bad(format!("test[{k}].packings[{j}]"), format!("{} does not exist", path.display())));
                    }
                    v.push(Some(std::path::absolute(&path).unwrap_or(path)));
                }
                v
            }
        };
        let name = t.name.clone().unwrap_or_else(|| machine.to_string());
        if tests.iter().any(|x| x.name == name) {
            return Err(bad(format!("test[{k}].name"), format!("two tests are called \"{name}\"; give each a `name`")));
        }
        let bonds = match &t.bonds {
            None => None,
            Some(rel) => {
                let path = dir.join(rel);
                if !path.is_file() {
                    return Err(bad(format!("test[{k}].bonds"), format!("{} does not exist (a calibrated.toml with a [bond] table)", path.display())));
                }
                // Every `[[bond]] include` takes the set; `resolved_doc` below refuses a
                // scenario without one.
                Some(std::path::absolute(&path).unwrap_or(path))
            }
        };
        let key = if !t.set.is_empty() {
            format!("test[{k}].set")
        } else if t.bonds.is_some() {
            format!("test[{k}].bonds")
        } else {
            format!("test[{k}].scenario")
        };
        if let Some((path, _)) = t.set.iter().find(|(_, v)| v.is_table()) {
            return Err(bad(format!("test[{k}].set.{path}"), "is a table: write each dotted key in quotes (`set = { \"brazilian.strength_at\" = \"peak\" }`), one value per key".into()));
        }
        let test = Test { name, scenario: std::path::absolute(&scenario).unwrap_or(scenario), machine, packings, confining, bonds, set: t.set.clone() };
        let doc = test.resolved_doc(&raw_text).map_err(|e| bad(key.clone(), e.to_string()))?;
        if !test.set.is_empty() {
            // A value the scenario does not allow is refused here, not at the first simulation.
            let text = toml::to_string(&doc).map_err(|e| bad(key.clone(), e.to_string()))?;
            crate::config::parse(&text, &test.scenario).map_err(|e| bad(key, e.to_string()))?;
        }
        docs.push(doc);
        tests.push(test);
    }
    if tests.is_empty() {
        return Err(bad("test".into(), "at least one [[test]] (a Brazilian or UCS scenario) is needed".into()));
    }
    let known = |name: &str, docs: &mut Vec<toml::Table>| -> Result<(), String> {
        if let Some(path) = name.strip_prefix(SCENARIO_KEY) {
            if docs.iter_mut().any(|d| crate::config::edit::get_number(d, path).is_some()) {
                return Ok(());
            }
            return Err(format!("no test's scenario has a numeric key `{path}`"));
        }
        let all = parameters();
        if all.iter().any(|(n, _)| n == name) {
            return Ok(());
        }
        let names: Vec<&str> = all.iter().map(|(n, _)| n.as_str()).collect();
        Err(format!("unknown parameter \"{name}\"; allowed: {}, or {SCENARIO_KEY}<dotted key of a test scenario>", names.join(", ")))
    };
    let mut parameters = Vec::new();
    for (k, p) in raw.parameters.iter().enumerate() {
        known(&p.name, &mut docs).map_err(|m| bad(format!("parameter[{k}].name"), m))?;
        if parameters.iter().any(|x: &Parameter| x.name == p.name) {
            return Err(bad(format!("parameter[{k}].name"), format!("\"{}\" is freed twice", p.name)));
        }
        if !(p.lower.is_finite() && p.upper.is_finite() && p.lower < p.upper) {
            return Err(bad(format!("parameter[{k}].lower"), format!("bounds of {} must satisfy lower < upper (got lower = {}, upper = {})", p.name, p.lower, p.upper)));
        }
        if p.scale == Scale::Log && p.lower <= 0.0 {
            return Err(bad(format!("parameter[{k}].lower"), format!("a log-scaled parameter needs positive bounds (got {}); use scale = \"linear\"", p.lower)));
        }
        parameters.push(Parameter { name: p.name.clone(), lower: p.lower, upper: p.upper, scale: p.scale });
    }
    let mut fixed = Vec::new();
    for (name, v) in &raw.set {
        known(name, &mut docs).map_err(|m| bad(format!("set.\"{name}\""), m))?;
        if parameters.iter().any(|p| &p.name == name) {
            return Err(bad(format!("set.\"{name}\""), "is also a free [[parameter]]".into()));
        }
        // A model key may be 0 where the model says so (a calibration stage pins a flat
        // joint's friction angle, slit fraction or gap so); every other parameter is a
        // stiffness, strength or ratio.
        let may_be_zero = name.strip_prefix("bond.").is_some_and(|k| model_parameters().any(|m| m.name == k && m.may_be_zero));
        if !(v.is_finite() && (*v > 0.0 || (may_be_zero && *v == 0.0))) {
            return Err(bad(format!("set.\"{name}\""), format!("must be positive{} (got {v})", if may_be_zero { " or 0" } else { "" })));
        }
        fixed.push((name.clone(), *v));
    }
    let free = |n: &str| parameters.iter().any(|p| p.name == n) || fixed.iter().any(|(f, _)| f == n);
    if free("bond.shear_strength") && free("bond.strength_ratio") {
        return Err(bad("parameter".into(), "free either bond.shear_strength or bond.strength_ratio, not both".into()));
    }
    let parallel = raw.calibration.parallel.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
    let base = BaseModel { name: raw.calibration.name.clone(), seed: raw.calibration.seed, parallel, source: raw.calibration.source.clone(), tests, parameters, fixed };
    Ok((raw, base))
}
