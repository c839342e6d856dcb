//! The scenario file's schema. Every table rejects unknown keys.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub simulation: Simulation,
    #[serde(default)]
    pub output: Output,
    #[serde(rename = "material")]
    pub materials: Vec<MaterialCfg>,
    #[serde(rename = "interaction", default)]
    pub interactions: Vec<Interaction>,
    #[serde(rename = "wall", default)]
    pub walls: Vec<WallCfg>,
    /// Random insertion of a number of spheres into a box region at t = 0.
    #[serde(rename = "insert", default)]
    pub inserts: Vec<Insert>,
    /// Spheres created over time at a rate inside a box region.
    #[serde(rename = "inlet", default)]
    pub inlets: Vec<Inlet>,
    /// Spheres read from a particle CSV (`x,y,z,radius` in metres, optional `cluster`).
    #[serde(rename = "particles_csv", default)]
    pub csv: Vec<ParticlesCsv>,
    /// Copies of a packed rock (meta-particles) at random positions and orientations, each its
    /// own cluster.
    #[serde(rename = "rock", default)]
    pub rocks: Vec<RockCfg>,
    /// Parallel bonds between spheres of a material that share a cluster id, created at t = 0.
    #[serde(rename = "bond", default)]
    pub bonds: Vec<BondCfg>,
    /// A sectioned cone crusher with its feed (DESIGN §4.7).
    pub crusher: Option<crate::crusher::CrusherCfg>,
    /// A Brazilian test of the specimen given by [[particles_csv]] (DESIGN §4.5).
    pub brazilian: Option<crate::lab::BrazilianCfg>,
    /// A uniaxial compression test of the specimen given by [[particles_csv]] (DESIGN §4.5).
    pub ucs: Option<crate::lab::UcsCfg>,
    /// A triaxial compression test (the UCS cylinder under a confining stress).
    pub triaxial: Option<crate::lab::TriaxialCfg>,
    /// A vertical-shaft impact crusher with one or two impellers (seed 002).
    pub impact_crusher: Option<crate::impact::ImpactCrusherCfg>,
    /// A rotary offset crusher fed one particle (seed 000).
    pub rotary_offset_crusher: Option<crate::roc::RocCfg>,
    /// Particle-replacement breakage models, one per material (DESIGN §4.9).
    #[serde(rename = "breakage", default)]
    pub breakage: Vec<crate::breakage::config::BreakageCfg>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RockCfg {
    /// Packing CSV (x,y,z,radius in m), e.g. rocks/packed/NAME/packing.csv from `bpm pack`.
    pub file: String,
    pub material: String,
    pub count: usize,
    /// Region for the rocks' bounding spheres (each rock lies wholly inside, none overlap).
    pub region: Region,
    #[serde(default = "yes")]
    pub random_orientation: bool,
    #[serde(default)]
    pub velocity: [f64; 3],
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum BondRuleCfg {
    /// Bond when `d ≤ contact_radius_factor · (rA + rB)` (EDEM's contact radius).
    ContactRadius,
    /// Bond when the surface gap `d − rA − rB ≤ gap` (m).
    Gap,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum ScatterCfg {
    #[default]
    None,
    Normal,
    Weibull,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct BondCfg {
    pub material: String,
    pub rule: BondRuleCfg,
    pub contact_radius_factor: Option<f64>,
    pub gap: Option<f64>,
    /// λ̄: bond radius = λ̄ · min(rA, rB); or give `bond_radius` (m).
    pub radius_multiplier: Option<f64>,
    pub bond_radius: Option<f64>,
    /// k̄n, N/m³
    pub normal_stiffness: f64,
    /// k̄s, N/m³
    pub shear_stiffness: f64,
    /// σ̄c, Pa
    pub tensile_strength: f64,
    /// τ̄c, Pa
    pub shear_strength: f64,
    #[serde(default)]
    pub strength_scatter: ScatterCfg,
    /// Coefficient of variation for `strength_scatter = "normal"`.
    pub strength_cov: Option<f64>,
    /// Weibull modulus for `strength_scatter = "weibull"`.
    pub weibull_modulus: Option<f64>,
    /// ζ̄: bond dashpots at this fraction of critical damping (default 0; bond/laws.rs).
    #[serde(default)]
    pub damping_ratio: f64,
    /// Strain-rate-dependent σ̄c and τ̄c (bond/laws.rs), e.g.
    /// `{ form = "log_linear", coefficient = 0.05, reference_rate = 10.0 }`.
    pub rate_strength: Option<crate::bond::RateStrength>,
    /// Strengths scaled by the size of the bonded cluster (bond/laws.rs), e.g.
    /// `{ form = "power", exponent = 0.2, reference_size = 0.005 }`.
    pub size_strength: Option<crate::bond::SizeStrength>,
    /// The bond model (`crate::bond::MODEL_NAMES`): `parallel` (default: Potyondy & Cundall
    /// 2004) or `flat_joint` (Potyondy 2012; then `tensile_strength` is each element's σc and
    /// `shear_strength` its cohesion c).
    #[serde(default = "default_bond_model")]
    pub model: String,
    /// Every other key: the model's own (e.g. a flat joint's `elements_radial`), read and
    /// checked by the model (`ModelLaw::read`); a key of no model is refused there. (This
    /// table therefore cannot deny unknown fields itself: serde does not combine that with
    /// `flatten`.)
    #[serde(flatten)]
    pub model_keys: toml::Table,
}

fn default_bond_model() -> String {
    crate::bond::DEFAULT_MODEL.to_string()
}

/// The `[[bond]]` keys every bond model has (those of [`BondCfg`] besides its model's own).
pub const BOND_COMMON_KEYS: [&str; 17] = [
    "material",
    "rule",
    "contact_radius_factor",
    "gap",
    "radius_multiplier",
    "bond_radius",
    "normal_stiffness",
    "shear_stiffness",
    "tensile_strength",
    "shear_strength",
    "strength_scatter",
    "strength_cov",
    "weibull_modulus",
    "damping_ratio",
    "rate_strength",
    "size_strength",
    "model",
];

impl BondCfg {
    /// The family's model with its parameters (checked; an error names the key).
    pub fn model_law(&self) -> Result<crate::bond::ModelLaw, (String, String)> {
        crate::bond::ModelLaw::read(&self.model, &self.model_keys)
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    pub name: String,
    /// RNG seed: same seed and thread count, same result.
    pub seed: u64,
    /// Simulated time, s.
    pub duration: f64,
    /// Fixed time step, s; when absent, `time_step_safety` × the critical step.
    pub time_step: Option<f64>,
    #[serde(default = "default_safety")]
    pub time_step_safety: f64,
    /// Run a `time_step` above the critical estimate anyway (refused otherwise).
    #[serde(default)]
    pub allow_time_step_above_critical: bool,
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// PFC local damping α (0 = off).
    #[serde(default)]
    pub local_damping: f64,
    /// Verlet skin, m (default 0.2 × the smallest radius).
    pub skin: Option<f64>,
}

fn default_safety() -> f64 {
    0.2
}
fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[derive(Default)]
pub struct Output {
    /// Time-series interval, s (default: duration / 100).
    pub interval: Option<f64>,
    /// VTK snapshot interval, s (default: none but the final state).
    pub vtk_interval: Option<f64>,
    /// Checkpoint interval, s (default: none).
    pub checkpoint_interval: Option<f64>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialCfg {
    pub name: String,
    /// kg/m³
    pub density: f64,
    /// Pa
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
}

/// The contact law of one material pair; `model` selects it, and each variant's table is its
/// law's parameter struct ([`crate::contact::params`]): this enum is the laws' registry.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum Interaction {
    HertzMindlin(crate::contact::params::HertzMindlinParams),
    Linear(crate::contact::params::LinearParams),
    Hysteretic(crate::contact::params::HystereticParams),
}

impl Interaction {
    /// The law's table.
    pub fn params(&self) -> &dyn crate::contact::params::LawParams {
        match self {
            Interaction::HertzMindlin(p) => p,
            Interaction::Linear(p) => p,
            Interaction::Hysteretic(p) => p,
        }
    }

    pub fn materials(&self) -> &[String; 2] {
        self.params().materials()
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallCfg {
    /// Infinite plane; particles live on the side the normal points to.
    Plane {
        name: Option<String>,
        point: [f64; 3],
        normal: [f64; 3],
        material: String,
        #[serde(default)]
        motion: MotionCfg,
    },
    /// Triangle mesh from an STL file (ASCII or binary).
    Mesh {
        name: Option<String>,
        file: String,
        /// Length unit of the STL coordinates: "mm" or "m".
        unit: LengthUnit,
        #[serde(default)]
        offset: [f64; 3],
        /// Require a closed, manifold, consistently oriented mesh (set false for an open
        /// surface such as a chute or a liner section).
        #[serde(default = "yes")]
        closed: bool,
        material: String,
        #[serde(default)]
        motion: MotionCfg,
    },
    /// Axis-aligned box of planes: floor, four sides and (unless `open_top`) a lid.
    Box {
        name: Option<String>,
        min: [f64; 3],
        max: [f64; 3],
        #[serde(default = "yes")]
        open_top: bool,
        material: String,
    },
}

fn yes() -> bool {
    true
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum LengthUnit {
    Mm,
    M,
}

impl LengthUnit {
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::Mm => 1e-3,
            LengthUnit::M => 1.0,
        }
    }
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MotionCfg {
    #[default]
    Fixed,
    Translate {
        /// m/s
        velocity: [f64; 3],
    },
    /// About the axis through `point` along `axis` (right-handed), at `rate` rad/s or `rpm`
    /// revolutions per minute (one of the two).
    Rotate {
        point: [f64; 3],
        axis: [f64; 3],
        /// rad/s
        rate: Option<f64>,
        rpm: Option<f64>,
    },
    Oscillate {
        /// m
        amplitude: [f64; 3],
        frequency_hz: f64,
    },
    /// `parts` applied one after the other: the body moves by the first, the frame it moves in
    /// by the second, … (a rotor spinning on its shaft while the shaft turns about another axis).
    Compose { parts: Vec<MotionCfg> },
}

impl MotionCfg {
    /// A rotation's rate in rad/s (`rpm` converted).
    pub fn rotation_rate(rate: Option<f64>, rpm: Option<f64>) -> f64 {
        rate.unwrap_or_else(|| rpm.unwrap_or(0.0) * std::f64::consts::TAU / 60.0)
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// Sphere size: a single `radius`, or uniform in [`radius_min`, `radius_max`].
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Insert {
    pub material: String,
    pub count: usize,
    pub region: Region,
    pub radius: Option<f64>,
    pub radius_min: Option<f64>,
    pub radius_max: Option<f64>,
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Cluster id given to every inserted sphere (so that [[bond]] can bond them).
    pub cluster: Option<u32>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Inlet {
    pub material: String,
    /// Spheres per second.
    pub rate: f64,
    /// Total spheres to create.
    pub count: usize,
    #[serde(default)]
    pub start: f64,
    pub region: Region,
    pub radius: Option<f64>,
    pub radius_min: Option<f64>,
    pub radius_max: Option<f64>,
    #[serde(default)]
    pub velocity: [f64; 3],
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesCsv {
    pub file: String,
    pub material: String,
    /// Added to every position, m.
    #[serde(default)]
    pub offset: [f64; 3],
    /// Initial velocity of every sphere, m/s (replaces any vx,vy,vz columns).
    pub velocity: Option<[f64; 3]>,
    /// Cluster id for every sphere (replaces any `cluster` column), e.g. to bond a packing.
    pub cluster: Option<u32>,
}

#[cfg(test)]
mod bond_model_names {
    const TABLE: &str = "material = \"rock\"\nrule = \"contact_radius\"\nnormal_stiffness = 1e12\nshear_stiffness = 4e11\ntensile_strength = 2e7\nshear_strength = 4e7\n";

    /// Every registered model reads from a table with none of its own keys (its defaults), and
    /// an unknown model is refused under `model`.
    #[test]
    fn every_registered_model_reads_with_its_defaults() {
        for name in crate::bond::MODEL_NAMES {
            let b: super::BondCfg = toml::from_str(&format!("{TABLE}model = \"{name}\"\n")).unwrap();
            assert_eq!(b.model_law().unwrap_or_else(|e| panic!("{name}: {e:?}")).name(), *name);
        }
        let b: super::BondCfg = toml::from_str(&format!("{TABLE}model = \"beam\"\n")).unwrap();
        let (key, msg) = b.model_law().unwrap_err();
        assert_eq!(key, "model");
        assert!(msg.contains("flat_joint"), "{msg}");
    }

    /// The common keys are the table's fields: none of them lands among the model's keys, and
    /// no model claims one of them.
    #[test]
    fn the_common_keys_are_the_fields_of_the_table() {
        let full = format!(
            "{TABLE}contact_radius_factor = 1.1\ngap = 0.0\nradius_multiplier = 1.0\nbond_radius = 1e-3\nstrength_scatter = \"none\"\nstrength_cov = 0.1\nweibull_modulus = 5.0\ndamping_ratio = 0.0\nrate_strength = {{ coefficient = 0.1, reference_rate = 1.0 }}\nsize_strength = {{ form = \"power\", exponent = 0.1, reference_size = 1e-3 }}\nmodel = \"parallel\"\n"
        );
        let doc: toml::Table = full.parse().unwrap();
        let mut keys: Vec<&str> = doc.keys().map(String::as_str).collect();
        let mut common = super::BOND_COMMON_KEYS.to_vec();
        keys.sort();
        common.sort();
        assert_eq!(keys, common);
        let b: super::BondCfg = toml::from_str(&full).unwrap();
        assert!(b.model_keys.is_empty(), "{:?}", b.model_keys);
        for (model, k) in crate::bond::ModelLaw::all_keys() {
            assert!(!common.contains(&k.name), "{model} claims the common key {}", k.name);
        }
    }
}
