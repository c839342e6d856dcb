//! Uniaxial compression (UCS) test (DESIGN §4.5; ISRM suggested method): a bonded cylinder
//! of diameter D and height H (axis z) between two rigid platens closing at constant speed,
//! local damping for quasi-statics. Reported: `σc = F_peak / (π D²/4)`; Young's modulus as
//! the secant of stress against axial strain between 25 % and 50 % of σc; Poisson's ratio as
//! the ratio of lateral to axial strain over the same secant. Strains come from "gauges" on
//! the specimen, as the ISRM method uses strain gauges: least-squares fits of the spheres'
//! displacements in the middle part of the height, u_z = ε_z (z − z̄) and u_r = ε_r r, so
//! the compliance of the platen contacts does not enter E (the platen strain is reported too).

use super::loading::{LoadingState, StopRule, first_crossing, read_columns, require_positive, specimen_bounds};
use crate::config::{ConfigError, LengthUnit};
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
pub struct UcsCfg {
    pub length_unit: LengthUnit,
    pub diameter: f64,
    pub height: f64,
    pub platen_material: String,
    /// Closing speed of the platens (each moves at half of it), m/s.
    pub platen_speed: f64,
    /// Stop when the force has dropped below this fraction of its peak (default 0.7).
    pub stop_fraction: Option<f64>,
    /// Stop without failure at this axial strain (platen closure / H, default 0.05).
    pub max_strain: Option<f64>,
    /// The force must stay below `stop_fraction` of its peak over this much further strain
    /// (default 0.002).
    pub recovery_window: Option<f64>,
    /// Middle fraction of the height whose spheres are the strain gauges (default 0.5).
    pub gauge_length: Option<f64>,
}

pub struct Ucs {
    pub diameter: f64,
    pub height: f64,
    pub speed: f64,
    pub rule: StopRule,
    pub bottom: usize,
    pub top: usize,
    /// Initial positions by particle id, and which ids are gauges.
    reference: Vec<Vec3>,
    gauge: Vec<bool>,
    pub state: LoadingState,
}

#[derive(Serialize)]
pub struct UcsSummary {
    pub diameter_m: f64,
    pub height_m: f64,
    pub platen_speed_m_s: f64,
    pub peak_force_n: f64,
    /// σc = F_peak / (π D²/4), Pa.
    pub ucs_pa: f64,
    /// Secant 25–50 % of σc on the gauge strain, Pa (null if the curve never reached 50 %).
    pub youngs_modulus_pa: Option<f64>,
    /// The same secant on the platen strain (closure / H): includes the platen contacts.
    pub youngs_modulus_platen_pa: Option<f64>,
    /// Δε_lateral / Δε_axial over the same secant (lateral expansion and axial shortening
    /// both counted positive, so ν > 0).
    pub poisson_ratio: Option<f64>,
    pub axial_strain_at_peak: f64,
    pub platen_force_imbalance_at_peak: f64,
    pub kinetic_over_work_at_peak: f64,
    pub bond_failures_at_peak: u64,
    pub bond_failures: u64,
    pub end: String,
}

pub const HEADER: [&str; 11] = ["time", "closure", "force_bottom", "force_top", "force", "stress", "strain_platen", "strain_axial", "strain_lateral", "bond_failures", "kinetic_energy"];

impl Ucs {
    /// Checks the `[ucs]` table against the specimen, adds the two platens to `walls` and keeps
    /// their indices.
    pub fn build(cfg: &UcsCfg, file: &Path, particles: &Particles, platen_material: u16, walls: &mut Vec<Wall>) -> Result<Ucs, ConfigError> {
        let u = cfg.length_unit.metres();
        let (d, h) = (cfg.diameter * u, cfg.height * u);
        let bad = |key: &str, msg: String| ConfigError::invalid(file, format!("ucs.{key}"), msg);
        require_positive(bad, &[("diameter", d), ("height", h), ("platen_speed", cfg.platen_speed)])?;
        // Strain limits: closure as a fraction of H.
        let rule = StopRule::checked(bad, cfg.stop_fraction.unwrap_or(0.7), ("max_strain", cfg.max_strain.unwrap_or(0.05)), cfg.recovery_window.unwrap_or(0.002), h)?;
        let gauge_length = cfg.gauge_length.unwrap_or(0.5);
        if !(gauge_length > 0.0 && gauge_length <= 1.0) {
            return Err(bad("gauge_length", format!("must be in (0, 1] (got {gauge_length})")));
        }
        if particles.is_empty() {
            return Err(bad("diameter", "no specimen: add its spheres with [[particles_csv]]".into()));
        }
        let (lo, hi) = specimen_bounds(particles);
        let ext = hi - lo;
        if (ext.x - d).abs() > 0.1 * d || (ext.y - d).abs() > 0.1 * d || (ext.z - h).abs() > 0.1 * h {
            return Err(bad(
                "diameter",
                format!(
                    "the specimen measures {:.3} × {:.3} × {:.3} mm (x, y, z); a cylinder of D = {:.3} mm, H = {:.3} mm with its axis along z is expected",
                    ext.x * 1e3,
                    ext.y * 1e3,
                    ext.z * 1e3,
                    d * 1e3,
                    h * 1e3
                ),
            ));
        }
        let centre = 0.5 * (lo + hi);
        let n = particles.id.iter().max().map_or(0, |m| *m as usize + 1);
        let (mut reference, mut gauge) = (vec![Vec3::zeros(); n], vec![false; n]);
        for k in 0..particles.len() {
            let id = particles.id[k] as usize;
            reference[id] = particles.pos[k];
            gauge[id] = (particles.pos[k].z - centre.z).abs() <= 0.5 * gauge_length * h;
        }
        if gauge.iter().filter(|g| **g).count() < 4 {
            return Err(bad("gauge_length", format!("only {} spheres lie in the gauge length; make it longer", gauge.iter().filter(|g| **g).count())));
        }
        let v = 0.5 * cfg.platen_speed;
        let bottom = walls.len();
        walls.extend([
            Wall::plane("platen.bottom", Vec3::new(0.0, 0.0, lo.z), Vec3::z(), platen_material, Motion::Translate { velocity: Vec3::new(0.0, 0.0, v) }),
            Wall::plane("platen.top", Vec3::new(0.0, 0.0, hi.z), -Vec3::z(), platen_material, Motion::Translate { velocity: Vec3::new(0.0, 0.0, -v) }),
        ]);
        Ok(Ucs { diameter: d, height: h, speed: cfg.platen_speed, rule, bottom, top: bottom + 1, reference, gauge, state: LoadingState::default() })
    }

    pub fn area(&self) -> f64 {
        0.25 * std::f64::consts::PI * self.diameter * self.diameter
    }

    /// Compressive forces on the bottom and top platens, N.
    pub fn platen_forces(&self, scene: &Scene) -> (f64, f64) {
        (-scene.walls[self.bottom].load.force.z, scene.walls[self.top].load.force.z)
    }

    /// Gauge strains (axial compressive positive, lateral expansion positive) from the
    /// least-squares fits u_z = a + ε_z·(z − z̄) and u_r = ε_r·r about the gauge spheres'
    /// centroid with their mean displacement removed (a sideways drift is not a strain).
    pub fn gauge_strains(&self, p: &Particles) -> (f64, f64) {
        let gauges: Vec<usize> = (0..p.len()).filter(|&k| (p.id[k] as usize) < self.gauge.len() && self.gauge[p.id[k] as usize]).collect();
        let n = gauges.len() as f64;
        if n < 2.0 {
            return (f64::NAN, f64::NAN);
        }
        let (mut x_mean, mut u_mean) = (Vec3::zeros(), Vec3::zeros());
        for &k in &gauges {
            let id = p.id[k] as usize;
            x_mean += self.reference[id];
            u_mean += p.pos[k] - self.reference[id];
        }
        x_mean /= n;
        u_mean /= n;
        let (mut szz, mut szu, mut srr, mut sur) = (0.0, 0.0, 0.0, 0.0);
        for &k in &gauges {
            let id = p.id[k] as usize;
            let x0 = self.reference[id] - x_mean;
            let u = p.pos[k] - self.reference[id] - u_mean;
            szz += x0.z * x0.z;
            szu += x0.z * u.z;
            srr += x0.x * x0.x + x0.y * x0.y;
            sur += x0.x * u.x + x0.y * u.y;
        }
        (-szu / szz, sur / srr)
    }
}

impl Machine for Ucs {
    fn name(&self) -> &'static str {
        "ucs"
    }

    fn header(&self) -> Vec<&'static str> {
        HEADER.to_vec()
    }

    fn after_step(&mut self, scene: &mut Scene) -> Control {
        let (fb, ft) = self.platen_forces(scene);
        let closure = self.speed * scene.time;
        self.state.update(&self.rule, scene, fb, ft, closure)
    }

    fn row(&mut self, scene: &Scene) -> Vec<f64> {
        let (fb, ft) = self.platen_forces(scene);
        let f = 0.5 * (fb + ft);
        let closure = self.speed * scene.time;
        let (ea, el) = self.gauge_strains(&scene.particles);
        let e = scene.energy_report();
        vec![scene.time, closure, fb, ft, f, f / self.area(), closure / self.height, ea, el, self.state.failures as f64, e.kinetic_translational + e.kinetic_rotational]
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
        let (_, c) = read_columns(&out.join("ucs.csv"))?;
        let (stress, platen, axial, lateral) = (&c[5], &c[6], &c[7], &c[8]);
        let ucs = st.peak_force / self.area();
        // Secants on the rising branch up to the sampled peak.
        let end = stress.iter().enumerate().fold((0, f64::MIN), |b, (k, s)| if *s > b.1 { (k, *s) } else { b }).0 + 1;
        let secant = |strain: &[f64]| -> Option<f64> {
            let a = first_crossing(strain, stress, 0.25 * ucs, end)?;
            let b = first_crossing(strain, stress, 0.5 * ucs, end)?;
            (b > a).then(|| 0.25 * ucs / (b - a))
        };
        let poisson = (|| {
            let (a, b) = (first_crossing(axial, stress, 0.25 * ucs, end)?, first_crossing(axial, stress, 0.5 * ucs, end)?);
            let (la, lb) = (first_crossing(lateral, stress, 0.25 * ucs, end)?, first_crossing(lateral, stress, 0.5 * ucs, end)?);
            (b > a).then(|| (lb - la) / (b - a))
        })();
        let mpa = |v: &[f64]| -> Vec<(f64, f64)> { v.iter().zip(stress).map(|(e, s)| (e * 1e3, s * 1e-6)).collect() };
        line_plot(
            &out.join("ucs.png"),
            &Axes { title: "UCS test: axial stress vs strain", x_label: "strain [1e-3]", y_label: "stress [MPa]", log_x: false },
            &[Series { label: "axial (gauge)", points: mpa(axial) }, Series { label: "axial (platens)", points: mpa(platen) }, Series { label: "lateral (gauge)", points: mpa(lateral) }],
        )?;
        let s = UcsSummary {
            diameter_m: self.diameter,
            height_m: self.height,
            platen_speed_m_s: self.speed,
            peak_force_n: st.peak_force,
            ucs_pa: ucs,
            youngs_modulus_pa: secant(axial),
            youngs_modulus_platen_pa: secant(platen),
            poisson_ratio: poisson,
            axial_strain_at_peak: st.closure_at_peak / self.height,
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

/// The `[ucs]` table as a machine of the scenario builder: no spheres of its own; its
/// two platens go after the scenario's walls.
impl crate::machine::MachineCfg for UcsCfg {
    fn section(&self) -> &'static str {
        "ucs"
    }
    fn calibration_use(&self) -> crate::machine::CalibrationUse {
        crate::machine::CalibrationUse::LabTest
    }

    fn start<'a>(&'a self, _: &mut crate::machine::Workshop) -> Result<Box<dyn crate::machine::MachineBuild + 'a>, ConfigError> {
        Ok(Box::new(Walls(self)))
    }
}

struct Walls<'a>(&'a UcsCfg);

impl crate::machine::MachineBuild for Walls<'_> {
    fn add_walls(self: Box<Self>, w: &mut crate::machine::Workshop) -> Result<Box<dyn crate::machine::MachineFinish>, ConfigError> {
        let platen = w.material("ucs.platen_material", &self.0.platen_material)?;
        Ok(Box::new(Ucs::build(self.0, w.file, w.particles, platen, w.walls)?))
    }
}
