//! Broad phase: a cell grid builds a Verlet list of particle pairs within `r_i + r_j + skin`;
//! the list is rebuilt when any particle has moved more than half the skin since the last build.
//! Each pair carries its contact history, which survives rebuilds.
//!
//! Determinism: pairs are kept sorted by (i, j) and summed onto particles by fixed blocks of
//! particles ([`BlockLayout`]) in pair order, so forces do not depend on the number of threads.

pub mod grid;
pub mod kd;
#[cfg(test)]
pub(crate) mod test_support;

use crate::contact::ContactState;
use crate::math::Vec3;
use rayon::prelude::*;

#[derive(Clone, Debug, Default)]
pub struct PairList {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub state: Vec<ContactState>,
    /// Which block sums which pair, and where pairs crossing blocks leave their second half.
    pub layout: BlockLayout,
    ref_pos: Vec<Vec3>,
    pub skin: f64,
    /// Builds of this list (0: never built, see `is_stale`).
    pub builds: u64,
    /// Builds of the scene's lists so far, carried through `reset` (a removed or inserted
    /// particle set starts a new list) and through checkpoints: what a run reports.
    pub total_builds: u64,
    /// Unique number of the last build (process-wide), so that data derived at a build (wall
    /// candidates) can tell whether it is current.
    pub generation: u64,
}

static GENERATION: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl PairList {
    pub fn new(skin: f64) -> PairList {
        PairList { skin, ..Default::default() }
    }

    /// An empty list for a new particle set (rebuilt at the next step), keeping the count of
    /// builds so far.
    pub fn reset(&mut self, skin: f64) {
        *self = PairList { total_builds: self.total_builds, ..PairList::new(skin) };
    }

    pub fn len(&self) -> usize {
        self.i.len()
    }

    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// True when the particle set changed or a particle moved more than skin/2.
    pub fn needs_rebuild(&self, pos: &[Vec3]) -> bool {
        if self.is_stale(pos.len()) {
            return true;
        }
        let limit2 = self.rebuild_distance2();
        pos.par_iter().zip(self.ref_pos.par_iter()).any(|(p, r)| (p - r).norm_squared() > limit2)
    }

    /// Squared displacement from the last build beyond which the list must be rebuilt: (skin/2)².
    pub fn rebuild_distance2(&self) -> f64 {
        (0.5 * self.skin).powi(2)
    }

    /// True when the list was never built or was built for another number of particles.
    pub fn is_stale(&self, n: usize) -> bool {
        self.builds == 0 || self.ref_pos.len() != n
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
        self.total_builds += 1;
        self.generation = GENERATION.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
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
        (0..self.len()).filter(|&p| self.state[p] != ContactState::default()).map(|p| (self.i[p], self.j[p], self.state[p])).collect()
    }

    fn build_adjacency(&mut self, n: usize) {
        self.layout = BlockLayout::new(n, &self.i, &self.j);
    }

    /// Positions at the last build (a particle further than skin/2 from its own forces a rebuild).
    pub fn reference_positions(&self) -> &[Vec3] {
        &self.ref_pos
    }

    pub fn heap_bytes(&self) -> usize {
        self.i.capacity() * 4 + self.j.capacity() * 4 + self.state.capacity() * std::mem::size_of::<ContactState>() + self.layout.heap_bytes() + self.ref_pos.capacity() * 24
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

/// Particles per block of the deterministic force sum (a constant: the summation order must not
/// depend on the thread count).
pub const BLOCK: usize = 2048;

/// How links (contact pairs or bonds, sorted by (i, j) with i < j) are summed onto particles
/// without a per-link result array. Particles are cut into blocks of [`BLOCK`]; block b owns the
/// links whose i lies in it (a contiguous range, as links are sorted by i), evaluates them in
/// link order and adds both ends' loads into its own particles directly. A link whose j lies
/// in a later block leaves j's share in a numbered slot instead; the particle pass adds each
/// particle's slots in slot order. Every sum is formed in an order fixed by the link list alone.
#[derive(Clone, Debug, Default)]
pub struct BlockLayout {
    /// First link of each block; `nblocks + 1` entries.
    pub link_start: Vec<u32>,
    /// First crossing slot of each block; `nblocks + 1` entries.
    pub cross_start: Vec<u32>,
    /// For particle k, `cross_slots[cross_offsets[k]..cross_offsets[k + 1]]` are the slots that
    /// hold its share of crossing links, in increasing order.
    pub cross_offsets: Vec<u32>,
    pub cross_slots: Vec<u32>,
}

impl BlockLayout {
    pub fn new(n: usize, i: &[u32], j: &[u32]) -> BlockLayout {
        debug_assert!(i.windows(2).all(|w| w[0] <= w[1]), "links must be sorted by i");
        let nblocks = n.div_ceil(BLOCK);
        let mut link_start = Vec::with_capacity(nblocks + 1);
        let mut cross_start = Vec::with_capacity(nblocks + 1);
        let mut count = vec![0u32; n + 1];
        let mut slot = 0u32;
        let mut l = 0;
        for b in 0..nblocks {
            link_start.push(l as u32);
            cross_start.push(slot);
            let end = ((b + 1) * BLOCK) as u32;
            while l < i.len() && i[l] < end {
                if j[l] >= end {
                    count[j[l] as usize + 1] += 1;
                    slot += 1;
                }
                l += 1;
            }
        }
        link_start.push(l as u32);
        cross_start.push(slot);
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut cursor = count.clone();
        let mut cross_slots = vec![0u32; slot as usize];
        let mut s = 0u32;
        for b in 0..nblocks {
            let end = ((b + 1) * BLOCK) as u32;
            for l in link_start[b] as usize..link_start[b + 1] as usize {
                if j[l] >= end {
                    let c = &mut cursor[j[l] as usize];
                    cross_slots[*c as usize] = s;
                    *c += 1;
                    s += 1;
                }
            }
        }
        BlockLayout { link_start, cross_start, cross_offsets: count, cross_slots }
    }

    pub fn blocks(&self) -> usize {
        self.link_start.len().saturating_sub(1)
    }

    /// Number of crossing slots.
    pub fn crossing(&self) -> usize {
        self.cross_start.last().copied().unwrap_or(0) as usize
    }

    /// Slots holding particle k's share of crossing links.
    #[inline]
    pub fn slots_of(&self, k: usize) -> &[u32] {
        if k + 1 >= self.cross_offsets.len() {
            return &[];
        }
        &self.cross_slots[self.cross_offsets[k] as usize..self.cross_offsets[k + 1] as usize]
    }

    /// Cuts a per-link array into the blocks' ranges.
    pub fn split_links<'a, T>(&self, links: &'a mut [T]) -> Vec<&'a mut [T]> {
        split_ranges(links, &self.link_start)
    }

    /// Cuts the crossing-slot array into the blocks' ranges.
    pub fn split_cross<'a, T>(&self, cross: &'a mut [T]) -> Vec<&'a mut [T]> {
        split_ranges(cross, &self.cross_start)
    }

    pub fn heap_bytes(&self) -> usize {
        4 * (self.link_start.capacity() + self.cross_start.capacity() + self.cross_offsets.capacity() + self.cross_slots.capacity())
    }
}

fn split_ranges<'a, T>(mut rest: &'a mut [T], starts: &[u32]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(starts.len().saturating_sub(1));
    for w in starts.windows(2) {
        let (head, tail) = std::mem::take(&mut rest).split_at_mut((w[1] - w[0]) as usize);
        out.push(head);
        rest = tail;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run's count of builds survives a new particle set (the list is reset) and a
    /// checkpoint restore (which builds once more), while the list's own count restarts.
    #[test]
    fn total_builds_survive_a_reset_and_a_restore() {
        let pos = vec![Vec3::zeros(), Vec3::new(1.5e-3, 0.0, 0.0)];
        let radius = vec![1e-3; 2];
        let mut list = PairList::new(1e-4);
        list.rebuild(&pos, &radius);
        list.rebuild(&pos, &radius);
        assert_eq!((list.builds, list.total_builds, list.len()), (2, 2, 1));
        list.reset(1e-4);
        assert!(list.is_stale(2) && list.is_empty());
        assert_eq!((list.builds, list.total_builds), (0, 2));
        list.restore(&pos, &radius, &[]);
        assert_eq!((list.builds, list.total_builds, list.len()), (1, 3, 1));
    }
}
