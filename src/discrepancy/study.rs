//! The study file (`STUDY.toml`): the base model (a `bpm calibrate` file: tests, free base
//! parameters with bounds), the measured data, condition variables mapped to scenario keys
//! per test, observables and their transforms, the held-out split, the candidate effects, the
//! simulation budget, the decision rules and the twin settings. Every table rejects unknown
//! keys, and every error names the file and the key.

use super::effects::{self, Effect};
use super::observable::{Observable, Transform};
use crate::calibrate::config::{Machines, Scale, load_base};
use crate::config::ConfigError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    study: Meta,
    #[serde(rename = "condition", default)]
    conditions: Vec<ConditionCfg>,
    #[serde(rename = "observable", default)]
    observables: Vec<ObservableCfg>,
    #[serde(default)]
    split: SplitCfg,
    #[serde(rename = "effect", default)]
    effects: Vec<EffectCfg>,
    #[serde(default)]
    design: DesignCfg,
    #[serde(default)]
    rules: Rules,
    #[serde(default)]
    twin: TwinCfg,
    #[serde(default)]
    replicates: ReplicatesCfg,
    #[serde(default)]
    simulator: SimulatorCfg,
    /// Base point θ0 per free parameter (default: the test scenarios' own values), e.g. a
    /// calibration's result.
    #[serde(default)]
    base_point: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Meta {
    name: String,
    #[serde(default = "one")]
    seed: u64,
    /// The base model: a `bpm calibrate` file (its targets and driver are not used: the
    /// measured data are the targets). Not used by a closed-form simulator.
    base: Option<String>,
    /// The measured data (CSV, long format; see `data.rs`).
    measured: String,
    /// Simulations this study may run (design, refits, held-out); checked before any runs.
    budget: usize,
    /// Simulations at once (default: all cores), one thread each.
    parallel: Option<usize>,
    source: Option<String>,
}

fn one() -> u64 {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConditionCfg {
    name: String,
    unit: Option<String>,
    /// How residual trends against this condition are tested: `log` (default) or `linear`.
    #[serde(default)]
    scale: Scale,
    /// Scenario key (dotted path, `config::edit`) the condition sets, per test name.
    keys: BTreeMap<String, String>,
    /// A typical level (default: the geometric or arithmetic mean of the data's levels).
    reference: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObservableCfg {
    name: String,
    transform: Option<Transform>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SplitCfg {
    /// Condition name → levels whose data are never used for fitting or naming.
    #[serde(default)]
    heldout: BTreeMap<String, Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EffectCfg {
    name: String,
    lower: Option<Vec<f64>>,
    upper: Option<Vec<f64>>,
    /// A prior-typical magnitude per parameter (the secant of the screen).
    typical: Option<Vec<f64>>,
    /// The effect's fixed settings (e.g. `reference_rate` of the rate law).
    #[serde(default)]
    settings: BTreeMap<String, f64>,
}

/// Replicates by seed, for machines whose randomness is their feed (a crusher's rocks are
/// placed at random): per test name, the `simulation.seed` of each replicate (with the base
/// file's packings, replicate r takes packing r and seed r, each list cycling).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReplicatesCfg {
    #[serde(default)]
    seeds: BTreeMap<String, Vec<u64>>,
}

/// How the design around the base point is laid out.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignCfg {
    /// Latin-hypercube points over the base parameters (default 2p + 3).
    pub base_samples: Option<usize>,
    /// Half-width of the design box in ln(parameter) (log-scaled) or relative (linear).
    #[serde(default = "default_span")]
    pub span: f64,
    /// Replicate packings simulated at the design centre (default: all the test's packings).
    pub replicates: Option<usize>,
    /// Real-simulation refits (Gauss–Newton steps on the surrogate's Jacobian) in the show
    /// stage.
    #[serde(default = "one_usize")]
    pub refits: usize,
    /// Levels per physics candidate: 2 (typical and twice typical, or ± typical; the signature
    /// is then quadratic) or 1 (typical only; a secant, linear beyond).
    #[serde(default = "two_usize")]
    pub effect_levels: usize,
    /// Runs per effect level, at base parameters jittered by 1 % (the first not), averaged:
    /// a chaotic simulator's signature then carries 1/√runs of one run's scatter.
    #[serde(default = "one_usize")]
    pub effect_runs: usize,
    /// Runs per held-out prediction, jittered the same way and averaged.
    #[serde(default = "one_usize")]
    pub heldout_runs: usize,
}

fn default_span() -> f64 {
    0.3
}
fn one_usize() -> usize {
    1
}

impl Default for DesignCfg {
    fn default() -> Self {
        DesignCfg { base_samples: None, span: default_span(), replicates: None, refits: 1, effect_levels: 2, effect_runs: 1, heldout_runs: 1 }
    }
}

/// The decision rules' thresholds (DESIGN §4.10).
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Rules {
    /// Family-wise level of the detection tests.
    #[serde(default = "alpha")]
    pub alpha: f64,
    /// How the detection family is corrected: `holm` (Holm's step-down, as DESIGN §4.10 asks:
    /// valid whatever the checks' dependence, conservative — 0.65 % false alarms measured at
    /// α = 0.01) or `max_t` (Westfall–Young step-down minP over a parametric bootstrap of the
    /// base model: aware of the checks' correlation and of the residuals' reduced variance,
    /// its adjusted p 1.7× smaller than Holm's at the margin, 1.45 % ± 0.27 % measured at
    /// α = 0.01; see
    /// `detect.rs`).
    #[serde(default)]
    pub family: FamilyCorrection,
    /// Null draws of the max-T correction (its adjusted p resolves to 1/(draws + 1)).
    #[serde(default = "null_draws")]
    pub null_draws: usize,
    /// Level of the per-candidate score test of the screen (uncorrected: a screen keeps too
    /// many rather than too few).
    #[serde(default = "screen_alpha")]
    pub screen_alpha: f64,
    /// Survivors of the screen fitted in full (singles and pairs).
    #[serde(default = "four")]
    pub max_candidates: usize,
    /// Bootstrap resamples for the inclusion frequencies.
    #[serde(default = "bootstrap")]
    pub bootstrap: usize,
    /// "Clearly better" on held-out folds: the gain in log predictive density must exceed
    /// this many paired standard errors…
    #[serde(default = "two")]
    pub clear_se: f64,
    /// …and this many nats; a gain above `decisive_nats` is clear whatever its standard error
    /// (under the null a one-parameter effect gains > 5 nats on held-out data with p ≈ 0.002).
    #[serde(default = "two")]
    pub clear_nats: f64,
    #[serde(default = "five")]
    pub decisive_nats: f64,
    /// Two passing candidates are separated when one is clearly better on the folds or its
    /// Laplace evidence is higher by at least twice this (nats); otherwise they tie.
    #[serde(default = "one_f")]
    pub tie_nats: f64,
}

fn alpha() -> f64 {
    0.01
}
fn null_draws() -> usize {
    1000
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FamilyCorrection {
    #[default]
    Holm,
    MaxT,
}
fn screen_alpha() -> f64 {
    0.05
}
fn four() -> usize {
    4
}
fn bootstrap() -> usize {
    200
}
fn two() -> f64 {
    2.0
}
fn five() -> f64 {
    5.0
}
fn one_f() -> f64 {
    1.0
}

impl Default for Rules {
    fn default() -> Self {
        Rules {
            alpha: alpha(),
            family: FamilyCorrection::Holm,
            null_draws: null_draws(),
            screen_alpha: screen_alpha(),
            max_candidates: four(),
            bootstrap: bootstrap(),
            clear_se: two(),
            clear_nats: two(),
            decisive_nats: five(),
            tie_nats: one_f(),
        }
    }
}

/// How `bpm discrepancy twin` makes its truth (DESIGN §4.10, "test the tester").
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TwinCfg {
    /// Other packings than the study's, per test name (the lab's specimens).
    #[serde(default)]
    pub packings: BTreeMap<String, Vec<String>>,
    /// Other seeds than the study's, per test name (other random feeds).
    #[serde(default)]
    pub seeds: BTreeMap<String, Vec<u64>>,
    /// The truth's time step relative to the study's.
    #[serde(default = "dt_factor")]
    pub time_step_factor: f64,
    /// Nuisance: the truth's base parameters are the study's base point times exp(N(0, s²)).
    #[serde(default = "nuisance")]
    pub nuisance: f64,
    /// Lab-like noise, relative sd per specimen (default: the measured file's sd / value).
    pub noise: Option<f64>,
    /// Specimens averaged per datum.
    #[serde(default = "two_usize")]
    pub specimens: usize,
    /// `same`: every condition tests the same specimens (the first `specimens` packings), so
    /// their spread is one offset per test, as a series cut from one block; the written sd is
    /// the noise. `different`: each condition gets its own specimens, drawn in turn from
    /// `packings`; the written sd then includes the specimens' spread.
    #[serde(default)]
    pub specimens_across_conditions: SpecimenMode,
    /// Each noise seed tests its own specimens (seed k takes the k-th set of `specimens`
    /// packings from `packings`/`seeds`), as independent lab data sets would; otherwise every
    /// seed of a case shares the first set (cheaper on the DEM: one truth per case).
    #[serde(default)]
    pub specimens_per_seed: bool,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SpecimenMode {
    #[default]
    Same,
    Different,
}

fn two_usize() -> usize {
    2
}

fn dt_factor() -> f64 {
    0.75
}
fn nuisance() -> f64 {
    0.05
}

impl Default for TwinCfg {
    fn default() -> Self {
        TwinCfg {
            packings: BTreeMap::new(),
            seeds: BTreeMap::new(),
            time_step_factor: dt_factor(),
            nuisance: nuisance(),
            noise: None,
            specimens: 2,
            specimens_across_conditions: SpecimenMode::Same,
            specimens_per_seed: false,
        }
    }
}

#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulatorCfg {
    /// `dem` (default): the base model's scenarios run by `bpm run`; `closed_form`: a built-in
    /// analytic model (tests and demonstrations; see `closed_form.rs`).
    #[serde(default)]
    pub kind: SimulatorKind,
    /// Which closed-form model: `lab` or `crusher`.
    pub model: Option<String>,
    /// Closed-form only: the study's replicate packings per test (default 2; the twin's truth
    /// draws from 20 others).
    pub replicates: Option<usize>,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SimulatorKind {
    #[default]
    Dem,
    ClosedForm,
}

/// A test of the study: its name and machine, and for DEM its scenario and packings.
#[derive(Debug, Clone)]
pub struct TestSpec {
    pub name: String,
    pub machine: String,
    pub scenario: Option<PathBuf>,
    pub packings: Vec<Option<PathBuf>>,
    pub truth_packings: Vec<Option<PathBuf>>,
    /// Replicate seeds (empty: the scenario's own), and the twin's.
    pub seeds: Vec<u64>,
    pub truth_seeds: Vec<u64>,
}

impl TestSpec {
    /// Replicates of the study's model, or of the twin's truth.
    pub fn replicates(&self, truth: bool) -> usize {
        if truth { self.truth_packings.len().max(self.truth_seeds.len()) } else { self.packings.len().max(self.seeds.len()).max(1) }
    }
}

/// A free base parameter around its base point θ0.
#[derive(Debug, Clone)]
pub struct BaseParam {
    pub name: String,
    pub value: f64,
    pub lower: f64,
    pub upper: f64,
    pub scale: Scale,
}

impl BaseParam {
    /// Physical value at design coordinate ξ (ln θ/θ0, or (θ − θ0)/θ0 for linear scale).
    pub fn at(&self, xi: f64) -> f64 {
        match self.scale {
            Scale::Log => self.value * xi.exp(),
            Scale::Linear => self.value * (1.0 + xi),
        }
    }

    /// Design coordinate of a physical value.
    pub fn xi(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Log => (v / self.value).ln(),
            Scale::Linear => v / self.value - 1.0,
        }
    }

    /// The design box [−span, span] within the parameter's bounds.
    pub fn box_xi(&self, span: f64) -> (f64, f64) {
        (self.xi(self.lower).max(-span), self.xi(self.upper).min(span))
    }
}

#[derive(Debug, Clone)]
pub struct Condition {
    pub name: String,
    pub unit: String,
    pub scale: Scale,
    /// Scenario key per test index (None: the condition does not apply to that test).
    pub keys: Vec<Option<String>>,
    pub reference: Option<f64>,
}

impl Condition {
    /// The condition on its trend scale (ln for log).
    pub fn t(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Log => v.ln(),
            Scale::Linear => v,
        }
    }
}

/// A candidate effect with the study's bounds, typical magnitudes and settings.
#[derive(Clone)]
pub struct Candidate {
    pub effect: &'static dyn Effect,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub typical: Vec<f64>,
    pub settings: BTreeMap<String, f64>,
}

impl std::fmt::Debug for Candidate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.effect.name())
    }
}

impl Candidate {
    pub fn name(&self) -> &'static str {
        self.effect.name()
    }
    /// The null values (no effect).
    pub fn null(&self) -> Vec<f64> {
        self.effect.parameters().iter().map(|p| p.null).collect()
    }
    pub fn setting(&self, key: &str) -> f64 {
        self.settings.get(key).copied().unwrap_or_else(|| self.effect.settings().iter().find(|(k, _, _)| *k == key).map_or(f64::NAN, |s| s.1))
    }
}

#[derive(Debug)]
pub struct Study {
    pub file: PathBuf,
    pub name: String,
    pub seed: u64,
    pub budget: usize,
    pub parallel: usize,
    pub source: Option<String>,
    pub measured: PathBuf,
    pub simulator: SimulatorCfg,
    /// The base model as `bpm calibrate` reads it (DEM only).
    pub base: Option<crate::calibrate::Calibration>,
    pub tests: Vec<TestSpec>,
    pub params: Vec<BaseParam>,
    pub conditions: Vec<Condition>,
    pub observables: BTreeMap<Observable, Transform>,
    /// Whether the study listed its observables (data with others are then refused).
    pub observables_listed: bool,
    pub heldout: BTreeMap<String, Vec<f64>>,
    pub candidates: Vec<Candidate>,
    pub design: DesignCfg,
    pub rules: Rules,
    pub twin: TwinCfg,
}

impl Study {
    pub fn test_index(&self, name: &str) -> Option<usize> {
        self.tests.iter().position(|t| t.name == name)
    }
    pub fn transform(&self, o: Observable) -> Transform {
        self.observables.get(&o).copied().unwrap_or(o.default_transform())
    }
}

/// The base point θ0 of a calibration parameter: the value the test scenario has now.
fn current_value(doc: &mut toml::Table, name: &str) -> Option<f64> {
    use crate::config::edit::get_number;
    if let Some(path) = name.strip_prefix(crate::calibrate::config::SCENARIO_KEY) {
        return get_number(doc, path);
    }
    let bond = |doc: &mut toml::Table, key: &str| get_number(doc, &format!("bond.0.{key}"));
    match name {
        "bond.normal_stiffness" => bond(doc, "normal_stiffness"),
        "bond.stiffness_ratio" => Some(bond(doc, "shear_stiffness")? / bond(doc, "normal_stiffness")?),
        "bond.tensile_strength" => bond(doc, "tensile_strength"),
        "bond.shear_strength" => bond(doc, "shear_strength"),
        "bond.strength_ratio" => Some(bond(doc, "shear_strength")? / bond(doc, "tensile_strength")?),
        "bond.radius_multiplier" => bond(doc, "radius_multiplier"),
        "contact.friction" => {
            let m = doc.get("bond")?.as_array()?.first()?.get("material")?.as_str()?.to_string();
            doc.get("interaction")?.as_array()?.iter().find_map(|l| {
                let ms = l.get("materials")?.as_array()?;
                (ms.len() == 2 && ms[0].as_str() == Some(&m) && ms[1].as_str() == Some(&m)).then(|| l.get("friction")?.as_float()).flatten()
            })
        }
        _ => None,
    }
}

pub fn load(file: &Path) -> Result<Study, ConfigError> {
    let text = std::fs::read_to_string(file).map_err(|e| ConfigError::Io { file: file.to_path_buf(), message: e.to_string() })?;
    let raw: StudyFile = toml::from_str(&text).map_err(|e| ConfigError::Parse { file: file.to_path_buf(), message: e.to_string().trim_end().to_string() })?;
    let bad = |key: &str, msg: String| ConfigError::invalid(file, key, msg);
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let abs = |p: &str| {
        let q = dir.join(p);
        std::path::absolute(&q).unwrap_or(q)
    };
    // The base model: tests and free parameters.
    let (tests, params, base) = match raw.simulator.kind {
        SimulatorKind::Dem => {
            if raw.simulator.replicates.is_some() {
                return Err(bad("simulator.replicates", "closed-form only: a DEM study's replicates are the base file's `packings` (and `[replicates] seeds`)".into()));
            }
            let base_rel = raw.study.base.as_deref().ok_or_else(|| bad("study.base", "missing: a DEM study needs its base model (a bpm calibrate file)".into()))?;
            let base_file = abs(base_rel);
            let (_, bm) = load_base(&base_file, Machines::Any).map_err(|e| bad("study.base", e.to_string()))?;
            let mut tests = Vec::new();
            let mut docs = Vec::new();
            for t in &bm.tests {
                let truth = match raw.twin.packings.get(&t.name) {
                    Some(list) => {
                        let mut v = Vec::new();
                        for (j, p) in list.iter().enumerate() {
                            let path = abs(p);
                            if !path.is_file() {
                                return Err(bad(&format!("twin.packings.{}[{j}]", t.name), format!("{} does not exist", path.display())));
                            }
                            v.push(Some(path));
                        }
                        v
                    }
                    None => Vec::new(),
                };
                let text = std::fs::read_to_string(&t.scenario).map_err(|e| bad("study.base", format!("{}: {e}", t.scenario.display())))?;
                // The set its simulations start from: the test's own `bonds`, else the include.
                let doc = t.resolved_doc(&text).map_err(|e| bad("study.base", format!("{}: {e}", t.scenario.display())))?;
                docs.push(doc);
                tests.push(TestSpec {
                    name: t.name.clone(),
                    machine: t.machine.to_string(),
                    scenario: Some(t.scenario.clone()),
                    packings: t.packings.clone(),
                    truth_packings: truth,
                    seeds: raw.replicates.seeds.get(&t.name).cloned().unwrap_or_default(),
                    truth_seeds: raw.twin.seeds.get(&t.name).cloned().unwrap_or_default(),
                });
            }
            for (table, keys) in
                [("twin.packings", raw.twin.packings.keys().collect::<Vec<_>>()), ("twin.seeds", raw.twin.seeds.keys().collect()), ("replicates.seeds", raw.replicates.seeds.keys().collect())]
            {
                for k in keys {
                    if !tests.iter().any(|t| &t.name == k) {
                        return Err(bad(&format!("{table}.{k}"), format!("no test is called \"{k}\"; tests: {:?}", tests.iter().map(|t| &t.name).collect::<Vec<_>>())));
                    }
                }
            }
            let mut params = Vec::new();
            for (k, p) in bm.parameters.iter().enumerate() {
                let v = docs.iter_mut().find_map(|d| current_value(d, &p.name));
                let v = v.ok_or_else(|| bad("study.base", format!("parameter[{k}] {}: no test scenario has a value to start from", p.name)))?;
                params.push(BaseParam { name: p.name.clone(), value: v.clamp(p.lower, p.upper), lower: p.lower, upper: p.upper, scale: p.scale });
            }
            let cal = crate::calibrate::Calibration {
                file: base_file,
                name: bm.name.clone(),
                seed: bm.seed,
                parallel: 1,
                source: bm.source.clone(),
                tests: bm.tests.clone(),
                targets: Vec::new(),
                parameters: bm.parameters.clone(),
                fixed: bm.fixed.clone(),
                doe: None,
                optimiser: None,
            };
            (tests, params, Some(cal))
        }
        SimulatorKind::ClosedForm => {
            if raw.study.base.is_some() {
                return Err(bad("study.base", "a closed-form simulator has its own tests and parameters; leave `base` out".into()));
            }
            let name = raw.simulator.model.as_deref().unwrap_or("");
            let model = super::closed_form::model(name).ok_or_else(|| bad("simulator.model", format!("unknown closed-form model \"{name}\"; allowed: {}", super::closed_form::MODELS.join(", "))))?;
            let replicates = raw.simulator.replicates.unwrap_or(2);
            if !(2..=20).contains(&replicates) {
                return Err(bad("simulator.replicates", format!("must be 2 to 20 replicate packings (got {replicates})")));
            }
            (model.tests(replicates), model.params(), None)
        }
    };
    if params.is_empty() {
        return Err(bad("study.base", "the base model frees no [[parameter]]: the base fit needs at least one".into()));
    }
    let mut params = params;
    for (name, v) in &raw.base_point {
        let Some(p) = params.iter_mut().find(|p| &p.name == name) else {
            return Err(bad(&format!("base_point.\"{name}\""), format!("not a free parameter of the base model ({})", params.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", "))));
        };
        if !(v.is_finite() && *v >= p.lower && *v <= p.upper) {
            return Err(bad(&format!("base_point.\"{name}\""), format!("must lie within the parameter's bounds [{}, {}] (got {v})", p.lower, p.upper)));
        }
        p.value = *v;
    }
    let mut conditions = Vec::new();
    for (k, c) in raw.conditions.iter().enumerate() {
        if ["test", "observable", "x", "value", "sd", "n", "source"].contains(&c.name.as_str()) {
            return Err(bad(&format!("condition[{k}].name"), format!("\"{}\" is a column of the measured file already", c.name)));
        }
        if conditions.iter().any(|x: &Condition| x.name == c.name) {
            return Err(bad(&format!("condition[{k}].name"), format!("\"{}\" is declared twice", c.name)));
        }
        let mut keys = vec![None; tests.len()];
        for (t, path) in &c.keys {
            let Some(ti) = tests.iter().position(|x| &x.name == t) else {
                return Err(bad(&format!("condition[{k}].keys.{t}"), format!("no test is called \"{t}\"; tests: {:?}", tests.iter().map(|t| &t.name).collect::<Vec<_>>())));
            };
            if let Some(s) = &tests[ti].scenario {
                let text = std::fs::read_to_string(s).map_err(|e| bad("study.base", e.to_string()))?;
                let mut doc: toml::Table = text.parse().map_err(|e| bad("study.base", format!("{e}")))?;
                if crate::config::edit::get_number(&mut doc, path).is_none() {
                    return Err(bad(&format!("condition[{k}].keys.{t}"), format!("{} has no numeric key `{path}`", s.display())));
                }
            }
            keys[ti] = Some(path.clone());
        }
        if keys.iter().all(|k| k.is_none()) {
            return Err(bad(&format!("condition[{k}].keys"), format!("condition \"{}\" is mapped to no test's scenario key", c.name)));
        }
        if let Some(r) = c.reference
            && !(r.is_finite() && (c.scale == Scale::Linear || r > 0.0))
        {
            return Err(bad(&format!("condition[{k}].reference"), format!("must be a finite (and, on a log scale, positive) level (got {r})")));
        }
        conditions.push(Condition { name: c.name.clone(), unit: c.unit.clone().unwrap_or_default(), scale: c.scale, keys, reference: c.reference });
    }
    let mut observables = BTreeMap::new();
    for (k, o) in raw.observables.iter().enumerate() {
        let obs =
            Observable::parse(&o.name).ok_or_else(|| bad(&format!("observable[{k}].name"), format!("unknown observable \"{}\"; allowed: {}", o.name, Observable::ALL.map(|o| o.name()).join(", "))))?;
        if !tests.iter().any(|t| t.machine == obs.machine() || (obs.machine() == "breakage")) {
            return Err(bad(&format!("observable[{k}].name"), format!("{} is measured by a {} test, and no test is one", o.name, obs.machine())));
        }
        observables.insert(obs, o.transform.unwrap_or(obs.default_transform()));
    }
    for (c, levels) in &raw.split.heldout {
        if !conditions.iter().any(|x| &x.name == c) {
            return Err(bad(&format!("split.heldout.{c}"), format!("not a condition of the study; conditions: {:?}", conditions.iter().map(|c| &c.name).collect::<Vec<_>>())));
        }
        if levels.is_empty() {
            return Err(bad(&format!("split.heldout.{c}"), "give at least one level to hold out".into()));
        }
    }
    let mut candidates = Vec::new();
    let chosen: Vec<(String, Option<&EffectCfg>)> =
        if raw.effects.is_empty() { effects::library().iter().map(|e| (e.name().to_string(), None)).collect() } else { raw.effects.iter().map(|e| (e.name.clone(), Some(e))).collect() };
    for (k, (name, cfg)) in chosen.iter().enumerate() {
        let key = |f: &str| format!("effect[{k}].{f}");
        let effect =
            effects::find(name).ok_or_else(|| bad(&key("name"), format!("unknown effect \"{name}\"; the library: {}", effects::library().iter().map(|e| e.name()).collect::<Vec<_>>().join(", "))))?;
        if candidates.iter().any(|c: &Candidate| c.name() == effect.name()) {
            return Err(bad(&key("name"), format!("\"{name}\" is listed twice")));
        }
        let ps = effect.parameters();
        let pick = |given: Option<&Vec<f64>>, default: Vec<f64>, field: &str| -> Result<Vec<f64>, ConfigError> {
            match given {
                None => Ok(default),
                Some(v) if v.len() == ps.len() && v.iter().all(|x| x.is_finite()) => Ok(v.clone()),
                Some(v) => Err(bad(&key(field), format!("{name} has {} parameter(s) ({}); got {v:?}", ps.len(), ps.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")))),
            }
        };
        let cfg_lower = cfg.and_then(|c| c.lower.as_ref());
        let cfg_upper = cfg.and_then(|c| c.upper.as_ref());
        let cfg_typ = cfg.and_then(|c| c.typical.as_ref());
        let lower = pick(cfg_lower, ps.iter().map(|p| p.lower).collect(), "lower")?;
        let upper = pick(cfg_upper, ps.iter().map(|p| p.upper).collect(), "upper")?;
        let typical = pick(cfg_typ, ps.iter().map(|p| p.typical).collect(), "typical")?;
        for (j, p) in ps.iter().enumerate() {
            if !(lower[j] < upper[j]) || !(lower[j] <= p.null && p.null <= upper[j]) {
                return Err(bad(&key("lower"), format!("{name}.{}: bounds must satisfy lower < upper and contain the null value {} (got [{}, {}])", p.name, p.null, lower[j], upper[j])));
            }
            if typical[j] == p.null || !(lower[j] <= typical[j] && typical[j] <= upper[j]) {
                return Err(bad(&key("typical"), format!("{name}.{}: the typical magnitude must differ from the null ({}) and lie within the bounds (got {})", p.name, p.null, typical[j])));
            }
        }
        let mut settings = BTreeMap::new();
        if let Some(c) = cfg {
            for (s, v) in &c.settings {
                let Some(def) = effect.settings().iter().find(|x| x.0 == s) else {
                    return Err(bad(&key(&format!("settings.{s}")), format!("{name} has no setting \"{s}\"; settings: {:?}", effect.settings().iter().map(|x| x.0).collect::<Vec<_>>())));
                };
                if !(v.is_finite() && *v > 0.0) {
                    return Err(bad(&key(&format!("settings.{s}")), format!("must be positive ({}; got {v})", def.2)));
                }
                settings.insert(s.clone(), *v);
            }
        }
        candidates.push(Candidate { effect, lower, upper, typical, settings });
    }
    let d = &raw.design;
    if !(d.span > 0.0 && d.span <= 2.0) {
        return Err(bad("design.span", format!("must be in (0, 2] (got {})", d.span)));
    }
    if let Some(n) = d.base_samples
        && n < params.len() + 2
    {
        return Err(bad("design.base_samples", format!("need at least parameters + 2 = {} (got {n})", params.len() + 2)));
    }
    if !(1..=2).contains(&d.effect_levels) {
        return Err(bad("design.effect_levels", format!("must be 1 or 2 (got {})", d.effect_levels)));
    }
    if d.effect_runs == 0 || d.heldout_runs == 0 {
        return Err(bad(if d.effect_runs == 0 { "design.effect_runs" } else { "design.heldout_runs" }, "must be at least 1".into()));
    }
    if d.replicates == Some(0) {
        return Err(bad("design.replicates", "must be at least 1".into()));
    }
    let r = &raw.rules;
    for (k, v, lo, hi) in [("rules.alpha", r.alpha, 0.0, 0.5), ("rules.screen_alpha", r.screen_alpha, 0.0, 1.0)] {
        if !(v > lo && v <= hi) {
            return Err(bad(k, format!("must be in ({lo}, {hi}] (got {v})")));
        }
    }
    if r.family == FamilyCorrection::MaxT && r.null_draws < 100 {
        return Err(bad("rules.null_draws", format!("the max-T correction needs at least 100 null draws (got {}); 1000 resolve α = 0.01", r.null_draws)));
    }
    if r.max_candidates == 0 {
        return Err(bad("rules.max_candidates", "must be at least 1".into()));
    }
    if !(raw.twin.time_step_factor > 0.0 && raw.twin.time_step_factor <= 1.0) {
        return Err(bad("twin.time_step_factor", format!("must be in (0, 1] (got {})", raw.twin.time_step_factor)));
    }
    if raw.twin.specimens == 0 {
        return Err(bad("twin.specimens", "must be at least 1".into()));
    }
    if !(raw.twin.nuisance >= 0.0 && raw.twin.nuisance < 1.0) {
        return Err(bad("twin.nuisance", format!("must be in [0, 1) (got {})", raw.twin.nuisance)));
    }
    if raw.study.budget == 0 {
        return Err(bad("study.budget", "must be at least 1 simulation".into()));
    }
    let parallel = raw.study.parallel.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
    Ok(Study {
        file: file.to_path_buf(),
        name: raw.study.name,
        seed: raw.study.seed,
        budget: raw.study.budget,
        parallel,
        source: raw.study.source,
        measured: abs(&raw.study.measured),
        simulator: raw.simulator,
        base,
        tests,
        params,
        conditions,
        observables_listed: !raw.observables.is_empty(),
        observables,
        heldout: raw.split.heldout,
        candidates,
        design: raw.design,
        rules: raw.rules,
        twin: raw.twin,
    })
}
