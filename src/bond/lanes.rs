//! The bond pass's parallel bonds, a batch at a time: [`super::force`]'s per-bond update
//! (frame turn of the stored loads, increments of P&C eqs. 10a–d, the strength test of eq. 11,
//! strain energy, loads on the spheres) over struct-of-arrays lanes.
//!
//! One bond updated alone costs ≈ 840 instructions: two roots and seven divisions in a chain
//! of nalgebra temporaries, and branches on the law for every bond. Here up to [`BATCH`] bonds
//! of a chunk are gathered into one array per quantity ([`Stage`]) and updated by two straight
//! loops around a scalar patch of the twist's sine and cosine; see [`crate::lanes`] for the
//! vector widths. Every lane performs the scalar code's IEEE operations in its order, so the
//! results are bit-for-bit those of the one-at-a-time path (asserted below over stretched,
//! sheared, bent, twisted, turning and failing bonds) and which bonds take this path changes
//! no result. A failing lane is finished one at a time (its event and the energy it releases).
//! Bonds it does not take — dashpots, flat joints — go one by one.
//!
//! Equations: Potyondy & Cundall (2004) eqs. 8–11 (DESIGN §4.2).

use super::Section;
use super::force::{BondFailure, BondResult, Chunk, FailureMode, Shared};
use crate::math::Vec3;

/// Bonds per batch (the stage's 75 arrays × 32 × 8 B = 19 kB stay in L1).
pub(super) const BATCH: usize = 32;

/// Whether a family's bonds go through the lanes: parallel bonds without dashpots (with or
/// without a rate law); decided on the family's kernel, so a model of its own never does.
pub(super) fn takes(kernel: &super::model::Kernel) -> bool {
    matches!(kernel, super::model::Kernel::Parallel(p) if !(p.damping_ratio > 0.0))
}

crate::lanes::stage! {
    /// One array per quantity, one lane per bond of the batch; `item` is the bond's index in
    /// its chunk.
    pub(super) struct Stage[BATCH] {
        /// Inputs: centre distance vector (j − i), radii, velocities, spins.
        dx, dy, dz, ri, rj, vix, viy, viz, vjx, vjy, vjz, oix, oiy, oiz, ojx, ojy, ojz;
        /// Inputs: the bond's last normal and length, its loads F̄n, F̄s, M̄n, M̄s.
        onx, ony, onz, length, fn0, fsx, fsy, fsz, mn0, msx, msy, msz;
        /// Inputs: bond radius R̄, k̄n, k̄s, σ̄c, τ̄c; the filtered strain rate, the filter's
        /// weight this step and 1 where the family has a rate law.
        rb, kn, ks, sigma_c, tau_c, rate0, filter, rated;
        /// Between the loops: normal, distance, arm to the contact point, the section, the
        /// twist angle with its sine and cosine, the frame turn (old × new, cos, 1/(1 + cos)),
        /// the normal increment, shear velocity, twist and bending spin.
        /// The new filtered strain rate and the strength factor at it (1 without a rate law).
        nx, ny, nz, dist, li, area, inertia, polar, theta, sin, cos, ax, ay, az, turn_cos, turn_inv, dl, vsx, vsy, vsz, wn, wsx, wsy, wsz, rate1, strength;
        /// Outputs: the turned loads before this step's increment, the new loads, failure mode
        /// (0 none, 1 tension, 2 shear), strain energy, force on i and the torques.
        hfsx, hfsy, hfsz, hmsx, hmsy, hmsz, fn1, fsx1, fsy1, fsz1, mn1, msx1, msy1, msz1, mode, stored, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz;
    }
}

/// Puts chunk bond k (intact, of a family the lanes take) into the next lane; its inputs are
/// gathered at [`flush`].
#[inline]
pub(super) fn push(stage: &mut Stage, k: usize) {
    stage.item[stage.used] = k;
    stage.used += 1;
}

/// Broken bonds a block may carry along; with more, its intact bonds are gathered into the
/// stage instead (with the next block's), so lanes are not spent on bonds that are gone.
const MAX_DEAD: u32 = 8;

/// A whole aligned block: chunk bonds `k0..k0 + BATCH` when each is intact and of a family the
/// lanes take, or broken for good (a broken bond its model says still acts is neither). Returns the mask of
/// its broken bonds, or None when a bond of the block must go one at a time or when more than
/// [`MAX_DEAD`] but not all of them are broken.
#[inline]
pub(super) fn block_mask(s: &Shared, chunk: &Chunk, k0: usize) -> Option<u32> {
    let mut dead = 0u32;
    for l in 0..BATCH {
        let k = k0 + l;
        if chunk.intact[k] {
            if !s.in_lanes[s.family[chunk.first + k] as usize] {
                return None;
            }
        } else if chunk.models.acts_unbonded(k) {
            return None;
        } else {
            dead |= 1 << l;
        }
    }
    let count = dead.count_ones();
    (count <= MAX_DEAD || count == BATCH as u32).then_some(dead)
}

/// Updates the aligned block of chunk bonds `k0..k0 + BATCH` in one batch: their state arrays
/// are copied into the lanes and back whole (no gather per bond); the broken bonds in `dead`
/// ride along and keep their state. Call with the stage empty ([`flush`] first).
pub(super) fn block(stage: &mut Stage, s: &Shared, chunk: &mut Chunk, k0: usize, dead: u32) {
    debug_assert_eq!(stage.used, 0);
    let run = k0..k0 + BATCH;
    if dead == u32::MAX >> (32 - BATCH) {
        chunk.res[run].iter_mut().for_each(|r| r.active = false);
        return;
    }
    // The next block's arrays on their way while this one computes (bond pass of the 8000-sphere
    // bonded bench: 138 → 125 ns per particle-step, best of six).
    let next = k0 + BATCH..(k0 + 2 * BATCH).min(chunk.res.len());
    if !next.is_empty() {
        let bn = chunk.first + next.start..chunk.first + next.end;
        use crate::lanes::prefetch;
        for c in block_inputs(s, chunk, next.clone()) {
            prefetch(c);
        }
        prefetch(&s.bi[bn.clone()]);
        prefetch(&s.bj[bn]);
        prefetch(&chunk.res[next]);
    }
    for l in 0..BATCH {
        stage.item[l] = k0 + l;
    }
    stage.used = BATCH;
    let from = block_inputs(s, chunk, run.clone()).map(whole);
    {
        let st = &mut *stage;
        let mut to = [
            &mut st.onx,
            &mut st.ony,
            &mut st.onz,
            &mut st.length,
            &mut st.fn0,
            &mut st.fsx,
            &mut st.fsy,
            &mut st.fsz,
            &mut st.mn0,
            &mut st.msx,
            &mut st.msy,
            &mut st.msz,
            &mut st.rate0,
            &mut st.rb,
            &mut st.kn,
            &mut st.ks,
            &mut st.sigma_c,
            &mut st.tau_c,
        ];
        copy(&mut to, &from);
    }
    let family = &s.family[chunk.first + k0..chunk.first + k0 + BATCH];
    for l in 0..BATCH {
        let f = family[l] as usize;
        stage.filter[l] = s.filter[f];
        stage.rated[l] = s.rated[f];
    }
    gather_particles(stage, s, chunk.first);
    evaluate(stage, s, chunk, dead);
    if dead == 0 {
        let c = &mut *chunk;
        let (force_s, moment_s, normal) = (&mut c.models.parallel.force_s, &mut c.models.parallel.moment_s, &mut c.normal);
        let mut to = [
            whole_mut(&mut c.models.parallel.force_n[run.clone()]),
            whole_mut(&mut force_s.x[run.clone()]),
            whole_mut(&mut force_s.y[run.clone()]),
            whole_mut(&mut force_s.z[run.clone()]),
            whole_mut(&mut c.models.parallel.moment_n[run.clone()]),
            whole_mut(&mut moment_s.x[run.clone()]),
            whole_mut(&mut moment_s.y[run.clone()]),
            whole_mut(&mut moment_s.z[run.clone()]),
            whole_mut(&mut normal.x[run.clone()]),
            whole_mut(&mut normal.y[run.clone()]),
            whole_mut(&mut normal.z[run.clone()]),
            whole_mut(&mut c.strain_rate[run.clone()]),
        ];
        let st = &*stage;
        let from = [&st.fn1, &st.fsx1, &st.fsy1, &st.fsz1, &st.mn1, &st.msx1, &st.msy1, &st.msz1, &st.nx, &st.ny, &st.nz, &st.rate1];
        copy(&mut to, &from);
        if s.dt > 0.0 {
            copy(&mut [whole_mut(&mut c.length[run])], &[&st.dist]);
        }
    } else {
        write_state(stage, s, chunk, dead);
    }
    finish(stage, s, chunk, dead);
}

/// The runs over chunk bonds `run` of the arrays a block copies into the stage, in the order of
/// its stage arrays (`block` copies them, and prefetches the next block's).
fn block_inputs<'a>(s: &Shared<'a>, chunk: &'a Chunk, run: std::ops::Range<usize>) -> [&'a [f64]; 18] {
    let bonds = chunk.first + run.start..chunk.first + run.end;
    [
        &chunk.normal.x[run.clone()],
        &chunk.normal.y[run.clone()],
        &chunk.normal.z[run.clone()],
        &chunk.length[run.clone()],
        &chunk.models.parallel.force_n[run.clone()],
        &chunk.models.parallel.force_s.x[run.clone()],
        &chunk.models.parallel.force_s.y[run.clone()],
        &chunk.models.parallel.force_s.z[run.clone()],
        &chunk.models.parallel.moment_n[run.clone()],
        &chunk.models.parallel.moment_s.x[run.clone()],
        &chunk.models.parallel.moment_s.y[run.clone()],
        &chunk.models.parallel.moment_s.z[run.clone()],
        &chunk.strain_rate[run],
        &s.radius[bonds.clone()],
        &s.kn[bonds.clone()],
        &s.ks[bonds.clone()],
        &s.sigma_c[bonds.clone()],
        &s.tau_c[bonds],
    ]
}

/// A block's run of a state array as the stage's array type.
fn whole(from: &[f64]) -> &[f64; BATCH] {
    from.try_into().expect("a whole block")
}

fn whole_mut(to: &mut [f64]) -> &mut [f64; BATCH] {
    to.try_into().expect("a whole block")
}

/// Gathers the inputs of the pushed bonds into their lanes: the spheres' state, then the
/// bonds'.
fn gather(stage: &mut Stage, s: &Shared, chunk: &Chunk) {
    gather_particles(stage, s, chunk.first);
    // One length per array, so that one check per bond covers its loads.
    let n = chunk.res.len();
    let bonds = chunk.first..chunk.first + n;
    let (radius, kn, ks, sigma_c, tau_c, family) = (&s.radius[bonds.clone()], &s.kn[bonds.clone()], &s.ks[bonds.clone()], &s.sigma_c[bonds.clone()], &s.tau_c[bonds.clone()], &s.family[bonds]);
    let (length, force_n, moment_n, strain_rate) = (&chunk.length[..n], &chunk.models.parallel.force_n[..n], &chunk.models.parallel.moment_n[..n], &chunk.strain_rate[..n]);
    for l in 0..stage.used {
        let k = stage.item[l];
        assert!(k < n);
        put3(&mut stage.onx, &mut stage.ony, &mut stage.onz, l, chunk.normal.get(k));
        stage.length[l] = length[k];
        stage.fn0[l] = force_n[k];
        put3(&mut stage.fsx, &mut stage.fsy, &mut stage.fsz, l, chunk.models.parallel.force_s.get(k));
        stage.mn0[l] = moment_n[k];
        put3(&mut stage.msx, &mut stage.msy, &mut stage.msz, l, chunk.models.parallel.moment_s.get(k));
        stage.rb[l] = radius[k];
        stage.kn[l] = kn[k];
        stage.ks[l] = ks[k];
        stage.sigma_c[l] = sigma_c[k];
        stage.tau_c[l] = tau_c[k];
        let family = family[k] as usize;
        stage.rate0[l] = strain_rate[k];
        stage.filter[l] = s.filter[family];
        stage.rated[l] = s.rated[family];
    }
}

/// The spheres' side of the lanes' inputs: centre vector, radii, velocities and spins of the
/// bond's two spheres (`first`: the chunk's first bond).
fn gather_particles(stage: &mut Stage, s: &Shared, first: usize) {
    let p = s.p;
    let np = p.len();
    let (pos, vel, omega, prad) = (&p.pos[..np], &p.vel[..np], &p.omega[..np], &p.radius[..np]);
    for l in 0..stage.used {
        let b = first + stage.item[l];
        let (i, j) = (s.bi[b] as usize, s.bj[b] as usize);
        assert!(i < np && j < np);
        let d = pos[j] - pos[i];
        put3(&mut stage.dx, &mut stage.dy, &mut stage.dz, l, d);
        stage.ri[l] = prad[i];
        stage.rj[l] = prad[j];
        put3(&mut stage.vix, &mut stage.viy, &mut stage.viz, l, vel[i]);
        put3(&mut stage.vjx, &mut stage.vjy, &mut stage.vjz, l, vel[j]);
        put3(&mut stage.oix, &mut stage.oiy, &mut stage.oiz, l, omega[i]);
        put3(&mut stage.ojx, &mut stage.ojy, &mut stage.ojz, l, omega[j]);
    }
}

#[inline(always)]
fn put3(x: &mut [f64; BATCH], y: &mut [f64; BATCH], z: &mut [f64; BATCH], l: usize, v: Vec3) {
    x[l] = v.x;
    y[l] = v.y;
    z[l] = v.z;
}

#[inline(always)]
fn get3(x: &[f64; BATCH], y: &[f64; BATCH], z: &[f64; BATCH], l: usize) -> Vec3 {
    Vec3::new(x[l], y[l], z[l])
}

/// Updates the pushed bonds and writes them back into the chunk in bond order: state, loads,
/// the stored energy's sum, failure events. Leaves the stage empty.
pub(super) fn flush(stage: &mut Stage, s: &Shared, chunk: &mut Chunk) {
    if stage.used == 0 {
        return;
    }
    gather(stage, s, chunk);
    stage.pad();
    evaluate(stage, s, chunk, 0);
    write_state(stage, s, chunk, 0);
    finish(stage, s, chunk, 0);
}

/// The staged lanes' arithmetic: both loops and the scalar patches between them (sin and cos
/// of twists beyond the series, rate-law strength factors). Lanes in `dead` are skipped where
/// a patch would call a law.
fn evaluate(stage: &mut Stage, s: &Shared, chunk: &Chunk, dead: u32) {
    geometry(stage, s.dt);
    for l in 0..BATCH {
        if !(stage.theta[l].abs() < 1e-2) {
            (stage.sin[l], stage.cos[l]) = stage.theta[l].sin_cos();
        }
    }
    stage.strength.fill(1.0);
    if stage.rated.iter().any(|&r| r != 0.0) {
        for l in 0..stage.used {
            if dead & (1 << l) != 0 {
                continue;
            }
            if let Some(r) = &s.laws[s.family[chunk.first + stage.item[l]] as usize].rate {
                stage.strength[l] = r.factor(stage.rate1[l]);
            }
        }
        let pad = stage.strength[0];
        stage.strength[stage.used..].fill(pad);
    }
    loads(stage, s.dt);
}

/// Writes the new state of the used lanes (but those in `dead`) into the chunk, one bond at a
/// time.
fn write_state(stage: &Stage, s: &Shared, chunk: &mut Chunk, dead: u32) {
    let st = stage;
    let n = chunk.res.len();
    let (force_n, moment_n, length) = (&mut chunk.models.parallel.force_n[..n], &mut chunk.models.parallel.moment_n[..n], &mut chunk.length[..n]);
    for l in 0..st.used {
        if dead & (1 << l) != 0 {
            continue;
        }
        let k = st.item[l];
        assert!(k < n);
        force_n[k] = st.fn1[l];
        chunk.models.parallel.force_s.set(k, get3(&st.fsx1, &st.fsy1, &st.fsz1, l));
        moment_n[k] = st.mn1[l];
        chunk.models.parallel.moment_s.set(k, get3(&st.msx1, &st.msy1, &st.msz1, l));
        chunk.normal.set(k, get3(&st.nx, &st.ny, &st.nz, l));
        if s.dt > 0.0 {
            length[k] = st.dist[l];
        }
        chunk.strain_rate[k] = st.rate1[l];
    }
}

/// The used lanes' loads, stored energy and failures, in bond order (the broken bonds in
/// `dead` only marked inactive). Leaves the stage empty.
fn finish(stage: &mut Stage, s: &Shared, chunk: &mut Chunk, dead: u32) {
    let st = &*stage;
    let n = chunk.res.len();
    let res = &mut chunk.res[..n];
    for l in 0..st.used {
        let k = st.item[l];
        assert!(k < n);
        if dead & (1 << l) != 0 {
            res[k].active = false;
            continue;
        }
        if st.mode[l] != 0.0 {
            // As in the one-at-a-time path: the energy released is the mean of the energy
            // before and after this step's increment (see force.rs).
            let b = chunk.first + k;
            let nrm = get3(&st.nx, &st.ny, &st.nz, l);
            let (fs, ms) = (get3(&st.fsx1, &st.fsy1, &st.fsz1, l), get3(&st.msx1, &st.msy1, &st.msz1, l));
            let rb = st.rb[l];
            let sec = Section::of(rb);
            let before = sec.strain_energy(st.kn[l], st.ks[l], st.fn0[l], &get3(&st.hfsx, &st.hfsy, &st.hfsz, l), st.mn0[l], &get3(&st.hmsx, &st.hmsy, &st.hmsz, l));
            let inv_area = 1.0 / sec.area;
            let r_over_i = 4.0 * inv_area / rb;
            let i = s.bi[b] as usize;
            chunk.intact[k] = false;
            res[k].active = false;
            chunk.failures.push(BondFailure {
                time: s.time,
                bond: b,
                particle_i: s.p.id[i],
                particle_j: s.p.id[s.bj[b] as usize],
                position: s.p.pos[i] + nrm * st.li[l],
                mode: if st.mode[l] == 1.0 { FailureMode::Tension } else { FailureMode::Shear },
                energy: 0.5 * (before + st.stored[l]),
                sigma_max: st.fn1[l] * inv_area + ms.norm() * r_over_i,
                tau_max: fs.norm() * inv_area + st.mn1[l].abs() * (0.5 * r_over_i),
                strain_rate: st.rate1[l],
                element: None,
            });
            continue;
        }
        chunk.energy += st.stored[l];
        if !chunk.models.parallel.damper.is_empty() {
            chunk.models.parallel.damper[k] = [Vec3::zeros(); 2];
        }
        res[k] = BondResult { force: get3(&st.fx, &st.fy, &st.fz, l), torque_i: get3(&st.tix, &st.tiy, &st.tiz, l), torque_j: get3(&st.tjx, &st.tjy, &st.tjz, l), active: true };
    }
    stage.used = 0;
}

crate::lanes::widest!(geometry = geometry_lanes(s: &mut Stage, dt: f64));
crate::lanes::widest!(loads = load_lanes(s: &mut Stage, dt: f64));
crate::lanes::widest!(copy = copy_lanes(to: &mut [&mut [f64; BATCH]], from: &[&[f64; BATCH]]));

/// Whole-array copies between a block's state and the stage: compiled with the kernels' vector
/// width, so each is a few vector moves (a plain copy of this size calls `memcpy`, whose start
/// costs more than the copy).
#[inline(always)]
fn copy_lanes(to: &mut [&mut [f64; BATCH]], from: &[&[f64; BATCH]]) {
    for (t, f) in to.iter_mut().zip(from) {
        **t = **f;
    }
}

/// The first half of force.rs's update of a parallel bond, every lane: geometry, relative
/// motion at the contact point, the strain-rate filter, FrameTurn::new and the twist angle
/// (with the series of its sine and cosine).
#[inline(always)]
fn geometry_lanes(s: &mut Stage, dt: f64) {
    for l in 0..BATCH {
        let (dx, dy, dz) = (s.dx[l], s.dy[l], s.dz[l]);
        let dist = (dx * dx + dy * dy + dz * dz).sqrt();
        let inv_d = 1.0 / dist;
        let (nx, ny, nz) = (dx * inv_d, dy * inv_d, dz * inv_d);
        let (ri, rj) = (s.ri[l], s.rj[l]);
        let li = ri + 0.5 * (dist - ri - rj);
        let lj = dist - li;
        let rb = s.rb[l];
        let area = std::f64::consts::PI * rb * rb;
        let inertia = area * rb * rb / 4.0;
        let (oix, oiy, oiz) = (s.oix[l], s.oiy[l], s.oiz[l]);
        let (ojx, ojy, ojz) = (s.ojx[l], s.ojy[l], s.ojz[l]);
        let theta = ((oix + ojx) * 0.5 * nx + (oiy + ojy) * 0.5 * ny + (oiz + ojz) * 0.5 * nz) * dt;
        let (onx, ony, onz) = (s.onx[l], s.ony[l], s.onz[l]);
        let (ax, ay, az) = (ony * nz - onz * ny, onz * nx - onx * nz, onx * ny - ony * nx);
        let cos = onx * nx + ony * ny + onz * nz;
        let inv = super::force::inv_one_plus_cos(cos);
        let turns = inv > 0.0;
        (s.ax[l], s.ay[l], s.az[l]) = if turns { (ax, ay, az) } else { (0.0, 0.0, 0.0) };
        s.turn_cos[l] = if turns { cos } else { 1.0 };
        s.turn_inv[l] = inv;
        s.dl[l] = if dt > 0.0 { dist - s.length[l] } else { 0.0 };
        // face_motion: j relative to i at the contact point.
        let (aix, aiy, aiz) = (nx * li, ny * li, nz * li);
        let vcix = s.vix[l] + (oiy * aiz - oiz * aiy);
        let vciy = s.viy[l] + (oiz * aix - oix * aiz);
        let vciz = s.viz[l] + (oix * aiy - oiy * aix);
        let (ajx, ajy, ajz) = (nx * lj, ny * lj, nz * lj);
        let vcjx = s.vjx[l] - (ojy * ajz - ojz * ajy);
        let vcjy = s.vjy[l] - (ojz * ajx - ojx * ajz);
        let vcjz = s.vjz[l] - (ojx * ajy - ojy * ajx);
        let (vrx, vry, vrz) = (vcjx - vcix, vcjy - vciy, vcjz - vciz);
        let (wrx, wry, wrz) = (ojx - oix, ojy - oiy, ojz - oiz);
        let vn = vrx * nx + vry * ny + vrz * nz;
        (s.vsx[l], s.vsy[l], s.vsz[l]) = (vrx - nx * vn, vry - ny * vn, vrz - nz * vn);
        let wn = wrx * nx + wry * ny + wrz * nz;
        s.wn[l] = wn;
        let speed = (vrx * vrx + vry * vry + vrz * vrz).sqrt();
        let rate0 = s.rate0[l];
        s.rate1[l] = if s.rated[l] != 0.0 && dt > 0.0 { rate0 + s.filter[l] * (speed / dist - rate0) } else { rate0 };
        (s.wsx[l], s.wsy[l], s.wsz[l]) = (wrx - nx * wn, wry - ny * wn, wrz - nz * wn);
        (s.nx[l], s.ny[l], s.nz[l], s.dist[l], s.li[l]) = (nx, ny, nz, dist, li);
        (s.area[l], s.inertia[l], s.polar[l]) = (area, inertia, 2.0 * inertia);
        s.theta[l] = theta;
        // math::sin_cos_small's series; larger angles are patched below.
        let t2 = theta * theta;
        s.sin[l] = theta * (1.0 - t2 / 6.0);
        s.cos[l] = 1.0 - 0.5 * t2 * (1.0 - t2 / 12.0);
    }
}

/// The second half, every lane: FrameTurn::carry of F̄s and M̄s, eqs. 10a–d, eq. 11, strain
/// energy, loads.
#[inline(always)]
fn load_lanes(s: &mut Stage, dt: f64) {
    for l in 0..BATCH {
        let (nx, ny, nz) = (s.nx[l], s.ny[l], s.nz[l]);
        let (ax, ay, az, cos, inv) = (s.ax[l], s.ay[l], s.az[l], s.turn_cos[l], s.turn_inv[l]);
        let (ts, tc, twists) = (s.sin[l], s.cos[l], s.theta[l] != 0.0);
        let carry = |vx: f64, vy: f64, vz: f64| {
            let adv = (ax * vx + ay * vy + az * vz) * inv;
            let wx = vx * cos + (ay * vz - az * vy) + ax * adv;
            let wy = vy * cos + (az * vx - ax * vz) + ay * adv;
            let wz = vz * cos + (ax * vy - ay * vx) + az * adv;
            let (wx, wy, wz) = if twists { (wx * tc + (ny * wz - nz * wy) * ts, wy * tc + (nz * wx - nx * wz) * ts, wz * tc + (nx * wy - ny * wx) * ts) } else { (wx, wy, wz) };
            let along = nx * wx + ny * wy + nz * wz;
            (wx - nx * along, wy - ny * along, wz - nz * along)
        };
        let (hfsx, hfsy, hfsz) = carry(s.fsx[l], s.fsy[l], s.fsz[l]);
        let (hmsx, hmsy, hmsz) = carry(s.msx[l], s.msy[l], s.msz[l]);
        let (kn, ks, rb) = (s.kn[l], s.ks[l], s.rb[l]);
        let (area, inertia, polar) = (s.area[l], s.inertia[l], s.polar[l]);
        let fn1 = s.fn0[l] + kn * area * s.dl[l];
        let shear = ks * area * dt;
        let (fsx, fsy, fsz) = (hfsx + s.vsx[l] * shear, hfsy + s.vsy[l] * shear, hfsz + s.vsz[l] * shear);
        let mn1 = s.mn0[l] + ks * polar * s.wn[l] * dt;
        let bend = kn * inertia * dt;
        let (msx, msy, msz) = (hmsx + s.wsx[l] * bend, hmsy + s.wsy[l] * bend, hmsz + s.wsz[l] * bend);
        let inv_area = 1.0 / area;
        let r_over_i = 4.0 * inv_area / rb;
        let strength = s.strength[l];
        let tension_margin = strength * s.sigma_c[l] - fn1 * inv_area;
        let shear_margin = strength * s.tau_c[l] - mn1.abs() * (0.5 * r_over_i);
        let ms2 = msx * msx + msy * msy + msz * msz;
        let fs2 = fsx * fsx + fsy * fsy + fsz * fsz;
        let tension = tension_margin <= 0.0 || ms2 * (r_over_i * r_over_i) >= tension_margin * tension_margin;
        let sheared = shear_margin <= 0.0 || fs2 * (inv_area * inv_area) >= shear_margin * shear_margin;
        s.mode[l] = if tension {
            1.0
        } else if sheared {
            2.0
        } else {
            0.0
        };
        s.stored[l] = fn1 * fn1 / (2.0 * kn * area) + fs2 / (2.0 * ks * area) + mn1 * mn1 / (2.0 * ks * polar) + ms2 / (2.0 * kn * inertia);
        // Loads on i: tension pulls i towards j; shear drags i along with j.
        let (fx, fy, fz) = (nx * fn1 + fsx, ny * fn1 + fsy, nz * fn1 + fsz);
        let (mx, my, mz) = (nx * mn1 + msx, ny * mn1 + msy, nz * mn1 + msz);
        let li = s.li[l];
        let lj = s.dist[l] - li;
        let (aix, aiy, aiz) = (nx * li, ny * li, nz * li);
        (s.tix[l], s.tiy[l], s.tiz[l]) = ((aiy * fz - aiz * fy) + mx, (aiz * fx - aix * fz) + my, (aix * fy - aiy * fx) + mz);
        let (ajx, ajy, ajz) = (nx * lj, ny * lj, nz * lj);
        (s.tjx[l], s.tjy[l], s.tjz[l]) = ((ajy * fz - ajz * fy) - mx, (ajz * fx - ajx * fz) - my, (ajx * fy - ajy * fx) - mz);
        (s.fx[l], s.fy[l], s.fz[l]) = (fx, fy, fz);
        (s.hfsx[l], s.hfsy[l], s.hfsz[l], s.hmsx[l], s.hmsy[l], s.hmsz[l]) = (hfsx, hfsy, hfsz, hmsx, hmsy, hmsz);
        (s.fn1[l], s.fsx1[l], s.fsy1[l], s.fsz1[l]) = (fn1, fsx, fsy, fsz);
        (s.mn1[l], s.msx1[l], s.msy1[l], s.msz1[l]) = (mn1, msx, msy, msz);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{BondLaw, BondParams, Bonds, RateStrength};
    use super::*;
    use crate::particles::Particles;
    use rand::{RngExt, SeedableRng};

    fn unit(rng: &mut impl rand::Rng) -> Vec3 {
        Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)).normalize()
    }

    /// Independent bonded pairs in every state the lanes meet: stretched and compressed, the
    /// stored normal equal to the new one, turned a little, turned far and reversed (no
    /// defined turn), slow and fast spins (series and sin_cos twist), loads that break bonds
    /// in tension and in shear; family 2 has a rate law (in the lanes too). Family 1 (dashpots,
    /// one at a time) is mixed in at random when `mixed`.
    fn bed(seed: u64, n: usize, mixed: bool) -> (Particles, Bonds) {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut p = Particles::default();
        let mut bonds = Bonds::default();
        let params = BondParams { normal_stiffness: 1.67e12, shear_stiffness: 6.7e11, tensile_strength: 0.0, shear_strength: 0.0 };
        for b in 0..n {
            let (ri, rj) = (rng.random_range(0.35e-3..1.0e-3), rng.random_range(0.35e-3..1.0e-3));
            let pi = Vec3::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
            let dir = unit(&mut rng);
            let dist = (ri + rj) * rng.random_range(0.98..1.02);
            let spin = if b % 5 == 0 { 3e4 } else { 50.0 };
            let mut omega = || Vec3::new(rng.random_range(-spin..spin), rng.random_range(-spin..spin), rng.random_range(-spin..spin));
            let (oi, oj) = (omega(), omega());
            let i = p.push(pi, unit(&mut rng) * rng.random_range(0.0..2.0), ri, 2650.0, 0, crate::particles::NO_CLUSTER);
            let j = p.push(pi + dir * dist, unit(&mut rng) * rng.random_range(0.0..2.0), rj, 2650.0, 0, crate::particles::NO_CLUSTER);
            (p.omega[i], p.omega[j]) = (oi, oj);
            let old = match b % 4 {
                0 => dir,
                1 => (dir + unit(&mut rng) * 1e-3).normalize(),
                2 => unit(&mut rng),
                _ => -dir,
            };
            let rb = ri.min(rj);
            let area = std::f64::consts::PI * rb * rb;
            let (sigma, tau) = (rng.random_range(5e6..5e7), rng.random_range(5e6..5e7));
            bonds.push(i as u32, j as u32, old, dist * rng.random_range(0.9999..1.0001), rb, &params, sigma, tau);
            let in_plane = |v: Vec3| v - old * old.dot(&v);
            bonds.models.parallel.force_n[b] = rng.random_range(-1.0..1.0) * 30e6 * area;
            bonds.models.parallel.force_s.set(b, in_plane(unit(&mut rng)) * rng.random_range(0.0..30e6) * area);
            bonds.models.parallel.moment_n[b] = rng.random_range(-1.0..1.0) * 10e6 * area * rb;
            bonds.models.parallel.moment_s.set(b, in_plane(unit(&mut rng)) * rng.random_range(0.0..5e6) * area * rb);
            let u = rng.random_range(0.0..1.0);
            bonds.family[b] = if mixed && u < 0.3 {
                1
            } else if u > 0.6 {
                2
            } else {
                0
            };
            bonds.strain_rate[b] = rng.random_range(0.0..10.0);
        }
        bonds.laws = vec![
            BondLaw::default(),
            BondLaw { damping_ratio: 0.05, ..Default::default() },
            BondLaw { rate: Some(RateStrength { form: Default::default(), coefficient: 0.05, reference_rate: 1.0, static_rate: None, filter_time: 1e-5 }), ..Default::default() },
        ];
        bonds.build_adjacency(p.len());
        (p, bonds)
    }

    /// Everything a pass leaves behind, to the bit (Debug prints each f64 exactly, −0 too).
    fn outcome(bonds: &Bonds, results: &[BondResult], pass: &super::super::force::BondPass) -> String {
        format!("{bonds:?}\n{results:?}\n{:?} {:?} {:?}\n{:?}", pass.stored.to_bits(), pass.damped.to_bits(), pass.friction.to_bits(), pass.failures)
    }

    fn same_as_one_at_a_time(seed: u64, mixed: bool) {
        let (p, mut lanes) = bed(seed, 300, mixed);
        let mut alone = lanes.clone();
        let (mut ra, mut rb) = (Vec::new(), Vec::new());
        let mut failures = [0, 0];
        // Two steps, then a refresh (Δt = 0) that changes no state.
        for (step, dt) in [1e-6, 1e-6, 0.0].into_iter().enumerate() {
            let a = lanes.compute_in(&p, dt, step as f64 * 1e-6, &mut ra, true);
            let b = alone.compute_in(&p, dt, step as f64 * 1e-6, &mut rb, false);
            assert_eq!(outcome(&lanes, &ra, &a), outcome(&alone, &rb, &b), "seed {seed} step {step}");
            for f in &a.failures {
                failures[(f.mode == FailureMode::Shear) as usize] += 1;
            }
        }
        let intact = lanes.intact_count();
        assert!(failures[0] > 10 && failures[1] > 10 && intact > 60, "tension {} shear {} intact {intact}", failures[0], failures[1]);
    }

    /// Aligned blocks with broken bonds riding along (a whole block broken, half a block,
    /// one bond): their state stays as it was, the rest as one at a time.
    #[test]
    fn broken_bonds_in_a_block_keep_their_state() {
        let (p, mut lanes) = bed(7, 200, false);
        for b in (0..BATCH).chain((BATCH..2 * BATCH).step_by(2)).chain([3 * BATCH + 5]) {
            lanes.intact[b] = false;
        }
        let mut alone = lanes.clone();
        let (mut ra, mut rb) = (Vec::new(), Vec::new());
        let a = lanes.compute_in(&p, 1e-6, 0.0, &mut ra, true);
        let b = alone.compute_in(&p, 1e-6, 0.0, &mut rb, false);
        assert_eq!(outcome(&lanes, &ra, &a), outcome(&alone, &rb, &b));
        assert!(ra[..BATCH].iter().all(|r| !r.active));
    }

    #[test]
    fn lanes_give_the_one_at_a_time_results_bit_for_bit() {
        same_as_one_at_a_time(3, false);
    }

    /// Bonds the lanes do not take (dashpots), between lane bonds: sums and events keep bond
    /// order.
    #[test]
    fn mixed_families_keep_bond_order() {
        same_as_one_at_a_time(5, true);
    }

    /// The portable (SSE2) loops and the machine's widest give the same bits.
    #[test]
    fn every_vector_width_rounds_alike() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(13);
        let mut a = Box::<Stage>::default();
        macro_rules! fill {
            ($($name:ident: $lo:expr, $hi:expr;)+) => { $(for x in a.$name.iter_mut() { *x = rng.random_range($lo..$hi); })+ };
        }
        fill! {
            dx: -1e-3, 1e-3; dy: -1e-3, 1e-3; dz: 0.8e-3, 1e-3; ri: 0.5e-3, 0.6e-3; rj: 0.5e-3, 0.6e-3;
            vix: -1.0, 1.0; viy: -1.0, 1.0; viz: -1.0, 1.0; vjx: -1.0, 1.0; vjy: -1.0, 1.0; vjz: -1.0, 1.0;
            oix: -3e4, 3e4; oiy: -3e4, 3e4; oiz: -3e4, 3e4; ojx: -100.0, 100.0; ojy: -100.0, 100.0; ojz: -100.0, 100.0;
            onx: -0.3, 0.3; ony: -0.3, 0.3; onz: 0.9, 1.0; length: 1.0e-3, 1.2e-3;
            fn0: -50.0, 50.0; fsx: -10.0, 10.0; fsy: -10.0, 10.0; fsz: -10.0, 10.0;
            mn0: -1e-3, 1e-3; msx: -1e-3, 1e-3; msy: -1e-3, 1e-3; msz: -1e-3, 1e-3;
            rb: 0.4e-3, 0.6e-3; kn: 1e12, 2e12; ks: 5e11, 8e11; sigma_c: 5e6, 5e7; tau_c: 5e6, 5e7;
            rate0: 0.0, 10.0; filter: 0.0, 0.2; rated: 0.0, 2.0; strength: 0.8, 1.2;
        }
        for x in a.rated.iter_mut() {
            *x = x.floor();
        }
        a.used = BATCH;
        let mut b = Box::<Stage>::default();
        macro_rules! copy {
            ($($name:ident),+) => { $(b.$name = a.$name;)+ };
        }
        copy!(
            dx, dy, dz, ri, rj, vix, viy, viz, vjx, vjy, vjz, oix, oiy, oiz, ojx, ojy, ojz, onx, ony, onz, length, fn0, fsx, fsy, fsz, mn0, msx, msy, msz, rb, kn, ks, sigma_c, tau_c, rate0, filter,
            rated, strength
        );
        geometry_lanes(&mut a, 1e-6);
        load_lanes(&mut a, 1e-6);
        geometry(&mut b, 1e-6);
        loads(&mut b, 1e-6);
        macro_rules! same {
            ($($name:ident),+) => { $(for l in 0..BATCH { assert_eq!(a.$name[l].to_bits(), b.$name[l].to_bits(), stringify!($name)); })+ };
        }
        same!(rate1, hfsx, hfsy, hfsz, hmsx, hmsy, hmsz, fn1, fsx1, fsy1, fsz1, mn1, msx1, msy1, msz1, mode, stored, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, dist, li);
    }
}
