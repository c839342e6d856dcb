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
pub mod feed;
pub mod force_map;
pub mod liner;
pub mod nutation;
pub mod report;
mod setup;
pub mod steady;

pub use chamber::Chamber;
pub use config::CrusherCfg;
pub use nutation::{HeadSpin, Nutation, SpinState};
pub use setup::{CrusherBuild, build};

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
    /// Its spheres' mass at the material's density, without the packing-density correction
    /// (checkpoints older than the correction lack it; they had none), kg.
    #[serde(default)]
    pub sphere_mass: f64,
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
    /// ∫ P_eccentric dt, J (older checkpoints lack it: counted from the resume on).
    #[serde(default)]
    pub eccentric_work: f64,
    #[serde(default)]
    pub last_eccentric_work: f64,
    /// Bond failures per height bin.
    pub failures_by_height: Vec<u64>,
    /// Values at the previous time-series row: time, mantle work, radial work, discharged mass.
    pub last_row: [f64; 4],
    /// Continuous feed: level checks made, the next cluster id, and the rocks added (sieve
    /// size, mass).
    #[serde(default)]
    pub feed_checks: u64,
    #[serde(default)]
    pub next_cluster: u32,
    #[serde(default)]
    pub fed: Vec<[f64; 2]>,
    /// Checks that wanted feed but found no place for a rock in the hopper zone (too narrow
    /// for the rocks where the liners close in, or full; older checkpoints: from the resume on).
    #[serde(default)]
    pub feed_checks_starved: u64,
    /// The level read at the last check, m (NaN before the first).
    #[serde(default)]
    pub level: Option<f64>,
    /// The mantle force map's sums (force_map.rs; older checkpoints: from the resume on).
    #[serde(default)]
    pub force_map: force_map::ForceMapSums,
    /// Spheres that left the machine through a liner or the section's sides ([`Chamber::escaped`]),
    /// and their mass, kg (older checkpoints: from the resume on).
    #[serde(default)]
    pub escaped_spheres: u64,
    #[serde(default)]
    pub escaped_mass: f64,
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
    pub steady_rule: steady::SteadyRule,
    /// Choke feeding by a refilled hopper (None: the batch only).
    pub continuous: Option<feed::ContinuousFeed>,
    /// Bond's power inputs: work index kWh/t and machine constant.
    pub bond_power: Option<(f64, f64)>,
    /// No-load power of the full machine, W (`crusher.no_load_power`; 0 when not given).
    pub no_load_power: f64,
    /// The meta-particles' mass correction and each batch rock's packing solid fraction (NaN
    /// where not needed).
    pub mass_correction: config::MassCorrection,
    pub solid_fractions: Vec<f64>,
    pub resolution: FractionResolution,
    /// Cells of the mantle force map.
    pub force_grid: force_map::ForceMapGrid,
    pub state: CrusherState,
}

/// The feed's fraction spheres against the CSS (checked at load; seed 001 eq. 15, seed 003).
#[derive(Clone, Debug, Default, Serialize)]
pub struct FractionResolution {
    pub largest_diameter_mm: f64,
    pub smallest_diameter_mm: f64,
    /// CSS over the largest fraction sphere's diameter (must exceed 1).
    pub css_over_largest: f64,
    /// Seed 001 eq. 15: CSS over the smallest simulated size (the smallest fraction sphere).
    pub k_ms: f64,
    /// Mean fraction spheres per batch rock (template).
    pub spheres_per_rock: f64,
}

impl FractionResolution {
    /// Seed 003 found false forces when the fraction spheres were not well below the CSS: a
    /// bonded feed whose fraction spheres are as large as the CSS or larger is refused. Seed
    /// 001 finds k_ms > 10 enough for the product's size distribution (reported, not
    /// enforced: seed 004's own runs sit near 2).
    pub fn check(&self) -> Result<(), String> {
        if self.css_over_largest <= 1.0 {
            return Err(format!(
                "the largest fraction sphere ({:.3} mm diameter) is not smaller than the CSS ({:.3} mm): it cannot pass the closed side and loads the liners falsely (seed 003); pack the rocks with finer spheres",
                self.largest_diameter_mm,
                self.largest_diameter_mm * self.css_over_largest
            ));
        }
        Ok(())
    }
}

/// Bond's crushing power (seed 001 eq. 1), W: `P = 10 k_m W_i Ṁ (1/√P80 − 1/√F80)`, the
/// equation's units (W_i kWh/t, Ṁ t/h, sizes µm, P kW) from SI arguments (kg/s, m).
pub fn bond_power_w(work_index: f64, machine_constant: f64, flow: f64, p80: f64, f80: f64) -> f64 {
    let tph = flow * 3.6;
    1e3 * 10.0 * machine_constant * work_index * tph * (1.0 / (p80 * 1e6).sqrt() - 1.0 / (f80 * 1e6).sqrt())
}

pub const CRUSHER_HEADER: [&str; 16] = [
    "time",
    "feed_mass",
    "discharged_mass",
    "chamber_mass",
    "mass_flow_section",
    "power_fv_section",
    "power_radial_section",
    "power_eccentric_section",
    "mantle_normal_force",
    "mantle_pressure",
    "mantle_contacts",
    "head_spin_rate",
    "closed_side_deg",
    "intact_bonds",
    "feed_level",
    "rocks_fed",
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
        // Torque of the particles on the mantle about the pivot.
        let tp = w.load.torque + (w.translation - self.chamber.pivot).cross(&w.load.force);
        self.state.eccentric_work += self.nutation.eccentric_power(&tp) * dt;
        if matches!(self.nutation.spin_mode, HeadSpin::Free { .. }) {
            self.nutation.advance_free_spin(scene.time, dt, tp.dot(&w.axis()));
        }
        self.state.spin = self.nutation.spin_state();
        let every = ((self.discharge_interval / dt).round() as u64).max(1);
        if scene.steps.is_multiple_of(every) {
            // The contacts of this step's force pass, held for one sampling interval.
            if self.state.released {
                let axis = scene.walls[self.mantle].axis();
                let closed = self.nutation.closed_side_azimuth(scene.time);
                let cycle = ((scene.time - self.release_time).max(0.0) * self.omega() / std::f64::consts::TAU) as usize;
                self.state.force_map.sample(&self.force_grid, &scene.eccentric_contacts, &self.chamber.pivot, &axis, closed, every as f64 * dt, cycle);
            }
            self.discharge(scene);
        }
        self.feed_hook(scene);
    }

    /// Continuous feed: at each check after the release, read the level and, while it is
    /// below the set height, fill the hopper zone with rocks (bonded as the batch's).
    fn feed_hook(&mut self, scene: &mut Scene) {
        let Some(cf) = &self.continuous else { return };
        if !self.state.released {
            return;
        }
        let due = self.release_time + self.state.feed_checks as f64 * cf.check_interval;
        if scene.time < due || scene.time > cf.until {
            return;
        }
        let check = self.state.feed_checks;
        self.state.feed_checks += 1;
        let level = cf.level(&scene.particles);
        self.state.level = Some(level);
        let wanted = cf.wanted(level, self.chamber_mass(scene));
        if !(wanted > 0.0) {
            return;
        }
        let rocks = cf.fill(check, &self.chamber, &self.nutation, scene.time, &scene.particles, wanted);
        if rocks.is_empty() {
            self.state.feed_checks_starved += 1;
            return;
        }
        let mut bonds = std::mem::take(&mut scene.bonds);
        for rock in rocks {
            let first = scene.particles.len();
            let cluster = self.state.next_cluster;
            self.state.next_cluster += 1;
            let v = crate::math::Vec3::new(0.0, 0.0, -cf.drop_speed);
            for (x, r) in &rock.spheres {
                scene.add_particle_scaled(*x, v, *r, cf.material, cluster, rock.mass_scale).expect("the feed material's laws were checked at build");
            }
            bonds.append(&cf.bonds_of(&rock, first, cluster, check, self.state.fed.len()));
            self.state.fed.push([rock.size, rock.mass]);
        }
        scene.set_bonds(bonds);
    }

    /// Feed F80 by the product's sieve rule (√2 classes from 0.5 mm, intermediate extent,
    /// by mass), m.
    pub fn feed_f80(&self) -> Option<f64> {
        let sizes = self.all_feed_sizes();
        let upper = sizes.iter().map(|s| s.0).fold(1e-3, f64::max);
        let sieves = crate::psd::sqrt2_classes(0.5e-3, upper);
        crate::psd::percentile_size(&sieves, &crate::psd::passing(&sizes, &sieves), 80.0)
    }

    /// The batch feed in one paragraph (`bpm check`): rocks, mass, F80, the fraction spheres
    /// against the CSS and the mass correction.
    pub fn feed_report(&self) -> String {
        let sizes: Vec<f64> = self.feed_sizes.iter().map(|s| s.0 * 1e3).collect();
        let (lo, hi) = (sizes.iter().copied().fold(f64::INFINITY, f64::min), sizes.iter().copied().fold(0.0, f64::max));
        let r = &self.resolution;
        let mut s = format!(
            "feed: {} rocks, {:.4e} kg in the section, sieve sizes {lo:.2}–{hi:.2} mm, F80 {}",
            sizes.len(),
            self.feed_mass,
            self.feed_f80().map_or("–".into(), |f| format!("{:.2} mm", f * 1e3))
        );
        if !self.replaced {
            s += &format!(
                "\nfraction spheres: {:.1} per rock, diameters {:.3}–{:.3} mm; CSS / largest {:.2}, k_ms = CSS / smallest {:.2} (seed 001 eq. 15; > 10 resolves the product)",
                r.spheres_per_rock, r.smallest_diameter_mm, r.largest_diameter_mm, r.css_over_largest, r.k_ms
            );
        }
        s += &match self.mass_correction {
            config::MassCorrection::None if self.replaced => "\nmass correction: none".to_string(),
            config::MassCorrection::None => "\nmass correction: none (the rocks weigh their fraction spheres)".to_string(),
            config::MassCorrection::Density => {
                format!("\nmass correction: density (sphere masses × 1/φ; packing solid fractions φ {})", self.solid_fractions.iter().map(|f| format!("{f:.3}")).collect::<Vec<_>>().join(", "))
            }
        };
        s
    }

    /// Batch plus the rocks the continuous feed added, kg.
    pub fn total_feed_mass(&self) -> f64 {
        self.feed_mass + self.state.fed.iter().map(|f| f[1]).sum::<f64>()
    }

    /// Sieve size and mass of every feed rock (batch and added), for F80.
    pub fn all_feed_sizes(&self) -> Vec<(f64, f64)> {
        self.feed_sizes.iter().copied().chain(self.state.fed.iter().map(|f| (f[0], f[1]))).collect()
    }

    /// [`bond_power_w`] with this scenario's work index and machine constant, if given;
    /// `flow` kg/s (full machine), sizes m.
    pub fn bond_power(&self, flow: f64, p80: f64, f80: f64) -> Option<f64> {
        let (wi, km) = self.bond_power?;
        Some(bond_power_w(wi, km, flow, p80, f80))
    }

    /// Power draw of the full machine from a section's radial-torque crushing power: scaled
    /// to the full machine plus the no-load power (seed 001 table 8), W.
    pub fn power_draw(&self, radial_power_section: f64) -> f64 {
        radial_power_section * self.scale + self.no_load_power
    }

    /// Crushing power from the radial-force torque (seed 001 eq. 4): the eccentric works
    /// against the particles' torque, `P = −ω T_z`.
    pub fn radial_power(&self, radial_torque: f64) -> f64 {
        -self.omega() * radial_torque
    }

    /// Removes the spheres that have left the machine ([`Chamber::escaped`]) and books them
    /// (count and mass; their energy as removed in the ledger).
    fn remove_escaped(&mut self, scene: &mut Scene) {
        let p = &scene.particles;
        let remove: Vec<bool> = (0..p.len()).map(|k| self.chamber.escaped(&p.pos[k], p.radius[k], self.section_angle)).collect();
        let (count, mass) = remove.iter().zip(&p.mass).filter(|(r, _)| **r).fold((0u64, 0.0), |(c, m), (_, x)| (c + 1, m + x));
        if count == 0 {
            return;
        }
        self.state.escaped_spheres += count;
        self.state.escaped_mass += mass;
        scene.remove_particles(&remove);
    }

    /// Removes every cluster whose centre of mass is `discharge_depth` below the exit and
    /// records it, and every sphere that escaped the machine.
    pub fn discharge(&mut self, scene: &mut Scene) {
        self.remove_escaped(scene);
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
            let sphere_mass: f64 = m.iter().map(|&k| scene.interactions.materials[p.material[k] as usize].density * 4.0 / 3.0 * std::f64::consts::PI * p.radius[k].powi(3)).sum();
            let c = clusters::measure(p, m);
            let id = self.state.discharged.len() as u32;
            for &k in &c.members {
                remove[k] = true;
                self.state.spheres.push(DischargedSphere { cluster: id, pos: p.pos[k].into(), radius: p.radius[k] });
            }
            self.state.discharged.push(Discharged {
                time: scene.time,
                mass: c.mass,
                sphere_mass,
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
    pub fn row_values(&mut self, scene: &Scene) -> [f64; 16] {
        let w = &scene.walls[self.mantle];
        let [t0, work0, radial0, mass0] = self.state.last_row;
        let discharged = self.discharged_mass() + scene.fines_of(self.feed_material);
        let dt = scene.time - t0;
        let rate = |now: f64, before: f64| if dt > 0.0 { (now - before) / dt } else { 0.0 };
        let row = [
            scene.time,
            self.total_feed_mass(),
            discharged,
            self.chamber_mass(scene),
            rate(discharged, mass0),
            rate(w.work, work0),
            rate(self.state.radial_work, radial0),
            rate(self.state.eccentric_work, self.state.last_eccentric_work),
            w.load.normal_force_sum,
            w.load.normal_force_sum / self.mantle_area,
            w.load.contacts as f64,
            self.state.spin.rate,
            self.nutation.closed_side_azimuth(scene.time).to_degrees(),
            scene.bonds.intact_count() as f64,
            self.state.level.unwrap_or(f64::NAN),
            self.state.fed.len() as f64,
        ];
        self.state.last_row = [scene.time, w.work, self.state.radial_work, discharged];
        self.state.last_eccentric_work = self.state.eccentric_work;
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
    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any> {
        self
    }
    fn check_report(&self) -> Option<String> {
        Some(self.feed_report())
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn bond_power_in_the_equations_units() {
        // 0.1209 kg/s = 0.43524 t/h; 16 kWh/t; P80 2090 µm, F80 7697 µm:
        // 10 × 16 × 0.43524 × (1/√2090 − 1/√7697) kW by hand = 0.72951 kW.
        let by_hand = 10.0 * 16.0 * 0.43524 * (1.0 / 2090f64.sqrt() - 1.0 / 7697f64.sqrt()) * 1e3;
        let p = super::bond_power_w(16.0, 1.0, 0.1209, 2.09e-3, 7.697e-3);
        assert!((p - by_hand).abs() < 1e-9 * by_hand && (p - 729.51).abs() < 0.01, "{p} vs {by_hand}");
        assert!((super::bond_power_w(16.0, 1.3, 0.1209, 2.09e-3, 7.697e-3) - 1.3 * p).abs() < 1e-9 * p);
    }
}
