//! The bond pass: every bond in parallel into per-bond results, gathered onto particles by the
//! scene. Failures are returned as events in bond order (deterministic).

use super::Bonds;
use super::model::{Dissipated, Failure, Kernel, Kinematics, ModelColumns, Props};
use crate::math::{Vec3, Vec3ColumnMut};
use crate::particles::Particles;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FailureMode {
    Tension,
    Shear,
}

/// A bond failure event (DESIGN §4.2): when, where, how, and the strain energy released.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondFailure {
    pub time: f64,
    pub bond: usize,
    pub particle_i: u64,
    pub particle_j: u64,
    pub position: Vec3,
    pub mode: FailureMode,
    /// Strain energy released, J: the mean of the bond's stored energy before and after the
    /// step's increment (the spheres did half of that increment's work before it failed).
    pub energy: f64,
    pub sigma_max: f64,
    pub tau_max: f64,
    /// Filtered bond strain rate at failure, 1/s (tracked only for families with a rate law;
    /// 0 otherwise).
    #[serde(default)]
    pub strain_rate: f64,
    /// The element of a flat joint that failed (its interface is the bond); None for a
    /// parallel bond. `sigma_max`, `tau_max` are then the element's σ and τ.
    #[serde(default)]
    pub element: Option<u32>,
}

#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct BondResult {
    pub force: Vec3,
    pub torque_i: Vec3,
    pub torque_j: Vec3,
    pub active: bool,
}

/// The turn of a bond's frame over one step: the minimal rotation taking the old normal to the
/// new one, then a twist about the new normal. Found once per bond and applied to both stored
/// vectors (shear force and bending moment).
pub struct FrameTurn {
    new: Vec3,
    /// `old × new` (sin of the angle times the unit axis), `old · new` (its cosine) and
    /// `1/(1 + cos)`; Rodrigues' formula in these terms needs no root and no unit axis.
    axis: Vec3,
    cos: f64,
    inv_one_plus_cos: f64,
    /// sin and cos of the twist angle.
    twist: Option<(f64, f64)>,
}

/// 1/(1 + cos) = ½/(1 − e/2), e = 1 − cos: a series for the small turns of one step
/// (truncation below 1e-21 for e ≤ 1e-4), the division otherwise; 0 for a reversed normal
/// (cos = −1), which has no defined turn and is left as it is.
#[inline(always)]
pub(super) fn inv_one_plus_cos(cos: f64) -> f64 {
    let e = 1.0 - cos;
    if e <= 1e-4 {
        0.5 * (1.0 + e * (0.5 + e * (0.25 + e * (0.125 + e * 0.0625))))
    } else if 1.0 + cos > 1e-300 {
        1.0 / (1.0 + cos)
    } else {
        0.0
    }
}

impl FrameTurn {
    #[inline]
    fn new(old: &Vec3, new: &Vec3, twist: f64) -> FrameTurn {
        let axis = old.cross(new);
        let cos = old.dot(new);
        let inv_one_plus_cos = inv_one_plus_cos(cos);
        let (axis, cos) = if inv_one_plus_cos > 0.0 { (axis, cos) } else { (Vec3::zeros(), 1.0) };
        let twist = (twist != 0.0).then(|| crate::math::sin_cos_small(twist));
        FrameTurn { new: *new, axis, cos, inv_one_plus_cos, twist }
    }

    /// Rotates a vector stored in the plane normal to the old normal into the new plane.
    #[inline]
    pub(super) fn carry(&self, v: Vec3) -> Vec3 {
        let a = &self.axis;
        // v cos θ + (k × v) sin θ + k (k·v)(1 − cos θ), with a = k sin θ.
        let mut v = v * self.cos + a.cross(&v) + a * (a.dot(&v) * self.inv_one_plus_cos);
        if let Some((ts, tc)) = self.twist {
            v = v * tc + self.new.cross(&v) * ts;
        }
        // Keep it exactly in the plane (round-off).
        v - self.new * self.new.dot(&v)
    }
}

impl Bonds {
    /// Updates every intact bond over Δt and returns the per-bond loads, the stored energy, the
    /// energy its dashpots dissipated over the step and the failures of this step. `dt = 0`
    /// refreshes the loads with no increment (the stored loads are only carried into the
    /// current frame).
    pub(crate) fn compute(&mut self, p: &Particles, dt: f64, time: f64, results: &mut Vec<BondResult>) -> BondPass {
        self.compute_in(p, dt, time, results, true)
    }

    /// [`Self::compute`], with the lanes ([`super::lanes`]) or every bond one at a time.
    pub(super) fn compute_in(&mut self, p: &Particles, dt: f64, time: f64, results: &mut Vec<BondResult>, use_lanes: bool) -> BondPass {
        const CHUNK: usize = 1024;
        let n = self.len();
        results.resize(n, BondResult::default());
        if self.length.len() != n {
            self.length = self.i.iter().zip(&self.j).map(|(&i, &j)| (p.pos[j as usize] - p.pos[i as usize]).norm()).collect();
        }
        self.models.prepare(n, &self.laws);
        let nchunks = n.div_ceil(CHUNK);
        let models = self.models.columns(n, CHUNK, nchunks);
        let laws = &self.laws;
        let kernels: Vec<Kernel> = laws.iter().map(Kernel::of).collect();
        // Strain-rate filter weight per family for this step (first-order low pass).
        let filter: Vec<f64> = laws.iter().map(|l| l.rate.map_or(0.0, |r| -(-dt / r.filter_time).exp_m1())).collect();
        let in_lanes: Vec<bool> = kernels.iter().map(|k| use_lanes && super::lanes::takes(k)).collect();
        let rated: Vec<f64> = laws.iter().map(|l| if l.rate.is_some() { 1.0 } else { 0.0 }).collect();
        let shared = Shared {
            p,
            bi: &self.i,
            bj: &self.j,
            radius: &self.radius,
            kn: &self.kn,
            ks: &self.ks,
            sigma_c: &self.sigma_c,
            tau_c: &self.tau_c,
            family: &self.family,
            laws,
            kernels: &kernels,
            filter: &filter,
            in_lanes: &in_lanes,
            rated: &rated,
            dt,
            time,
        };
        let chunks: Vec<Chunk> = results
            .par_chunks_mut(CHUNK)
            .zip(self.normal.par_chunks_mut(CHUNK).zip(self.length.par_chunks_mut(CHUNK)))
            .zip(self.intact.par_chunks_mut(CHUNK))
            .zip(self.strain_rate.par_chunks_mut(CHUNK))
            .zip(models.into_par_iter())
            .enumerate()
            .map_init(crate::lanes::Reused::<super::lanes::Stage>::take, |stage, (c, ((((res, (normal, length)), intact), strain_rate), models))| {
                let mut chunk = Chunk { first: c * CHUNK, res, normal, length, intact, strain_rate, models, energy: 0.0, lost: Dissipated::default(), failures: Vec::new(), failed: Vec::new() };
                // Bonds in order: parallel bonds without dashpots wait in the stage; any other
                // bond first flushes it, so every sum and event keeps bond order.
                stage.used = 0;
                let (n, batch) = (chunk.res.len(), super::lanes::BATCH);
                let mut k = 0;
                while k < n {
                    // An aligned block the lanes take whole (the usual case) skips the
                    // gather of its state.
                    if use_lanes && k % batch == 0 && k + batch <= n {
                        if let Some(dead) = super::lanes::block_mask(&shared, &chunk, k) {
                            super::lanes::flush(stage, &shared, &mut chunk);
                            super::lanes::block(stage, &shared, &mut chunk, k, dead);
                            k += batch;
                            continue;
                        }
                    }
                    // A broken bond is skipped unless its model says it still acts.
                    if !chunk.intact[k] && !chunk.models.acts_unbonded(k) {
                        chunk.res[k].active = false;
                    } else if shared.in_lanes[shared.family[chunk.first + k] as usize] {
                        super::lanes::push(stage, k);
                        if stage.used == super::lanes::BATCH {
                            super::lanes::flush(stage, &shared, &mut chunk);
                        }
                    } else {
                        super::lanes::flush(stage, &shared, &mut chunk);
                        chunk.general(&shared, k);
                    }
                    k += 1;
                }
                super::lanes::flush(stage, &shared, &mut chunk);
                chunk
            })
            .collect();
        let mut pass = BondPass::default();
        for c in chunks {
            pass.stored += c.energy;
            pass.damped += c.lost.damped;
            pass.friction += c.lost.friction;
            pass.failures.extend(c.failures);
        }
        pass
    }
}

/// What every chunk of the bond pass reads: the particles, the bonds' fixed properties and
/// the step.
pub(super) struct Shared<'a> {
    pub p: &'a Particles,
    pub bi: &'a [u32],
    pub bj: &'a [u32],
    pub radius: &'a [f64],
    pub kn: &'a [f64],
    pub ks: &'a [f64],
    pub sigma_c: &'a [f64],
    pub tau_c: &'a [f64],
    pub family: &'a [u16],
    pub laws: &'a [super::BondLaw],
    /// Per family: its model, prepared for this pass.
    pub kernels: &'a [Kernel],
    pub filter: &'a [f64],
    /// Per family: whether its bonds go through the lanes ([`super::lanes::takes`]).
    pub in_lanes: &'a [bool],
    /// Per family: 1 where it has a rate law, 0 otherwise.
    pub rated: &'a [f64],
    pub dt: f64,
    pub time: f64,
}

/// One chunk of bonds: its slices of the bond state (index k is bond `first + k`) and what
/// its bonds add up to.
pub(super) struct Chunk<'a> {
    pub first: usize,
    pub res: &'a mut [BondResult],
    pub normal: Vec3ColumnMut<'a>,
    pub length: &'a mut [f64],
    pub intact: &'a mut [bool],
    pub strain_rate: &'a mut [f64],
    /// Every model's state over the chunk.
    pub models: ModelColumns<'a>,
    pub energy: f64,
    pub lost: Dissipated,
    pub failures: Vec<BondFailure>,
    /// A kernel's failures of the bond being stepped (emptied into `failures`).
    failed: Vec<Failure>,
}

impl Chunk<'_> {
    /// Any intact (or still acting) bond k, one at a time: parallel bonds with dashpots, flat
    /// joints (and every bond when the lanes are switched off).
    fn general(&mut self, s: &Shared, k: usize) {
        let Shared { p, bi, bj, radius, kn, ks, sigma_c, tau_c, family, laws, kernels, filter, dt, time, .. } = *s;
        let b = self.first + k;
        let Chunk { res, normal: nv, length: len, intact: alive, strain_rate: rate, models, energy, lost, failures, failed, .. } = self;
        let (i, j) = (bi[b] as usize, bj[b] as usize);
        let d = p.pos[j] - p.pos[i];
        let dist = d.norm();
        let nrm = d * (1.0 / dist);
        let (ri, rj) = (p.radius[i], p.radius[j]);
        // Contact point: mid-way across the gap (or overlap) between the surfaces.
        let li = ri + 0.5 * (dist - ri - rj);
        let lj = dist - li;
        // Frame rotation of the stored shear force and bending moment.
        let mean_spin = (p.omega[i] + p.omega[j]) * 0.5;
        let twist = mean_spin.dot(&nrm) * dt;
        let old_n = nv.get(k);
        let turn = FrameTurn::new(&old_n, &nrm, twist);
        // Normal displacement over the step: the change of the centre distance.
        // (vn Δt instead counts |Δd|²/2d of stretch every step when the pair turns
        // — Δd ⊥ d — and a spinning bonded rock then pulls itself in and gains
        // kinetic energy from nothing.) A refresh (Δt = 0) changes no state.
        let dl = if dt > 0.0 {
            let dl = dist - len[k];
            len[k] = dist;
            dl
        } else {
            0.0
        };
        // Relative motion of j with respect to i at the contact point.
        let (vrel, wrel) = face_motion(p, i, j, &nrm, li, lj);
        let vn = vrel.dot(&nrm);
        let vs = vrel - nrm * vn;
        let wn = wrel.dot(&nrm);
        let ws = wrel - nrm * wn;
        let f = family[b] as usize;
        // Strength factor of a rate-dependent family at its filtered strain rate.
        let strength = match &laws[f].rate {
            Some(r) => {
                if dt > 0.0 {
                    rate[k] += filter[f] * (vrel.norm() / dist - rate[k]);
                }
                r.factor(rate[k])
            }
            None => 1.0,
        };
        nv.set(k, nrm);
        let kin = Kinematics { normal: nrm, old_normal: old_n, turn: &turn, stretch: dl, vrel, wrel, vn, vs, wn, ws, mass: [p.mass[i], p.mass[j]], inertia: [p.inertia[i], p.inertia[j]], dt };
        let props = Props { radius: radius[b], kn: kn[b], ks: ks[b], sigma_c: sigma_c[b], tau_c: tau_c[b], strength };
        let outcome = kernels[f].step(&props, &kin, models, k, b, lost, failed);
        for f in failed.drain(..) {
            let centre = p.pos[i] + nrm * li;
            failures.push(BondFailure {
                time,
                bond: b,
                particle_i: p.id[i],
                particle_j: p.id[j],
                position: f.offset.map_or(centre, |[a, c]| centre + a + c),
                mode: f.mode,
                energy: f.released,
                sigma_max: f.sigma,
                tau_max: f.tau,
                strain_rate: rate[k],
                element: f.element,
            });
        }
        alive[k] = outcome.bonded;
        res[k] = match outcome.load {
            Some((force, moment)) => {
                *energy += outcome.stored;
                BondResult {
                    force,
                    torque_i: (nrm * li).cross(&force) + moment,
                    torque_j: (nrm * lj).cross(&force) - moment, // (−lj n) × (−F) − M
                    active: true,
                }
            }
            None => BondResult { active: false, ..res[k] },
        };
    }
}

/// What one bond pass returns besides the per-bond loads.
#[derive(Default)]
pub(crate) struct BondPass {
    /// Strain energy in intact bonds, J.
    pub stored: f64,
    /// Energy the bond dashpots dissipated over the step, J.
    pub damped: f64,
    /// Energy friction on unbonded flat-joint elements dissipated over the step, J.
    pub friction: f64,
    pub failures: Vec<BondFailure>,
}

/// Velocity and spin of j relative to i at the bond's contact point (lever arms li, lj along
/// the normal).
#[inline]
fn face_motion(p: &Particles, i: usize, j: usize, nrm: &Vec3, li: f64, lj: f64) -> (Vec3, Vec3) {
    let vci = p.vel[i] + p.omega[i].cross(&(nrm * li));
    let vcj = p.vel[j] - p.omega[j].cross(&(nrm * lj));
    (vcj - vci, p.omega[j] - p.omega[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carry_follows_a_rotation_of_the_frame() {
        let old = Vec3::x();
        let new = Vec3::new(0.6, 0.8, 0.0);
        let v = Vec3::new(0.0, 1.0, 0.0) * 2.0;
        let w = FrameTurn::new(&old, &new, 0.0).carry(v);
        assert!((w - Vec3::new(-0.8, 0.6, 0.0) * 2.0).norm() < 1e-14);
        let t = FrameTurn::new(&old, &old, std::f64::consts::FRAC_PI_2).carry(Vec3::z());
        assert!((t - (-Vec3::y())).norm() < 1e-14);
    }
}
