//! Brazilian test (DESIGN §4.5; seed 003 calibrates its bonds on it): a bonded disc of
//! diameter D and thickness t (axis z) between two rigid platens closing along x at constant
//! speed, local damping for quasi-statics. The indirect tensile strength is
//! `σt = 2 F_peak / (π D t)`. The run stops once the force has fallen to `stop_fraction` of its
//! peak (or at `max_closure` without failure); the platen-force imbalance at the peak and the
//! kinetic energy against the platens' work say whether the loading was quasi-static.

use super::loading::{LoadingState, StopRule, read_columns, require_positive, specimen_bounds};
use crate::config::{ConfigError, LengthUnit};
use crate::geometry::TriMesh;
use crate::machine::{Control, Machine};
use crate::math::Vec3;
use crate::output::plot::{Axes, Series, line_plot};
use crate::particles::Particles;
use crate::scene::Scene;
use crate::walls::{Motion, Wall};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BrazilianCfg {
    pub length_unit: LengthUnit,
    /// Disc diameter and thickness for σt (the specimen's particles must match them).
    pub diameter: f64,
    pub thickness: f64,
    pub platen_material: String,
    /// Closing speed of the platens (each moves at half of it), m/s.
    pub platen_speed: f64,
    /// Stop when the force has dropped below this fraction of its peak (default 0.5).
    pub stop_fraction: Option<f64>,
    /// Stop without failure at this closure, as a fraction of D (default 0.1).
    pub max_closure: Option<f64>,
    /// The force must stay below `stop_fraction` of the peak over this much further closure,
    /// as a fraction of D (default 0.01): a local failure under a platen, after which the
    /// force recovers, does not end the test.
    pub recovery_window: Option<f64>,
    /// `flat` platens or `curved` jaws (ISRM suggested method: arcs of radius 1.5 × the disc
    /// radius, which spread the load over several fractions instead of crushing the one in
    /// contact). Default `curved`.
    #[serde(default)]
    pub jaws: Jaws,
    /// Radius of the curved jaws in `length_unit` (default 1.5 × D/2, ISRM).
    pub jaw_radius: Option<f64>,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Jaws {
    Flat,
    #[default]
    Curved,
}

pub struct Brazilian {
    pub diameter: f64,
    pub thickness: f64,
    pub speed: f64,
    pub rule: StopRule,
    /// Wall indices of the platens at −x and +x.
    pub left: usize,
    pub right: usize,
    pub state: LoadingState,
}

#[derive(Serialize)]
pub struct BrazilianSummary {
    pub diameter_m: f64,
    pub thickness_m: f64,
    pub platen_speed_m_s: f64,
    pub peak_force_n: f64,
    /// σt = 2 F_peak / (π D t), Pa.
    pub tensile_strength_pa: f64,
    pub closure_at_peak_m: f64,
    /// |F_left − F_right| / mean at the peak: near 0 when quasi-static.
    pub platen_force_imbalance_at_peak: f64,
    /// Kinetic energy of the specimen over the platens' work at the peak.
    pub kinetic_over_work_at_peak: f64,
    pub bond_failures_at_peak: u64,
    pub bond_failures: u64,
    /// Why the test ended.
    pub end: String,
}

pub const HEADER: [&str; 8] = ["time", "closure", "force_left", "force_right", "force", "stress_2f_pi_d_t", "bond_failures", "kinetic_energy"];

impl Brazilian {
    /// Checks the table against the specimen and returns the machine and its two platens
    /// (touching the outermost spheres along x).
    /// Checks the `[brazilian]` table against the specimen, adds the platens (or jaws) to
    /// `walls` and keeps their indices.
    pub fn build(cfg: &BrazilianCfg, file: &Path, particles: &Particles, platen_material: u16, walls: &mut Vec<Wall>) -> Result<Brazilian, ConfigError> {
        let u = cfg.length_unit.metres();
        let (d, t) = (cfg.diameter * u, cfg.thickness * u);
        let bad = |key: &str, msg: String| ConfigError::invalid(file, format!("brazilian.{key}"), msg);
        require_positive(bad, &[("diameter", d), ("thickness", t), ("platen_speed", cfg.platen_speed)])?;
        // Closure limits as fractions of D.
        let rule = StopRule::checked(bad, cfg.stop_fraction.unwrap_or(0.5), ("max_closure", cfg.max_closure.unwrap_or(0.1)), cfg.recovery_window.unwrap_or(0.01), d)?;
        if particles.is_empty() {
            return Err(bad("diameter", "no specimen: add its spheres with [[particles_csv]]".into()));
        }
        let (lo, hi) = specimen_bounds(particles);
        let ext = hi - lo;
        if (ext.x - d).abs() > 0.1 * d || (ext.y - d).abs() > 0.1 * d || (ext.z - t).abs() > 0.15 * t {
            return Err(bad(
                "diameter",
                format!(
                    "the specimen measures {:.3} × {:.3} × {:.3} mm (x, y, z); a disc of D = {:.3} mm, t = {:.3} mm with its axis along z is expected",
                    ext.x * 1e3,
                    ext.y * 1e3,
                    ext.z * 1e3,
                    d * 1e3,
                    t * 1e3
                ),
            ));
        }
        let v = 0.5 * cfg.platen_speed;
        let left = Motion::Translate { velocity: Vec3::new(v, 0.0, 0.0) };
        let right = Motion::Translate { velocity: Vec3::new(-v, 0.0, 0.0) };
        let jaws = match cfg.jaws {
            Jaws::Flat => vec![
                Wall::plane("platen.left", Vec3::new(lo.x, 0.0, 0.0), Vec3::x(), platen_material, left),
                Wall::plane("platen.right", Vec3::new(hi.x, 0.0, 0.0), -Vec3::x(), platen_material, right),
            ],
            Jaws::Curved => {
                let rj = cfg.jaw_radius.map(|r| r * u).unwrap_or(0.75 * d);
                if !(rj >= 0.5 * d && rj.is_finite()) {
                    return Err(bad("jaw_radius", format!("must be at least the disc radius {:.3} mm (got {:.3} mm)", 0.5 * d * 1e3, rj * 1e3)));
                }
                let (yc, z0, z1) = (0.5 * (lo.y + hi.y), lo.z - 0.25 * t, hi.z + 0.25 * t);
                let reach = particles.max_radius();
                let width = 0.8 * d;
                // The facets' mid-chords lie inside the arc by its sag; clear against them.
                let inner = rj * ((0.5 * width / rj).min(1.0).asin() / JAW_FACETS as f64).cos();
                let cl = clear_jaw_centre(particles, lo.x + rj, yc, inner, -1.0, width);
                let cr = clear_jaw_centre(particles, hi.x - rj, yc, inner, 1.0, width);
                vec![
                    Wall::mesh("jaw.left", curved_jaw(cl, yc, rj, -1.0, width, z0, z1), reach, platen_material, left),
                    Wall::mesh("jaw.right", curved_jaw(cr, yc, rj, 1.0, width, z0, z1), reach, platen_material, right),
                ]
            }
        };
        let left = walls.len();
        walls.extend(jaws);
        Ok(Brazilian { diameter: d, thickness: t, speed: cfg.platen_speed, rule, left, right: left + 1, state: LoadingState::default() })
    }

    /// Platen forces (compressive, N): left, right.
    fn forces(&self, scene: &Scene) -> (f64, f64) {
        (-scene.walls[self.left].load.force.x, scene.walls[self.right].load.force.x)
    }

    fn closure(&self, scene: &Scene) -> f64 {
        self.speed * scene.time
    }

    pub fn tensile_strength(&self, force: f64) -> f64 {
        2.0 * force / (std::f64::consts::PI * self.diameter * self.thickness)
    }
}

const JAW_FACETS: u32 = 32;

/// An open cylindrical arc of radius `r` about the z-parallel axis through (cx, yc), on the
/// side `side` (−1: towards −x), spanning `width` in y and z0..z1: a loading jaw whose
/// concave face holds the disc.
fn curved_jaw(cx: f64, yc: f64, r: f64, side: f64, width: f64, z0: f64, z1: f64) -> TriMesh {
    let half = (0.5 * width / r).min(1.0).asin();
    let n = JAW_FACETS;
    let mut m = TriMesh::default();
    for k in 0..=n {
        let a = -half + 2.0 * half * k as f64 / n as f64;
        let (x, y) = (cx + side * r * a.cos(), yc + r * a.sin());
        m.vertices.push(Vec3::new(x, y, z0));
        m.vertices.push(Vec3::new(x, y, z1));
    }
    for k in 0..n {
        let (a, b, c, e) = (2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 3);
        m.triangles.push([a, c, e]);
        m.triangles.push([a, e, b]);
    }
    m
}

/// Moves a jaw's axis (x = `cx`) outwards along x until no sphere under its arc reaches
/// through it: a specimen must start unloaded, or the initial overlap is a load that does not
/// scale with the bond strengths.
fn clear_jaw_centre(p: &Particles, mut cx: f64, yc: f64, r: f64, side: f64, width: f64) -> f64 {
    for _ in 0..50 {
        let mut worst: f64 = 0.0;
        for k in 0..p.len() {
            let (x, y) = (p.pos[k].x, p.pos[k].y);
            if (y - yc).abs() > 0.5 * width || side * (x - cx) < 0.0 {
                continue;
            }
            worst = worst.max(((x - cx).powi(2) + (y - yc).powi(2)).sqrt() + p.radius[k] - r);
        }
        if worst <= 0.0 {
            break;
        }
        cx += side * (worst + 1e-9);
    }
    cx
}

impl Machine for Brazilian {
    fn name(&self) -> &'static str {
        "brazilian"
    }

    fn header(&self) -> Vec<&'static str> {
        HEADER.to_vec()
    }

    fn after_step(&mut self, scene: &mut Scene) -> Control {
        let (fl, fr) = self.forces(scene);
        let closure = self.closure(scene);
        self.state.update(&self.rule, scene, fl, fr, closure)
    }

    fn row(&mut self, scene: &Scene) -> Vec<f64> {
        let (fl, fr) = self.forces(scene);
        let f = 0.5 * (fl + fr);
        let e = scene.energy_report();
        vec![scene.time, self.closure(scene), fl, fr, f, self.tensile_strength(f), self.state.failures as f64, e.kinetic_translational + e.kinetic_rotational]
    }

    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.state).expect("state serialises")
    }

    fn restore(&mut self, state: serde_json::Value) -> anyhow::Result<()> {
        self.state = serde_json::from_value(state)?;
        Ok(())
    }

    fn finish(&self, _scene: &Scene, out: &Path) -> anyhow::Result<serde_json::Value> {
        let st = &self.state;
        let (_, cols) = read_columns(&out.join("brazilian.csv"))?;
        let curve: Vec<(f64, f64)> = cols[1].iter().zip(&cols[4]).map(|(c, f)| (c * 1e3, *f)).collect();
        line_plot(
            &out.join("brazilian.png"),
            &Axes { title: "Brazilian test: platen force vs closure", x_label: "platen closure [mm]", y_label: "force [N]", log_x: false },
            &[Series { label: "mean platen force", points: curve }],
        )?;
        let s = BrazilianSummary {
            diameter_m: self.diameter,
            thickness_m: self.thickness,
            platen_speed_m_s: self.speed,
            peak_force_n: st.peak_force,
            tensile_strength_pa: self.tensile_strength(st.peak_force),
            closure_at_peak_m: st.closure_at_peak,
            platen_force_imbalance_at_peak: st.imbalance_at_peak,
            kinetic_over_work_at_peak: st.kinetic_over_work_at_peak,
            bond_failures_at_peak: st.failures_at_peak,
            bond_failures: st.failures,
            end: st.end(),
        };
        Ok(serde_json::to_value(s)?)
    }
    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any> {
        self
    }
}

/// The `[brazilian]` table as a machine of the scenario builder: no spheres of its own; its
/// platens (or curved jaws) go after the scenario's walls.
impl crate::machine::MachineCfg for BrazilianCfg {
    fn section(&self) -> &'static str {
        "brazilian"
    }
    fn calibration_use(&self) -> crate::machine::CalibrationUse {
        crate::machine::CalibrationUse::LabTest
    }

    fn start<'a>(&'a self, _: &mut crate::machine::Workshop) -> Result<Box<dyn crate::machine::MachineBuild + 'a>, ConfigError> {
        Ok(Box::new(Walls(self)))
    }
}

struct Walls<'a>(&'a BrazilianCfg);

impl crate::machine::MachineBuild for Walls<'_> {
    fn add_walls(self: Box<Self>, w: &mut crate::machine::Workshop) -> Result<Box<dyn crate::machine::MachineFinish>, ConfigError> {
        let platen = w.material("brazilian.platen_material", &self.0.platen_material)?;
        Ok(Box::new(Brazilian::build(self.0, w.file, w.particles, platen, w.walls)?))
    }
}
