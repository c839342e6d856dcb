//! Brazilian test (DESIGN §4.5; seed 003 calibrates its bonds on it): a bonded disc of
//! diameter D and thickness t (axis z) between two rigid platens closing along x at constant
//! speed, local damping for quasi-statics. The indirect tensile strength is
//! `σt = 2 F / (π D t)`, with F the peak force or, with `strength_at = "split"`, the force at
//! which the disc split. The ISRM suggested method (1978) takes the failure load, which in the
//! laboratory is the split: the halves come apart and the load falls. A bonded disc between
//! curved jaws can split and then take more load as its confined halves are crushed, the more
//! so with flat joints, whose broken elements still carry compression; its global peak then
//! measures the crushing of the halves, not the tensile split. The split is an unstable crack
//! through the centre: over a closure window of `split_window` × D, at least
//! `split_central_damage` of the bonds in the disc's centre (within D/4 of its axis, where the
//! Brazilian's tensile stress is largest and the split starts) break while the force gains less
//! than `split_stall` of what the secant stiffness (the force maximum over the current
//! closure) would add — it falls or stalls. σt is read at the force maximum up to that moment. A local failure under a jaw also
//! stops the force but breaks nothing in the centre; diffuse damage before the split breaks
//! central bonds while the force still climbs. Both readings are reported either way. The run
//! stops once the force has fallen to `stop_fraction` of its peak (or at `max_closure` without
//! failure); the platen-force imbalance at the peak and the kinetic energy against the platens'
//! work say whether the loading was quasi-static.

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
    /// Which force σt is read from: `peak` (the largest, default) or `split`.
    #[serde(default)]
    pub strength_at: StrengthAt,
    /// The split's closure window as a fraction of D (default 1.25e-4: 1 µm on an 8 mm disc,
    /// about the closure over which a split's burst of failures happens at 0.1 m/s), in
    /// (0, 0.01].
    pub split_window: Option<f64>,
    /// The fraction of the central bonds that must break (any element of a flat joint) within
    /// the window (default 0.05, in (0, 1]).
    pub split_central_damage: Option<f64>,
    /// The force gain over the window, as a fraction of the secant stiffness (force maximum /
    /// closure) × window, below which the force has stalled (default 0.5, in (0, 1)). The quasi-static force is smooth
    /// to 0.1 % step by step, so a stall is no noise.
    pub split_stall: Option<f64>,
}

/// The force the indirect tensile strength is read from.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum StrengthAt {
    #[default]
    Peak,
    Split,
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
    pub strength_at: StrengthAt,
    /// Split window (m of closure), central damage fraction, stall fraction.
    pub split_window: f64,
    pub split_central_damage: f64,
    pub split_stall: f64,
    /// The disc's axis (x, y) at the start.
    pub centre: (f64, f64),
    pub split_watch: SplitWatch,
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
    /// σt = 2 F / (π D t), Pa, with F read as `strength_at` says.
    pub tensile_strength_pa: f64,
    pub strength_at: StrengthAt,
    /// 2 F_peak / (π D t), Pa.
    pub peak_tensile_strength_pa: f64,
    /// The force maximum at which the disc split, with its σt, closure and failures (null when
    /// no split was seen: then σt is read at the peak whatever `strength_at` says).
    pub split_force_n: Option<f64>,
    pub split_tensile_strength_pa: Option<f64>,
    pub closure_at_split_m: Option<f64>,
    pub bond_failures_at_split: Option<u64>,
    /// `burst` or `fall` (see [`SplitFoundBy`]).
    pub split_found_by: Option<SplitFoundBy>,
    /// Bonds within D/4 of the disc's axis, the split's central zone.
    pub central_bonds: usize,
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
        let split_window = cfg.split_window.unwrap_or(1.25e-4);
        if !(split_window > 0.0 && split_window <= 0.01) {
            return Err(bad("split_window", format!("must be in (0, 0.01] × D (got {split_window})")));
        }
        let split_central_damage = cfg.split_central_damage.unwrap_or(0.05);
        if !(split_central_damage > 0.0 && split_central_damage <= 1.0) {
            return Err(bad("split_central_damage", format!("must be in (0, 1] (got {split_central_damage})")));
        }
        let split_stall = cfg.split_stall.unwrap_or(0.5);
        if !(split_stall > 0.0 && split_stall < 1.0) {
            return Err(bad("split_stall", format!("must be in (0, 1) (got {split_stall})")));
        }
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
        Ok(Brazilian {
            diameter: d,
            thickness: t,
            speed: cfg.platen_speed,
            rule,
            strength_at: cfg.strength_at,
            split_window: split_window * d,
            split_central_damage,
            split_stall,
            centre: (0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y)),
            split_watch: SplitWatch::default(),
            left,
            right: left + 1,
            state: LoadingState::default(),
        })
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

/// What the split detector keeps between steps (checkpointed with the loading record).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SplitWatch {
    /// Bonds whose contact point lies within D/4 of the disc's axis (counted at the first step).
    pub central_bonds: Option<usize>,
    /// (closure, force) of the steps in the window, and the last one before it.
    pub forces: std::collections::VecDeque<(f64, f64)>,
    /// (closure, bond) of the central failures (any element) in the window.
    pub central_failures: std::collections::VecDeque<(f64, usize)>,
    /// Time of the last failure looked at, s.
    pub seen_until: f64,
    /// How the split was found, once it was.
    #[serde(default)]
    pub found_by: Option<SplitFoundBy>,
}

/// How the split was found: a burst of central failures while the force fell or stalled, or
/// (no burst seen) the test's end on the force's fall to `stop_fraction` of its peak.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum SplitFoundBy {
    Burst,
    Fall,
}

impl SplitWatch {
    /// Books this step's force and central failures and says whether the disc splits now (see
    /// the module's doc). The scene keeps failures until the recorder drains them, so the new
    /// ones are those after `seen_until`.
    fn look(&mut self, scene: &Scene, test: &Brazilian, closure: f64, force: f64) -> bool {
        let (cx, cy) = test.centre;
        let radius = 0.25 * test.diameter;
        let central = |p: &Vec3| (p.x - cx).powi(2) + (p.y - cy).powi(2) < radius * radius;
        let n_central = *self.central_bonds.get_or_insert_with(|| {
            let (b, pos, r) = (&scene.bonds, &scene.particles.pos, &scene.particles.radius);
            (0..b.len())
                .filter(|&k| {
                    let (i, j) = (b.i[k] as usize, b.j[k] as usize);
                    // The point on the centre line dividing it as the radii do: where failures
                    // are reported (mid-gap) for touching spheres, within half the gap otherwise.
                    b.intact[k] && central(&(pos[i] + (pos[j] - pos[i]) * (r[i] / (r[i] + r[j]))))
                })
                .count()
        });
        // Failures are appended in time order, and this step's all get this closure.
        let seen = self.seen_until;
        self.central_failures.extend(scene.failures.iter().rev().take_while(|f| f.time > seen).filter(|f| central(&f.position)).map(|f| (closure, f.bond)));
        self.seen_until = scene.failures.last().map_or(seen, |f| f.time.max(seen));
        self.forces.push_back((closure, force));
        let start = closure - test.split_window;
        while self.forces.len() > 1 && self.forces[1].0 <= start {
            self.forces.pop_front();
        }
        while self.central_failures.front().is_some_and(|&(c, _)| c <= start) {
            self.central_failures.pop_front();
        }
        let needed = test.split_central_damage * n_central as f64;
        let Some(&(c0, f0)) = self.forces.front() else { return false };
        if c0 > start || self.central_failures.is_empty() || (self.central_failures.len() as f64) < needed || closure <= 0.0 {
            return false;
        }
        let mut bonds: Vec<usize> = self.central_failures.iter().map(|&(_, b)| b).collect();
        bonds.sort_unstable();
        bonds.dedup();
        let secant = test.state.peak_force / closure;
        bonds.len() as f64 >= needed && force - f0 < test.split_stall * secant * (closure - c0)
    }
}

/// A checkpoint's Brazilian state: the loading record's fields and the split detector's.
#[derive(Serialize, Deserialize)]
struct Saved {
    #[serde(flatten)]
    loading: LoadingState,
    /// Absent from checkpoints written before the split reading existed. Not `split`: the
    /// flattened loading record has a field of that name (the split's reading).
    #[serde(default)]
    split_watch: SplitWatch,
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
        let control = self.state.update(&self.rule, scene, fl, fr, closure);
        if self.state.split.is_none() {
            let mut watch = std::mem::take(&mut self.split_watch);
            // A test that ends because the force fell to `stop_fraction` of its peak has seen
            // the disc fail, though not always the detector's burst (a parallel-bond disc can
            // fall more slowly than the window): its split is then at the peak.
            let fell = control == Control::Stop && self.state.fall_held(&self.rule, closure);
            let burst = watch.look(scene, self, closure, 0.5 * (fl + fr));
            if burst || fell {
                watch.found_by = Some(if burst { SplitFoundBy::Burst } else { SplitFoundBy::Fall });
            }
            self.split_watch = watch;
            self.state.note_split(burst || fell);
        }
        control
    }

    fn row(&mut self, scene: &Scene) -> Vec<f64> {
        let (fl, fr) = self.forces(scene);
        let f = 0.5 * (fl + fr);
        let e = scene.energy_report();
        vec![scene.time, self.closure(scene), fl, fr, f, self.tensile_strength(f), self.state.failures as f64, e.kinetic_translational + e.kinetic_rotational]
    }

    fn save(&self) -> serde_json::Value {
        serde_json::to_value(Saved { loading: self.state.clone(), split_watch: self.split_watch.clone() }).expect("state serialises")
    }

    fn restore(&mut self, state: serde_json::Value) -> anyhow::Result<()> {
        let saved: Saved = serde_json::from_value(state)?;
        (self.state, self.split_watch) = (saved.loading, saved.split_watch);
        Ok(())
    }

    fn finish(&self, _scene: &Scene, out: &Path) -> anyhow::Result<serde_json::Value> {
        let st = &self.state;
        let (_, cols) = read_columns(&out.join("brazilian.csv"))?;
        let curve: Vec<(f64, f64)> = cols[1].iter().zip(&cols[4]).map(|(c, f)| (c * 1e3, *f)).collect();
        // Both readings as vertical marks, so a split that is not the peak shows.
        let mark = |c: f64, f: f64| vec![(c * 1e3, 0.0), (c * 1e3, f)];
        let mut series = vec![Series { label: "mean platen force", points: curve }, Series { label: "peak", points: mark(st.closure_at_peak, st.peak_force) }];
        if let Some(sp) = st.split {
            series.push(Series { label: "split", points: mark(sp.closure, sp.force) });
        }
        line_plot(&out.join("brazilian.png"), &Axes { title: "Brazilian test: platen force vs closure", x_label: "platen closure [mm]", y_label: "force [N]", log_x: false }, &series)?;
        let split = st.split;
        let read = match (self.strength_at, split) {
            (StrengthAt::Split, Some(d)) => d.force,
            _ => st.peak_force,
        };
        let s = BrazilianSummary {
            diameter_m: self.diameter,
            thickness_m: self.thickness,
            platen_speed_m_s: self.speed,
            peak_force_n: st.peak_force,
            tensile_strength_pa: self.tensile_strength(read),
            strength_at: self.strength_at,
            peak_tensile_strength_pa: self.tensile_strength(st.peak_force),
            split_force_n: split.map(|d| d.force),
            split_tensile_strength_pa: split.map(|d| self.tensile_strength(d.force)),
            closure_at_split_m: split.map(|d| d.closure),
            bond_failures_at_split: split.map(|d| d.failures),
            split_found_by: self.split_watch.found_by,
            central_bonds: self.split_watch.central_bonds.unwrap_or(0),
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
