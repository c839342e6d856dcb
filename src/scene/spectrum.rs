//! Collision energy spectra (seed 002: PFC impact crusher energy spectra): every new contact
//! adds its impact energy `½ m* v_n²` (relative normal speed at first touch, m* the reduced
//! mass; the sphere's mass against a wall) to a log-spaced histogram, separately for
//! particle–particle and particle–wall contacts. Energies below `e_min` are not counted (the
//! resting contacts of bonded neighbours start at zero speed).

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CollisionSpectrum {
    /// Lower edge of the first bin, J.
    pub e_min: f64,
    pub bins_per_decade: usize,
    /// Counts and summed energies per bin.
    pub particle_count: Vec<u64>,
    pub particle_energy: Vec<f64>,
    pub wall_count: Vec<u64>,
    pub wall_energy: Vec<f64>,
    /// Energies a machine counts impacts above exactly (seed 002's threshold energy E_x0 of
    /// a useful impact), J; with the counts above each.
    #[serde(default)]
    pub thresholds: Vec<f64>,
    #[serde(default)]
    pub particle_above: Vec<u64>,
    #[serde(default)]
    pub wall_above: Vec<u64>,
}

impl Default for CollisionSpectrum {
    fn default() -> Self {
        // 1e-12 J … 1e2 J in tenths of a decade.
        let n = 140;
        CollisionSpectrum {
            e_min: 1e-12,
            bins_per_decade: 10,
            particle_count: vec![0; n],
            particle_energy: vec![0.0; n],
            wall_count: vec![0; n],
            wall_energy: vec![0.0; n],
            thresholds: Vec::new(),
            particle_above: Vec::new(),
            wall_above: Vec::new(),
        }
    }
}

impl CollisionSpectrum {
    pub fn bin(&self, e: f64) -> Option<usize> {
        if !(e >= self.e_min) {
            return None;
        }
        let k = ((e / self.e_min).log10() * self.bins_per_decade as f64).floor() as usize;
        Some(k.min(self.particle_count.len() - 1))
    }

    /// Lower and upper edge of bin k, J.
    pub fn edges(&self, k: usize) -> (f64, f64) {
        let f = |k: usize| self.e_min * 10f64.powf(k as f64 / self.bins_per_decade as f64);
        (f(k), f(k + 1))
    }

    pub fn add_particle(&mut self, e: f64) {
        if let Some(k) = self.bin(e) {
            self.particle_count[k] += 1;
            self.particle_energy[k] += e;
            for (n, t) in self.particle_above.iter_mut().zip(&self.thresholds) {
                *n += (e > *t) as u64;
            }
        }
    }

    pub fn add_wall(&mut self, e: f64) {
        if let Some(k) = self.bin(e) {
            self.wall_count[k] += 1;
            self.wall_energy[k] += e;
            for (n, t) in self.wall_above.iter_mut().zip(&self.thresholds) {
                *n += (e > *t) as u64;
            }
        }
    }

    /// Impacts above threshold `k` so far: (particle–particle, particle–wall); none without it.
    pub fn above(&self, k: usize) -> (u64, u64) {
        (self.particle_above.get(k).copied().unwrap_or(0), self.wall_above.get(k).copied().unwrap_or(0))
    }

    /// Counts impacts above these energies from now on (J, each above `e_min`).
    pub fn count_above(&mut self, thresholds: &[f64]) {
        self.thresholds = thresholds.to_vec();
        self.particle_above = vec![0; thresholds.len()];
        self.wall_above = vec![0; thresholds.len()];
    }

    pub fn total(&self) -> (u64, u64) {
        (self.particle_count.iter().sum(), self.wall_count.iter().sum())
    }

    /// `e_low,e_high,particle_collisions,particle_energy,wall_collisions,wall_energy` rows
    /// from the first to the last non-empty bin.
    pub fn write_csv(&self, path: &std::path::Path) -> std::io::Result<()> {
        let used: Vec<usize> = (0..self.particle_count.len()).filter(|&k| self.particle_count[k] + self.wall_count[k] > 0).collect();
        let mut s = String::from("e_low,e_high,particle_collisions,particle_energy,wall_collisions,wall_energy\n");
        if let (Some(&a), Some(&b)) = (used.first(), used.last()) {
            for k in a..=b {
                let (lo, hi) = self.edges(k);
                s += &format!("{lo:.4e},{hi:.4e},{},{},{},{}\n", self.particle_count[k], self.particle_energy[k], self.wall_count[k], self.wall_energy[k]);
            }
        }
        crate::output::write_atomic(path, s.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_are_log_spaced() {
        let s = CollisionSpectrum::default();
        assert_eq!(s.bin(1e-13), None);
        assert_eq!(s.bin(1e-12), Some(0));
        assert_eq!(s.bin(1.5e-9), Some(31));
        let (lo, hi) = s.edges(31);
        assert!(lo <= 1.5e-9 && 1.5e-9 < hi);
    }

    #[test]
    fn threshold_counts_are_exact_within_a_bin() {
        let mut s = CollisionSpectrum::default();
        s.count_above(&[0.7, 0.8]);
        for e in [0.69, 0.71, 0.75, 0.79, 0.81] {
            s.add_particle(e);
        }
        s.add_wall(0.75);
        // All five particle impacts share two bins; the counters split them at the thresholds.
        assert_eq!(s.particle_above, vec![4, 1]);
        assert_eq!(s.wall_above, vec![1, 0]);
    }
}
