//! Static pair queries on a k-d tree (kiddo's immutable tree): which spheres of a fixed set lie
//! within reach of each other, for what is asked once of positions that do not move — bond
//! creation after packing and the packer's overlap checks. The dynamic neighbour list keeps the
//! cell grid ([`super::grid`]), which it rebuilds every few steps in a counting sort.
//!
//! The tree only proposes candidates: each sphere's query reaches `r_i + r_max + skin` (padded
//! by one part in 10⁹ so kiddo's own rounding of the distance cannot drop a pair at the edge),
//! and the pair is kept by the grid's own test, `|x_j − x_i|² < (r_i + r_j + skin)²`. So both
//! give the same pairs in the same order, bit for bit.

use crate::math::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// All pairs (i < j) with centre distance below `r_i + r_j + skin`, sorted by (i, j): the
/// contract of [`super::grid::pairs_within`].
pub fn pairs_within(pos: &[Vec3], radius: &[f64], skin: f64) -> (Vec<u32>, Vec<u32>) {
    let n = pos.len();
    if n < 2 {
        return (Vec::new(), Vec::new());
    }
    let points: Vec<[f64; 3]> = pos.iter().map(|p| [p.x, p.y, p.z]).collect();
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&points).expect("positions fit a k-d tree");
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    super::grid::sorted_pairs(n, |i, local| {
        let (p, ri) = (pos[i], radius[i]);
        let reach = (ri + rmax + skin) * (1.0 + 1e-9);
        for hit in tree.query(&points[i]).within::<SquaredEuclidean<f64>>(reach * reach).unsorted().execute() {
            let j = hit.item;
            if (j as usize) <= i {
                continue;
            }
            let cut = ri + radius[j as usize] + skin;
            if (pos[j as usize] - p).norm_squared() < cut * cut {
                local.push(j);
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same pairs as the grid and as brute force: random bimodal spheres in a flat box, and
    /// a cubic lattice whose spheres share coordinates and sit exactly at the cut-off.
    #[test]
    fn tree_pairs_match_the_grid_and_brute_force() {
        let mut rnd = crate::neighbours::test_support::uniform(987654321);
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        for _ in 0..2000 {
            pos.push(Vec3::new(rnd(), rnd(), rnd() * 0.3) * 0.05);
            rad.push(if rnd() < 0.3 { 0.002 } else { 0.001 });
        }
        let brute = crate::neighbours::test_support::brute_force_pairs;
        for skin in [0.0, 0.0004] {
            let (pi, pj) = pairs_within(&pos, &rad, skin);
            let got: Vec<(u32, u32)> = pi.iter().copied().zip(pj.iter().copied()).collect();
            assert_eq!(got, brute(&pos, &rad, skin));
            assert_eq!((pi, pj), super::super::grid::pairs_within(&pos, &rad, skin));
        }
        // Lattice: spacing 2r, so touching neighbours are exactly at r_i + r_j (not < : not
        // paired without a skin) and paired with any skin.
        let (mut lat, mut lr) = (Vec::new(), Vec::new());
        for x in 0..12 {
            for y in 0..12 {
                for z in 0..12 {
                    lat.push(Vec3::new(x as f64, y as f64, z as f64) * 0.002);
                    lr.push(0.001);
                }
            }
        }
        for skin in [0.0, 1e-6] {
            let got = pairs_within(&lat, &lr, skin);
            assert_eq!(got, super::super::grid::pairs_within(&lat, &lr, skin));
            assert_eq!(got.0.len(), brute(&lat, &lr, skin).len());
        }
        assert_eq!(pairs_within(&lat, &lr, 1e-6).0.len(), 3 * 12 * 12 * 11);
    }
}
