//! Sectioned cone crusher (DESIGN §4.7, seed 004 §2.2, seed 003): liners as surfaces of
//! revolution, a nutating mantle with optional head spin, a wedge section between two
//! low-friction walls, a batch feed of bonded rocks released from a temporary gate, discharge
//! of clusters below the exit, and the measurements (mass flow, power two ways, pressure, bond
//! failures by height, product size distribution).
//!
//! The machine plugs into `bpm run`: a scenario with a `[crusher]` table gets these walls and
//! the feed at build time and the hooks below during the run.

pub mod chamber;
pub mod config;
pub mod liner;
pub mod nutation;
pub mod report;
mod setup;

pub use chamber::Chamber;
pub use config::CrusherCfg;
pub use nutation::{HeadSpin, Nutation, SpinState};
pub use setup::{build, CrusherBuild};

use crate::bond::BondFailure;
use crate::clusters;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// One cluster that left the chamber.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Discharged {
    pub time: f64,
    pub mass: f64,
    pub fractions: usize,
    /// Feed rock (meta-particle) it came from; `u32::MAX` for a free sphere.
    pub rock: u32,
    pub material: u16,
    /// Principal extents, largest first, m.
    pub extents: [f64; 3],
    pub centroid: [f64; 3],
}

/// A fraction sphere at the moment its cluster left (for image analysis of the product).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DischargedSphere {
    pub cluster: u32,
    pub pos: [f64; 3],
    pub radius: f64,
}

/// Everything that changes during a run (checkpointed).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CrusherState {
    pub released: bool,
    pub spin: SpinState,
    pub discharged: Vec<Discharged>,
    pub spheres: Vec<DischargedSphere>,
    /// ∫ P_radial dt, J.
    pub radial_work: f64,
    /// Bond failures per height bin.
    pub failures_by_height: Vec<u64>,
    /// Values at the previous time-series row: time, mantle work, radial work, discharged mass.
    pub last_row: [f64; 4],
}

pub struct Crusher {
    pub chamber: Chamber,
    pub nutation: Arc<Nutation>,
    pub mantle: usize,
    pub gate: usize,
    pub section_angle: f64,
    /// Full machine / section.
    pub scale: f64,
    pub release_time: f64,
    pub discharge_depth: f64,
    pub discharge_interval: f64,
    pub feed_material: u16,
    pub feed_mass: f64,
    /// Feed clusters' sieve sizes (intermediate extent, m) and masses, for F80.
    pub feed_sizes: Vec<(f64, f64)>,
    /// The feed material breaks by a replacement model: a lone sphere is a product particle
    /// of its own diameter (not a liberated fraction sphere), and the model's accounted fines
    /// count as discharged product the moment they form.
    pub replaced: bool,
    /// Mantle surface inside the section (for pressure), m².
    pub mantle_area: f64,
    pub height_bin: f64,
    pub state: CrusherState,
}

pub const CRUSHER_HEADER: [&str; 13] = [
    "time", "feed_mass", "discharged_mass", "chamber_mass", "mass_flow_section", "power_fv_section", "power_radial_section",
    "mantle_normal_force", "mantle_pressure", "mantle_contacts", "head_spin_rate", "closed_side_deg", "intact_bonds",
];

impl Crusher {
    /// Offsets the wall indices once the crusher's walls follow `first` scenario walls.
    pub fn place_walls(&mut self, first: usize) {
        self.mantle += first;
        self.gate += first;
    }

    pub fn omega(&self) -> f64 {
        self.nutation.omega
    }

    /// Restores a checkpointed state (before the scene's walls are updated).
    pub fn restore_state(&mut self, state: CrusherState) {
        self.nutation.set_spin_state(state.spin);
        self.state = state;
    }

    /// Every step: release the gate on time, integrate the radial power and the free head spin,
    /// and discharge clusters below the exit at the discharge interval.
    pub fn step_hook(&mut self, scene: &mut Scene) {
        let dt = scene.settings.dt;
        if !self.state.released && scene.time >= self.release_time {
            scene.walls[self.gate].enabled = false;
            self.state.released = true;
        }
        let w = &scene.walls[self.mantle];
        self.state.radial_work += self.radial_power(w.load.radial_torque) * dt;
        if matches!(self.nutation.spin_mode, HeadSpin::Free { .. }) {
            // Torque of the particles on the mantle about the pivot, along its axis.
            let tp = w.load.torque + (w.translation - self.chamber.pivot).cross(&w.load.force);
            self.nutation.advance_free_spin(scene.time, dt, tp.dot(&w.axis()));
        }
        self.state.spin = self.nutation.spin_state();
        let every = ((self.discharge_interval / dt).round() as u64).max(1);
        if scene.steps.is_multiple_of(every) {
            self.discharge(scene);
        }
    }

    /// Crushing power from the radial-force torque (seed 001 eq. 4): the eccentric works
    /// against the particles' torque, `P = −ω T_z`.
    pub fn radial_power(&self, radial_torque: f64) -> f64 {
        -self.omega() * radial_torque
    }

    /// Removes every cluster whose centre of mass is `discharge_depth` below the exit and
    /// records it.
    pub fn discharge(&mut self, scene: &mut Scene) {
        let p = &scene.particles;
        let z_cut = self.chamber.exit_height - self.discharge_depth;
        if !p.pos.iter().any(|x| x.z < z_cut) {
            return;
        }
        let lab = clusters::labels(p.len(), &scene.bonds);
        let members = clusters::members_by_label(&lab);
        let mut remove = vec![false; p.len()];
        for m in members {
            let mass: f64 = m.iter().map(|&k| p.mass[k]).sum();
            let zc = m.iter().map(|&k| p.pos[k].z * p.mass[k]).sum::<f64>() / mass;
            if zc >= z_cut {
                continue;
            }
            let first = m[0];
            let c = clusters::measure(p, m);
            let id = self.state.discharged.len() as u32;
            for &k in &c.members {
                remove[k] = true;
                self.state.spheres.push(DischargedSphere { cluster: id, pos: p.pos[k].into(), radius: p.radius[k] });
            }
            self.state.discharged.push(Discharged {
                time: scene.time,
                mass: c.mass,
                fractions: c.fractions(),
                rock: if p.cluster[first] >= crate::particles::PROGENY_CLUSTER_BASE { u32::MAX } else { p.cluster[first] },
                material: p.material[first],
                extents: c.extents,
                centroid: c.centroid.into(),
            });
        }
        scene.remove_particles(&remove);
    }

    /// Bins bond failures by height.
    pub fn bin_failures(&mut self, failures: &[BondFailure]) {
        let z0 = self.chamber.exit_height - 0.02;
        for f in failures {
            let bin = (((f.position.z - z0) / self.height_bin).floor().max(0.0) as usize).min(self.state.failures_by_height.len() - 1);
            self.state.failures_by_height[bin] += 1;
        }
    }

    /// Product discharged so far (feed material), kg.
    pub fn discharged_mass(&self) -> f64 {
        self.state.discharged.iter().filter(|d| d.material == self.feed_material).map(|d| d.mass).sum::<f64>() + 0.0
    }

    /// Feed material still in the scene, kg.
    pub fn chamber_mass(&self, scene: &Scene) -> f64 {
        let p = &scene.particles;
        (0..p.len()).filter(|&k| p.material[k] == self.feed_material).map(|k| p.mass[k]).sum()
    }

    /// One crusher.csv row (section values; rates averaged since the previous row).
    pub fn row_values(&mut self, scene: &Scene) -> [f64; 13] {
        let w = &scene.walls[self.mantle];
        let [t0, work0, radial0, mass0] = self.state.last_row;
        let discharged = self.discharged_mass() + scene.fines_of(self.feed_material);
        let dt = scene.time - t0;
        let rate = |now: f64, before: f64| if dt > 0.0 { (now - before) / dt } else { 0.0 };
        let row = [
            scene.time,
            self.feed_mass,
            discharged,
            self.chamber_mass(scene),
            rate(discharged, mass0),
            rate(w.work, work0),
            rate(self.state.radial_work, radial0),
            w.load.normal_force_sum,
            w.load.normal_force_sum / self.mantle_area,
            w.load.contacts as f64,
            self.state.spin.rate,
            self.nutation.closed_side_azimuth(scene.time).to_degrees(),
            scene.bonds.intact_count() as f64,
        ];
        self.state.last_row = [scene.time, w.work, self.state.radial_work, discharged];
        row
    }
}

impl crate::machine::Machine for Crusher {
    fn name(&self) -> &'static str {
        "crusher"
    }

    fn header(&self) -> Vec<&'static str> {
        CRUSHER_HEADER.to_vec()
    }

    fn after_step(&mut self, scene: &mut Scene) -> crate::machine::Control {
        self.step_hook(scene);
        crate::machine::Control::Continue
    }

    fn row(&mut self, scene: &Scene) -> Vec<f64> {
        self.row_values(scene).to_vec()
    }

    fn observe_failures(&mut self, failures: &[BondFailure]) {
        self.bin_failures(failures);
    }

    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.state).expect("crusher state serialises")
    }

    fn restore(&mut self, state: serde_json::Value) -> anyhow::Result<()> {
        self.restore_state(serde_json::from_value(state)?);
        Ok(())
    }

    fn sync(&self, scene: &mut Scene) {
        scene.walls[self.gate].enabled = !self.state.released;
    }

    fn finish(&self, scene: &Scene, out: &std::path::Path) -> anyhow::Result<serde_json::Value> {
        Ok(serde_json::to_value(report::finish(self, scene, out)?)?)
    }
}
