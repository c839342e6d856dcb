//! The simulation core: a [`Scene`] holds particles, walls, the interaction table, contact
//! history and the energy ledger, and advances them with velocity Verlet (DESIGN §4.3).
//! Machines build a scene and attach measurements; nothing here knows about machines.

pub mod energy;
mod forces;
mod pair_lanes;
pub mod profile;
pub mod spectrum;

pub use energy::{EnergyLedger, EnergyReport};
use profile::Laps;
pub use profile::{PHASES, Phase, PhaseTimes};
pub use spectrum::CollisionSpectrum;

use crate::bond::{BondFailure, Bonds};
use crate::contact::{ContactModel, ContactState};
use crate::material::{InteractionTable, MissingPair};
use crate::math::{REDUCE_CHUNK, Vec3};
use crate::neighbours::PairList;
use crate::particles::Particles;
use crate::walls::Wall;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Time step, s.
    pub dt: f64,
    /// m/s².
    pub gravity: Vec3,
    /// PFC local damping coefficient α (0 for dynamic runs, ≈ 0.7 for quasi-static ones).
    pub local_damping: f64,
    /// Verlet skin distance, m.
    pub skin: f64,
}

/// History of one sphere–wall contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallContact {
    pub wall: u16,
    /// Triangle index, or `u32::MAX` for a plane.
    pub triangle: u32,
    pub normal: Vec3,
    pub state: ContactState,
}

/// The full dynamic state, for checkpoints (bitwise identical resume).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SceneState {
    pub particles: Particles,
    pub time: f64,
    pub steps: u64,
    pub pair_states: Vec<(u32, u32, ContactState)>,
    /// Neighbour-list builds so far (a checkpoint from before it: 0).
    #[serde(default)]
    pub neighbour_builds: u64,
    pub wall_contacts: Vec<Vec<WallContact>>,
    pub energy: EnergyLedger,
    pub wall_work: Vec<f64>,
    pub forces_valid: bool,
    #[serde(default)]
    pub bonds: Bonds,
    #[serde(default)]
    pub failure_counts: (usize, usize),
    #[serde(default)]
    pub collisions: CollisionSpectrum,
    /// What a replacement model reads after the step (see the Scene fields of these names).
    #[serde(default)]
    pub contact_energy: Vec<f64>,
    #[serde(default)]
    pub wall_energy: Vec<f64>,
    #[serde(default)]
    pub newborn: std::ops::Range<usize>,
    #[serde(default)]
    pub accounted_fines: std::collections::BTreeMap<u16, f64>,
    #[serde(default)]
    pub applied_loads: Vec<Vec3>,
}

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error(transparent)]
    MissingPair(#[from] MissingPair),
    #[error("time step must be positive and finite (got {0})")]
    TimeStep(f64),
    #[error("checkpoint does not match this scene: {0}")]
    Checkpoint(String),
}

pub struct Scene {
    pub particles: Particles,
    pub walls: Vec<Wall>,
    pub interactions: InteractionTable,
    models: Vec<ContactModel>,
    pub settings: Settings,
    pub time: f64,
    pub steps: u64,
    pub pairs: PairList,
    pub wall_contacts: Vec<Vec<WallContact>>,
    pub energy: EnergyLedger,
    /// Parallel bonds (empty for a granular scene).
    pub bonds: Bonds,
    /// Bond failures since the last [`Scene::take_failures`] (recorders drain them).
    pub failures: Vec<BondFailure>,
    /// Bond failures so far in (tension, shear).
    pub failure_counts: (usize, usize),
    /// Active particle–particle contacts at the last force evaluation.
    pub particle_contacts: usize,
    /// Impact energies of all collisions so far.
    pub collisions: CollisionSpectrum,
    /// Contact elastic energy held by each particle at the last force evaluation, J: half of
    /// every particle–particle contact's, all of every wall contact's (what the replacement
    /// breakage models read as the energy a particle absorbs).
    pub contact_energy: Vec<f64>,
    /// Mass a replacement model keeps as fines instead of particles, by material, kg.
    pub accounted_fines: std::collections::BTreeMap<u16, f64>,
    /// Wall-contact part of `contact_energy`, J.
    pub wall_energy: Vec<f64>,
    /// Particles born this step (replacement progeny): their first contacts start from the
    /// overlap they were placed with (no force, no energy).
    pub newborn: std::ops::Range<usize>,
    /// Energy each particle absorbed from the contacts that started in the last step, J
    /// (particle index, its share of ½ m* v_n²): what a replacement model judges an impact by.
    pub impacts: Vec<(u32, f64)>,
    /// Contacts on walls with an eccentric frame (a crusher's mantle) at the last force
    /// evaluation, in a fixed order: contact point, the force on the wall and its normal
    /// magnitude (polar force maps, loaded-area pressure).
    pub eccentric_contacts: Vec<(Vec3, Vec3, f64)>,
    /// Position-based part of each particle's contact force at the last evaluation, N
    /// (scratch of the force pass, for the energy ledger's half-step correction).
    pub conservative_force: Vec<Vec3>,
    /// Time per phase of the step, when set (benchmarks).
    pub profile: Option<PhaseTimes>,
    /// External forces a machine applies to particles, by index, N (a triaxial test's
    /// confining pressure on the specimen's surface spheres); empty for none, shorter than
    /// the particles for none on the rest. Held over a step; their work is booked in
    /// `EnergyLedger::applied_load_work`.
    pub applied_loads: Vec<Vec3>,
    forces_valid: bool,
    energy_initialised: bool,
    /// Crossing pairs' shares for later blocks (see [`crate::neighbours::BlockLayout`]).
    pair_cross: Vec<forces::CrossLoad>,
    /// Elastic energy of every listed pair at the last force evaluation, J (0 when apart).
    pair_elastic: Vec<f64>,
    /// Per particle, the walls it may touch (forces.rs).
    wall_candidates: forces::WallCandidates,
    bond_results: Vec<crate::bond::force::BondResult>,
}

impl Scene {
    pub fn new(particles: Particles, walls: Vec<Wall>, interactions: InteractionTable, settings: Settings) -> Result<Scene, SceneError> {
        if !(settings.dt > 0.0 && settings.dt.is_finite()) {
            return Err(SceneError::TimeStep(settings.dt));
        }
        let models = interactions.dense();
        let n = particles.len();
        let nw = walls.len();
        let scene = Scene {
            particles,
            walls,
            interactions,
            models,
            pairs: PairList::new(settings.skin),
            settings,
            time: 0.0,
            steps: 0,
            wall_contacts: vec![Vec::new(); n],
            energy: EnergyLedger { dissipated_wall: vec![0.0; nw], dissipated_wall_tangential: vec![0.0; nw], ..Default::default() },
            particle_contacts: 0,
            collisions: CollisionSpectrum::default(),
            contact_energy: Vec::new(),
            accounted_fines: Default::default(),
            wall_energy: Vec::new(),
            newborn: 0..0,
            impacts: Vec::new(),
            eccentric_contacts: Vec::new(),
            conservative_force: Vec::new(),
            profile: None,
            applied_loads: Vec::new(),
            forces_valid: false,
            energy_initialised: false,
            pair_cross: Vec::new(),
            pair_elastic: Vec::new(),
            wall_candidates: Default::default(),
            bonds: Bonds::default(),
            failures: Vec::new(),
            failure_counts: (0, 0),
            bond_results: Vec::new(),
        };
        scene.check_materials()?;
        Ok(scene)
    }

    /// Every material pair that can meet must have a law (particles among themselves and with
    /// every wall).
    pub fn check_materials(&self) -> Result<(), MissingPair> {
        let mut used: Vec<usize> = self.particles.material.iter().map(|&m| m as usize).collect();
        used.sort_unstable();
        used.dedup();
        self.interactions.check_pairs(&used)?;
        for w in &self.walls {
            for &m in &used {
                if self.interactions.get(m, w.material as usize).is_none() {
                    return Err(MissingPair { a: self.interactions.materials[m].name.clone(), b: self.interactions.materials[w.material as usize].name.clone() });
                }
            }
        }
        Ok(())
    }

    /// Sets new radii (radius expansion while packing); masses and inertias follow, the pair
    /// list is rebuilt and mesh walls re-indexed as needed.
    pub fn set_radii(&mut self, radii: &[f64]) {
        let p = &mut self.particles;
        for k in 0..p.len() {
            let density = self.interactions.materials[p.material[k] as usize].density;
            let r = radii[k];
            p.radius[k] = r;
            p.mass[k] = density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
            p.inertia[k] = 0.4 * p.mass[k] * r * r;
        }
        self.pairs.reset(self.settings.skin);
        self.forces_valid = false;
    }

    /// Installs bonds (created for the current particles, e.g. by [`crate::bond::create_bonds`]).
    pub fn set_bonds(&mut self, mut bonds: Bonds) {
        bonds.build_adjacency(self.particles.len());
        self.bonds = bonds;
        self.forces_valid = false;
    }

    /// Drains the bond-failure events recorded since the last call.
    pub fn take_failures(&mut self) -> Vec<BondFailure> {
        std::mem::take(&mut self.failures)
    }

    /// Adds a sphere during a run (insertion, inlets); its energy enters the ledger.
    pub fn add_particle(&mut self, pos: Vec3, vel: Vec3, radius: f64, material: u16, cluster: u32) -> Result<usize, MissingPair> {
        self.add_particle_scaled(pos, vel, radius, material, cluster, 1.0)
    }

    /// [`Scene::add_particle`] with its mass (and inertia) scaled by `mass_scale` (a
    /// meta-particle's packing-density correction).
    pub fn add_particle_scaled(&mut self, pos: Vec3, vel: Vec3, radius: f64, material: u16, cluster: u32, mass_scale: f64) -> Result<usize, MissingPair> {
        let density = self.interactions.materials[material as usize].density * mass_scale;
        let k = self.particles.push(pos, vel, radius, density, material, cluster);
        self.wall_contacts.push(Vec::new());
        if self.contact_energy.len() == k {
            self.contact_energy.push(0.0);
        }
        if self.wall_energy.len() == k {
            self.wall_energy.push(0.0);
        }
        if self.particles.material[..k].iter().all(|&m| m != material)
            && let Err(e) = self.check_materials()
        {
            self.remove_last();
            return Err(e);
        }
        let m = self.particles.mass[k];
        self.energy.inserted += 0.5 * m * vel.norm_squared() - m * self.settings.gravity.dot(&pos);
        self.forces_valid = false;
        Ok(k)
    }

    /// Elastic energy of every contact (particle–particle, counted once, and wall) that
    /// involves a flagged particle, at the last force evaluation, J.
    pub fn contact_energy_of(&self, flagged: &[bool]) -> f64 {
        let mut e: f64 = flagged.iter().enumerate().filter(|&(_, &f)| f).map(|(k, _)| self.wall_energy.get(k).copied().unwrap_or(0.0)).sum();
        for (p, (&i, &j)) in self.pairs.i.iter().zip(&self.pairs.j).enumerate() {
            if flagged.get(i as usize).copied().unwrap_or(false) || flagged.get(j as usize).copied().unwrap_or(false) {
                e += self.pair_elastic.get(p).copied().unwrap_or(0.0);
            }
        }
        e
    }

    /// Accounted fines of one material, kg.
    pub fn fines_of(&self, material: u16) -> f64 {
        self.accounted_fines.get(&material).copied().unwrap_or(0.0)
    }

    /// Removes the flagged particles (discharge), keeping the others in their order. Bonds and
    /// contact histories among the kept particles survive with renumbered indices; bonds to a
    /// removed particle are dropped. The removed energy (kinetic, gravitational, cut bonds'
    /// strain) is booked in the ledger so that the balance still closes.
    pub fn remove_particles(&mut self, remove: &[bool]) {
        assert_eq!(remove.len(), self.particles.len());
        if !remove.iter().any(|&r| r) {
            return;
        }
        let g = self.settings.gravity;
        let mut new_index = vec![u32::MAX; remove.len()];
        let mut next = 0u32;
        for (k, &r) in remove.iter().enumerate() {
            if r {
                let p = &self.particles;
                self.energy.removed += 0.5 * p.mass[k] * p.vel[k].norm_squared() + 0.5 * p.inertia[k] * p.omega[k].norm_squared() - p.mass[k] * g.dot(&p.pos[k]);
            } else {
                new_index[k] = next;
                next += 1;
            }
        }
        let pair_states: Vec<(u32, u32, ContactState)> = self
            .pairs
            .active_states()
            .into_iter()
            .filter_map(|(i, j, st)| {
                let (a, b) = (new_index[i as usize], new_index[j as usize]);
                (a != u32::MAX && b != u32::MAX).then_some((a, b, st))
            })
            .collect();
        let keep: Vec<bool> = remove.iter().map(|r| !r).collect();
        // Progeny born this step (the tail `newborn`) stay the tail, but a removal below them
        // (a machine's discharge after the breakage hook) shifts their indices: the range must
        // follow them, or their first contacts would take the birth overlaps at full load.
        if !self.newborn.is_empty() {
            let (a, b) = (self.newborn.start.min(keep.len()), self.newborn.end.min(keep.len()));
            let before = keep[..a].iter().filter(|&&k| k).count();
            self.newborn = before..before + keep[a..b].iter().filter(|&&k| k).count();
        }
        for b in 0..self.bonds.len() {
            let cut = !keep[self.bonds.i[b] as usize] || !keep[self.bonds.j[b] as usize];
            // What a bond still acting stores leaves with it (a broken flat joint whose
            // faces touch stores energy in the pass's elastic term too).
            if cut && self.bonds.acts(b) {
                self.energy.removed += self.bonds.stored_energy(b);
            }
        }
        self.bonds.retain_between(&keep, &new_index);
        self.particles.retain(&keep);
        crate::particles::retain_flagged(&mut self.wall_contacts, &keep);
        if self.contact_energy.len() == keep.len() {
            crate::particles::retain_flagged(&mut self.contact_energy, &keep);
        }
        if self.wall_energy.len() == keep.len() {
            crate::particles::retain_flagged(&mut self.wall_energy, &keep);
        }
        if self.applied_loads.len() == keep.len() {
            crate::particles::retain_flagged(&mut self.applied_loads, &keep);
        } else {
            self.applied_loads.clear();
        }
        let n = self.particles.len();
        self.bonds.build_adjacency(n);
        self.pairs.reset(self.settings.skin);
        self.pairs.restore(&self.particles.pos, &self.particles.radius, &pair_states);
        self.forces_valid = false;
    }

    fn remove_last(&mut self) {
        let p = &mut self.particles;
        let n = p.len() - 1;
        p.id.truncate(n);
        p.pos.truncate(n);
        p.vel.truncate(n);
        p.omega.truncate(n);
        p.radius.truncate(n);
        p.mass.truncate(n);
        p.inertia.truncate(n);
        p.material.truncate(n);
        p.cluster.truncate(n);
        p.force.truncate(n);
        p.torque.truncate(n);
        p.fixed.truncate(n);
        self.wall_contacts.truncate(n);
        self.contact_energy.truncate(n);
        self.wall_energy.truncate(n);
    }

    /// Makes forces current (without advancing any contact history) and, on first use, fixes
    /// the initial energy of the ledger. `step` calls it; call it before reporting at t = 0.
    pub fn prepare(&mut self) {
        if !self.forces_valid {
            self.refresh_forces();
        }
        if !self.energy_initialised {
            self.energy.initial = self.current_energy() - self.energy.inserted;
            self.energy_initialised = true;
        }
    }

    /// Advances one time step (velocity Verlet).
    pub fn step(&mut self) {
        let dt = self.settings.dt;
        self.prepare();
        let mut laps = Laps::new(self.profile.is_some());
        let moved_far = self.kick_drift(0.5 * dt, dt);
        self.time += dt;
        self.steps += 1;
        for w in &mut self.walls {
            if !w.motion.is_fixed() {
                w.update(self.time);
            }
        }
        laps.lap(Phase::Integrate);
        if moved_far || self.pairs.is_stale(self.particles.len()) {
            self.pairs.rebuild(&self.particles.pos, &self.particles.radius);
            laps.lap(Phase::NeighbourBuild);
        }
        self.compute_forces(dt, &mut laps);
        self.kick(0.5 * dt);
        laps.lap(Phase::Integrate);
        laps.add_to(&mut self.profile);
    }

    pub fn run_steps(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }

    fn refresh_forces(&mut self) {
        for w in &mut self.walls {
            w.update(self.time);
        }
        if self.pairs.needs_rebuild(&self.particles.pos) {
            self.pairs.rebuild(&self.particles.pos, &self.particles.radius);
        }
        self.compute_forces(0.0, &mut Laps::new(false));
    }

    /// Second half kick: v += F h/m, ω += T h/I (in fixed chunks: a small scene runs on one
    /// thread without waking the others).
    fn kick(&mut self, h: f64) {
        let p = &mut self.particles;
        let (force, torque, mass, inertia, fixed) = (&p.force, &p.torque, &p.mass, &p.inertia, &p.fixed);
        p.vel.par_chunks_mut(REDUCE_CHUNK).zip(p.omega.par_chunks_mut(REDUCE_CHUNK)).enumerate().for_each(|(c, (vs, ws))| {
            for l in 0..vs.len() {
                let i = c * REDUCE_CHUNK + l;
                if !fixed[i] {
                    half_kick(&mut vs[l], &mut ws[l], &force[i], &torque[i], mass[i], inertia[i], h);
                }
            }
        });
    }

    /// First half kick and drift in one sweep: v += F h/m, ω += T h/I, x += v Δt. Returns
    /// whether any particle is now further than half the skin from where the pair list was
    /// built (so the list must be rebuilt). A sphere's orientation is not integrated: no
    /// sphere property reads it.
    fn kick_drift(&mut self, h: f64, dt: f64) -> bool {
        let p = &mut self.particles;
        let (force, torque, mass, inertia, fixed) = (&p.force, &p.torque, &p.mass, &p.inertia, &p.fixed);
        let reference = self.pairs.reference_positions();
        let check = reference.len() == p.pos.len();
        let limit2 = self.pairs.rebuild_distance2();
        p.pos
            .par_chunks_mut(REDUCE_CHUNK)
            .zip(p.vel.par_chunks_mut(REDUCE_CHUNK))
            .zip(p.omega.par_chunks_mut(REDUCE_CHUNK))
            .enumerate()
            .map(|(c, ((xs, vs), ws))| {
                let mut far = false;
                for l in 0..xs.len() {
                    let i = c * REDUCE_CHUNK + l;
                    if !fixed[i] {
                        half_kick(&mut vs[l], &mut ws[l], &force[i], &torque[i], mass[i], inertia[i], h);
                    }
                    xs[l] += vs[l] * dt;
                    far |= check && (xs[l] - reference[i]).norm_squared() > limit2;
                }
                far
            })
            .reduce(|| false, |a, b| a || b)
    }

    fn current_energy(&self) -> f64 {
        let (kt, kr, g) = energy::state_energies(&self.particles, &self.settings.gravity);
        kt + kr + g + self.energy.elastic_particle + self.energy.elastic_wall + self.energy.elastic_bond
    }

    pub fn wall_work(&self) -> f64 {
        self.walls.iter().map(|w| w.work).sum()
    }

    pub fn energy_report(&self) -> EnergyReport {
        energy::report(&self.particles, &self.settings.gravity, &self.energy, self.wall_work())
    }

    pub fn wall_contact_count(&self) -> usize {
        self.wall_contacts.iter().map(|c| c.len()).sum()
    }

    /// First particle with a non-finite position or velocity (numerical blow-up).
    pub fn find_non_finite(&self) -> Option<usize> {
        let p = &self.particles;
        (0..p.len()).find(|&i| !(p.pos[i].iter().all(|x| x.is_finite()) && p.vel[i].iter().all(|x| x.is_finite())))
    }

    pub fn save_state(&self) -> SceneState {
        SceneState {
            particles: self.particles.clone(),
            time: self.time,
            steps: self.steps,
            pair_states: self.pairs.active_states(),
            neighbour_builds: self.pairs.total_builds,
            wall_contacts: self.wall_contacts.clone(),
            energy: self.energy.clone(),
            wall_work: self.walls.iter().map(|w| w.work).collect(),
            forces_valid: self.forces_valid,
            bonds: self.bonds.clone(),
            failure_counts: self.failure_counts,
            collisions: self.collisions.clone(),
            contact_energy: self.contact_energy.clone(),
            wall_energy: self.wall_energy.clone(),
            newborn: self.newborn.clone(),
            accounted_fines: self.accounted_fines.clone(),
            applied_loads: self.applied_loads.clone(),
        }
    }

    pub fn restore_state(&mut self, s: SceneState) -> Result<(), SceneError> {
        if s.wall_work.len() != self.walls.len() || s.wall_contacts.len() != s.particles.len() {
            return Err(SceneError::Checkpoint(format!("{} walls and {} particles in the checkpoint, {} walls in the scene", s.wall_work.len(), s.particles.len(), self.walls.len())));
        }
        self.particles = s.particles;
        self.time = s.time;
        self.steps = s.steps;
        self.wall_contacts = s.wall_contacts;
        self.energy = s.energy;
        // A checkpoint from before the tangential split: the split starts at zero.
        self.energy.dissipated_wall_tangential.resize(self.walls.len(), 0.0);
        for (w, work) in self.walls.iter_mut().zip(s.wall_work) {
            w.work = work;
            w.update(self.time);
        }
        self.forces_valid = s.forces_valid;
        self.energy_initialised = true;
        self.bonds = s.bonds;
        self.failure_counts = s.failure_counts;
        self.collisions = s.collisions;
        self.contact_energy = s.contact_energy;
        self.wall_energy = s.wall_energy;
        self.newborn = s.newborn;
        self.accounted_fines = s.accounted_fines;
        self.applied_loads = s.applied_loads;
        self.bonds.build_adjacency(self.particles.len());
        self.pairs.reset(self.settings.skin);
        // The restore's own build counts: a resumed run rebuilds at the checkpoint.
        self.pairs.total_builds = s.neighbour_builds;
        self.pairs.restore(&self.particles.pos, &self.particles.radius, &s.pair_states);
        self.check_materials()?;
        Ok(())
    }

    /// Heap bytes of particles and contact data (memory report).
    pub fn heap_bytes(&self) -> usize {
        self.particles.heap_bytes()
            + self.bonds.heap_bytes()
            + self.pairs.heap_bytes()
            + self.pair_cross.capacity() * std::mem::size_of::<forces::CrossLoad>()
            + self.pair_elastic.capacity() * 8
            + self.wall_candidates.heap_bytes()
            + self.wall_contacts.iter().map(|c| 24 + c.capacity() * std::mem::size_of::<WallContact>()).sum::<usize>()
    }
}

/// v += F h/m, ω += T h/I: one sphere's half kick (both kicks of velocity Verlet).
#[inline]
fn half_kick(v: &mut Vec3, w: &mut Vec3, force: &Vec3, torque: &Vec3, mass: f64, inertia: f64, h: f64) {
    *v += force * (h / mass);
    *w += torque * (h / inertia);
}
