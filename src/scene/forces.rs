//! The force pass: (A) the pair list by fixed blocks of particles, in parallel: each block
//! evaluates the pairs it owns in pair order and adds both ends' loads to its own particles,
//! leaving the share of a particle in a later block in a numbered slot
//! ([`crate::neighbours::BlockLayout`]); (B) every particle in parallel: its crossing slots, bonds,
//! wall contacts, gravity and local damping. No two threads write the same memory, and every
//! sum is formed in an order independent of the thread count.

use super::pair_lanes::{self, NO_SLOT, Touching};
use super::profile::{Laps, Phase};
use super::{Scene, WallContact};
use crate::contact::{ContactGeometry, ContactModel, ContactState, rolling::rolling_torques};
use crate::math::{REDUCE_CHUNK, Vec3};
use crate::neighbours::BLOCK;

/// Touching pairs a block evaluates together.
const PENDING: usize = pair_lanes::BATCH;
use crate::walls::{MeshHit, WallHit, WallLoad};
use rayon::prelude::*;
use std::time::Instant;

/// A later block's particle's share of a pair that crosses blocks.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct CrossLoad {
    force: Vec3,
    torque: Vec3,
    /// Half the pair's elastic energy, J.
    energy: f64,
    /// The position-based part of the force (ContactOutput::conservative_normal), N.
    conservative: Vec3,
}

/// Loads of one touching pair.
#[derive(Clone, Copy, Debug)]
pub(super) struct PairLoad {
    /// Force on i (j feels the opposite), N.
    pub(super) force: Vec3,
    pub(super) torque_i: Vec3,
    pub(super) torque_j: Vec3,
    pub(super) elastic: f64,
    pub(super) dissipated: f64,
    /// Of `dissipated`: in the contact plane, J.
    pub(super) dissipated_tangential: f64,
    pub(super) stiffness_work: f64,
    /// Impact energy of a contact that started this step (0 otherwise), J.
    pub(super) impact: f64,
    /// Position-based part of the force on i, N.
    pub(super) conservative: Vec3,
}

/// What a block of the pair pass sums besides the particles' loads.
#[derive(Clone, Default)]
struct PairSums {
    elastic: f64,
    dissipated: f64,
    dissipated_tangential: f64,
    stiffness_work: f64,
    contacts: usize,
    /// Contacts that started this step, in pair order: (i, j, impact energy J).
    impacts: Vec<(u32, u32, f64)>,
}

#[derive(Clone, Default)]
struct ChunkSums {
    stiffness_work: f64,
    elastic_wall: f64,
    dissipated_wall: Vec<f64>,
    dissipated_wall_tangential: Vec<f64>,
    loads: Vec<WallLoad>,
    local_damping: f64,
    /// Work of the applied loads, Σ F·v Δt (v the half-step velocity, as for local damping).
    applied_work: f64,
    /// Σ (F_pd·F/2m + T·T/2I) Δt² of this chunk's particles (EnergyLedger::half_step_correction).
    half_step: f64,
    /// Wall contacts that started this step: (particle, wall, impact energy J).
    impacts_wall: Vec<(u32, u16, f64)>,
    /// Contacts on walls with an eccentric frame (the mantle): point, force on the wall and
    /// normal-force magnitude.
    eccentric_contacts: Vec<(Vec3, Vec3, f64)>,
}

impl Scene {
    /// Computes forces and torques at the current positions; `dt` advances contact histories
    /// (0 for a refresh that must not change them).
    pub(crate) fn compute_forces(&mut self, dt: f64, laps: &mut Laps) {
        self.update_wall_candidates();
        let n_mat = self.interactions.n_materials();
        let n = self.particles.len();
        let layout = &self.pairs.layout;
        assert_eq!(layout.blocks(), n.div_ceil(BLOCK), "pair list built for another particle count");
        self.pair_cross.resize(layout.crossing(), CrossLoad::default());
        self.pair_elastic.resize(self.pairs.len(), 0.0);
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let mut held = std::mem::take(&mut self.contact_energy);
        held.resize(n, 0.0);
        let mut cons_buf = std::mem::take(&mut self.conservative_force);
        cons_buf.resize(n, Vec3::zeros());
        let p = &self.particles;
        let models = &self.models;
        let lane_laws = pair_lanes::lane_laws(models);
        let lane_laws = &lane_laws;
        let (pi, pj) = (&self.pairs.i, &self.pairs.j);
        let newborn_range = self.newborn.clone();
        let newborn = &newborn_range;

        // (A) pair pass, and the bond pass beside it: the two write disjoint memory (the
        // particles' sums and the pair states; the per-bond results and bond states) and read
        // only the particles, so with two threads or more they run at once — a chamber of one
        // block (one pair block, a bond chunk or two) would otherwise keep one thread idle.
        let states = layout.split_links(&mut self.pairs.state);
        let elastic = layout.split_links(&mut self.pair_elastic);
        let cross = layout.split_cross(&mut self.pair_cross);
        let beside = !self.bonds.is_empty() && rayon::current_num_threads() > 1;
        let (force_ref, torque_ref, held_ref, cons_ref) = (&mut force, &mut torque, &mut held, &mut cons_buf);
        // Each pass's own busy time, read only when the phase timer is on.
        let timing = laps.is_on();
        let busy = |started: Option<Instant>| started.map_or(0.0, |t| t.elapsed().as_secs_f64());
        let pair_pass = move || -> (Vec<PairSums>, f64) {
            let started = timing.then(Instant::now);
            let sums = force_ref
                .par_chunks_mut(BLOCK)
                .zip(torque_ref.par_chunks_mut(BLOCK))
                .zip(held_ref.par_chunks_mut(BLOCK))
                .zip(cons_ref.par_chunks_mut(BLOCK))
                .zip(states.into_par_iter().zip(elastic.into_par_iter()).zip(cross.into_par_iter()))
                .enumerate()
                .map(|(b, ((((fs, ts), hs), cs), ((states, elastic), cross)))| {
                    fs.fill(Vec3::zeros());
                    ts.fill(Vec3::zeros());
                    hs.fill(0.0);
                    cs.fill(Vec3::zeros());
                    let base = b * BLOCK;
                    let end = base + fs.len();
                    let first = layout.link_start[b] as usize;
                    let mut sums = PairSums::default();
                    let mut slot = 0;
                    // Touching pairs wait in `pending` (a few at a time, so their loads stay in
                    // L1) and are evaluated together, in lanes where they can; their loads are
                    // then added in pair order, so the sums do not depend on the batching.
                    let mut pending: Vec<Touching> = Vec::with_capacity(PENDING);
                    let mut evaluated = crate::lanes::Reused::<pair_lanes::Evaluated>::take();
                    let mut apply = |pending: &mut Vec<Touching>, states: &mut [ContactState], elastic: &mut [f64], cross: &mut [CrossLoad]| {
                        pair_lanes::evaluate(p, models, lane_laws, n_mat, pending, states, dt, newborn, &mut evaluated);
                        for (k, t) in pending.iter().enumerate() {
                            let (i, j) = (t.i as usize, t.j as usize);
                            let Some(r) = evaluated.load(k) else {
                                elastic[t.q as usize] = 0.0;
                                if t.slot != NO_SLOT {
                                    cross[t.slot as usize] = CrossLoad::default();
                                }
                                continue;
                            };
                            elastic[t.q as usize] = r.elastic;
                            let half = 0.5 * r.elastic;
                            let a = i - base;
                            fs[a] += r.force;
                            ts[a] += r.torque_i;
                            hs[a] += half;
                            cs[a] += r.conservative;
                            if t.slot != NO_SLOT {
                                cross[t.slot as usize] = CrossLoad { force: -r.force, torque: r.torque_j, energy: half, conservative: -r.conservative };
                            } else {
                                let c = j - base;
                                fs[c] -= r.force;
                                ts[c] += r.torque_j;
                                hs[c] += half;
                                cs[c] -= r.conservative;
                            }
                            sums.elastic += r.elastic;
                            sums.dissipated += r.dissipated;
                            sums.dissipated_tangential += r.dissipated_tangential;
                            sums.stiffness_work += r.stiffness_work;
                            sums.contacts += 1;
                            if r.impact > 0.0 {
                                sums.impacts.push((i as u32, j as u32, r.impact));
                            }
                        }
                        pending.clear();
                    };
                    for q in 0..states.len() {
                        let (i, j) = (pi[first + q] as usize, pj[first + q] as usize);
                        let crossing = j >= end;
                        let this_slot = if crossing {
                            slot += 1;
                            slot - 1
                        } else {
                            NO_SLOT as usize
                        };
                        let sum = p.radius[i] + p.radius[j];
                        if (p.pos[j] - p.pos[i]).norm_squared() >= sum * sum {
                            states[q] = ContactState::default();
                            elastic[q] = 0.0;
                            if crossing {
                                cross[this_slot] = CrossLoad::default();
                            }
                            continue;
                        }
                        pending.push(Touching { q: q as u32, i: i as u32, j: j as u32, slot: this_slot as u32 });
                        if pending.len() == PENDING {
                            apply(&mut pending, states, elastic, cross);
                        }
                    }
                    apply(&mut pending, states, elastic, cross);
                    debug_assert_eq!(slot, cross.len());
                    sums
                })
                .collect();
            (sums, busy(started))
        };
        // Bond pass (per-bond results, gathered in the particle pass).
        let (bonds, bond_results, time) = (&mut self.bonds, &mut self.bond_results, self.time);
        let mut bond_pass = move || -> (Option<crate::bond::force::BondPass>, f64) {
            let started = timing.then(Instant::now);
            let pass = (!bonds.is_empty()).then(|| bonds.compute(p, dt, time, bond_results));
            (pass, busy(started))
        };
        let ((pair_sums, pair_seconds), (bond_pass, bond_seconds)) = if beside {
            rayon::join(pair_pass, bond_pass)
        } else {
            let a = pair_pass();
            (a, bond_pass())
        };
        laps.lap_shared(&[(Phase::Pairs, pair_seconds), (Phase::Bonds, bond_seconds)]);
        if let Some(crate::bond::force::BondPass { stored, damped, friction, failures }) = bond_pass {
            self.energy.elastic_bond = stored;
            self.energy.dissipated_bond_damping += damped;
            self.energy.dissipated_joint_friction += friction;
            for f in &failures {
                self.energy.released_bond_failure += f.energy;
                match f.mode {
                    crate::bond::FailureMode::Tension => self.failure_counts.0 += 1,
                    crate::bond::FailureMode::Shear => self.failure_counts.1 += 1,
                }
            }
            self.failures.extend(failures);
        }
        let bond_results = &self.bond_results;
        let bonds = &self.bonds;

        // (B) particle pass.
        let candidates = &self.wall_candidates.mask;
        let (layout, cross) = (&self.pairs.layout, &self.pair_cross);
        let walls = &self.walls;
        let nw = walls.len();
        let gravity = self.settings.gravity;
        let alpha = self.settings.local_damping;
        let mut on_walls = std::mem::take(&mut self.wall_energy);
        on_walls.resize(n, 0.0);
        let p = &self.particles;
        let cons = &cons_buf;
        let applied = &self.applied_loads;
        let sums: Vec<ChunkSums> = force
            .par_chunks_mut(REDUCE_CHUNK)
            .zip(torque.par_chunks_mut(REDUCE_CHUNK))
            .zip(self.wall_contacts.par_chunks_mut(REDUCE_CHUNK))
            .zip(held.par_chunks_mut(REDUCE_CHUNK))
            .zip(on_walls.par_chunks_mut(REDUCE_CHUNK))
            .enumerate()
            .map(|(c, ((((fs, ts), wcs), hs), ws))| {
                let mut s = ChunkSums { dissipated_wall: vec![0.0; nw], dissipated_wall_tangential: vec![0.0; nw], loads: vec![WallLoad::default(); nw], ..Default::default() };
                let mut hits: Vec<WallHit> = Vec::new();
                let mut hit_walls: Vec<u16> = Vec::new();
                let mut scratch: Vec<MeshHit> = Vec::new();
                let mut new_contacts: Vec<WallContact> = Vec::new();
                for local in 0..fs.len() {
                    let k = c * REDUCE_CHUNK + local;
                    let mut f = fs[local];
                    let mut t = ts[local];
                    let mut energy_held = hs[local];
                    let mut energy_walls = 0.0;
                    let mut f_cons = cons[k];
                    for &slot in layout.slots_of(k) {
                        let x = &cross[slot as usize];
                        f += x.force;
                        t += x.torque;
                        energy_held += x.energy;
                        f_cons += x.conservative;
                    }
                    f += gravity * p.mass[k];
                    if let Some(a) = applied.get(k) {
                        f += a;
                        s.applied_work += a.dot(&p.vel[k]) * dt;
                    }
                    // Bond loads: their energy is a function of the bond's state, whose
                    // increments are position differences (v_half Δt), and their dashpots are
                    // booked time-centred (bond/force.rs): no half-step correction.
                    let (mut f_bond, mut t_bond) = (Vec3::zeros(), Vec3::zeros());
                    for &e in bonds.adjacency(k) {
                        let r = &bond_results[(e >> 1) as usize];
                        if !r.active {
                            continue;
                        }
                        // Added one by one as before (the load's rounding is unchanged);
                        // their sum kept apart for the correction. The end is a select, not a
                        // branch (i or j in no learnable pattern: a quarter of the bonded
                        // bench's branch misses were here); F · (−1) and f + (−F) are exactly
                        // −F and f − F, so the sums are bit for bit those of the branch.
                        let end = (e & 1) as usize;
                        let force = r.force * [1.0, -1.0][end];
                        let torque = *[&r.torque_i, &r.torque_j][end];
                        f += force;
                        t += torque;
                        f_bond += force;
                        t_bond += torque;
                    }
                    if nw > 0 {
                        hits.clear();
                        hit_walls.clear();
                        let mask = candidates.get(k).copied().unwrap_or(u64::MAX);
                        for (w, wall) in walls.iter().enumerate() {
                            if w < 64 && mask & (1 << w) == 0 {
                                continue;
                            }
                            wall.detect(&p.pos[k], p.radius[k], &mut hits, &mut scratch);
                            hit_walls.resize(hits.len(), w as u16);
                        }
                        if !hits.is_empty() || !wcs[local].is_empty() {
                            let ctx = WallPass { walls, models, n_mat, dt };
                            let before = s.elastic_wall;
                            ctx.particle(p, k, &hits, &hit_walls, &mut wcs[local], &mut new_contacts, &mut f, &mut t, &mut f_cons, &mut s, newborn.contains(&k));
                            energy_walls = s.elastic_wall - before;
                            energy_held += energy_walls;
                        }
                    }
                    if alpha > 0.0 {
                        // sign(0) = 0 as in PFC: a component at rest is not damped (f64::signum
                        // gives +1 for +0.0).
                        let sign = |x: f64| {
                            if x > 0.0 {
                                1.0
                            } else if x < 0.0 {
                                -1.0
                            } else {
                                0.0
                            }
                        };
                        for d in 0..3 {
                            let fd = -alpha * f[d].abs() * sign(p.vel[k][d]);
                            s.local_damping -= fd * p.vel[k][d] * dt;
                            f[d] += fd;
                            let td = -alpha * t[d].abs() * sign(p.omega[k][d]);
                            s.local_damping -= td * p.omega[k][d] * dt;
                            t[d] += td;
                        }
                    }
                    // The closing half-kick changes v by F Δt/2m and ω by T Δt/2I: the work of
                    // the path-dependent forces over it (EnergyLedger::half_step_correction).
                    if dt > 0.0 && !p.fixed[k] {
                        let f_pd = f - gravity * p.mass[k] - f_cons - f_bond;
                        let t_pd = t - t_bond;
                        s.half_step += (f_pd.dot(&f) / (2.0 * p.mass[k]) + t_pd.dot(&t) / (2.0 * p.inertia[k])) * dt * dt;
                    }
                    fs[local] = f;
                    ts[local] = t;
                    hs[local] = energy_held;
                    ws[local] = energy_walls;
                }
                s
            })
            .collect();
        self.contact_energy = held;
        self.conservative_force = cons_buf;
        self.wall_energy = on_walls;
        if dt > 0.0 {
            self.newborn = 0..0;
        }
        self.particles.force = force;
        self.particles.torque = torque;
        debug_assert_eq!(self.particles.force.len(), n);
        laps.lap(Phase::Particles);

        // Ordered reduction of the block and chunk sums.
        let e = &mut self.energy;
        e.elastic_particle = 0.0;
        e.elastic_wall = 0.0;
        for w in self.walls.iter_mut() {
            w.load = WallLoad::default();
        }
        let mut contacts = 0;
        if dt > 0.0 {
            self.impacts.clear();
        }
        self.eccentric_contacts.clear();
        // Each body's share of a contact's energy: its part of the Hertz approach,
        // (1 − ν²)/E over the pair's sum (Johnson 1985 §4.2), so a rock on steel absorbs
        // nearly all of it and two like rocks half each.
        let materials = &self.interactions.materials;
        let compliance = |m: u16| {
            let mt = &materials[m as usize];
            (1.0 - mt.poisson_ratio * mt.poisson_ratio) / mt.youngs_modulus
        };
        let pm = &self.particles.material;
        for s in &pair_sums {
            e.elastic_particle += s.elastic;
            e.dissipated_particle += s.dissipated;
            e.dissipated_particle_tangential += s.dissipated_tangential;
            e.stiffness_work += s.stiffness_work;
            contacts += s.contacts;
            for &(i, j, x) in &s.impacts {
                self.collisions.add_particle(x);
                let (ci, cj) = (compliance(pm[i as usize]), compliance(pm[j as usize]));
                self.impacts.push((i, x * ci / (ci + cj)));
                self.impacts.push((j, x * cj / (ci + cj)));
            }
        }
        for s in &sums {
            e.elastic_wall += s.elastic_wall;
            e.dissipated_local_damping += s.local_damping;
            e.applied_load_work += s.applied_work;
            e.half_step_correction += s.half_step;
            e.stiffness_work += s.stiffness_work;
            self.eccentric_contacts.extend_from_slice(&s.eccentric_contacts);
            for &(k, w, x) in &s.impacts_wall {
                self.collisions.add_wall(x);
                let (ck, cw) = (compliance(pm[k as usize]), compliance(self.walls[w as usize].material));
                self.impacts.push((k, x * ck / (ck + cw)));
            }
            for (w, wall) in self.walls.iter_mut().enumerate() {
                e.dissipated_wall[w] += s.dissipated_wall[w];
                e.dissipated_wall_tangential[w] += s.dissipated_wall_tangential[w];
                let l = &s.loads[w];
                wall.load.force += l.force;
                wall.load.torque += l.torque;
                wall.load.power += l.power;
                wall.load.contacts += l.contacts;
                wall.load.normal_force_sum += l.normal_force_sum;
                wall.load.radial_torque += l.radial_torque;
            }
        }
        for wall in self.walls.iter_mut() {
            wall.work += wall.load.power * dt;
        }
        self.particle_contacts = contacts;
        self.forces_valid = true;
        laps.lap(Phase::Reduce);
    }
}

impl Scene {
    /// Keeps, per particle, the walls it may touch ([`WallCandidates`]). A mask found at
    /// position x₀ with the wall at pose P₀ holds while the particle is within a skin of x₀ and
    /// the wall has not moved (fixed walls, margin: the skin) or has travelled less than a skin
    /// (moving meshes, margin: two skins). Between neighbour builds a particle stays within
    /// half a skin of where it was at the build; so at each build only the particles that have
    /// come half a skin from their x₀ are searched again, and a wall that moved has its bit
    /// found again for every particle. Moving planes are cheap to test: every particle keeps
    /// them. A candidate set larger than the contacts changes no result.
    fn update_wall_candidates(&mut self) {
        let c = &mut self.wall_candidates;
        let (walls, p) = (&self.walls, &self.particles);
        if walls.len() > 64 || walls.is_empty() {
            c.mask.clear();
            return;
        }
        let skin = self.pairs.skin;
        let margin = |w: &crate::walls::Wall| {
            if w.motion.is_fixed() {
                Some(skin)
            } else if w.is_mesh() {
                Some(2.0 * skin)
            } else {
                None
            }
        };
        let bit = |w: usize, x: &Vec3, r: f64| -> u64 {
            match margin(&walls[w]) {
                Some(m) if !walls[w].may_touch(x, r, m) => 0,
                _ => 1 << w,
            }
        };
        let all_walls = |x: &Vec3, r: f64| (0..walls.len()).fold(0u64, |mask, w| mask | bit(w, x, r));
        // The particle set changes only with a new pair list: its ids are compared then.
        let rebuilt = c.generation != self.pairs.generation;
        let same_set = c.mask.len() == p.len() && c.skin == skin && c.margin.iter().copied().eq(walls.iter().map(margin)) && (!rebuilt || c.id == p.id);
        if !same_set {
            c.mask = (0..p.len()).into_par_iter().map(|k| all_walls(&p.pos[k], p.radius[k])).collect();
            c.at = p.pos.clone();
            c.radius = p.radius.clone();
            c.id = p.id.clone();
            c.skin = skin;
            c.margin = walls.iter().map(margin).collect();
            c.pose = walls.iter().map(|w| w.pose()).collect();
            c.generation = self.pairs.generation;
            return;
        }
        // Walls that moved: a fixed one by any amount (its margin is the skin only), a moving
        // mesh by a skin. Their bits are found again at the particles' x₀.
        let moved: Vec<usize> = (0..walls.len())
            .filter(|&w| match c.margin[w] {
                Some(_) if walls[w].motion.is_fixed() => walls[w].pose() != c.pose[w],
                Some(_) => !(walls[w].travel_since(&c.pose[w]) < skin),
                None => false,
            })
            .collect();
        if !moved.is_empty() {
            let clear = moved.iter().fold(u64::MAX, |m, &w| m & !(1 << w));
            let (at, radius) = (&c.at, &c.radius);
            c.mask.par_iter_mut().enumerate().for_each(|(k, mask)| {
                *mask = moved.iter().fold(*mask & clear, |m, &w| m | bit(w, &at[k], radius[k]));
            });
            for &w in &moved {
                c.pose[w] = walls[w].pose();
            }
        }
        if rebuilt {
            let half2 = (0.5 * skin).powi(2);
            let WallCandidates { mask, at, radius, .. } = c;
            mask.par_iter_mut().zip(at.par_iter_mut()).zip(radius.par_iter_mut()).enumerate().for_each(|(k, ((mask, at), radius))| {
                if !((p.pos[k] - *at).norm_squared() < half2) || p.radius[k] > *radius {
                    *mask = all_walls(&p.pos[k], p.radius[k]);
                    *at = p.pos[k];
                    *radius = p.radius[k];
                }
            });
            c.generation = self.pairs.generation;
        }
    }
}

/// Per particle, the walls it may touch until they are found again
/// ([`Scene::update_wall_candidates`]).
#[derive(Clone, Debug, Default)]
pub(crate) struct WallCandidates {
    /// Bit w set when wall w must be tested (empty: test every wall; more than 64 walls are
    /// never culled).
    pub(crate) mask: Vec<u64>,
    /// Where each particle was, and its radius, when its mask was found.
    at: Vec<Vec3>,
    radius: Vec<f64>,
    /// The particle set and the skin the masks were found for.
    id: Vec<u64>,
    skin: f64,
    /// Each wall's margin (None: always tested) and pose when its bits were found.
    margin: Vec<Option<f64>>,
    pose: Vec<(crate::math::Mat3, Vec3)>,
    /// Pair-list generation at the last update.
    generation: u64,
}

impl WallCandidates {
    pub(crate) fn heap_bytes(&self) -> usize {
        self.mask.capacity() * 8 + self.at.capacity() * 24 + self.radius.capacity() * 8 + self.id.capacity() * 8 + self.pose.capacity() * std::mem::size_of::<(crate::math::Mat3, Vec3)>()
    }
}

/// One particle–particle pair: geometry, law, torques (DESIGN §4.1). None when not touching.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn pair_contact(
    p: &crate::particles::Particles,
    models: &[ContactModel],
    n_mat: usize,
    i: usize,
    j: usize,
    state: &mut ContactState,
    dt: f64,
    newborn: &std::ops::Range<usize>,
) -> Option<PairLoad> {
    let d = p.pos[j] - p.pos[i];
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let dist2 = d.norm_squared();
    let sum = ri + rj;
    if dist2 >= sum * sum {
        *state = ContactState::default();
        return None;
    }
    let dist = dist2.sqrt();
    let n = d * (1.0 / dist);
    let mut overlap = sum - dist;
    let untouched = state.is_untouched();
    let fresh = dt > 0.0 && untouched;
    // A force refresh (dt = 0) may come first after a birth: the offset is set either way.
    if untouched && (newborn.contains(&i) || newborn.contains(&j)) {
        state.offset = overlap;
    }
    if state.offset > 0.0 {
        state.offset = state.offset.min(overlap);
        overlap -= state.offset;
        if overlap <= 0.0 {
            return None;
        }
    }
    // Contact point arms: the contact point sits mid-overlap.
    let ai = ri - 0.5 * overlap;
    let aj = rj - 0.5 * overlap;
    let vci = p.vel[i] + p.omega[i].cross(&(n * ai));
    let vcj = p.vel[j] - p.omega[j].cross(&(n * aj));
    let vrel = vci - vcj;
    let vn = vrel.dot(&n);
    let (mi, mj) = (p.mass[i], p.mass[j]);
    // R* = ri rj / (ri + rj) and m* = mi mj / (mi + mj) with one division.
    let inv = 1.0 / (sum * (mi + mj));
    let (eff_radius, eff_mass) = (ri * rj * (mi + mj) * inv, mi * mj * sum * inv);
    let model = &models[p.material[i] as usize * n_mat + p.material[j] as usize];
    let out = apply_law(model, ri, rj, n, overlap, vrel, (eff_radius, eff_mass), &((p.omega[i] + p.omega[j]) * 0.5), state, dt);
    let nxf = n.cross(&out.force);
    let mut torque_i = nxf * ai;
    let mut torque_j = nxf * aj;
    let mut dissipated = out.dissipated;
    let mu_r = model.rolling_friction();
    if mu_r > 0.0 {
        let (ii, ij) = (p.inertia[i], p.inertia[j]);
        let (ti, tj) = rolling_torques(mu_r, out.normal_force, ri, rj, &(p.omega[i] - p.omega[j]), ii * ij / (ii + ij), dt.max(1e-300));
        torque_i += ti;
        torque_j += tj;
        dissipated -= (ti.dot(&p.omega[i]) + tj.dot(&p.omega[j])) * dt;
    }
    let impact = if fresh { 0.5 * eff_mass * vn * vn } else { 0.0 };
    Some(PairLoad {
        force: out.force,
        torque_i,
        torque_j,
        elastic: out.elastic_energy,
        dissipated,
        dissipated_tangential: out.dissipated_tangential,
        stiffness_work: out.stiffness_work,
        impact,
        conservative: -n * out.conservative_normal,
    })
}

/// The contact law on one contact, sphere–sphere or sphere–wall (radius_j = ∞): the geometry
/// (normal n from i towards j, overlap, velocity of i's contact point relative to j's, R*, m*),
/// the stored spring turned into the contact plane and twisted with the mean spin, then the law.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn apply_law(
    model: &ContactModel,
    radius_i: f64,
    radius_j: f64,
    n: Vec3,
    overlap: f64,
    vrel: Vec3,
    (eff_radius, eff_mass): (f64, f64),
    mean_spin: &Vec3,
    state: &mut ContactState,
    dt: f64,
) -> crate::contact::ContactOutput {
    let vn = vrel.dot(&n);
    let g = ContactGeometry { normal: n, overlap, eff_radius, eff_mass, normal_speed: vn, tangential_velocity: vrel - n * vn, radius_i, radius_j };
    state.rotate_into_plane(&n);
    state.twist_with(&n, mean_spin, dt);
    model.compute(&g, state, dt)
}

/// Sphere–wall contacts of particle k: match each hit with the previous step's history (same
/// wall and triangle; else the best-aligned unmatched contact of the same wall, so a sphere
/// sliding across triangle edges keeps its tangential spring), apply the law, accumulate.
struct WallPass<'a> {
    walls: &'a [crate::walls::Wall],
    models: &'a [ContactModel],
    n_mat: usize,
    dt: f64,
}

impl WallPass<'_> {
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn particle(
        &self,
        p: &crate::particles::Particles,
        k: usize,
        hits: &[WallHit],
        hit_walls: &[u16],
        old: &mut Vec<WallContact>,
        new_contacts: &mut Vec<WallContact>,
        f: &mut Vec3,
        t: &mut Vec3,
        f_cons: &mut Vec3,
        s: &mut ChunkSums,
        newborn: bool,
    ) {
        let dt = self.dt;
        new_contacts.clear();
        let mut used: u128 = 0; // bit o: old contact o already inherited (≤ 128 per particle)
        let (v, w, r, m) = (p.vel[k], p.omega[k], p.radius[k], p.mass[k]);
        for (h, hit) in hits.iter().enumerate() {
            let wi = hit_walls[h];
            let wall = &self.walls[wi as usize];
            let n = hit.normal;
            let exact = old.iter().position(|c| c.wall == wi && c.triangle == hit.triangle);
            let found = exact.or_else(|| {
                old.iter()
                    .enumerate()
                    .filter(|(o, c)| c.wall == wi && *o < 128 && used & (1 << *o) == 0 && c.normal.dot(&n) > 0.9)
                    .filter(|(_, c)| !(0..hits.len()).any(|q| hit_walls[q] == wi && hits[q].triangle == c.triangle))
                    .max_by(|a, b| a.1.normal.dot(&n).total_cmp(&b.1.normal.dot(&n)))
                    .map(|(o, _)| o)
            });
            let mut new_wall_contact = false;
            let born_here = newborn && found.is_none();
            let mut state = match found {
                Some(o) => {
                    if o < 128 {
                        used |= 1 << o;
                    }
                    old[o].state
                }
                None => {
                    if dt > 0.0 {
                        new_wall_contact = true;
                    }
                    ContactState::default()
                }
            };
            let a = r - 0.5 * hit.overlap;
            let vc = v + w.cross(&(n * a));
            let vw = wall.velocity_at(&hit.point);
            let vrel = vc - vw;
            let vn = vrel.dot(&n);
            if born_here {
                state.offset = hit.overlap; // progeny start unloaded (see ContactState::offset)
            } else if new_wall_contact {
                s.impacts_wall.push((k as u32, wi, 0.5 * m * vn * vn));
            }
            let mut overlap = hit.overlap;
            if state.offset > 0.0 {
                state.offset = state.offset.min(overlap);
                overlap -= state.offset;
                if overlap <= 0.0 {
                    new_contacts.push(WallContact { wall: wi, triangle: hit.triangle, normal: n, state });
                    continue;
                }
            }
            let model = &self.models[p.material[k] as usize * self.n_mat + wall.material as usize];
            let out = apply_law(model, r, f64::INFINITY, n, overlap, vrel, (r, m), &((w + wall.angular_velocity) * 0.5), &mut state, dt);
            let mut tq = n.cross(&out.force) * a;
            let mut dissipated = out.dissipated;
            let mu_r = model.rolling_friction();
            let mut t_roll = Vec3::zeros();
            if mu_r > 0.0 {
                let rel = w - wall.angular_velocity;
                let (ti, _) = rolling_torques(mu_r, out.normal_force, r, f64::INFINITY, &rel, p.inertia[k], dt.max(1e-300));
                t_roll = ti;
                tq += ti;
                dissipated -= ti.dot(&rel) * dt;
            }
            *f += out.force;
            *t += tq;
            *f_cons -= n * out.conservative_normal;
            let load = &mut s.loads[wi as usize];
            load.force -= out.force;
            load.torque -= (hit.point - wall.translation).cross(&out.force) + t_roll;
            // The rolling couple works too where the wall turns (t·ω_wall).
            load.power += out.force.dot(&vw) + t_roll.dot(&wall.angular_velocity);
            load.contacts += 1;
            load.normal_force_sum += out.normal_force.abs();
            if let Some(ecc) = &wall.eccentric {
                load.radial_torque += ecc.radial_torque(&wall.axis(), &hit.point, &-out.force);
                s.eccentric_contacts.push((hit.point, -out.force, out.normal_force.abs()));
            }
            s.elastic_wall += out.elastic_energy;
            s.stiffness_work += out.stiffness_work;
            s.dissipated_wall[wi as usize] += dissipated;
            s.dissipated_wall_tangential[wi as usize] += out.dissipated_tangential;
            new_contacts.push(WallContact { wall: wi, triangle: hit.triangle, normal: n, state });
        }
        old.clear();
        old.extend_from_slice(new_contacts);
    }
}

#[cfg(test)]
mod tests {
    use crate::contact::ContactModel;
    use crate::geometry::mesh::TriMesh;
    use crate::material::{InteractionTable, Material};
    use crate::math::Vec3;
    use crate::particles::{NO_CLUSTER, Particles};
    use crate::scene::{Scene, Settings};
    use crate::walls::{Motion, Wall};
    use rand::{RngExt, SeedableRng};

    /// Every wall a sphere touches is among its candidates at every step, while spheres fly
    /// through a turning box, an oscillating one, a fixed one and a plane at up to 6 m/s (a
    /// neighbour build every few steps, most spheres slow) — and the lists do cull.
    #[test]
    fn wall_candidates_cover_every_contact() {
        const STEPS: usize = 6000;
        let rock = Material { name: "rock".into(), density: 2650.0, youngs_modulus: 5e7, poisson_ratio: 0.25 };
        let mut table = InteractionTable::new(vec![rock.clone()]);
        table.set(0, 0, ContactModel::hertz_mindlin(&rock, &rock, 0.5, 0.5, 0.0));
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut p = Particles::default();
        for k in 0..300 {
            let x = Vec3::new(rng.random_range(-0.02..0.02), rng.random_range(-0.02..0.02), rng.random_range(-0.02..0.02));
            // A few fast spheres force frequent builds; the rest barely move between them.
            let speed = if k % 30 == 0 { 6.0 } else { 0.05 };
            let v = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)).normalize() * speed;
            p.push(x, v, rng.random_range(0.0006..0.0012), rock.density, 0, NO_CLUSTER);
        }
        // Spheres at rest 1 mm above the oscillating box, which rises into them: only the
        // box's own travel can make them candidates in time.
        for a in 0..5 {
            for b in 0..5 {
                let x = Vec3::new(0.0085 + 0.0018 * a as f64, 0.0085 + 0.0018 * b as f64, 0.004 + 0.0008 + 0.001);
                p.push(x, Vec3::zeros(), 0.0008, rock.density, 0, NO_CLUSTER);
            }
        }
        let cube = |c: Vec3, h: f64| TriMesh::cuboid(c - Vec3::repeat(h), c + Vec3::repeat(h));
        let walls = vec![
            Wall::mesh("turning", cube(Vec3::zeros(), 0.006), 0.002, 0, Motion::Rotate { point: Vec3::zeros(), axis: Vec3::new(0.2, 0.0, 1.0), rate: 40.0 }),
            Wall::mesh("oscillating", cube(Vec3::new(0.012, 0.012, 0.0), 0.004), 0.002, 0, Motion::Oscillate { amplitude: Vec3::new(0.0, 0.0, 0.004), frequency: 25.0 }),
            Wall::mesh("fixed", cube(Vec3::new(-0.012, -0.012, 0.0), 0.004), 0.002, 0, Motion::Fixed),
            Wall::plane("floor", Vec3::new(0.0, 0.0, -0.015), Vec3::z(), 0, Motion::Fixed),
        ];
        let settings = Settings { dt: 1e-6, gravity: Vec3::zeros(), local_damping: 0.0, skin: 2e-4 };
        let mut scene = Scene::new(p, walls, table, settings).expect("valid scene");
        scene.prepare();
        let (mut hits, mut scratch) = (Vec::new(), Vec::new());
        let (mut contacts, mut culled, builds0) = (0usize, 0usize, scene.pairs.total_builds);
        for _ in 0..STEPS {
            scene.step();
            let mask = &scene.wall_candidates.mask;
            assert_eq!(mask.len(), scene.particles.len());
            for k in 0..scene.particles.len() {
                for (w, wall) in scene.walls.iter().enumerate() {
                    hits.clear();
                    wall.detect(&scene.particles.pos[k], scene.particles.radius[k], &mut hits, &mut scratch);
                    if !hits.is_empty() {
                        contacts += 1;
                        assert!(mask[k] & (1 << w) != 0, "step {}: sphere {k} touches wall {} but is not its candidate", scene.steps, wall.name);
                    } else if mask[k] & (1 << w) == 0 {
                        culled += 1;
                    }
                }
            }
        }
        let n = scene.particles.len();
        let risen = scene.particles.vel[n - 25..].iter().filter(|v| v.z > 0.01).count();
        let builds = scene.pairs.total_builds - builds0;
        assert!(builds > 100, "neighbour builds: {builds}");
        assert!(contacts > 1000, "sphere-wall contacts seen: {contacts}");
        // Most sphere-wall tests are culled.
        assert!(culled as f64 > 0.5 * (STEPS * n * 4) as f64, "culled {culled}");
        assert!(risen >= 20, "spheres the rising box lifted: {risen} of 25");
    }
}
