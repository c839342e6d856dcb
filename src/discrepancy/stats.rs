//! The statistics the workflow needs, small and deterministic: bounded Levenberg–Marquardt
//! least squares with the Laplace covariance, distribution tails (statrs), Holm's step-down
//! correction, weighted linear regression, least squares by SVD.

use nalgebra::{DMatrix, DVector};
use statrs::distribution::{ChiSquared, ContinuousCDF, Normal, StudentsT};

/// A standard normal draw (Box–Muller), reproducible from the generator's seed.
pub fn gauss(rng: &mut impl rand::Rng) -> f64 {
    use rand::RngExt;
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Upper tail P(χ²_k ≥ x), computed as the tail itself (not 1 − cdf, which is 0 for every
/// p below 1e-16 and leaves strong signals tied).
pub fn chi2_sf(x: f64, k: f64) -> f64 {
    if k <= 0.0 {
        return if x > 0.0 { 0.0 } else { 1.0 };
    }
    ChiSquared::new(k).map_or(f64::NAN, |d| d.sf(x.max(0.0)))
}

/// ln P(χ²_k ≥ x), also where the tail underflows (x ≳ 1400): there the leading term of the
/// upper incomplete gamma, ln Γ(k/2, x/2) ≈ (k/2 − 1) ln(x/2) − x/2. Ranks statistics of
/// different degrees of freedom whose p-values are all 0 in floating point.
pub fn chi2_ln_sf(x: f64, k: f64) -> f64 {
    let p = chi2_sf(x, k);
    if p > 1e-290 || k <= 0.0 {
        return p.ln();
    }
    (0.5 * k - 1.0) * (0.5 * x).ln() - 0.5 * x - statrs::function::gamma::ln_gamma(0.5 * k)
}

/// The χ²_k quantile at probability p.
pub fn chi2_quantile(p: f64, k: f64) -> f64 {
    ChiSquared::new(k).map_or(f64::NAN, |d| d.inverse_cdf(p))
}

/// Two-sided normal tail P(|Z| ≥ |z|).
pub fn normal_two_sided(z: f64) -> f64 {
    2.0 * Normal::standard().sf(z.abs())
}

pub fn normal_quantile(p: f64) -> f64 {
    Normal::standard().inverse_cdf(p)
}

/// Student's t quantile at probability p on ν degrees of freedom (the normal's past 1e6).
pub fn t_quantile(p: f64, nu: f64) -> f64 {
    if !(nu < 1e6) {
        return normal_quantile(p);
    }
    StudentsT::new(0.0, 1.0, nu.max(1e-3)).map_or(f64::NAN, |d| d.inverse_cdf(p))
}

/// Welch–Satterthwaite effective degrees of freedom of a variance `total` of which the part
/// `estimated` rests on a variance estimate with ν degrees of freedom and the rest is known
/// (GUM, JCGM 100:2008, G.4.1): ν_eff = ν total² / estimated².
pub fn welch_satterthwaite(total: f64, estimated: f64, nu: f64) -> f64 {
    if !(estimated > 0.0) || !(total > 0.0) {
        return f64::INFINITY;
    }
    nu * (total / estimated).powi(2)
}

/// The variance of parameter `at` were the parameters from `keep` on known (held at the
/// optimum): [(J_kᵀJ_k)⁺]_aa over the first `keep` columns of the fit's Jacobian.
pub fn variance_with_rest_known(fit: &Fit, keep: usize, at: usize) -> f64 {
    let j = fit.jac.columns(0, keep.min(fit.jac.ncols()));
    let h = j.transpose() * j;
    pinv_sym(&h, 1e-12)[(at, at)].max(0.0)
}

/// P(at least two of n independent |Z| exceed t): the tail of the second-largest |z|
/// (history matching's implausibility I₂).
pub fn second_largest_tail(t: f64, n: usize) -> f64 {
    if n < 2 {
        return 1.0;
    }
    let q = normal_two_sided(t);
    let n = n as f64;
    (1.0 - (1.0 - q).powf(n) - n * q * (1.0 - q).powf(n - 1.0)).clamp(0.0, 1.0)
}

/// Holm's step-down adjusted p-values (same order as given).
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adj = vec![1.0; m];
    let mut running: f64 = 0.0;
    for (rank, &k) in order.iter().enumerate() {
        let v = ((m - rank) as f64 * p[k]).min(1.0);
        running = running.max(v);
        adj[k] = running;
    }
    adj
}

/// Westfall–Young step-down minP adjusted p-values (Westfall & Young 1993, *Resampling-based
/// multiple testing*, Algorithm 2.8): with the observed p sorted ascending, p̃₍ₖ₎ = the share of
/// null draws whose smallest p over the checks ranked k and after is ≤ p₍ₖ₎, made monotone.
/// Each draw's p-values come from the same nominal formulas as the observed ones, so the
/// formulas need only order a check's values, not be calibrated: the draws calibrate them,
/// with the checks' correlation kept. The share is (count + 1)/(draws + 1), so the smallest
/// adjusted p is 1/(draws + 1).
pub fn step_down_min_p(observed: &[f64], draws: &[Vec<f64>]) -> Vec<f64> {
    let m = observed.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| observed[a].total_cmp(&observed[b]));
    let mut count = vec![0usize; m];
    for d in draws {
        // Successive minima from the least significant check up.
        let mut running = f64::INFINITY;
        for rank in (0..m).rev() {
            running = running.min(d[order[rank]]);
            if running <= observed[order[rank]] {
                count[rank] += 1;
            }
        }
    }
    let mut adj = vec![1.0; m];
    let mut running: f64 = 0.0;
    for (rank, &k) in order.iter().enumerate() {
        running = running.max((count[rank] + 1) as f64 / (draws.len() + 1) as f64);
        adj[k] = running.min(1.0);
    }
    adj
}

/// The linear map of an unweighted regression y = a + b x (+ c x²) with unit-variance
/// errors: row k gives coefficient k as a combination of the y's; and the coefficients'
/// standard errors.
pub fn regression_map(x: &[f64], quadratic: bool) -> Option<(DMatrix<f64>, Vec<f64>)> {
    let nf = if quadratic { 3 } else { 2 };
    if x.len() <= nf {
        return None;
    }
    let a = DMatrix::from_fn(x.len(), nf, |r, c| x[r].powi(c as i32));
    let inv = (a.transpose() * &a).try_inverse()?;
    let se = (0..nf).map(|k| inv[(k, k)].max(0.0).sqrt()).collect();
    Some((&inv * a.transpose(), se))
}

/// Weighted regression y = a + b x (+ c x²), weights 1/σ² with σ = 1 (standardised
/// residuals): coefficients and their standard errors.
pub fn regression(x: &[f64], y: &[f64], quadratic: bool) -> Option<(Vec<f64>, Vec<f64>)> {
    let (map, se) = regression_map(x, quadratic)?;
    let coef = map * DVector::from_column_slice(y);
    Some((coef.iter().copied().collect(), se))
}

/// Least squares by SVD: coefficients of `a · c ≈ y`.
pub fn lstsq(a: &DMatrix<f64>, y: &DVector<f64>) -> Option<DVector<f64>> {
    a.clone().svd(true, true).solve(y, 1e-12).ok()
}

/// Moore–Penrose pseudo-inverse of a symmetric matrix (eigenvalues below `tol` × the largest
/// dropped).
pub fn pinv_sym(m: &DMatrix<f64>, tol: f64) -> DMatrix<f64> {
    let e = m.clone().symmetric_eigen();
    let max = e.eigenvalues.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let mut d = DMatrix::zeros(m.nrows(), m.ncols());
    for k in 0..m.nrows() {
        let l = e.eigenvalues[k];
        if l.abs() > tol * max && l.abs() > 0.0 {
            d[(k, k)] = 1.0 / l;
        }
    }
    &e.eigenvectors * d * e.eigenvectors.transpose()
}

/// A bounded least-squares fit: the optimum, its χ², and the Laplace covariance.
#[derive(Clone, Debug)]
pub struct Fit {
    pub x: Vec<f64>,
    pub chi2: f64,
    /// (JᵀWJ)⁻¹ at the optimum (pseudo-inverse where a parameter is not identified).
    pub cov: DMatrix<f64>,
    /// ln det(2π cov) over the identified directions.
    pub log_det_2pi_cov: f64,
    /// Standardised Jacobian at the optimum (rows: residuals).
    pub jac: DMatrix<f64>,
}

/// Minimises Σ r_i(x)² with `residuals` returning standardised residuals, x within
/// [lower, upper], from each start; Levenberg–Marquardt with a numeric Jacobian and a
/// projected step. Deterministic.
pub fn least_squares(residuals: &dyn Fn(&[f64]) -> Vec<f64>, starts: &[Vec<f64>], lower: &[f64], upper: &[f64]) -> Fit {
    let clamp = |x: &mut Vec<f64>| {
        for (k, v) in x.iter_mut().enumerate() {
            *v = v.clamp(lower[k], upper[k]);
        }
    };
    let cost = |x: &[f64]| residuals(x).iter().map(|r| r * r).sum::<f64>();
    let mut best: Option<(Vec<f64>, f64)> = None;
    for s in starts {
        let mut x = s.clone();
        clamp(&mut x);
        let mut c = cost(&x);
        let mut lambda = 1e-3;
        for _ in 0..200 {
            let r = residuals(&x);
            let j = jacobian(residuals, &x, &r, lower, upper);
            let g = j.transpose() * DVector::from_column_slice(&r);
            let h = j.transpose() * &j;
            let mut improved = false;
            for _ in 0..12 {
                let mut hd = h.clone();
                for k in 0..x.len() {
                    hd[(k, k)] += lambda * (h[(k, k)].abs() + 1e-12);
                }
                let Some(step) = hd.lu().solve(&(-&g)) else { break };
                let mut t: Vec<f64> = x.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
                clamp(&mut t);
                let ct = cost(&t);
                if ct < c - 1e-14 * (1.0 + c) {
                    let moved: f64 = t.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                    x = t;
                    c = ct;
                    lambda = (lambda * 0.3).max(1e-9);
                    improved = moved > 1e-12;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                break;
            }
        }
        if best.as_ref().is_none_or(|b| c < b.1) {
            best = Some((x, c));
        }
    }
    let (x, chi2) = best.expect("at least one start");
    let r = residuals(&x);
    let jac = jacobian(residuals, &x, &r, lower, upper);
    let h = jac.transpose() * &jac;
    let cov = pinv_sym(&h, 1e-12);
    let e = cov.clone().symmetric_eigen();
    let log_det_2pi_cov = e.eigenvalues.iter().filter(|l| **l > 0.0).map(|l| (2.0 * std::f64::consts::PI * l).ln()).sum();
    Fit { x, chi2, cov, log_det_2pi_cov, jac }
}

/// Forward/backward differences that stay inside the bounds.
fn jacobian(residuals: &dyn Fn(&[f64]) -> Vec<f64>, x: &[f64], r: &[f64], lower: &[f64], upper: &[f64]) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(r.len(), x.len());
    for k in 0..x.len() {
        let span = (upper[k] - lower[k]).abs().max(1e-12);
        let mut h = 1e-6 * span.clamp(1e-9, 1.0);
        if x[k] + h > upper[k] {
            h = -h;
        }
        let mut t = x.to_vec();
        t[k] += h;
        let rt = residuals(&t);
        for i in 0..r.len() {
            j[(i, k)] = (rt[i] - r[i]) / h;
        }
    }
    j
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_squares_recovers_a_line_and_its_covariance() {
        // y = 2 + 3x with unit noise-free data: χ² = 0, cov = (XᵀX)⁻¹.
        let xs = [0.0, 1.0, 2.0, 3.0];
        let res = |p: &[f64]| xs.iter().map(|x| 2.0 + 3.0 * x - (p[0] + p[1] * x)).collect::<Vec<_>>();
        let f = least_squares(&res, &[vec![0.0, 0.0]], &[-10.0, -10.0], &[10.0, 10.0]);
        assert!((f.x[0] - 2.0).abs() < 1e-8 && (f.x[1] - 3.0).abs() < 1e-8 && f.chi2 < 1e-14);
        // (XᵀX)⁻¹ for x = 0..3: [[0.7, −0.3], [−0.3, 0.2]].
        assert!((f.cov[(0, 0)] - 0.7).abs() < 1e-6 && (f.cov[(1, 1)] - 0.2).abs() < 1e-6 && (f.cov[(0, 1)] + 0.3).abs() < 1e-6);
        // The intercept's variance with the slope known: 1/n.
        assert!((variance_with_rest_known(&f, 1, 0) - 0.25).abs() < 1e-6);
        // A bound holds.
        let g = least_squares(&res, &[vec![0.0, 0.0]], &[-10.0, -10.0], &[10.0, 2.5]);
        assert!((g.x[1] - 2.5).abs() < 1e-12);
    }

    #[test]
    fn tails_keep_precision_far_out_and_rank_across_dof() {
        // P(χ²₁ ≥ 200) = erfc(10) ≈ 2.09e-45: 1 − cdf would give 0.
        let p = chi2_sf(200.0, 1.0);
        assert!(p > 1.5e-45 && p < 2.5e-45, "{p}");
        assert!(normal_two_sided(10.0) > 1e-24);
        // χ²₂'s tail is exp(−x/2) exactly; beyond the underflow the asymptote carries on.
        assert!((chi2_ln_sf(114.0, 2.0) + 57.0).abs() < 1e-9);
        assert!((chi2_ln_sf(2000.0, 2.0) + 1000.0).abs() < 1e-6);
        assert!(chi2_ln_sf(120.0, 1.0) < chi2_ln_sf(114.0, 2.0) && chi2_ln_sf(3000.0, 1.0) < chi2_ln_sf(2990.0, 2.0));
    }

    #[test]
    fn student_quantiles_and_effective_dof() {
        // Tables: t₀.₉₅ = 6.314 (ν = 1), 2.132 (ν = 4), → 1.645.
        assert!((t_quantile(0.95, 1.0) - 6.3138).abs() < 1e-3);
        assert!((t_quantile(0.95, 4.0) - 2.1318).abs() < 1e-3);
        assert!((t_quantile(0.95, f64::INFINITY) - 1.6449).abs() < 1e-3);
        // Half the variance estimated on 1 dof: ν_eff = 4; none estimated: ∞.
        assert!((welch_satterthwaite(2.0, 1.0, 1.0) - 4.0).abs() < 1e-12);
        assert!(welch_satterthwaite(2.0, 0.0, 1.0).is_infinite());
    }

    #[test]
    fn step_down_min_p_knows_how_its_checks_correlate() {
        use rand::SeedableRng;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let b = 20000;
        // Five independent checks: the smallest p is adjusted as Šidák's 1 − (1 − p)⁵ …
        let indep: Vec<Vec<f64>> = (0..b).map(|_| (0..5).map(|_| normal_two_sided(gauss(&mut rng))).collect()).collect();
        let obs = [0.002, 0.3, 0.5, 0.7, 0.9];
        let a = step_down_min_p(&obs, &indep);
        let sidak = 1.0 - (1.0f64 - 0.002).powi(5);
        assert!((a[0] - sidak).abs() < 0.003, "{} against Šidák {sidak}", a[0]);
        // … and never below Holm's bound by more than the draws' resolution where they are
        // independent (step-down: the second is adjusted over four, not five).
        assert!((a[1] - (1.0 - 0.7f64.powi(4))).abs() < 0.02, "{}", a[1]);
        // Five copies of one check: no multiplicity at all, the adjusted p is the raw p.
        let same: Vec<Vec<f64>> = (0..b).map(|_| vec![normal_two_sided(gauss(&mut rng)); 5]).collect();
        let c = step_down_min_p(&[0.002, 0.002, 0.002, 0.002, 0.002], &same);
        assert!(c.iter().all(|v| (v - 0.002).abs() < 0.0015), "{c:?}");
        // A nominal formula that is conservative (the true null sd is 0.5, not 1) is
        // calibrated by the draws: |z| = 1.5 has nominal p 0.134 but true p 0.0027.
        let narrow: Vec<Vec<f64>> = (0..b).map(|_| vec![normal_two_sided(0.5 * gauss(&mut rng))]).collect();
        let d = step_down_min_p(&[normal_two_sided(1.5)], &narrow);
        assert!((d[0] - 0.0027).abs() < 0.0015, "{}", d[0]);
        // Monotone in the observed order; resolution 1/(draws + 1).
        assert!(a.windows(2).all(|w| w[0] <= w[1]));
        assert!(step_down_min_p(&[0.0], &indep)[0] >= 1.0 / (b as f64 + 1.0));
    }

    #[test]
    fn holm_and_tails() {
        let a = holm(&[0.01, 0.04, 0.03]);
        assert!((a[0] - 0.03).abs() < 1e-12 && (a[2] - 0.06).abs() < 1e-12 && (a[1] - 0.06).abs() < 1e-12);
        assert!((chi2_sf(3.841, 1.0) - 0.05).abs() < 1e-3);
        assert!((normal_two_sided(1.96) - 0.05).abs() < 1e-3);
        // Two of 10 beyond 3σ: rare.
        assert!(second_largest_tail(3.0, 10) < 0.001);
    }
}
