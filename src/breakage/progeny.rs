//! Progeny of a replacement: fragment sizes from the passing curve with the parent's mass
//! conserved exactly (the unresolved part and the remainders are kept as accounted fines, not
//! particles), and their placement inside the parent with its velocity field, so the progeny's
//! momentum is the parent's momentum less what the fines carry.

use crate::math::Vec3;
use rand::{Rng, RngExt};

#[derive(Clone, Debug, PartialEq)]
pub struct Fragmentation {
    /// Progeny diameters, largest first, m.
    pub diameters: Vec<f64>,
    /// Mass of the progeny spheres and of the accounted fines, kg; they sum to the parent's.
    pub progeny_mass: f64,
    pub fines_mass: f64,
}

pub fn sphere_mass(d: f64, density: f64) -> f64 {
    density * std::f64::consts::PI / 6.0 * d * d * d
}

/// Fragments of a parent of diameter `d` and mass `mass`: √2 size classes below d, each
/// filled with spheres of its geometric-mean size; what a class cannot fill with a whole
/// sphere moves to the next finer class; mass below `min_size` and the last remainder are fines.
/// `passing(x)` is the cumulative mass fraction finer than x·d.
pub fn fragment(d: f64, mass: f64, density: f64, min_size: f64, passing: impl Fn(f64) -> f64) -> Fragmentation {
    let mut diameters = Vec::new();
    let mut carry = 0.0;
    let ratio = std::f64::consts::SQRT_2;
    let mut hi = 1.0;
    loop {
        let lo = hi / ratio;
        if lo * d < min_size {
            break;
        }
        let class_mass = (passing(hi) - passing(lo)).max(0.0) * mass + carry;
        let size = d * (hi * lo).sqrt();
        let m = sphere_mass(size, density);
        let n = (class_mass / m).floor();
        for _ in 0..n as usize {
            diameters.push(size);
        }
        carry = class_mass - n * m;
        hi = lo;
    }
    let progeny_mass: f64 = diameters.iter().map(|s| sphere_mass(*s, density)).sum();
    Fragmentation { diameters, progeny_mass, fines_mass: mass - progeny_mass }
}

#[derive(Clone, Debug)]
pub struct Placement {
    pub positions: Vec<Vec3>,
    pub velocities: Vec<Vec3>,
    /// Largest overlap between two progeny as a fraction of the smaller radius.
    pub max_overlap: f64,
}

/// Places the fragments (diameters, largest first) inside the parent sphere (centre `x`,
/// radius `r`): each at the first of up to 200 random positions whose overlap with those
/// placed is at most `max_overlap` of the smaller radius, else at the least overlapping one.
/// Every fragment gets the parent's rigid velocity about the progeny's centre of mass c,
/// v + ω × (x_i − c), so Σ m_i v_i = (Σ m_i) v.
pub fn place(x: Vec3, r: f64, v: Vec3, omega: Vec3, diameters: &[f64], max_overlap: f64, rng: &mut impl Rng) -> Placement {
    let mut pos: Vec<Vec3> = Vec::with_capacity(diameters.len());
    let mut worst: f64 = 0.0;
    for &dd in diameters {
        let ri = 0.5 * dd;
        let room = (r - ri).max(0.0);
        let mut best = (f64::INFINITY, x);
        for _ in 0..200 {
            let c = loop {
                let q = Vec3::new(rng.random::<f64>() * 2.0 - 1.0, rng.random::<f64>() * 2.0 - 1.0, rng.random::<f64>() * 2.0 - 1.0);
                if q.norm_squared() <= 1.0 {
                    break x + q * room;
                }
            };
            let ov = pos
                .iter()
                .zip(diameters)
                .map(|(p, dj)| {
                    let rj = 0.5 * dj;
                    ((ri + rj - (c - p).norm()) / ri.min(rj)).max(0.0)
                })
                .fold(0.0, f64::max);
            if ov < best.0 {
                best = (ov, c);
            }
            if ov <= max_overlap {
                break;
            }
        }
        worst = worst.max(best.0);
        pos.push(best.1);
    }
    // Rigid-body velocities about the progeny's own centre of mass: Σ m_i v_i = (Σ m_i) v
    // exactly, and every fragment stays inside the parent (none is pushed into a neighbour
    // or a wall the parent touched).
    let masses: Vec<f64> = diameters.iter().map(|d| d * d * d).collect();
    let total: f64 = masses.iter().sum();
    let com = if total > 0.0 { pos.iter().zip(&masses).fold(Vec3::zeros(), |a, (p, m)| a + p * *m) / total } else { x };
    let velocities = pos.iter().map(|p| v + omega.cross(&(p - com))).collect();
    Placement { positions: pos, velocities, max_overlap: worst }
}
