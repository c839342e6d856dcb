//! Design of experiments (seed 003 calibrates its bonds this way): a Latin hypercube or a full
//! factorial over the normalised parameter box, a response surface fitted per macro-property
//! (ln property, quadratic in the normalised parameters when the design has enough points,
//! linear otherwise: a power law in log-scaled parameters), and the parameter set that
//! minimises the surrogate objective.

use super::config::{Calibration, Design, DoeCfg, Property};
use super::evaluate::Evaluation;
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::collections::BTreeMap;

pub fn points(cfg: &DoeCfg, n: usize, seed: u64) -> Vec<Vec<f64>> {
    match cfg.design {
        Design::LatinHypercube => latin_hypercube(cfg.samples.unwrap_or(n + 2), n, seed),
        Design::Factorial => factorial(cfg.levels.unwrap_or(3), n),
    }
}

/// `samples` points, one per stratum of every axis, jittered within the stratum.
pub fn latin_hypercube(samples: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut pts = vec![vec![0.0; n]; samples];
    for d in 0..n {
        let mut perm: Vec<usize> = (0..samples).collect();
        for k in (1..samples).rev() {
            perm.swap(k, rng.random_range(0..=k));
        }
        for (s, p) in perm.iter().enumerate() {
            pts[s][d] = (*p as f64 + rng.random::<f64>()) / samples as f64;
        }
    }
    pts
}

/// Every combination of `levels` equally spaced levels per axis, bounds included.
pub fn factorial(levels: usize, n: usize) -> Vec<Vec<f64>> {
    let total = levels.pow(n as u32);
    (0..total)
        .map(|mut k| {
            (0..n)
                .map(|_| {
                    let l = k % levels;
                    k /= levels;
                    l as f64 / (levels - 1) as f64
                })
                .collect()
        })
        .collect()
}

/// A fitted response surface of one property.
#[derive(Clone, Debug)]
pub struct Surface {
    pub log: bool,
    pub quadratic: bool,
    pub coef: Vec<f64>,
    /// Coefficient of determination of the fit.
    pub r2: f64,
}

fn features(u: &[f64], quadratic: bool) -> Vec<f64> {
    let mut f = vec![1.0];
    f.extend_from_slice(u);
    if quadratic {
        for i in 0..u.len() {
            for j in i..u.len() {
                f.push(u[i] * u[j]);
            }
        }
    }
    f
}

impl Surface {
    pub fn fit(evals: &[&Evaluation], prop: Property) -> Option<Surface> {
        let rows: Vec<(&Vec<f64>, f64)> = evals.iter().filter_map(|e| e.props.get(&prop).map(|s| (&e.u, s.mean))).filter(|(_, v)| v.is_finite()).collect();
        let n = rows.first()?.0.len();
        let quad_terms = 1 + n + n * (n + 1) / 2;
        let quadratic = rows.len() > quad_terms;
        let nf = if quadratic { quad_terms } else { 1 + n };
        if rows.len() < nf {
            return None;
        }
        let log = rows.iter().all(|(_, v)| *v > 0.0);
        let y = DVector::from_iterator(rows.len(), rows.iter().map(|(_, v)| if log { v.ln() } else { *v }));
        let a = DMatrix::from_fn(rows.len(), nf, |r, c| features(rows[r].0, quadratic)[c]);
        let coef = a.clone().svd(true, true).solve(&y, 1e-12).ok()?;
        let fitted = &a * &coef;
        let mean = y.mean();
        let ss_tot: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
        let ss_res: f64 = y.iter().zip(fitted.iter()).map(|(a, b)| (a - b).powi(2)).sum();
        Some(Surface { log, quadratic, coef: coef.iter().copied().collect(), r2: if ss_tot > 0.0 { 1.0 - ss_res / ss_tot } else { 1.0 } })
    }

    pub fn predict(&self, u: &[f64]) -> f64 {
        let y: f64 = features(u, self.quadratic).iter().zip(&self.coef).map(|(f, c)| f * c).sum();
        if self.log { y.exp() } else { y }
    }

    /// ∂ ln(property) / ∂u_i at u (central difference of the surface).
    pub fn dln_du(&self, u: &[f64], i: usize) -> f64 {
        let h = 1e-4;
        let (mut a, mut b) = (u.to_vec(), u.to_vec());
        a[i] -= h;
        b[i] += h;
        let (pa, pb) = (self.predict(&a), self.predict(&b));
        if self.log { (pb.ln() - pa.ln()) / (2.0 * h) } else { (pb - pa) / (2.0 * h) / self.predict(u) }
    }
}

pub fn surfaces(cal: &Calibration, evals: &[&Evaluation]) -> BTreeMap<Property, Surface> {
    cal.targets.iter().filter_map(|t| Surface::fit(evals, t.property).map(|s| (t.property, s))).collect()
}

/// The surrogate objective Σ ((prediction − target)/uncertainty)².
pub fn surrogate_objective(cal: &Calibration, s: &BTreeMap<Property, Surface>, u: &[f64]) -> f64 {
    cal.targets.iter().map(|t| s.get(&t.property).map_or(0.0, |f| ((f.predict(u) - t.value) / t.uncertainty).powi(2))).sum()
}

/// Minimises the surrogate over [0, 1]^n: a grid (or many random points in higher
/// dimensions), then coordinate-wise refinement with shrinking steps.
pub fn minimise(cal: &Calibration, s: &BTreeMap<Property, Surface>, n: usize, seed: u64) -> Vec<f64> {
    let candidates = if n <= 3 {
        factorial(
            if n == 1 {
                201
            } else if n == 2 {
                41
            } else {
                17
            },
            n,
        )
    } else {
        latin_hypercube(4000, n, seed)
    };
    let f = |u: &[f64]| surrogate_objective(cal, s, u);
    let mut best = candidates.into_iter().min_by(|a, b| f(a).total_cmp(&f(b))).unwrap_or_else(|| vec![0.5; n]);
    let mut step = 0.05;
    while step > 1e-6 {
        let mut improved = false;
        for i in 0..n {
            for dir in [-1.0, 1.0] {
                let mut c = best.clone();
                c[i] = (c[i] + dir * step).clamp(0.0, 1.0);
                if f(&c) < f(&best) {
                    best = c;
                    improved = true;
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_fills_every_stratum_once() {
        let p = latin_hypercube(10, 3, 7);
        for d in 0..3 {
            let mut strata: Vec<usize> = p.iter().map(|x| (x[d] * 10.0) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..10).collect::<Vec<_>>());
        }
        assert_eq!(p, latin_hypercube(10, 3, 7));
    }

    #[test]
    fn factorial_has_all_level_combinations() {
        let p = factorial(3, 2);
        assert_eq!(p.len(), 9);
        assert!(p.contains(&vec![0.0, 1.0]) && p.contains(&vec![0.5, 0.5]) && p.contains(&vec![1.0, 0.0]));
    }
}
