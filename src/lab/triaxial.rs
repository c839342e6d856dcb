//! Triaxial compression test (ISRM suggested method for triaxial compression; DESIGN §4.5):
//! the UCS cylinder of [`super::ucs`] with a confining stress σ3 on its curved surface, then
//! axial loading by the platens at constant speed. Reported: the peak axial stress σ1 at σ3,
//! the peak deviator q = σ1 − σ3, its secant modulus and Poisson's ratio from the gauges.
//!
//! **The lateral boundary is a flexible membrane of applied forces**, not a servo wall. A
//! rigid cylinder held at σ3 by a servo forces the whole surface to move radially alike, so
//! it cannot bulge or let a shear band cross it; that stiffens the specimen and raises its
//! peak. Here the surface is cut into cells (sectors × layers between the platens, about
//! `membrane_cell` mean sphere diameters on a side); in each cell the spheres whose outer edge
//! lies within half a mean radius of the outermost one carry the cell's share σ3·ρ·Δθ·Δz,
//! split equally, pushed towards the axis. The surface is found again every step, so the load
//! follows the specimen as it deforms (after Cheung & O'Sullivan 2008, "Effective simulation
//! of flexible lateral boundaries in two- and three-dimensional DEM simulations", Particuology
//! 6, who distribute the pressure over the boundary spheres; the cells here stand in for their
//! triangulation). The work of these forces is booked in the energy ledger.
//!
//! **Loading path**: the confinement follows the highest axial stress reached so far until it
//! equals σ3 (an isotropic path, σ1 = σ3, while the platens close), then stays at σ3 while the
//! platens go on closing at the same speed. The test ends as the UCS test does, on the
//! deviator: once q has fallen below `stop_fraction` of its peak over the recovery window.
//! With σ3 = 0 the membrane carries nothing and the test is the UCS test to the bit.

use super::loading::{LoadingState, first_crossing, read_columns, specimen_bounds};
use super::ucs::{Ucs, UcsCfg};
use crate::config::{ConfigError, LengthUnit};
use crate::machine::{Control, Machine};
use crate::math::Vec3;
use crate::output::plot::{Axes, Series, line_plot};
use crate::particles::Particles;
use crate::scene::Scene;
use crate::walls::Wall;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TriaxialCfg {
    pub length_unit: LengthUnit,
    pub diameter: f64,
    pub height: f64,
    pub platen_material: String,
    /// Closing speed of the platens (each moves at half of it), m/s.
    pub platen_speed: f64,
    /// σ3, Pa (≥ 0).
    pub confining_stress: f64,
    /// Stop when the deviator has dropped below this fraction of its peak (default 0.8: a
    /// confined specimen keeps much of its strength after the peak).
    pub stop_fraction: Option<f64>,
    /// Stop without failure at this axial strain (default 0.05).
    pub max_strain: Option<f64>,
    /// The deviator must stay below `stop_fraction` of its peak over this much further strain
    /// (default 0.002).
    pub recovery_window: Option<f64>,
    /// Middle fraction of the height whose spheres are the strain gauges (default 0.5).
    pub gauge_length: Option<f64>,
    /// Side of a membrane cell in mean sphere diameters (default 1.5, at least 0.5).
    pub membrane_cell: Option<f64>,
}

/// The confining membrane: cells over the curved surface between the platens.
#[derive(Clone, Debug)]
pub struct Membrane {
    /// The specimen's axis (parallel to z) passes through (x, y).
    pub centre: (f64, f64),
    pub sectors: usize,
    pub layers: usize,
    /// A sphere is on the surface of its cell when its outer edge lies within this of the
    /// cell's outermost, m.
    pub tolerance: f64,
}

/// What one application of the membrane did.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct MembraneLoad {
    /// Σ of the radial forces, N.
    pub force: f64,
    /// Σ of the loaded cells' areas ρ·Δθ·Δz, m².
    pub area: f64,
    /// Fraction of the cells that hold a sphere.
    pub coverage: f64,
}

impl Membrane {
    /// Cells of about `cell` on a side over a cylinder of diameter `d` and height `h`.
    pub fn new(centre: (f64, f64), d: f64, h: f64, cell: f64, mean_radius: f64) -> Membrane {
        let sectors = ((std::f64::consts::PI * d / cell).round() as usize).max(6);
        let layers = ((h / cell).round() as usize).max(3);
        Membrane { centre, sectors, layers, tolerance: 0.5 * mean_radius }
    }

    /// Cell of every sphere (None: on the axis) and each sphere's outer distance from it.
    fn cells(&self, p: &Particles, z0: f64, z1: f64) -> Vec<Option<(usize, f64, Vec3)>> {
        let (ns, nl) = (self.sectors, self.layers);
        (0..p.len())
            .map(|k| {
                let (dx, dy) = (p.pos[k].x - self.centre.0, p.pos[k].y - self.centre.1);
                let rho = dx.hypot(dy);
                if !(rho > 0.0) {
                    return None;
                }
                let theta = dy.atan2(dx) + std::f64::consts::PI;
                let s = ((theta / std::f64::consts::TAU * ns as f64) as usize).min(ns - 1);
                let l = (((p.pos[k].z - z0) / (z1 - z0) * nl as f64).floor().max(0.0) as usize).min(nl - 1);
                Some((l * ns + s, rho + p.radius[k], Vec3::new(dx / rho, dy / rho, 0.0)))
            })
            .collect()
    }

    /// Fraction of the cells that hold a sphere between heights `z0` and `z1`.
    pub fn coverage(&self, p: &Particles, z0: f64, z1: f64) -> f64 {
        let mut held = vec![false; self.sectors * self.layers];
        for (c, _, _) in self.cells(p, z0, z1).into_iter().flatten() {
            held[c] = true;
        }
        held.iter().filter(|h| **h).count() as f64 / held.len() as f64
    }

    /// Sets `scene.applied_loads` to the pressure `pressure` (Pa) on the surface between the
    /// platen faces at `z0` < `z1`; clears them for a zero pressure.
    pub fn apply(&self, scene: &mut Scene, pressure: f64, z0: f64, z1: f64) -> MembraneLoad {
        let p = &scene.particles;
        let cells = self.cells(p, z0, z1);
        let nc = self.sectors * self.layers;
        let mut outer = vec![f64::NEG_INFINITY; nc];
        for &(c, o, _) in cells.iter().flatten() {
            outer[c] = outer[c].max(o);
        }
        let coverage = outer.iter().filter(|o| o.is_finite()).count() as f64 / nc as f64;
        scene.applied_loads.clear();
        if !(pressure > 0.0) {
            return MembraneLoad { force: 0.0, area: 0.0, coverage };
        }
        let mut members = vec![0usize; nc];
        for &(c, o, _) in cells.iter().flatten() {
            if o >= outer[c] - self.tolerance {
                members[c] += 1;
            }
        }
        let (dtheta, dz) = (std::f64::consts::TAU / self.sectors as f64, (z1 - z0) / self.layers as f64);
        let mut load = MembraneLoad { coverage, ..Default::default() };
        for c in 0..nc {
            if members[c] > 0 {
                load.area += outer[c] * dtheta * dz;
            }
        }
        load.force = pressure * load.area;
        scene.applied_loads.resize(p.len(), Vec3::zeros());
        for (k, cell) in cells.iter().enumerate() {
            if let Some((c, o, radial)) = *cell
                && o >= outer[c] - self.tolerance
            {
                scene.applied_loads[k] = radial * (-pressure * outer[c] * dtheta * dz / members[c] as f64);
            }
        }
        load
    }
}

/// The test's running record (checkpointed).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TriaxialState {
    /// On the deviator force (F − σm·A).
    pub loading: LoadingState,
    /// Highest axial stress so far, Pa (the confinement follows it up to σ3).
    pub axial_max: f64,
    /// Current confining stress σm, Pa.
    pub confinement: f64,
    /// Platen closure when σm reached σ3, m.
    pub reached_at: Option<f64>,
    pub membrane: MembraneLoad,
    /// Lowest cell coverage seen.
    pub coverage_min: f64,
}

pub struct Triaxial {
    pub ucs: Ucs,
    pub confining: f64,
    pub membrane: Membrane,
    /// Platen faces at t = 0 (bottom, top), m.
    faces: (f64, f64),
    pub state: TriaxialState,
}

#[derive(Serialize)]
pub struct TriaxialSummary {
    pub diameter_m: f64,
    pub height_m: f64,
    pub platen_speed_m_s: f64,
    pub confining_stress_pa: f64,
    /// σ1 at the peak deviator, Pa.
    pub peak_axial_stress_pa: f64,
    /// q = σ1 − σ3 at its peak, Pa.
    pub peak_deviator_pa: f64,
    /// Platen strain at the peak.
    pub axial_strain_at_peak: f64,
    /// Platen strain at which the confinement reached σ3.
    pub confinement_reached_at_strain: Option<f64>,
    /// Secant of q against the gauge axial strain between 25 % and 50 % of the peak deviator.
    pub youngs_modulus_pa: Option<f64>,
    /// Δε_lateral / Δε_axial over the same secant.
    pub poisson_ratio: Option<f64>,
    pub membrane_sectors: usize,
    pub membrane_layers: usize,
    /// Lowest fraction of membrane cells holding a sphere over the test.
    pub membrane_coverage_min: f64,
    pub platen_force_imbalance_at_peak: f64,
    pub kinetic_over_work_at_peak: f64,
    pub bond_failures_at_peak: u64,
    pub bond_failures: u64,
    pub end: String,
}

pub const HEADER: [&str; 17] = [
    "time",
    "closure",
    "force_bottom",
    "force_top",
    "axial_stress",
    "confining_stress",
    "deviator_stress",
    "strain_platen",
    "strain_axial",
    "strain_lateral",
    "strain_volumetric",
    "membrane_force",
    "membrane_area",
    "membrane_coverage",
    "membrane_work",
    "bond_failures",
    "kinetic_energy",
];

impl Triaxial {
    pub fn build(cfg: &TriaxialCfg, file: &Path, particles: &Particles, platen_material: u16, walls: &mut Vec<Wall>) -> Result<Triaxial, ConfigError> {
        let bad = |key: &str, msg: String| ConfigError::invalid(file, format!("triaxial.{key}"), msg);
        if !(cfg.confining_stress >= 0.0 && cfg.confining_stress.is_finite()) {
            return Err(bad("confining_stress", format!("must be a stress ≥ 0 in Pa (got {})", cfg.confining_stress)));
        }
        let cell = cfg.membrane_cell.unwrap_or(1.5);
        if !(cell >= 0.5 && cell.is_finite()) {
            return Err(bad("membrane_cell", format!("must be at least 0.5 mean sphere diameters (got {cell})")));
        }
        let ucs_cfg = UcsCfg {
            length_unit: cfg.length_unit,
            diameter: cfg.diameter,
            height: cfg.height,
            platen_material: cfg.platen_material.clone(),
            platen_speed: cfg.platen_speed,
            stop_fraction: Some(cfg.stop_fraction.unwrap_or(0.8)),
            max_strain: cfg.max_strain,
            recovery_window: cfg.recovery_window,
            gauge_length: cfg.gauge_length,
        };
        // The UCS machine checks the shared keys; its errors name them under [triaxial].
        let ucs = Ucs::build(&ucs_cfg, file, particles, platen_material, walls).map_err(|e| match e {
            ConfigError::Invalid { file, key, message } => ConfigError::Invalid { file, key: key.replacen("ucs.", "triaxial.", 1), message },
            other => other,
        })?;
        let (lo, hi) = specimen_bounds(particles);
        let mean_radius = particles.radius.iter().sum::<f64>() / particles.len() as f64;
        let centre = (0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y));
        let membrane = Membrane::new(centre, ucs.diameter, ucs.height, cell * 2.0 * mean_radius, mean_radius);
        let coverage = membrane.coverage(particles, lo.z, hi.z);
        if coverage < 0.9 {
            return Err(bad(
                "membrane_cell",
                format!(
                    "only {:.0} % of the {} × {} membrane cells hold a sphere: the cells are too small for these spheres; make membrane_cell larger",
                    100.0 * coverage,
                    membrane.sectors,
                    membrane.layers
                ),
            ));
        }
        let state = TriaxialState { coverage_min: coverage, ..Default::default() };
        Ok(Triaxial { ucs, confining: cfg.confining_stress, membrane, faces: (lo.z, hi.z), state })
    }

    /// Platen faces now (bottom, top), m.
    fn faces_now(&self, scene: &Scene) -> (f64, f64) {
        (self.faces.0 + scene.walls[self.ucs.bottom].translation.z, self.faces.1 + scene.walls[self.ucs.top].translation.z)
    }
}

impl Machine for Triaxial {
    fn name(&self) -> &'static str {
        "triaxial"
    }

    fn header(&self) -> Vec<&'static str> {
        HEADER.to_vec()
    }

    fn after_step(&mut self, scene: &mut Scene) -> Control {
        let (fb, ft) = self.ucs.platen_forces(scene);
        let area = self.ucs.area();
        let closure = self.ucs.speed * scene.time;
        let st = &mut self.state;
        if st.reached_at.is_none() {
            st.axial_max = st.axial_max.max(0.5 * (fb + ft) / area);
            st.confinement = st.axial_max.min(self.confining);
            if st.confinement >= self.confining {
                st.reached_at = Some(closure);
            }
        }
        let control = if st.reached_at.is_some() {
            // On the deviator: with σ3 = 0 these are the UCS test's own forces.
            let q = st.confinement * area;
            st.loading.update(&self.ucs.rule, scene, fb - q, ft - q, closure)
        } else {
            st.loading.failures = (scene.failure_counts.0 + scene.failure_counts.1) as u64;
            if closure >= self.ucs.rule.max_closure {
                st.loading.stop = Some(format!("closure reached {:.4e} m before the confinement reached σ3", self.ucs.rule.max_closure));
                Control::Stop
            } else {
                Control::Continue
            }
        };
        let (z0, z1) = self.faces_now(scene);
        let pressure = self.state.confinement;
        let load = self.membrane.apply(scene, pressure, z0, z1);
        self.state.coverage_min = self.state.coverage_min.min(load.coverage);
        self.state.membrane = load;
        control
    }

    fn row(&mut self, scene: &Scene) -> Vec<f64> {
        let (fb, ft) = self.ucs.platen_forces(scene);
        let f = 0.5 * (fb + ft);
        let closure = self.ucs.speed * scene.time;
        let (ea, el) = self.ucs.gauge_strains(&scene.particles);
        let e = scene.energy_report();
        let (axial, sm) = (f / self.ucs.area(), self.state.confinement);
        let m = &self.state.membrane;
        vec![
            scene.time,
            closure,
            fb,
            ft,
            axial,
            sm,
            axial - sm,
            closure / self.ucs.height,
            ea,
            el,
            ea - 2.0 * el,
            m.force,
            m.area,
            m.coverage,
            e.applied_load_work,
            self.state.loading.failures as f64,
            e.kinetic_translational + e.kinetic_rotational,
        ]
    }

    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.state).expect("state serialises")
    }

    fn restore(&mut self, state: serde_json::Value) -> anyhow::Result<()> {
        self.state = serde_json::from_value(state)?;
        Ok(())
    }

    fn finish(&self, _scene: &Scene, out: &Path) -> anyhow::Result<serde_json::Value> {
        let st = &self.state.loading;
        let (_, c) = read_columns(&out.join("triaxial.csv"))?;
        let (deviator, axial, lateral, volumetric) = (&c[6], &c[8], &c[9], &c[10]);
        let area = self.ucs.area();
        let q_peak = st.peak_force / area;
        let end = deviator.iter().enumerate().fold((0, f64::MIN), |b, (k, s)| if *s > b.1 { (k, *s) } else { b }).0 + 1;
        let (modulus, poisson) = match (first_crossing(axial, deviator, 0.25 * q_peak, end), first_crossing(axial, deviator, 0.5 * q_peak, end)) {
            (Some(a), Some(b)) if b > a => {
                let nu = match (first_crossing(lateral, deviator, 0.25 * q_peak, end), first_crossing(lateral, deviator, 0.5 * q_peak, end)) {
                    (Some(la), Some(lb)) => Some((lb - la) / (b - a)),
                    _ => None,
                };
                (Some(0.25 * q_peak / (b - a)), nu)
            }
            _ => (None, None),
        };
        let mpa = |v: &[f64]| -> Vec<(f64, f64)> { v.iter().zip(deviator).map(|(e, s)| (e * 1e3, s * 1e-6)).collect() };
        line_plot(
            &out.join("triaxial.png"),
            &Axes { title: &format!("Triaxial test at σ3 = {:.1} MPa: deviator vs strain", self.confining * 1e-6), x_label: "strain [1e-3]", y_label: "σ1 − σ3 [MPa]", log_x: false },
            &[Series { label: "axial (gauge)", points: mpa(axial) }, Series { label: "lateral (gauge)", points: mpa(lateral) }, Series { label: "volumetric (gauge)", points: mpa(volumetric) }],
        )?;
        let s = TriaxialSummary {
            diameter_m: self.ucs.diameter,
            height_m: self.ucs.height,
            platen_speed_m_s: self.ucs.speed,
            confining_stress_pa: self.confining,
            peak_axial_stress_pa: q_peak + self.confining,
            peak_deviator_pa: q_peak,
            axial_strain_at_peak: st.closure_at_peak / self.ucs.height,
            confinement_reached_at_strain: self.state.reached_at.map(|c| c / self.ucs.height),
            youngs_modulus_pa: modulus,
            poisson_ratio: poisson,
            membrane_sectors: self.membrane.sectors,
            membrane_layers: self.membrane.layers,
            membrane_coverage_min: self.state.coverage_min,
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

/// The `[triaxial]` table as a machine of the scenario builder: no spheres of its own; its
/// two platens go after the scenario's walls.
impl crate::machine::MachineCfg for TriaxialCfg {
    fn section(&self) -> &'static str {
        "triaxial"
    }
    fn calibration_use(&self) -> crate::machine::CalibrationUse {
        crate::machine::CalibrationUse::LabTest
    }

    fn start<'a>(&'a self, _: &mut crate::machine::Workshop) -> Result<Box<dyn crate::machine::MachineBuild + 'a>, ConfigError> {
        Ok(Box::new(Walls(self)))
    }
}

struct Walls<'a>(&'a TriaxialCfg);

impl crate::machine::MachineBuild for Walls<'_> {
    fn add_walls(self: Box<Self>, w: &mut crate::machine::Workshop) -> Result<Box<dyn crate::machine::MachineFinish>, ConfigError> {
        let platen = w.material("triaxial.platen_material", &self.0.platen_material)?;
        Ok(Box::new(Triaxial::build(self.0, w.file, w.particles, platen, w.walls)?))
    }
}
