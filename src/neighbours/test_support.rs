//! What the pair-query tests share: a seeded uniform generator and the brute-force answer.

use crate::math::Vec3;

/// Uniform numbers in [0, 1) from a 64-bit linear congruential generator (Knuth's MMIX
/// constants), the top 53 bits: the same sequence on every machine, no dependency.
pub(crate) fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Every pair (i < j) with centre distance below r_i + r_j + skin, by testing all of them.
pub(crate) fn brute_force_pairs(pos: &[Vec3], rad: &[f64], skin: f64) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let cut = rad[i] + rad[j] + skin;
            if (pos[j] - pos[i]).norm_squared() < cut * cut {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}
