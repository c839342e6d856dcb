//! The `[crusher]` table of a scenario: liner profiles (inline or from a liner file), setting,
//! kinematics, section, feed and discharge. Lengths are in `length_unit` (mm or m), converted
//! to metres once here; angles in degrees and speeds in Hz, as the keys say.

use crate::config::{ConfigError, LengthUnit};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CrusherCfg {
    /// Unit of every length in this table (and in the liner file's profiles).
    pub length_unit: LengthUnit,
    /// A liner file (`mantle_profile`, `concave_profile`, `description`), relative to the
    /// scenario; or give the two profiles inline.
    pub liner: Option<String>,
    pub mantle_profile: Option<Vec<[f64; 2]>>,
    pub concave_profile: Option<Vec<[f64; 2]>>,
    /// Or STL liners (surfaces of revolution about z, mantle in its untilted pose, in
    /// `length_unit`): the meshes become the walls and their r(z), averaged over each ring
    /// of vertices, drives the CSS/throw solver and the gap checks.
    pub mantle_stl: Option<String>,
    pub concave_stl: Option<String>,
    /// Closed side setting: smallest horizontal gap at `css_height` over a cycle. Give it or
    /// `oss`.
    #[serde(default)]
    pub css: Option<f64>,
    /// Or the open side setting, the largest gap at `css_height` (a gyratory's usual figure,
    /// seed 001 table 5): css = oss − throw.
    #[serde(default)]
    pub oss: Option<f64>,
    /// What sets the CSS: `concave` (default: the concave moves up or down, a cone crusher's
    /// top shell) or `shaft` (the mantle slides up its axis through the fixed pivot, a
    /// gyratory's hydraulic shaft position; seed 001 §4.3).
    #[serde(default)]
    pub setting: super::chamber::Setting,
    /// Eccentric throw: largest minus smallest gap at `css_height`.
    pub throw: f64,
    /// Height at which CSS and throw are measured (default: the exit height).
    pub css_height: Option<f64>,
    /// Chamber exit: clusters discharge below it (default: lowest point of the concave).
    pub exit_height: Option<f64>,
    /// Pivot point of the mantle axis on the crusher axis.
    pub pivot_height: f64,
    pub eccentric_speed_hz: f64,
    /// Azimuth of the closed side at t = 0 (the section spans ±angle/2 about azimuth 0).
    #[serde(default = "default_closed_side")]
    pub initial_closed_side_deg: f64,
    #[serde(default = "default_section")]
    pub section_angle_deg: f64,
    /// Largest liner triangle edge (default: 2 mm).
    pub mesh_edge: Option<f64>,
    pub mantle_material: String,
    pub concave_material: String,
    /// Material of the section walls (give it a low friction in its [[interaction]]).
    pub section_material: String,
    #[serde(default)]
    pub head_spin: HeadSpinCfg,
    /// A cluster is discharged when its centre of mass is this far below the exit (default 3 mm).
    pub discharge_depth: Option<f64>,
    /// Seconds between discharge checks (default 1e-4 s).
    pub discharge_interval: Option<f64>,
    pub feed: FeedCfg,
    pub choke: Option<ChokeCfg>,
    /// How the steady window is judged (default: ≥ 10 cycles, drift ≤ 10 %).
    pub steady: Option<SteadyCfg>,
    /// Bond's power for reference (seed 001 eq. 1), reported when given.
    pub bond_power: Option<BondPowerCfg>,
    /// No-load (idle) power of the full machine, W: added to the crushing power of the
    /// radial-force torque for the power draw, as seed 001 does (its table 8: 443 kW measured
    /// idle for the Metso 60-110). Default 0 (no power draw reported).
    #[serde(default)]
    pub no_load_power: Option<f64>,
}

/// `[crusher.bond_power]`: P = 10 k_m W_i Ṁ (1/√P80 − 1/√F80), W_i kWh/t, Ṁ t/h, sizes µm.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BondPowerCfg {
    /// Bond work index W_i of the rock, kWh/t.
    pub work_index: f64,
    /// Machine constant k_m (default 1).
    pub machine_constant: Option<f64>,
}

/// `[crusher.steady]`: the summary's steady-window means (crusher/steady.rs).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SteadyCfg {
    /// Shortest steady window, eccentric cycles (default 10).
    pub min_cycles: Option<usize>,
    /// Largest drift of mass flow, power or chamber mass over the window, fraction of its mean
    /// (default 0.1).
    pub max_drift: Option<f64>,
}

fn default_closed_side() -> f64 {
    180.0
}
fn default_section() -> f64 {
    40.0
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum HeadSpinCfg {
    #[default]
    None,
    /// φ̇ = ratio × eccentric speed.
    Ratio { ratio: f64 },
    /// Seed 004's prescribed counter-rotation: the ratio at which the mantle rolls on the bed
    /// without sideways slip at the closed side at `css_height` (`Chamber::rolling_ratio`).
    Rolling {},
    /// Driven by the particles' torque: inertia kg·m², Coulomb bearing torque N·m, viscous N·m·s.
    Free {
        inertia: f64,
        friction_torque: f64,
        #[serde(default)]
        viscous: f64,
    },
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FeedCfg {
    /// Material of the feed rocks (bonded by the scenario's [[bond]] table for it).
    pub material: String,
    /// Packed rocks (particle CSV with one cluster each, in metres) and copies of each.
    pub rocks: Vec<FeedRock>,
    /// Height of the temporary plane the feed settles on.
    pub gate_height: f64,
    /// Height of the region above the gate in which rocks are placed.
    pub fill_height: f64,
    /// Time at which the gate is removed, s.
    pub release_time: f64,
    /// Initial downward speed of the rocks, m/s (default 0).
    #[serde(default)]
    pub drop_speed: f64,
    /// Choke feeding: keep the bed's level by adding rocks during the run (feed.rs).
    pub continuous: Option<ContinuousCfg>,
    /// How the meta-particles' mass is corrected for their packing density (default none).
    #[serde(default)]
    pub mass_correction: MassCorrection,
}

/// `mass_correction`: the fraction spheres fill only their packing's solid fraction φ of the
/// rock's volume (0.5–0.6 for bimodal packings), so a packed rock weighs φ of the real one and
/// the mass flow reads low by φ (seed 004 §4). `density` scales each rock's sphere masses (and
/// inertias) by 1/φ of its own packing, so the rock has the mass of its shape at the
/// material's density; `none` keeps the spheres' own mass.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum MassCorrection {
    #[default]
    None,
    Density,
}

/// `[crusher.feed.continuous]`: a hopper refilled to keep the feed level (or, with `hold_up`,
/// the feed's mass in the section).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ContinuousCfg {
    /// Height the bed's top is kept at (length_unit): while the level reads below it, the
    /// zone above it is filled with rocks. With `hold_up` only the zone's floor.
    pub level_height: f64,
    /// Depth of the zone filled above `level_height` (length_unit; default: two of the
    /// largest rock's bounding diameters).
    pub zone_depth: Option<f64>,
    /// Seconds between level checks (default: half an eccentric cycle).
    pub check_interval: Option<f64>,
    /// Time after which no rocks are added, s (default: never).
    pub until: Option<f64>,
    /// The feeder's capacity: at most this many rocks per check (default: as many as the zone
    /// holds). A small chamber whose hold-up is a dozen rocks needs it — filling the whole zone
    /// at once overshoots the level by several rocks.
    pub max_rocks_per_check: Option<usize>,
    /// Feed to keep in the section instead of a level, kg: at each check rocks are added to the
    /// zone above `level_height` (then only the zone's floor) until the feed in the machine
    /// weighs this much. A regulated feed for a chamber too small to be choke fed (its level
    /// is set by the few rocks wedged at the top of the bed). With a replacement model the
    /// accounted fines count as discharged when they are made (as in the mass balance), so
    /// the hold-up is of the resolved pieces.
    pub hold_up: Option<f64>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FeedRock {
    pub file: String,
    /// Copies in the batch placed above the gate at t = 0 (may be 0).
    pub count: usize,
    /// Relative frequency of this rock in a continuous feed (default: `count`), so that a
    /// batch sized to the zone and a feed with the right mass shares can differ.
    #[serde(default)]
    pub weight: Option<usize>,
    /// The packing's solid fraction for `mass_correction = "density"` (default: read from the
    /// `summary.json` that `bpm pack` wrote beside the packing).
    pub solid_fraction: Option<f64>,
}

/// Large unbonded spheres on top of the feed for a choke pressure (seed 004 §2.2).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ChokeCfg {
    pub material: String,
    pub radius: f64,
    pub count: usize,
}

/// The liner file's schema.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LinerFile {
    pub description: String,
    pub length_unit: LengthUnit,
    pub mantle_profile: Vec<[f64; 2]>,
    pub concave_profile: Vec<[f64; 2]>,
}

/// The two profiles in metres, as (r, z) points, and the liner meshes when given as STL.
pub struct Profiles {
    pub mantle: Vec<(f64, f64)>,
    pub concave: Vec<(f64, f64)>,
    pub mantle_mesh: Option<crate::geometry::TriMesh>,
    pub concave_mesh: Option<crate::geometry::TriMesh>,
}

/// r(z) of a mesh of revolution about z: the mean radius of the vertices on each height
/// (rings within 1e-9 m of each other count as one).
pub fn profile_of_mesh(mesh: &crate::geometry::TriMesh) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = mesh.vertices.iter().map(|v| (v.z, (v.x * v.x + v.y * v.y).sqrt())).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64, usize)> = Vec::new();
    for (z, r) in pts {
        match out.last_mut() {
            Some(last) if (z - last.0).abs() <= 1e-9 => {
                last.1 += r;
                last.2 += 1;
            }
            _ => out.push((z, r, 1)),
        }
    }
    out.into_iter().map(|(z, r, n)| (r / n as f64, z)).collect()
}

impl CrusherCfg {
    /// Reads the profiles (from the liner file or inline), in metres.
    pub fn profiles(&self, file: &Path, base: &Path) -> Result<Profiles, ConfigError> {
        let conv = |pts: &[[f64; 2]], unit: LengthUnit| pts.iter().map(|p| (p[0] * unit.metres(), p[1] * unit.metres())).collect::<Vec<_>>();
        let none = |m: Vec<(f64, f64)>, c: Vec<(f64, f64)>| Profiles { mantle: m, concave: c, mantle_mesh: None, concave_mesh: None };
        if self.mantle_stl.is_some() || self.concave_stl.is_some() {
            let (Some(ms), Some(cs), None, None, None) = (&self.mantle_stl, &self.concave_stl, &self.liner, &self.mantle_profile, &self.concave_profile) else {
                return Err(ConfigError::invalid(file, "crusher.mantle_stl", "STL liners need both `mantle_stl` and `concave_stl`, and no `liner` or profiles"));
            };
            let load = |key: &str, f: &str| {
                let path = base.join(f);
                crate::geometry::TriMesh::load_stl(&path, self.unit()).map_err(|e| ConfigError::invalid(file, key, e.to_string()))
            };
            let (mm, cm) = (load("crusher.mantle_stl", ms)?, load("crusher.concave_stl", cs)?);
            return Ok(Profiles { mantle: profile_of_mesh(&mm), concave: profile_of_mesh(&cm), mantle_mesh: Some(mm), concave_mesh: Some(cm) });
        }
        match (&self.liner, &self.mantle_profile, &self.concave_profile) {
            (Some(l), None, None) => {
                let path = base.join(l);
                let text = std::fs::read_to_string(&path).map_err(|e| ConfigError::invalid(file, "crusher.liner", format!("cannot read {}: {e}", path.display())))?;
                let lf: LinerFile = toml::from_str(&text).map_err(|e| ConfigError::invalid(file, "crusher.liner", format!("{}: {}", path.display(), e.to_string().trim_end())))?;
                Ok(none(conv(&lf.mantle_profile, lf.length_unit), conv(&lf.concave_profile, lf.length_unit)))
            }
            (None, Some(m), Some(c)) => Ok(none(conv(m, self.length_unit), conv(c, self.length_unit))),
            _ => Err(ConfigError::invalid(file, "crusher.liner", "give either `liner` (a liner file), both `mantle_profile` and `concave_profile`, or both `mantle_stl` and `concave_stl`, not a mix")),
        }
    }

    /// Metres per unit of this table's lengths.
    pub fn unit(&self) -> f64 {
        self.length_unit.metres()
    }
}
