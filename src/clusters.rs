//! Clusters: connected components of intact bonds (union–find), measured for product size
//! analysis (DESIGN §4.8). A sphere with no intact bond is its own cluster ("liberated").

use crate::bond::Bonds;
use crate::math::{Mat3, Vec3};
use crate::particles::Particles;
use serde::Serialize;

/// Disjoint-set forest with path halving and union by size.
pub struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl UnionFind {
    pub fn new(n: usize) -> Self {
        UnionFind { parent: (0..n as u32).collect(), size: vec![1; n] }
    }
    pub fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[x as usize];
            self.parent[x as usize] = self.parent[p as usize];
            x = self.parent[x as usize];
        }
        x
    }
    pub fn union(&mut self, a: u32, b: u32) {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        if self.size[a as usize] < self.size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct Cluster {
    /// Indices of the member spheres, ascending.
    pub members: Vec<usize>,
    pub mass: f64,
    pub centroid: Vec3,
    /// Extents along the principal axes, largest first, m (sphere surfaces included).
    pub extents: [f64; 3],
}

impl Cluster {
    pub fn fractions(&self) -> usize {
        self.members.len()
    }
}

/// Labels each particle with a cluster index (0.., ordered by each cluster's lowest member).
pub fn labels(n: usize, bonds: &Bonds) -> Vec<usize> {
    let mut uf = UnionFind::new(n);
    for b in 0..bonds.len() {
        if bonds.intact[b] {
            uf.union(bonds.i[b], bonds.j[b]);
        }
    }
    let mut id = vec![usize::MAX; n];
    let mut out = vec![0; n];
    let mut next = 0;
    for k in 0..n {
        let r = uf.find(k as u32) as usize;
        if id[r] == usize::MAX {
            id[r] = next;
            next += 1;
        }
        out[k] = id[r];
    }
    out
}

/// All clusters with their mass, centroid and principal extents.
pub fn clusters(p: &Particles, bonds: &Bonds) -> Vec<Cluster> {
    members_by_label(&labels(p.len(), bonds)).into_iter().map(|m| measure(p, m)).collect()
}

/// Member lists per label, each ascending.
pub fn members_by_label(lab: &[usize]) -> Vec<Vec<usize>> {
    let count = lab.iter().copied().max().map_or(0, |m| m + 1);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (k, &l) in lab.iter().enumerate() {
        members[l].push(k);
    }
    members
}

/// Mass, centroid and principal extents of the spheres `m` (indices, ascending).
pub fn measure(p: &Particles, m: Vec<usize>) -> Cluster {
    let mass: f64 = m.iter().map(|&k| p.mass[k]).sum();
    let centroid = m.iter().map(|&k| p.pos[k] * p.mass[k]).sum::<Vec3>() / mass;
    // Mass-weighted second moment about the centroid (spheres' own moment included).
    let mut cov = Mat3::zeros();
    for &k in &m {
        let d = p.pos[k] - centroid;
        cov += d * d.transpose() * p.mass[k] + Mat3::identity() * (0.2 * p.mass[k] * p.radius[k].powi(2));
    }
    let eig = nalgebra::SymmetricEigen::new(cov / mass);
    let mut ext: Vec<f64> = (0..3)
        .map(|a| {
            let axis: Vec3 = eig.eigenvectors.column(a).into();
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for &k in &m {
                let s = (p.pos[k] - centroid).dot(&axis);
                lo = lo.min(s - p.radius[k]);
                hi = hi.max(s + p.radius[k]);
            }
            hi - lo
        })
        .collect();
    ext.sort_by(|a, b| b.total_cmp(a));
    Cluster { members: m, mass, centroid, extents: [ext[0], ext[1], ext[2]] }
}

/// (sieve size, mass) of each cluster id's spheres of one material: sieve size the intermediate
/// principal extent (DESIGN §4.8), a sphere's its diameter.
pub fn sized_by_cluster(p: &Particles, material: u16) -> Vec<(f64, f64)> {
    let mut by: std::collections::BTreeMap<u32, Vec<usize>> = Default::default();
    for k in (0..p.len()).filter(|&k| p.material[k] == material) {
        by.entry(p.cluster[k]).or_default().push(k);
    }
    by.into_values().map(|m| measure(p, m)).map(|c| (c.extents[1], c.mass)).collect()
}
