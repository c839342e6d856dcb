//! The pair pass's touching pairs, a batch at a time: the Hertz–Mindlin contact of
//! [`super::forces`]' `pair_contact` (geometry, history rotation and twist, law, torques)
//! over struct-of-arrays lanes.
//!
//! One contact evaluated alone costs ≈ 470 instructions and a chain of roots and divisions
//! (distance, normal, √(R*δ), √(Sn m*)). A batch gathers up to [`BATCH`] touching pairs into
//! one array per quantity ([`Stage`]), runs the arithmetic as two straight loops over the
//! lanes, which the compiler turns into vector code (AVX2 where the machine has it, checked at
//! run time; SSE2 otherwise), and scatters the loads back. Branches are selects: both sides
//! are computed, each lane keeps its own. Every lane performs the scalar code's IEEE
//! operations in the scalar code's order (no fused multiply–add, no reassociation), so the
//! results are bit-for-bit those of `pair_contact` at any vector width — asserted by the test
//! below over sticking, sliding, fresh, twisting and fast-spinning contacts — and which pairs
//! take this path changes no result. Pairs it does not cover go to `pair_contact`: other laws,
//! rolling resistance, newborn progeny (an overlap offset).
//!
//! Equations: Hertz (1882), Mindlin (1949), damping after Tsuji et al. (1992), as in
//! `contact/hertz_mindlin.rs` (DESIGN §4.1).

use super::forces::PairLoad;
use crate::contact::hertz_mindlin::SQRT_5_6;
use crate::contact::{ContactModel, ContactState, HertzMindlin};
use crate::math::Vec3;
use crate::particles::Particles;

/// Lanes of one batch (the stage's arrays stay in L1: 70 arrays × 32 × 8 B = 18 kB).
pub(super) const BATCH: usize = 32;

/// A touching pair waiting for its load: its index in the block's pair list, its ends and
/// (for a pair reaching a later block) its crossing slot.
#[derive(Clone, Copy, Debug)]
pub(super) struct Touching {
    pub q: u32,
    pub i: u32,
    pub j: u32,
    pub slot: u32,
}

/// No crossing slot.
pub(super) const NO_SLOT: u32 = u32::MAX;

crate::lanes::stage! {
    /// One array per quantity, one lane per pair of the batch; `item` is the pair's contact
    /// state index in the block.
    pub(super) struct Stage[BATCH] {
        /// Inputs: centre distance vector (j − i), radii, masses, velocities, spins.
        dx, dy, dz, ri, rj, mi, mj, vix, viy, viz, vjx, vjy, vjz, oix, oiy, oiz, ojx, ojy, ojz;
        /// Inputs: the stored spring δt and previous St; 1 for a contact new this step.
        tx, ty, tz, st_prev, fresh;
        /// Inputs: the law's E*, G*, β, μ, √(St/Sn).
        e_star, g_star, beta, friction, t_over_n;
        /// Between the loops: normal, overlap, contact arms, R*, m*, approach speed, tangential
        /// velocity, the spring turned into the new plane, twist angle and its sine and cosine.
        nx, ny, nz, overlap, ai, aj, eff_radius, eff_mass, vn, tvx, tvy, tvz, rx, ry, rz, theta, sin, cos;
        /// Outputs: force on i, torques, energies, the position-based normal force, the new
        /// spring and St.
        fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, elastic, dissipated, dissipated_t, stiffness_work, impact, f_elastic, sx, sy, sz, stiffness;
    }
}

/// The loads of one set of pending pairs: batched lanes in the stage, the others computed one
/// by one; `source[k]` says where pending pair k's load is.
pub(super) struct Evaluated {
    stage: Box<Stage>,
    scalar: Vec<Option<PairLoad>>,
    source: Vec<u32>,
}

/// Marks a `source` entry that indexes `scalar`.
const SCALAR: u32 = 1 << 31;

impl Default for Evaluated {
    fn default() -> Self {
        Evaluated { stage: Box::default(), scalar: Vec::new(), source: Vec::with_capacity(BATCH) }
    }
}

crate::lanes::pooled!(Evaluated);

impl Evaluated {
    /// The load of pending pair `k`; `None` where a newborn pair's offset leaves no overlap.
    #[inline(always)]
    pub(super) fn load(&self, k: usize) -> Option<PairLoad> {
        let src = self.source[k];
        if src & SCALAR != 0 {
            return self.scalar[(src & !SCALAR) as usize];
        }
        let (s, l) = (&*self.stage, src as usize);
        assert!(l < BATCH);
        let n = Vec3::new(s.nx[l], s.ny[l], s.nz[l]);
        Some(PairLoad {
            force: Vec3::new(s.fx[l], s.fy[l], s.fz[l]),
            torque_i: Vec3::new(s.tix[l], s.tiy[l], s.tiz[l]),
            torque_j: Vec3::new(s.tjx[l], s.tjy[l], s.tjz[l]),
            elastic: s.elastic[l],
            dissipated: s.dissipated[l],
            dissipated_tangential: s.dissipated_t[l],
            stiffness_work: s.stiffness_work[l],
            impact: s.impact[l],
            conservative: -n * s.f_elastic[l],
        })
    }
}

/// Per material pair, the law when the lanes can take its contacts (Hertz–Mindlin without
/// rolling resistance).
pub(super) fn lane_laws(models: &[ContactModel]) -> Vec<Option<&HertzMindlin>> {
    models
        .iter()
        .map(|m| match m {
            ContactModel::HertzMindlin(law) if !(law.rolling_friction > 0.0) => Some(law),
            _ => None,
        })
        .collect()
}

/// Evaluates `pending` (touching pairs, in pair order, at most [`BATCH`]): Hertz–Mindlin
/// pairs without rolling resistance or newborn ends in the stage's lanes, the rest one by one;
/// their loads are read back with [`Evaluated::load`].
#[allow(clippy::too_many_arguments)]
pub(super) fn evaluate(
    p: &Particles,
    models: &[ContactModel],
    lane_laws: &[Option<&HertzMindlin>],
    n_mat: usize,
    pending: &[Touching],
    states: &mut [ContactState],
    dt: f64,
    newborn: &std::ops::Range<usize>,
    out: &mut Evaluated,
) {
    assert!(pending.len() <= BATCH, "at most one batch of pending pairs");
    out.scalar.clear();
    out.source.clear();
    let stage = &mut *out.stage;
    stage.used = 0;
    // One length for every particle array, so that one check per pair covers the gathers.
    let np = p.len();
    let (pos, vel, omega, radius, mass) = (&p.pos[..np], &p.vel[..np], &p.omega[..np], &p.radius[..np], &p.mass[..np]);
    let no_newborn = newborn.is_empty();
    for t in pending {
        let (i, j) = (t.i as usize, t.j as usize);
        let state = &mut states[t.q as usize];
        match lane_laws[p.material[i] as usize * n_mat + p.material[j] as usize] {
            Some(law) if !(state.offset > 0.0) && (no_newborn || !(newborn.contains(&i) || newborn.contains(&j))) => {
                let l = stage.used;
                assert!(l < BATCH && i < np && j < np);
                let d = pos[j] - pos[i];
                put3(&mut stage.dx, &mut stage.dy, &mut stage.dz, l, d);
                stage.ri[l] = radius[i];
                stage.rj[l] = radius[j];
                stage.mi[l] = mass[i];
                stage.mj[l] = mass[j];
                put3(&mut stage.vix, &mut stage.viy, &mut stage.viz, l, vel[i]);
                put3(&mut stage.vjx, &mut stage.vjy, &mut stage.vjz, l, vel[j]);
                put3(&mut stage.oix, &mut stage.oiy, &mut stage.oiz, l, omega[i]);
                put3(&mut stage.ojx, &mut stage.ojy, &mut stage.ojz, l, omega[j]);
                put3(&mut stage.tx, &mut stage.ty, &mut stage.tz, l, state.tangential);
                stage.st_prev[l] = state.overlap;
                stage.fresh[l] = if dt > 0.0 && state.is_untouched() { 1.0 } else { 0.0 };
                stage.e_star[l] = law.eff_youngs;
                stage.g_star[l] = law.eff_shear;
                stage.beta[l] = law.beta;
                stage.friction[l] = law.friction;
                stage.t_over_n[l] = law.tangential_over_normal;
                stage.item[l] = t.q as usize;
                stage.used += 1;
                out.source.push(l as u32);
            }
            _ => {
                out.source.push(SCALAR | out.scalar.len() as u32);
                out.scalar.push(super::forces::pair_contact(p, models, n_mat, i, j, state, dt, newborn));
            }
        }
    }
    if stage.used > 0 {
        run(stage, states, dt);
    }
}

#[inline(always)]
fn put3(x: &mut [f64; BATCH], y: &mut [f64; BATCH], z: &mut [f64; BATCH], l: usize, v: Vec3) {
    x[l] = v.x;
    y[l] = v.y;
    z[l] = v.z;
}

/// Evaluates the staged lanes and writes their contact states back.
fn run(s: &mut Stage, states: &mut [ContactState], dt: f64) {
    s.pad();
    vector_width_dispatch(s, dt);
    for l in 0..s.used {
        let st = &mut states[s.item[l]];
        st.tangential = Vec3::new(s.sx[l], s.sy[l], s.sz[l]);
        st.overlap = s.stiffness[l];
    }
}

crate::lanes::widest!(vector_width_dispatch = lanes(s: &mut Stage, dt: f64));

/// `pair_contact`'s arithmetic for every lane (Hertz–Mindlin, no rolling resistance, no
/// offset), in two vectorisable loops around the twist's sine and cosine.
#[inline(always)]
fn lanes(s: &mut Stage, dt: f64) {
    // Geometry and ContactState::rotate_into_plane.
    for l in 0..BATCH {
        let (dx, dy, dz) = (s.dx[l], s.dy[l], s.dz[l]);
        let dist2 = dx * dx + dy * dy + dz * dz;
        let (ri, rj) = (s.ri[l], s.rj[l]);
        let sum = ri + rj;
        let dist = dist2.sqrt();
        let inv_d = 1.0 / dist;
        let (nx, ny, nz) = (dx * inv_d, dy * inv_d, dz * inv_d);
        let overlap = sum - dist;
        let ai = ri - 0.5 * overlap;
        let aj = rj - 0.5 * overlap;
        let (oix, oiy, oiz) = (s.oix[l], s.oiy[l], s.oiz[l]);
        let (ojx, ojy, ojz) = (s.ojx[l], s.ojy[l], s.ojz[l]);
        let (ax, ay, az) = (nx * ai, ny * ai, nz * ai);
        let vcix = s.vix[l] + (oiy * az - oiz * ay);
        let vciy = s.viy[l] + (oiz * ax - oix * az);
        let vciz = s.viz[l] + (oix * ay - oiy * ax);
        let (bx, by, bz) = (nx * aj, ny * aj, nz * aj);
        let vcjx = s.vjx[l] - (ojy * bz - ojz * by);
        let vcjy = s.vjy[l] - (ojz * bx - ojx * bz);
        let vcjz = s.vjz[l] - (ojx * by - ojy * bx);
        let (vrx, vry, vrz) = (vcix - vcjx, vciy - vcjy, vciz - vcjz);
        let vn = vrx * nx + vry * ny + vrz * nz;
        let (mi, mj) = (s.mi[l], s.mj[l]);
        let inv = 1.0 / (sum * (mi + mj));
        s.eff_radius[l] = ri * rj * (mi + mj) * inv;
        s.eff_mass[l] = mi * mj * sum * inv;
        s.tvx[l] = vrx - nx * vn;
        s.tvy[l] = vry - ny * vn;
        s.tvz[l] = vrz - nz * vn;
        let (tx, ty, tz) = (s.tx[l], s.ty[l], s.tz[l]);
        let mag2 = tx * tx + ty * ty + tz * tz;
        let inv_mag2 = 1.0 / mag2;
        let along = nx * tx + ny * ty + nz * tz;
        let (px, py, pz) = (tx - nx * along, ty - ny * along, tz - nz * along);
        let a = along * along * inv_mag2;
        let series = 1.0 + a * (0.5 + a * (0.375 + a * (0.3125 + a * 0.2734375)));
        let p2 = px * px + py * py + pz * pz;
        let root = (mag2 / p2).sqrt();
        let (keep, small, nonzero) = (mag2 == 0.0, a <= 1e-4, p2 > 0.0);
        let rotate = |t: f64, p: f64| {
            if keep {
                t
            } else if small {
                p * series
            } else if nonzero {
                p * root
            } else {
                0.0
            }
        };
        s.rx[l] = rotate(tx, px);
        s.ry[l] = rotate(ty, py);
        s.rz[l] = rotate(tz, pz);
        s.theta[l] = ((oix + ojx) * 0.5 * nx + (oiy + ojy) * 0.5 * ny + (oiz + ojz) * 0.5 * nz) * dt;
        (s.nx[l], s.ny[l], s.nz[l]) = (nx, ny, nz);
        (s.overlap[l], s.ai[l], s.aj[l], s.vn[l]) = (overlap, ai, aj, vn);
        // math::sin_cos_small's series; larger angles are patched below.
        let theta = s.theta[l];
        let t2 = theta * theta;
        s.sin[l] = theta * (1.0 - t2 / 6.0);
        s.cos[l] = 1.0 - 0.5 * t2 * (1.0 - t2 / 12.0);
    }
    for l in 0..BATCH {
        if !(s.theta[l].abs() < 1e-2) {
            (s.sin[l], s.cos[l]) = s.theta[l].sin_cos();
        }
    }
    // ContactState::twist_with, HertzMindlin::compute with tangential_spring, coulomb_limit
    // and tangential_loss, then pair_contact's torques and impact energy.
    for l in 0..BATCH {
        let (nx, ny, nz) = (s.nx[l], s.ny[l], s.nz[l]);
        let (rx, ry, rz) = (s.rx[l], s.ry[l], s.rz[l]);
        let (sin, cos) = (s.sin[l], s.cos[l]);
        let keep = s.theta[l] == 0.0 || rx * rx + ry * ry + rz * rz == 0.0;
        let twist = |r: f64, cross: f64| if keep { r } else { r * cos + cross * sin };
        let tx = twist(rx, ny * rz - nz * ry);
        let ty = twist(ry, nz * rx - nx * rz);
        let tz = twist(rz, nx * ry - ny * rx);
        let (overlap, vn, eff_mass) = (s.overlap[l], s.vn[l], s.eff_mass[l]);
        let root = (s.eff_radius[l] * overlap).sqrt();
        let sn = 2.0 * s.e_star[l] * root;
        let f_elastic = 2.0 / 3.0 * sn * overlap;
        let cn = -2.0 * SQRT_5_6 * s.beta[l] * (sn * eff_mass).sqrt();
        let f_normal = f_elastic + cn * vn;
        let stiffness = 8.0 * s.g_star[l] * root;
        let ct = cn * s.t_over_n[l];
        let old2 = tx * tx + ty * ty + tz * tz;
        s.stiffness_work[l] = 0.5 * (stiffness - s.st_prev[l]) * old2;
        let (tvx, tvy, tvz) = (s.tvx[l], s.tvy[l], s.tvz[l]);
        let (ux, uy, uz) = (tx + tvx * dt, ty + tvy * dt, tz + tvz * dt);
        let (gx, gy, gz) = (-ux * stiffness - tvx * ct, -uy * stiffness - tvy * ct, -uz * stiffness - tvz * ct);
        let limit = s.friction[l] * f_normal.max(0.0);
        let g2 = gx * gx + gy * gy + gz * gz;
        let sticks = g2 <= limit * limit;
        let scale = limit / g2.sqrt();
        let back = -1.0 / stiffness;
        let (ftx, fty, ftz) = if sticks { (gx, gy, gz) } else { (gx * scale, gy * scale, gz * scale) };
        let (sx, sy, sz) = if sticks { (ux, uy, uz) } else { (ftx * back, fty * back, ftz * back) };
        let new2 = sx * sx + sy * sy + sz * sz;
        let t_loss = -(ftx * tvx + fty * tvy + ftz * tvz) * dt - 0.5 * stiffness * (new2 - old2);
        let spring_energy = 0.5 * stiffness * new2;
        let normal_loss = cn * vn * vn * dt;
        let (fx, fy, fz) = (-nx * f_normal + ftx, -ny * f_normal + fty, -nz * f_normal + ftz);
        s.elastic[l] = 0.4 * f_elastic * overlap + spring_energy;
        s.dissipated[l] = normal_loss + t_loss;
        s.dissipated_t[l] = t_loss;
        let (cx, cy, cz) = (ny * fz - nz * fy, nz * fx - nx * fz, nx * fy - ny * fx);
        let (ai, aj) = (s.ai[l], s.aj[l]);
        (s.tix[l], s.tiy[l], s.tiz[l]) = (cx * ai, cy * ai, cz * ai);
        (s.tjx[l], s.tjy[l], s.tjz[l]) = (cx * aj, cy * aj, cz * aj);
        s.impact[l] = if s.fresh[l] != 0.0 { 0.5 * eff_mass * vn * vn } else { 0.0 };
        (s.fx[l], s.fy[l], s.fz[l]) = (fx, fy, fz);
        (s.sx[l], s.sy[l], s.sz[l]) = (sx, sy, sz);
        s.f_elastic[l] = f_elastic;
        s.stiffness[l] = stiffness;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Random touching pairs of every kind the lanes take: fresh and loaded springs, sticking
    /// and sliding, spins slow (series twist) and fast (sin_cos), a stored spring along the
    /// new normal (the root branch of the rotation), two laws in one batch.
    #[test]
    fn batched_lanes_give_pair_contacts_results_bit_for_bit() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let n = 64;
        let mut p = Particles::default();
        for k in 0..n {
            let r = rng.random_range(0.4e-3..1.2e-3);
            let pos = Vec3::new((k % 8) as f64 * 2e-3, (k / 8) as f64 * 2e-3, 0.0);
            p.push(pos, Vec3::zeros(), r, 2650.0, (k % 2) as u16, crate::particles::NO_CLUSTER);
        }
        let hm = |e: f64, mu: f64| ContactModel::HertzMindlin(crate::contact::HertzMindlin::new(e, e / 2.6, 0.5, mu, 0.0));
        let models = vec![hm(5e7, 0.5), hm(3e7, 0.3), hm(3e7, 0.3), hm(7e9, 0.7)];
        let dt = 1e-6;
        let (mut slid, mut stuck) = (0, 0);
        let mut out = Evaluated::default();
        for trial in 0..400 {
            let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
            if i == j {
                continue;
            }
            let dir = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)).normalize();
            let sum = p.radius[i] + p.radius[j];
            p.pos[j] = p.pos[i] + dir * sum * rng.random_range(0.97..0.9999);
            for k in [i, j] {
                p.vel[k] = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                let spin = if trial % 5 == 0 { 3e4 } else { 50.0 };
                p.omega[k] = Vec3::new(rng.random_range(-spin..spin), rng.random_range(-spin..spin), rng.random_range(-spin..spin));
            }
            let mut state = ContactState::default();
            match trial % 4 {
                0 => {}
                1 => state.tangential = Vec3::new(rng.random_range(-1e-6..1e-6), rng.random_range(-1e-6..1e-6), rng.random_range(-1e-6..1e-6)),
                2 => state.tangential = dir * 1e-5 + dir.cross(&Vec3::x()) * 1e-6,
                _ => state.tangential = dir.cross(&Vec3::z()) * 3e-4,
            }
            state.overlap = rng.random_range(0.0..1e4);
            let mut scalar = state;
            let expected = crate::scene::forces::pair_contact(&p, &models, 2, i, j, &mut scalar, dt, &(0..0)).unwrap();
            let f_normal = -expected.force.dot(&dir);
            let mu = if p.material[i] + p.material[j] == 0 {
                0.5
            } else if p.material[i] + p.material[j] == 1 {
                0.3
            } else {
                0.7
            };
            if (expected.force + dir * f_normal).norm() >= 0.999 * mu * f_normal {
                slid += 1
            } else {
                stuck += 1
            }
            let pending =
                [Touching { q: 0, i: i as u32, j: j as u32, slot: NO_SLOT }, Touching { q: 1, i: j as u32, j: i as u32, slot: NO_SLOT }, Touching { q: 2, i: i as u32, j: j as u32, slot: NO_SLOT }];
            let mut st = vec![state, ContactState::default(), state];
            evaluate(&p, &models, &lane_laws(&models), 2, &pending, &mut st, dt, &(0..0), &mut out);
            let got: Vec<PairLoad> = (0..3).map(|k| out.load(k).unwrap()).collect();
            let bits = |v: Vec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
            for l in [0, 2] {
                assert_eq!(bits(got[l].force), bits(expected.force), "trial {trial} lane {l}");
                assert_eq!(bits(got[l].torque_i), bits(expected.torque_i));
                assert_eq!(bits(got[l].torque_j), bits(expected.torque_j));
                assert_eq!(bits(got[l].conservative), bits(expected.conservative));
                for (a, b) in [(got[l].elastic, expected.elastic), (got[l].dissipated, expected.dissipated), (got[l].stiffness_work, expected.stiffness_work), (got[l].impact, expected.impact)] {
                    assert_eq!(a.to_bits(), b.to_bits(), "trial {trial} lane {l}");
                }
                assert_eq!(bits(st[l].tangential), bits(scalar.tangential));
                assert_eq!(st[l].overlap.to_bits(), scalar.overlap.to_bits());
            }
            // The reversed pair in lane 1 is its own contact: the same normal force magnitude.
            let mut rev = ContactState::default();
            let expected_rev = crate::scene::forces::pair_contact(&p, &models, 2, j, i, &mut rev, dt, &(0..0)).unwrap();
            assert_eq!(bits(got[1].force), bits(expected_rev.force));
            assert_eq!(bits(st[1].tangential), bits(rev.tangential));
        }
        assert!(slid > 50 && stuck > 50, "both Coulomb branches covered: {slid} sliding, {stuck} sticking");
    }

    /// The portable (SSE2) loops and the machine's widest give the same bits.
    #[test]
    fn every_vector_width_rounds_alike() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let mut a = Box::<Stage>::default();
        macro_rules! fill {
            ($($name:ident: $lo:expr, $hi:expr;)+) => { $(for x in a.$name.iter_mut() { *x = rng.random_range($lo..$hi); })+ };
        }
        fill! {
            dx: -1e-3, 1e-3; dy: -1e-3, 1e-3; dz: 0.8e-3, 1e-3; ri: 0.5e-3, 0.6e-3; rj: 0.5e-3, 0.6e-3;
            mi: 1e-6, 2e-6; mj: 1e-6, 2e-6; vix: -1.0, 1.0; viy: -1.0, 1.0; viz: -1.0, 1.0; vjx: -1.0, 1.0; vjy: -1.0, 1.0; vjz: -1.0, 1.0;
            oix: -3e4, 3e4; oiy: -3e4, 3e4; oiz: -3e4, 3e4; ojx: -100.0, 100.0; ojy: -100.0, 100.0; ojz: -100.0, 100.0;
            tx: -1e-5, 1e-5; ty: -1e-5, 1e-5; tz: -1e-5, 1e-5; st_prev: 0.0, 1e4; fresh: 0.0, 1.0;
            e_star: 1e7, 1e10; g_star: 1e7, 1e10; beta: -0.5, -0.1; friction: 0.1, 0.9; t_over_n: 0.5, 1.5;
        }
        let mut b = Box::<Stage>::default();
        macro_rules! copy {
            ($($name:ident),+) => { $(b.$name = a.$name;)+ };
        }
        copy!(dx, dy, dz, ri, rj, mi, mj, vix, viy, viz, vjx, vjy, vjz, oix, oiy, oiz, ojx, ojy, ojz, tx, ty, tz, st_prev, fresh, e_star, g_star, beta, friction, t_over_n);
        lanes(&mut a, 1e-6);
        vector_width_dispatch(&mut b, 1e-6);
        macro_rules! same {
            // Bit for bit; a lane the random fill left without overlap is NaN either way (the
            // sign of a NaN may differ between widths).
            ($($name:ident),+) => { $(for l in 0..BATCH { assert!(a.$name[l].to_bits() == b.$name[l].to_bits() || (a.$name[l].is_nan() && b.$name[l].is_nan()), "{} lane {l}: {} vs {}", stringify!($name), a.$name[l], b.$name[l]); })+ };
        }
        same!(fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, elastic, dissipated, dissipated_t, stiffness_work, impact, f_elastic, sx, sy, sz, stiffness);
    }
}
