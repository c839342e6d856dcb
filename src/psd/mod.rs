//! Product size distributions from clusters (DESIGN §4.8): the exact one from the clusters
//! themselves and an image-based one made as in the lab (seed 004 §2.3, after Quist &
//! Evertsson 2016), so the image method's bias can be measured against the truth.
//!
//! - [`render`]: orthographic greyscale images of sphere sets;
//! - [`regions`]: Gaussian filter, threshold, connected components, second-moment ellipses;
//! - [`cli`]: `bpm psd INPUT [--method image|exact|both]`.

pub mod cli;
pub mod regions;
pub mod render;

/// Sieve sizes of a √2 series through 1 mm covering [lower, upper], m.
pub fn sqrt2_classes(lower: f64, upper: f64) -> Vec<f64> {
    sieve_series(lower, upper, 1e-3, std::f64::consts::SQRT_2)
}

/// Sieve sizes `base · ratio^k` from the first at or above `lower` to the first above `upper`.
pub fn sieve_series(lower: f64, upper: f64, base: f64, ratio: f64) -> Vec<f64> {
    let mut k = ((lower / base).ln() / ratio.ln()).floor() as i32;
    let mut out = Vec::new();
    loop {
        let s = base * ratio.powi(k);
        if s >= lower * (1.0 - 1e-9) {
            out.push(s);
        }
        if s > upper {
            break;
        }
        k += 1;
    }
    out
}

/// Cumulative mass % passing each sieve for (size, mass) items; items with size ≤ 0
/// (liberated fraction spheres) pass every sieve. (`+ 0.0` turns an empty sum's −0 into 0.)
pub fn passing(items: &[(f64, f64)], sieves: &[f64]) -> Vec<f64> {
    let total: f64 = items.iter().map(|i| i.1).sum();
    sieves.iter().map(|&s| if total > 0.0 { 100.0 * items.iter().filter(|i| i.0 < s).map(|i| i.1).sum::<f64>() / total + 0.0 } else { 0.0 }).collect()
}

/// Size at which `pct` % passes, interpolated linearly in log size between sieves; None when
/// it lies outside the sieves.
pub fn percentile_size(sieves: &[f64], pass: &[f64], pct: f64) -> Option<f64> {
    for k in 1..sieves.len() {
        let (p0, p1) = (pass[k - 1], pass[k]);
        if p0 < pct && p1 >= pct {
            let f = (pct - p0) / (p1 - p0);
            return Some((sieves[k - 1].ln() + f * (sieves[k].ln() - sieves[k - 1].ln())).exp());
        }
    }
    None
}

/// Cumulative % passing for items of at least `lower_cut` (smaller ones are not resolved and
/// leave the distribution, as in seed 004's comparison above 0.5 mm).
pub fn passing_above(items: &[(f64, f64)], sieves: &[f64], lower_cut: f64) -> Vec<f64> {
    let kept: Vec<(f64, f64)> = items.iter().cloned().filter(|i| i.0 >= lower_cut).collect();
    passing(&kept, sieves)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sieves_and_percentiles() {
        let s = sqrt2_classes(0.5e-3, 8e-3);
        assert!((s[0] - 0.5e-3).abs() < 1e-12 && (s[2] - 1e-3).abs() < 1e-12);
        assert!(*s.last().unwrap() > 8e-3);
        // Two equal masses at 1.2 and 3 mm: 50 % passes 2 mm, 100 % passes 4 mm.
        let p = passing(&[(1.2e-3, 1.0), (3e-3, 1.0)], &s);
        let k2 = s.iter().position(|x| (x - 2e-3).abs() < 1e-12).unwrap();
        assert_eq!(p[k2], 50.0);
        let p80 = percentile_size(&s, &p, 80.0).unwrap();
        assert!(p80 > 2.83e-3 && p80 <= 4e-3);
    }
}

/// A batch machine's feed and product on one sieve series (the impact and rotary offset
/// crushers): a 2^(1/4) series from 0.25 mm to past 1.5 × the largest item, so that a screen
/// class as narrow as the seeds' spans a sieve or two of it.
pub struct FeedProduct {
    pub sieves: Vec<f64>,
    /// Cumulative mass % passing each sieve.
    pub feed: Vec<f64>,
    pub product: Vec<f64>,
}

impl FeedProduct {
    /// From (sieve size, mass) items; size 0 passes every sieve (fines).
    pub fn new(feed: &[(f64, f64)], product: &[(f64, f64)]) -> FeedProduct {
        let top = feed.iter().chain(product).map(|i| i.0).fold(1e-3, f64::max);
        let sieves = sieve_series(0.25e-3, 1.5 * top, 1e-3, 2f64.powf(0.25));
        FeedProduct { feed: passing(feed, &sieves), product: passing(product, &sieves), sieves }
    }

    /// `sieve_mm,feed_passing_percent,product_passing_percent`.
    pub fn write_csv(&self, path: &std::path::Path) -> std::io::Result<()> {
        let mut s = String::from("sieve_mm,feed_passing_percent,product_passing_percent\n");
        for k in 0..self.sieves.len() {
            s += &format!("{:.4},{:.4},{:.4}\n", self.sieves[k] * 1e3, self.feed[k], self.product[k]);
        }
        crate::output::write_atomic(path, s.as_bytes())
    }

    /// F_pct and P_pct, m.
    pub fn sizes(&self, pct: f64) -> (Option<f64>, Option<f64>) {
        (percentile_size(&self.sieves, &self.feed, pct), percentile_size(&self.sieves, &self.product, pct))
    }
}
