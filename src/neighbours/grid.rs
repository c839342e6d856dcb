//! Cell grid for the broad phase: a counting sort of the spheres into cubic cells of side
//! 2·r_max + skin, where r_max is the largest radius of the *ordinary* spheres. A few spheres
//! far larger than the rest (choke balls, a feed's boulders among its fines, a crusher's
//! unbroken rocks among their progeny) would otherwise size every cell: one 9 mm ball among
//! 0.5 mm fraction spheres makes cells of 18 mm, each holding thousands of spheres, and the
//! build turns quadratic. Those spheres are set apart ([`split_radius`]): each scans the cells
//! its own reach covers, and they are paired among themselves by the same search over their
//! subset (which may set its own largest apart in turn). The pairs are the
//! same set, tested by the same expression in the same (lower index first) order, so the list
//! — and every result — is identical to a single grid's.

use crate::math::Vec3;
use rayon::prelude::*;

/// Radius above which a sphere is searched apart from the grid: twice the median radius.
/// Bimodal fraction spheres (ratio ≈ 1.7) and narrow feeds stay in one grid; a sphere more
/// than twice the median is rare enough in the sets bpm builds (feeds, beds, chambers) that
/// scanning its own block of cells costs less than enlarging every cell for it.
pub fn split_radius(radius: &[f64]) -> f64 {
    let mut r: Vec<f64> = radius.to_vec();
    let mid = r.len() / 2;
    let (_, median, _) = r.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    2.0 * *median
}

/// All pairs (i < j) with centre distance below `r_i + r_j + skin`, sorted by (i, j).
pub fn pairs_within(pos: &[Vec3], radius: &[f64], skin: f64) -> (Vec<u32>, Vec<u32>) {
    let n = pos.len();
    if n < 2 {
        return (Vec::new(), Vec::new());
    }
    let rmax_all = radius.iter().cloned().fold(0.0, f64::max);
    let cut_radius = split_radius(radius);
    // Spheres set apart (ascending index) and whether each sphere is one of them.
    let large: Vec<u32> = if cut_radius > 0.0 && rmax_all > cut_radius { (0..n as u32).filter(|&i| radius[i as usize] > cut_radius).collect() } else { Vec::new() };
    let mut is_large = vec![false; if large.is_empty() { 0 } else { n }];
    for &l in &large {
        is_large[l as usize] = true;
    }
    let apart = |i: usize| !is_large.is_empty() && is_large[i];
    let rmax = if large.is_empty() { rmax_all } else { (0..n).filter(|&i| !apart(i)).map(|i| radius[i]).fold(0.0, f64::max) };
    // The one test every pair passes through, always from its lower index.
    let near = |i: usize, j: usize| {
        let cut = radius[i] + radius[j] + skin;
        (pos[j] - pos[i]).norm_squared() < cut * cut
    };
    let mut cell = (2.0 * rmax + skin).max(1e-12);
    let max_cells = (MAX_CELLS_PER_SPHERE * n + 64) as f64;
    let cells_for = |extent: Vec3, cell: f64| (extent / cell).iter().map(|e| e.floor() + 1.0).product::<f64>();
    let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    for p in pos {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    if cells_for(hi - lo, cell) > max_cells {
        (lo, hi) = trimmed_box(pos);
    }
    let extent = hi - lo;
    // Bound the number of cells (a sparse set must not blow up the grid).
    while cells_for(extent, cell) > max_cells {
        cell *= 1.25;
    }
    let dims = [0, 1, 2].map(|k| (extent[k] / cell).floor() as usize + 1);
    let cell_of = |p: &Vec3| -> [usize; 3] { [0, 1, 2].map(|k| (((p[k] - lo[k]) / cell) as usize).min(dims[k] - 1)) };
    let flat = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
    let ncell = dims[0] * dims[1] * dims[2];
    // Only the ordinary spheres go into the cells.
    const NONE: u32 = u32::MAX;
    let keys: Vec<u32> = (0..n).into_par_iter().map(|i| if apart(i) { NONE } else { flat(cell_of(&pos[i])) as u32 }).collect();
    let start = offsets(keys.iter().copied().filter(|&k| k != NONE), ncell);
    let mut cursor = start.clone();
    let mut sorted = vec![0u32; start[ncell] as usize];
    for (i, &k) in keys.iter().enumerate() {
        if k != NONE {
            sorted[cursor[k as usize] as usize] = i as u32;
            cursor[k as usize] += 1;
        }
    }
    // Every sphere set apart scans the cells within its reach r_l + r_max + skin: its partners
    // among the ordinary spheres, as (partner, large) where the partner has the lower index
    // (kept for that partner's list, sorted by it), and as the large sphere's own list otherwise.
    let scans: Vec<Vec<u32>> = large
        .par_iter()
        .map(|&l| {
            let l = l as usize;
            let reach = radius[l] + rmax + skin;
            let (a, b) = (cell_of(&(pos[l] - Vec3::repeat(reach))), cell_of(&(pos[l] + Vec3::repeat(reach))));
            let mut found = Vec::new();
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    // A row's cells a[0]..=b[0] are consecutive in the sort (the order of
                    // `found` does not matter: it is filtered and sorted below).
                    let row = flat([0, y, z]);
                    for &j in &sorted[start[row + a[0]] as usize..start[row + b[0] + 1] as usize] {
                        let j = j as usize;
                        if if j < l { near(j, l) } else { near(l, j) } {
                            found.push(j as u32);
                        }
                    }
                }
            }
            found
        })
        .collect();
    // Ordinary sphere i → the large spheres above it that it touches (CSR over i).
    let mut below: Vec<(u32, u32)> = Vec::new();
    for (s, &l) in scans.iter().zip(&large) {
        below.extend(s.iter().filter(|&&j| j < l).map(|&j| (j, l)));
    }
    below.sort_unstable();
    let below_start = if large.is_empty() { Vec::new() } else { offsets(below.iter().map(|b| b.0), n) };
    let large_rank = |l: usize| large.binary_search(&(l as u32)).expect("a sphere set apart");
    // Pairs among the spheres set apart: the same search over that subset (which may set its
    // own largest apart in turn); `large` is ascending, so lower-first order is kept.
    let (ll_i, ll_j) = if large.len() < 2 {
        (Vec::new(), Vec::new())
    } else {
        let sub_pos: Vec<Vec3> = large.iter().map(|&l| pos[l as usize]).collect();
        let sub_rad: Vec<f64> = large.iter().map(|&l| radius[l as usize]).collect();
        pairs_within(&sub_pos, &sub_rad, skin)
    };
    let ll_start = offsets(ll_i.iter().copied(), large.len());

    sorted_pairs(n, |i, local| {
        if apart(i) {
            let k = large_rank(i);
            local.extend(scans[k].iter().filter(|&&j| j as usize > i));
            local.extend(ll_j[ll_start[k] as usize..ll_start[k + 1] as usize].iter().map(|&b| large[b as usize]));
            return;
        }
        let p = pos[i];
        let ci = cell_of(&p);
        // The three cells of a row along x are consecutive in the sort: one run of candidates
        // per (y, z) row (their order does not matter, `local` is sorted).
        let (x0, x1) = (ci[0].saturating_sub(1), (ci[0] + 1).min(dims[0] - 1));
        for z in ci[2].saturating_sub(1)..=(ci[2] + 1).min(dims[2] - 1) {
            for y in ci[1].saturating_sub(1)..=(ci[1] + 1).min(dims[1] - 1) {
                let row = flat([0, y, z]);
                for &j in &sorted[start[row + x0] as usize..start[row + x1 + 1] as usize] {
                    if (j as usize) > i && near(i, j as usize) {
                        local.push(j);
                    }
                }
            }
        }
        if !below_start.is_empty() {
            local.extend(below[below_start[i] as usize..below_start[i + 1] as usize].iter().map(|&(_, l)| l));
        }
    })
}

/// Cells the grid may have per sphere (beyond which the cells grow): a dense bed needs about
/// one, a crusher's 40° wedge with its hopper column about nine. The two u32 arrays over the
/// cells cost 8 B each, only while the list is built.
const MAX_CELLS_PER_SPHERE: usize = 16;

/// The box the cells cover when the whole set's box would need too many: per axis, from the
/// ⌊n/1000⌋-th lowest to the ⌊n/1000⌋-th highest coordinate, so that a sphere that flew off
/// (a fragment out of a crusher, a bounce out of a box) does not stretch the cells of all the
/// others. The spheres outside are clamped into the boundary cells; clamping moves no two
/// spheres' cells further apart than one, so every pair within reach is still found (among
/// more candidates in those cells), and the list is the same.
fn trimmed_box(pos: &[Vec3]) -> (Vec3, Vec3) {
    let n = pos.len();
    let k = n / 1000;
    let mut lo = Vec3::zeros();
    let mut hi = Vec3::zeros();
    let mut c: Vec<f64> = Vec::with_capacity(n);
    for axis in 0..3 {
        c.clear();
        c.extend(pos.iter().map(|p| p[axis]));
        lo[axis] = *c.select_nth_unstable_by(k, f64::total_cmp).1;
        hi[axis] = *c.select_nth_unstable_by(n - 1 - k, f64::total_cmp).1;
    }
    (lo, hi)
}

/// Compressed-row offsets of `keys` over `0..n`: entry k is the number of keys below k, so the
/// items with key k sit at `offsets[k]..offsets[k + 1]` of a list sorted by key.
fn offsets(keys: impl Iterator<Item = u32>, n: usize) -> Vec<u32> {
    let mut start = vec![0u32; n + 1];
    for k in keys {
        start[k as usize + 1] += 1;
    }
    for c in 0..n {
        start[c + 1] += start[c];
    }
    start
}

/// The pairs (i, j) that `partners(i, list)` puts into `list` for every i (each j > i, in any
/// order), sorted by (i, j): chunks of 1024 spheres in parallel, concatenated in order.
pub(super) fn sorted_pairs(n: usize, partners: impl Fn(usize, &mut Vec<u32>) + Sync) -> (Vec<u32>, Vec<u32>) {
    const CHUNK: usize = 1024;
    let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let (mut pi, mut pj) = (Vec::new(), Vec::new());
            let mut local: Vec<u32> = Vec::with_capacity(32);
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                local.clear();
                partners(i, &mut local);
                local.sort_unstable();
                pi.extend(std::iter::repeat_n(i as u32, local.len()));
                pj.extend_from_slice(&local);
            }
            (pi, pj)
        })
        .collect();
    let total: usize = chunks.iter().map(|c| c.0.len()).sum();
    let (mut pi, mut pj) = (Vec::with_capacity(total), Vec::with_capacity(total));
    for (a, b) in chunks {
        pi.extend_from_slice(&a);
        pj.extend_from_slice(&b);
    }
    (pi, pj)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::test_support::{brute_force_pairs as brute_force, uniform};

    #[test]
    fn grid_pairs_match_brute_force() {
        let mut pos = Vec::new();
        let mut rad = Vec::new();
        let mut rnd = uniform(12345);
        for _ in 0..500 {
            pos.push(Vec3::new(rnd(), rnd(), rnd() * 0.3) * 0.05);
            rad.push(0.001 + 0.001 * rnd());
        }
        let skin = 0.0004;
        let (pi, pj) = pairs_within(&pos, &rad, skin);
        let got: Vec<(u32, u32)> = pi.into_iter().zip(pj).collect();
        assert_eq!(got, brute_force(&pos, &rad, skin));
    }

    /// A few spheres far off (flown out of a chamber, some of them near each other, one far
    /// below) leave the cells at the bulk's size, and the list is the brute-force one.
    #[test]
    fn spheres_far_off_are_clamped_into_the_boundary_cells() {
        let mut rnd = uniform(4242);
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        for _ in 0..4000 {
            pos.push(Vec3::new(rnd(), rnd(), rnd()) * 0.03);
            rad.push(0.0005 + 0.0002 * rnd());
        }
        for (k, far) in [Vec3::new(0.3, 0.01, 0.01), Vec3::new(0.3008, 0.0102, 0.0101), Vec3::new(0.01, -0.5, 0.02), Vec3::new(0.0305, 0.015, 0.015)].into_iter().enumerate() {
            pos.insert(37 * k + 5, far);
            rad.insert(37 * k + 5, 0.0006);
        }
        let skin = 0.0001;
        let (lo, hi) = trimmed_box(&pos);
        assert!(hi.x < 0.031 && lo.y > -0.001, "the far spheres lie outside the trimmed box: {lo:?} {hi:?}");
        let (pi, pj) = pairs_within(&pos, &rad, skin);
        let got: Vec<(u32, u32)> = pi.into_iter().zip(pj).collect();
        let brute = brute_force(&pos, &rad, skin);
        assert!(brute.contains(&(5, 42)), "the two far spheres touch each other");
        assert_eq!(got, brute);
    }

    /// Spheres far larger than the rest (set apart from the grid, at any index, some touching
    /// each other, some in nested size classes) give exactly the single grid's pairs.
    #[test]
    fn mixed_sizes_give_the_brute_force_pairs() {
        let mut rnd = uniform(777);
        // (a) fines with a few boulders and a middle class: the boulders reach across many cells.
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        for k in 0..3000 {
            pos.push(Vec3::new(rnd(), rnd(), rnd()) * 0.1);
            rad.push(match k % 300 {
                7 => 0.012 + 0.01 * rnd(),
                11 | 150 => 0.004 + 0.002 * rnd(),
                _ => 0.001 + 0.0005 * rnd(),
            });
        }
        let skin = 0.0003;
        assert!(split_radius(&rad) < 0.004, "the boulders and the middle class are set apart");
        let (pi, pj) = pairs_within(&pos, &rad, skin);
        let got: Vec<(u32, u32)> = pi.into_iter().zip(pj).collect();
        let brute = brute_force(&pos, &rad, skin);
        assert!(brute.iter().any(|&(i, j)| rad[i as usize] > 0.01 && rad[j as usize] > 0.01), "two boulders touch");
        assert_eq!(got, brute);
        // (b) half the spheres three times the size of the other half: half the set apart, and
        // that half's own search over it.
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        for k in 0..1500 {
            pos.push(Vec3::new(rnd(), rnd(), rnd()) * 0.06);
            rad.push(if k % 2 == 0 { 0.001 } else { 0.003 } * (1.0 + 0.05 * rnd()));
        }
        let (pi, pj) = pairs_within(&pos, &rad, skin);
        let got: Vec<(u32, u32)> = pi.into_iter().zip(pj).collect();
        assert_eq!(got, brute_force(&pos, &rad, skin));
    }
}
