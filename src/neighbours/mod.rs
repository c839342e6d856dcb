//! Broad phase: a cell grid builds a Verlet list of particle pairs within `r_i + r_j + skin`;
//! the list is rebuilt when any particle has moved more than half the skin since the last build.
//! Each pair carries its contact history, which survives rebuilds.
//!
//! Determinism: pairs are kept sorted by (i, j) and each particle gathers its pair results in
//! the order of the other particle's index, so forces do not depend on when the list was rebuilt
//! or on the number of threads.

pub mod grid;

use crate::contact::ContactState;
use crate::math::Vec3;
use rayon::prelude::*;

#[derive(Clone, Debug, Default)]
pub struct PairList {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub state: Vec<ContactState>,
    /// Gather adjacency (CSR): for particle k, `adj[offsets[k]..offsets[k+1]]` holds
    /// `2·pair + role` (role 0: k is i, role 1: k is j), in increasing pair order.
    pub offsets: Vec<u32>,
    pub adj: Vec<u32>,
    ref_pos: Vec<Vec3>,
    pub skin: f64,
    pub builds: u64,
}

impl PairList {
    pub fn new(skin: f64) -> PairList {
        PairList { skin, ..Default::default() }
    }

    pub fn len(&self) -> usize {
        self.i.len()
    }

    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// True when the particle set changed or a particle moved more than skin/2.
    pub fn needs_rebuild(&self, pos: &[Vec3]) -> bool {
        if pos.len() != self.ref_pos.len() || self.builds == 0 {
            return true;
        }
        let limit2 = (0.5 * self.skin).powi(2);
        pos.par_iter()
            .zip(self.ref_pos.par_iter())
            .any(|(p, r)| (p - r).norm_squared() > limit2)
    }

    /// Rebuilds the pair list, carrying each surviving pair's contact history.
    pub fn rebuild(&mut self, pos: &[Vec3], radius: &[f64]) {
        let (ni, nj) = grid::pairs_within(pos, radius, self.skin);
        let mut state = vec![ContactState::default(); ni.len()];
        // Merge-walk old and new lists (both sorted by (i, j)).
        let mut o = 0;
        for p in 0..ni.len() {
            let key = (ni[p], nj[p]);
            while o < self.i.len() && (self.i[o], self.j[o]) < key {
                o += 1;
            }
            if o < self.i.len() && (self.i[o], self.j[o]) == key {
                state[p] = self.state[o];
            }
        }
        self.i = ni;
        self.j = nj;
        self.state = state;
        self.build_adjacency(pos.len());
        self.ref_pos = pos.to_vec();
        self.builds += 1;
    }

    /// Replaces the list by explicit pairs and states (checkpoint restore). Pairs must be sorted.
    pub fn restore(&mut self, pos: &[Vec3], radius: &[f64], saved: &[(u32, u32, ContactState)]) {
        self.i = saved.iter().map(|s| s.0).collect();
        self.j = saved.iter().map(|s| s.1).collect();
        self.state = saved.iter().map(|s| s.2).collect();
        self.builds = 0;
        self.rebuild(pos, radius);
    }

    /// Pairs with a non-trivial history (for checkpoints).
    pub fn active_states(&self) -> Vec<(u32, u32, ContactState)> {
        (0..self.len())
            .filter(|&p| self.state[p] != ContactState::default())
            .map(|p| (self.i[p], self.j[p], self.state[p]))
            .collect()
    }

    fn build_adjacency(&mut self, n: usize) {
        (self.offsets, self.adj) = gather_adjacency(n, &self.i, &self.j);
    }

    pub fn heap_bytes(&self) -> usize {
        self.i.capacity() * 4
            + self.j.capacity() * 4
            + self.state.capacity() * std::mem::size_of::<ContactState>()
            + self.offsets.capacity() * 4
            + self.adj.capacity() * 4
            + self.ref_pos.capacity() * 24
    }
}

/// CSR adjacency for gathering per-link results onto particles: for particle k,
/// `adj[offsets[k]..offsets[k+1]]` lists `2·link + role` (role 0: k is i, 1: k is j) in
/// increasing link order. Shared by the pair list and the bonds.
pub fn gather_adjacency(n: usize, i: &[u32], j: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut count = vec![0u32; n + 1];
    for (&a, &b) in i.iter().zip(j) {
        count[a as usize + 1] += 1;
        count[b as usize + 1] += 1;
    }
    for k in 0..n {
        count[k + 1] += count[k];
    }
    let mut cursor = count.clone();
    let mut adj = vec![0u32; 2 * i.len()];
    for (p, (&a, &b)) in i.iter().zip(j).enumerate() {
        adj[cursor[a as usize] as usize] = 2 * p as u32;
        cursor[a as usize] += 1;
        adj[cursor[b as usize] as usize] = 2 * p as u32 + 1;
        cursor[b as usize] += 1;
    }
    (count, adj)
}
