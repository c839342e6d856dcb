//! Creating spheres: random placement without overlap in a box region (at t = 0 or from an
//! inlet over time). Placement is reproducible from the scenario's seed.

use crate::math::Vec3;
use rand::{Rng, RngExt};
use std::collections::HashMap;

/// Sphere size rule.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub enum RadiusRule {
    Fixed(f64),
    Uniform(f64, f64),
}

impl RadiusRule {
    pub fn sample(&self, rng: &mut impl Rng) -> f64 {
        match *self {
            RadiusRule::Fixed(r) => r,
            RadiusRule::Uniform(a, b) => {
                if b > a {
                    rng.random_range(a..b)
                } else {
                    a
                }
            }
        }
    }
    pub fn min(&self) -> f64 {
        match *self {
            RadiusRule::Fixed(r) | RadiusRule::Uniform(r, _) => r,
        }
    }
    pub fn max(&self) -> f64 {
        match *self {
            RadiusRule::Fixed(r) | RadiusRule::Uniform(_, r) => r,
        }
    }
}

/// Hash grid of placed spheres for overlap checks (random sequential placement of inserted
/// spheres and feed rocks). It stays a grid rather than a k-d tree: it grows one sphere at a
/// time, which kiddo's immutable tree cannot, and kiddo's mutable tree (fixed buckets of 32)
/// cannot split a bucket whose points share the split coordinate — the lattice beds the tests
/// and the benchmarks place beside do exactly that. The static queries are on the tree
/// (`neighbours::kd`).
pub struct Placer {
    cell: f64,
    cells: HashMap<[i64; 3], Vec<(Vec3, f64)>>,
    /// Largest radius in the cells.
    cell_radius: f64,
    /// Spheres larger than half a cell, tested one by one (a few boulders among fines must not
    /// size every cell).
    big: Vec<(Vec3, f64)>,
}

impl Placer {
    /// `cell`: the grid's cell size, best about the diameter of the commonest sphere. Larger
    /// spheres are kept apart and a large query scans as many rings of cells as its reach
    /// needs, so whether a sphere fits never depends on the cell size.
    pub fn new(cell: f64) -> Placer {
        Placer { cell, cells: HashMap::new(), cell_radius: 0.0, big: Vec::new() }
    }

    fn key(&self, p: &Vec3) -> [i64; 3] {
        [0, 1, 2].map(|k| (p[k] / self.cell).floor() as i64)
    }

    pub fn add(&mut self, p: Vec3, r: f64) {
        if r > 0.5 * self.cell {
            self.big.push((p, r));
            return;
        }
        self.cell_radius = self.cell_radius.max(r);
        let k = self.key(&p);
        self.cells.entry(k).or_default().push((p, r));
    }

    pub fn fits(&self, p: &Vec3, r: f64) -> bool {
        let clear = |q: &Vec3, rq: f64| (q - p).norm_squared() >= (r + rq) * (r + rq);
        if !self.big.iter().all(|(q, rq)| clear(q, *rq)) {
            return false;
        }
        let k = self.key(p);
        // Cells within r + the largest radius in them (one ring when that is below a cell).
        let rings = ((r + self.cell_radius) / self.cell).ceil().max(1.0) as i64;
        for dz in -rings..=rings {
            for dy in -rings..=rings {
                for dx in -rings..=rings {
                    if let Some(list) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz])
                        && !list.iter().all(|(q, rq)| clear(q, *rq))
                    {
                        return false;
                    }
                }
            }
        }
        true
    }

    /// Tries to place one sphere of radius r with its whole body inside [lo, hi].
    pub fn try_place(&mut self, lo: &Vec3, hi: &Vec3, r: f64, rng: &mut impl Rng, attempts: usize) -> Option<Vec3> {
        for _ in 0..attempts {
            let mut p = Vec3::zeros();
            for k in 0..3 {
                let (a, b) = (lo[k] + r, hi[k] - r);
                if b <= a {
                    return None;
                }
                p[k] = rng.random_range(a..b);
            }
            if self.fits(&p, r) {
                self.add(p, r);
                return Some(p);
            }
        }
        None
    }
}

/// A cell size for a [`Placer`] holding these (bounding radius, count) classes: the diameter
/// of the median sphere by count, so that a few boulders among many fines do not size every
/// cell (they are kept apart; the placements are the same for any cell size).
pub fn placer_cell(classes: &[(f64, usize)]) -> f64 {
    let mut sorted: Vec<(f64, usize)> = classes.iter().copied().filter(|c| c.1 > 0 && c.0 > 0.0).collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: usize = sorted.iter().map(|c| c.1).sum();
    let mut seen = 0;
    for (r, n) in &sorted {
        seen += n;
        if 2 * seen >= total {
            return (2.0 * r).max(1e-9);
        }
    }
    2.0 * classes.iter().map(|c| c.0).fold(1e-9, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether a sphere fits is the brute-force answer whatever the cell size, with boulders,
    /// fines and queries of every size.
    #[test]
    fn placer_answers_do_not_depend_on_the_cell() {
        let mut rnd = crate::neighbours::test_support::uniform(99);
        let mut placed: Vec<(Vec3, f64)> = Vec::new();
        for k in 0..400 {
            let r = if k % 40 == 0 { 0.05 + 0.05 * rnd() } else { 0.002 + 0.004 * rnd() };
            placed.push((Vec3::new(rnd(), rnd(), rnd()) * 0.3, r));
        }
        let mut placers: Vec<Placer> = [0.2, 0.012, 0.004].iter().map(|&c| Placer::new(c)).collect();
        for pl in &mut placers {
            for &(p, r) in &placed {
                pl.add(p, r);
            }
        }
        let mut disagreements = 0;
        let mut fits = 0;
        for k in 0..3000 {
            let r = if k % 10 == 0 { 0.03 + 0.07 * rnd() } else { 0.001 + 0.006 * rnd() };
            let p = Vec3::new(rnd(), rnd(), rnd()) * 0.3;
            let truth = placed.iter().all(|(q, rq)| (q - p).norm_squared() >= (r + rq) * (r + rq));
            fits += truth as usize;
            disagreements += placers.iter().filter(|pl| pl.fits(&p, r) != truth).count();
        }
        assert_eq!(disagreements, 0);
        assert!(fits > 300 && fits < 2700, "both answers exercised ({fits} of 3000 fit)");
        assert_eq!(placer_cell(&[(0.61, 1), (0.035, 1000), (0.061, 50)]), 0.07);
    }
}
