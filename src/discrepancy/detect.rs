//! Detection (DESIGN §4.10): at the base fit, standardised residuals z_i = (y_i − ŷ_i)/s_i;
//! a global χ² test; the implausibility I₂ (second-largest |z|, history matching); for every
//! observable and condition variable the slope and curvature of z against the condition; the
//! mean z of every observable and the contrast of every two (the sign pattern across tests:
//! "σt over while σc under"); a drift map (one base parameter refitted per condition level,
//! its slope against the condition); and the screen's score test of every library candidate
//! (its signature with what the base can mimic projected out: the most powerful test against
//! the alternatives the library names, where the generic checks above spread a small constant
//! shift over several observables and miss it). The family is Holm-corrected; detection fires
//! when any adjusted p < α, so a false alarm on data without an effect stays at α whatever the
//! family's size.

use super::model::{Spec, Surrogate};
use super::screen::Screened;
use super::stats::{self, Fit};
use serde::Serialize;

#[derive(Clone, Debug, Serialize)]
pub struct Check {
    pub name: String,
    pub statistic: f64,
    pub p: f64,
    pub p_holm: f64,
    pub fired: bool,
    pub detail: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Drift {
    pub parameter: String,
    pub condition: String,
    /// Refitted parameter per level: (level, value, sd).
    pub levels: Vec<(f64, f64, f64)>,
    /// d ln θ per unit of the condition's trend scale (ln for log conditions) and its sd.
    pub slope: f64,
    pub slope_sd: f64,
    pub p: f64,
    pub sentence: String,
}

pub struct Detection {
    pub fit: Fit,
    /// Standardised residual of every datum in the likelihood (parallel to `Surrogate::used`).
    pub z: Vec<f64>,
    pub chi2: f64,
    pub dof: f64,
    pub checks: Vec<Check>,
    pub drift: Vec<Drift>,
    pub fired: bool,
}

/// Detection at the base fit `fit` (of `s.used`): the generic checks, the screen's score test
/// of each visible candidate (`screened`, from the same fit), Holm's correction at α.
pub fn detect(s: &Surrogate, fit: Fit, screened: &[Screened], alpha: f64) -> Detection {
    let study = s.study;
    let base = Spec::base();
    let (z, chi2, dof) = s.data_misfit(&base, &fit);
    let n = z.len();
    let mut checks = Vec::new();
    checks.push(Check { name: "global χ²".into(), statistic: chi2, p: stats::chi2_sf(chi2, dof), p_holm: 1.0, fired: false, detail: format!("χ² = {chi2:.2} on {dof} degrees of freedom") });
    let mut abs: Vec<f64> = z.iter().map(|v| v.abs()).collect();
    abs.sort_by(|a, b| b.total_cmp(a));
    if n >= 2 {
        let i2 = abs[1];
        checks.push(Check {
            name: "implausibility I₂".into(),
            statistic: i2,
            p: stats::second_largest_tail(i2, n),
            p_holm: 1.0,
            fired: false,
            detail: format!("second-largest |z| = {i2:.2} (> 3: no base parameter set matches)"),
        });
    }
    // Per observable: mean z (sign pattern) and trends against each condition.
    let mut obs: Vec<_> = s.used.iter().map(|&i| s.data[i].observable).collect();
    obs.sort();
    obs.dedup();
    let mut means = Vec::with_capacity(obs.len());
    for o in &obs {
        let idx: Vec<usize> = (0..n).filter(|&k| s.data[s.used[k]].observable == *o).collect();
        let zm = idx.iter().map(|&k| z[k]).sum::<f64>() / idx.len() as f64;
        means.push((zm, idx.len() as f64));
        let stat = zm * (idx.len() as f64).sqrt();
        checks.push(Check {
            name: format!("mean z of {}", o.name()),
            statistic: stat,
            p: stats::normal_two_sided(stat),
            p_holm: 1.0,
            fired: false,
            detail: format!("mean z = {zm:+.2} over {} data", idx.len()),
        });
        for (c, cond) in study.conditions.iter().enumerate() {
            let pts: Vec<(f64, f64)> = idx.iter().filter_map(|&k| s.data[s.used[k]].conditions[c].map(|v| (cond.t(v), z[k]))).collect();
            let mut levels: Vec<f64> = pts.iter().map(|p| p.0).collect();
            levels.sort_by(f64::total_cmp);
            levels.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
            if levels.len() < 2 || pts.len() < 3 {
                continue;
            }
            let mean = levels.iter().sum::<f64>() / levels.len() as f64;
            let x: Vec<f64> = pts.iter().map(|p| p.0 - mean).collect();
            let y: Vec<f64> = pts.iter().map(|p| p.1).collect();
            if let Some((coef, se)) = stats::regression(&x, &y, false) {
                let t = coef[1] / se[1];
                checks.push(Check {
                    name: format!("slope of z({}) on {}", o.name(), cond.name),
                    statistic: t,
                    p: stats::normal_two_sided(t),
                    p_holm: 1.0,
                    fired: false,
                    detail: format!("dz/d{} = {:+.3} ± {:.3}", scale_name(cond), coef[1], se[1]),
                });
            }
            if levels.len() >= 3
                && let Some((coef, se)) = stats::regression(&x, &y, true)
            {
                let t = coef[2] / se[2];
                checks.push(Check {
                    name: format!("curvature of z({}) on {}", o.name(), cond.name),
                    statistic: t,
                    p: stats::normal_two_sided(t),
                    p_holm: 1.0,
                    fired: false,
                    detail: format!("d²z/d{}² = {:+.3} ± {:.3}", scale_name(cond), 2.0 * coef[2], 2.0 * se[2]),
                });
            }
        }
    }
    // Across observables: the contrast of their mean z, the pattern one base parameter cannot
    // make ("σt over while σc under" — a ratio the bonds' strengths fix moved). Each mean is
    // also tested alone above; the contrast sees a pattern whose halves stay each below the
    // threshold (the base fit splits a ratio change between the two).
    for (a, oa) in obs.iter().enumerate() {
        for (b, ob) in obs.iter().enumerate().skip(a + 1) {
            let ((za, na), (zb, nb)) = (means[a], means[b]);
            let stat = (za - zb) / (1.0 / na + 1.0 / nb).sqrt();
            checks.push(Check {
                name: format!("contrast of {} against {}", oa.name(), ob.name()),
                statistic: stat,
                p: stats::normal_two_sided(stat),
                p_holm: 1.0,
                fired: false,
                detail: format!("mean z {za:+.2} against {zb:+.2}"),
            });
        }
    }
    let drift = drift_map(s, &fit.x);
    for d in &drift {
        checks.push(Check { name: format!("drift of {} with {}", d.parameter, d.condition), statistic: d.slope / d.slope_sd, p: d.p, p_holm: 1.0, fired: false, detail: d.sentence.clone() });
    }
    for c in screened.iter().filter(|c| c.visible) {
        checks.push(Check {
            name: format!("library score of {}", c.effect),
            statistic: c.score,
            p: c.p,
            p_holm: 1.0,
            fired: false,
            detail: format!("T = {:.2} on {} dof (its signature less what the base mimics)", c.score, c.dof),
        });
    }
    let ps: Vec<f64> = checks.iter().map(|c| c.p).collect();
    let adj = stats::holm(&ps);
    let mut fired = false;
    for (c, a) in checks.iter_mut().zip(adj) {
        c.p_holm = a;
        c.fired = a < alpha;
        fired |= c.fired;
    }
    Detection { fit, z, chi2, dof, checks, drift, fired }
}

fn scale_name(c: &super::study::Condition) -> String {
    match c.scale {
        crate::calibrate::config::Scale::Log => format!("ln {}", c.name),
        crate::calibrate::config::Scale::Linear => c.name.clone(),
    }
}

/// Refits each base parameter alone per level of each condition (others at the base fit) and
/// regresses the refitted values on the condition.
fn drift_map(s: &Surrogate, x0: &[f64]) -> Vec<Drift> {
    let study = s.study;
    let base = Spec::base();
    let lay = s.layout(&base);
    let mut out = Vec::new();
    for (j, param) in study.params.iter().enumerate() {
        for (c, cond) in study.conditions.iter().enumerate() {
            let mut levels: Vec<f64> = s.used.iter().filter_map(|&i| s.data[i].conditions[c]).collect();
            levels.sort_by(f64::total_cmp);
            levels.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * a.abs().max(b.abs()));
            if levels.len() < 3 {
                continue;
            }
            let mut per = Vec::new();
            for lv in &levels {
                let subset: Vec<usize> = s.used.iter().copied().filter(|&i| super::data::close(s.data[i].conditions[c], Some(*lv))).collect();
                let res = |t: &[f64]| {
                    let mut x = x0.to_vec();
                    x[j] = t[0];
                    s.residuals(&base, &lay, &x, &subset)
                };
                let (lo, hi) = (lay.lower[j] - 1.0, lay.upper[j] + 1.0);
                let f = stats::least_squares(&res, &[vec![x0[j]]], &[lo], &[hi]);
                let sd = f.cov[(0, 0)].sqrt();
                // A parameter these data do not see at this level carries no information.
                if sd.is_finite() && sd > 0.0 && sd < 10.0 {
                    per.push((*lv, f.x[0], sd));
                }
            }
            if per.len() < 3 {
                continue;
            }
            // Weighted regression of ξ on the condition.
            let w: Vec<f64> = per.iter().map(|p| 1.0 / (p.2 * p.2)).collect();
            let xs: Vec<f64> = per.iter().map(|p| cond.t(p.0)).collect();
            let sw: f64 = w.iter().sum();
            let mx = xs.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / sw;
            let my = per.iter().zip(&w).map(|(p, w)| p.1 * w).sum::<f64>() / sw;
            let sxx: f64 = xs.iter().zip(&w).map(|(x, w)| w * (x - mx).powi(2)).sum();
            if sxx <= 0.0 {
                continue;
            }
            let slope = xs.iter().zip(&per).zip(&w).map(|((x, p), w)| w * (x - mx) * (p.1 - my)).sum::<f64>() / sxx;
            let slope_sd = (1.0 / sxx).sqrt();
            let p = stats::normal_two_sided(slope / slope_sd);
            let per_decade = match cond.scale {
                crate::calibrate::config::Scale::Log => format!("{:+.1} % per decade of {}", 100.0 * ((slope * std::f64::consts::LN_10).exp() - 1.0), cond.name),
                crate::calibrate::config::Scale::Linear => format!("{:+.1} % per unit of {}", 100.0 * (slope.exp() - 1.0), cond.name),
            };
            let sentence = format!("{} must change {per_decade} to match each level alone (p = {p:.2e})", param.name);
            out.push(Drift {
                parameter: param.name.clone(),
                condition: cond.name.clone(),
                levels: per.iter().map(|(l, x, sd)| (*l, param.at(*x), sd * param.at(*x))).collect(),
                slope,
                slope_sd,
                p,
                sentence,
            });
        }
    }
    out
}
