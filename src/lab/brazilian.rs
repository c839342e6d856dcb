//! Brazilian test (DESIGN §4.5; seed 003 calibrates its bonds on it): a bonded disc of
//! diameter D and thickness t (axis z) between two rigid platens closing along x at constant
//! speed, local damping for quasi-statics. The indirect tensile strength is
//! `σt = 2 F_peak / (π D t)`. The run stops once the force has fallen to `stop_fraction` of its
//! peak (or at `max_closure` without failure); the platen-force imbalance at the peak and the
//! kinetic energy against the platens' work say whether the loading was quasi-static.

use crate::config::{ConfigError, LengthUnit};
use crate::machine::{Control, Machine};
use crate::math::Vec3;
use crate::output::plot::{line_plot, Axes, Series};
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
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct BrazilianState {
    pub peak_force: f64,
    pub closure_at_peak: f64,
    pub imbalance_at_peak: f64,
    pub failures_at_peak: u64,
    pub kinetic_over_work_at_peak: f64,
    pub failures: u64,
    pub stop: Option<String>,
    /// Closure at which the force last fell below the stop fraction (None while above).
    pub below_since: Option<f64>,
}

pub struct Brazilian {
    pub diameter: f64,
    pub thickness: f64,
    pub speed: f64,
    pub stop_fraction: f64,
    pub max_closure: f64,
    pub recovery_window: f64,
    /// Wall indices of the platens at −x and +x.
    pub left: usize,
    pub right: usize,
    pub state: BrazilianState,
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
    pub fn build(cfg: &BrazilianCfg, file: &Path, particles: &Particles, platen_material: u16) -> Result<(Brazilian, Vec<Wall>), ConfigError> {
        let u = cfg.length_unit.metres();
        let (d, t) = (cfg.diameter * u, cfg.thickness * u);
        let bad = |key: &str, msg: String| ConfigError::invalid(file, format!("brazilian.{key}"), msg);
        for (key, v) in [("diameter", d), ("thickness", t), ("platen_speed", cfg.platen_speed)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(bad(key, format!("must be positive (got {v})")));
            }
        }
        let stop_fraction = cfg.stop_fraction.unwrap_or(0.5);
        if !(stop_fraction > 0.0 && stop_fraction < 1.0) {
            return Err(bad("stop_fraction", format!("must be in (0, 1) (got {stop_fraction})")));
        }
        let max_closure = cfg.max_closure.unwrap_or(0.1);
        if !(max_closure > 0.0 && max_closure < 0.5) {
            return Err(bad("max_closure", format!("must be in (0, 0.5) × D (got {max_closure})")));
        }
        let recovery_window = cfg.recovery_window.unwrap_or(0.01);
        if !(recovery_window >= 0.0 && recovery_window < max_closure) {
            return Err(bad("recovery_window", format!("must be in [0, max_closure) × D (got {recovery_window})")));
        }
        if particles.is_empty() {
            return Err(bad("diameter", "no specimen: add its spheres with [[particles_csv]]".into()));
        }
        let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
        for k in 0..particles.len() {
            let r = Vec3::repeat(particles.radius[k]);
            lo = lo.inf(&(particles.pos[k] - r));
            hi = hi.sup(&(particles.pos[k] + r));
        }
        let ext = hi - lo;
        if (ext.x - d).abs() > 0.1 * d || (ext.y - d).abs() > 0.1 * d || (ext.z - t).abs() > 0.15 * t {
            return Err(bad(
                "diameter",
                format!("the specimen measures {:.3} × {:.3} × {:.3} mm (x, y, z); a disc of D = {:.3} mm, t = {:.3} mm with its axis along z is expected", ext.x * 1e3, ext.y * 1e3, ext.z * 1e3, d * 1e3, t * 1e3),
            ));
        }
        let v = 0.5 * cfg.platen_speed;
        let walls = vec![
            Wall::plane("platen.left", Vec3::new(lo.x, 0.0, 0.0), Vec3::x(), platen_material, Motion::Translate { velocity: Vec3::new(v, 0.0, 0.0) }),
            Wall::plane("platen.right", Vec3::new(hi.x, 0.0, 0.0), -Vec3::x(), platen_material, Motion::Translate { velocity: Vec3::new(-v, 0.0, 0.0) }),
        ];
        let m = Brazilian { diameter: d, thickness: t, speed: cfg.platen_speed, stop_fraction, max_closure, recovery_window, left: 0, right: 1, state: BrazilianState::default() };
        Ok((m, walls))
    }

    pub fn place_walls(&mut self, first: usize) {
        self.left += first;
        self.right += first;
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

impl Machine for Brazilian {
    fn name(&self) -> &'static str {
        "brazilian"
    }

    fn header(&self) -> Vec<&'static str> {
        HEADER.to_vec()
    }

    fn after_step(&mut self, scene: &mut Scene) -> Control {
        let (fl, fr) = self.forces(scene);
        let f = 0.5 * (fl + fr);
        let st = &mut self.state;
        st.failures = (scene.failure_counts.0 + scene.failure_counts.1) as u64;
        if f > st.peak_force {
            st.peak_force = f;
            st.closure_at_peak = self.speed * scene.time;
            st.imbalance_at_peak = if f > 0.0 { (fl - fr).abs() / f } else { 0.0 };
            st.failures_at_peak = st.failures;
            let work = scene.wall_work();
            let e = scene.energy_report();
            st.kinetic_over_work_at_peak = if work > 0.0 { (e.kinetic_translational + e.kinetic_rotational) / work } else { 0.0 };
        }
        let closure = self.speed * scene.time;
        if st.failures > 0 && st.peak_force > 0.0 && f < self.stop_fraction * st.peak_force {
            let since = *st.below_since.get_or_insert(closure);
            if closure - since >= self.recovery_window * self.diameter {
                st.stop = Some(format!("force fell below {} of its peak and stayed there", self.stop_fraction));
                return Control::Stop;
            }
        } else {
            st.below_since = None;
        }
        if self.speed * scene.time >= self.max_closure * self.diameter {
            st.stop = Some(format!("closure reached {} × D", self.max_closure));
            return Control::Stop;
        }
        Control::Continue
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
        let mut rd = csv::Reader::from_path(out.join("brazilian.csv"))?;
        let mut curve = Vec::new();
        for r in rd.records() {
            let r = r?;
            let get = |k: usize| r.get(k).and_then(|x| x.parse::<f64>().ok()).unwrap_or(f64::NAN);
            curve.push((get(1) * 1e3, get(4)));
        }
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
            end: st.stop.clone().unwrap_or_else(|| "simulation.duration reached".into()),
        };
        Ok(serde_json::to_value(s)?)
    }
}
