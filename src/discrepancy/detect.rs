//! Detection (DESIGN §4.10): at the base fit, standardised residuals z_i = (y_i − ŷ_i)/s_i;
//! a global χ² test; the implausibility I₂ (second-largest |z|, history matching); for every
//! observable and condition variable the slope and curvature of z against the condition; the
//! mean z of every observable and the contrast of every two (the sign pattern across tests:
//! "σt over while σc under"); a drift map (one base parameter refitted per condition level,
//! its slope against the condition); and the screen's score test of every library candidate
//! (its signature with what the base can mimic projected out: the most powerful test against
//! the alternatives the library names, where the generic checks above spread a small constant
//! shift over several observables and miss it). Detection fires when any check's
//! family-adjusted p < α, so a false alarm on data without an effect stays at α whatever the
//! family's size.
//!
//! The family correction (`rules.family`). By default Holm's step-down, as DESIGN §4.10 asks:
//! valid whatever the checks' dependence, and conservative — it ignores that the checks
//! correlate (a slope and a drift of one observable, the contrasts that share a mean) and that
//! the residuals after the refit vary less than one, so the nominal p of a mean or a trend of
//! z is itself conservative. `max_t` takes both into account: the Westfall–Young step-down minP
//! over a parametric bootstrap of the null — data drawn from the fitted base model (its base
//! parameters, the packing offsets from their prior, unit-variance errors on the standardised
//! scale), each refitted, rescreened and checked as the data were.
//!
//! Measured (`max_t_holds_its_level_on_data_from_the_null`, the closed-form lab battery, data
//! sets drawn from its base model; BPM_NULL_CHECK="0.01,2000,1000"): at α = 0.01 Holm fires on
//! 13/2000 (0.65 %), max-T on 29/2000 (1.45 % ± 0.27 %); at α = 0.1, 7/150 and 14/150. A
//! linearised null (r* = P·e at the fit, no refits) was tried first: 36/2000 at α = 0.01, the
//! real refits' extreme tail being heavier than the linear one. On the closed-form suite the
//! linearised max-T changed no verdict (the crusher decoy's curvature test: adjusted 0.011
//! against Holm's 0.019, both above α).

use super::model::{Spec, Surrogate};
use super::screen::{self, Screened};
use super::stats::{self, Fit};
use super::study::{FamilyCorrection, Rules};
use rand::SeedableRng;
use serde::Serialize;

#[derive(Clone, Debug, Serialize)]
pub struct Check {
    pub name: String,
    pub statistic: f64,
    pub p: f64,
    /// p adjusted for the family (max-T or Holm, as `Detection::correction` says).
    pub p_adjusted: f64,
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
    /// The family correction, in words.
    pub correction: String,
}

/// Detection at the base fit `fit` (of `s.used`): the generic checks, the screen's score test
/// of each visible candidate (`screened`, from the same fit), the family corrected as `rules`
/// say (the bootstrap seeded from `seed`; `failed` as given to the screen).
pub fn detect(s: &Surrogate, fit: Fit, screened: &[Screened], rules: &Rules, seed: u64, failed: &[(String, String)]) -> Detection {
    let (z, chi2, dof) = s.data_misfit(&Spec::base(), &fit);
    let (checks, drift) = family(s, &fit, &z, chi2, dof, screened);
    let ps: Vec<f64> = checks.iter().map(|c| c.p).collect();
    let (adj, correction) = match rules.family {
        FamilyCorrection::Holm => (stats::holm(&ps), format!("Holm's step-down over {} checks", ps.len())),
        FamilyCorrection::MaxT => {
            let names: Vec<&str> = checks.iter().map(|c| c.name.as_str()).collect();
            let draws = null_family(s, &fit, &names, rules.null_draws, seed, failed);
            (stats::step_down_min_p(&ps, &draws), format!("max-T (Westfall–Young step-down minP) over {} checks, {} parametric-bootstrap draws of the base model", ps.len(), rules.null_draws))
        }
    };
    let mut fired = false;
    let mut checks = checks;
    for (c, a) in checks.iter_mut().zip(adj) {
        c.p_adjusted = a;
        c.fired = a < rules.alpha;
        fired |= c.fired;
    }
    Detection { fit, z, chi2, dof, checks, drift, fired, correction }
}

/// Every check's nominal p on `count` data sets drawn from the base model at `fit` (its base
/// parameters, the packing offsets drawn from their prior, a unit normal error per datum on
/// the standardised scale), each refitted, screened and checked in full. A check
/// a draw does not make (a drift level that draw's refit cannot see) counts as p = 1.
fn null_family(s: &Surrogate, fit: &Fit, names: &[&str], count: usize, seed: u64, failed: &[(String, String)]) -> Vec<Vec<f64>> {
    let base = Spec::base();
    let lay = s.layout(&base);
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xFA3111);
    let mut star = s.clone();
    (0..count)
        .map(|_| {
            let mut x = fit.x.clone();
            let delta = s.draw_offsets(&mut rng);
            x[lay.offset_at..lay.offset_at + delta.len()].copy_from_slice(&delta);
            for i in 0..s.data.len() {
                star.y[i] = s.predict(&base, &lay, &x, i) + s.s_of(&base, i) * stats::gauss(&mut rng);
            }
            let f = star.fit(&base, &star.used);
            let scr = screen::screen(&star, &f.x, failed);
            let (z, chi2, dof) = star.data_misfit(&base, &f);
            let (checks, _) = family(&star, &f, &z, chi2, dof, &scr);
            names.iter().map(|n| checks.iter().find(|c| c.name == *n).map_or(1.0, |c| c.p)).collect()
        })
        .collect()
}

/// The family's checks (raw p) and the drift map at a base fit with residuals `z`.
fn family(s: &Surrogate, fit: &Fit, z: &[f64], chi2: f64, dof: f64, screened: &[Screened]) -> (Vec<Check>, Vec<Drift>) {
    let study = s.study;
    let n = z.len();
    let mut checks = Vec::new();
    let mut push = |name: String, statistic: f64, p: f64, detail: String| checks.push(Check { name, statistic, p, p_adjusted: 1.0, fired: false, detail });
    push("global χ²".into(), chi2, stats::chi2_sf(chi2, dof), format!("χ² = {chi2:.2} on {dof} degrees of freedom"));
    let mut abs: Vec<f64> = z.iter().map(|v| v.abs()).collect();
    abs.sort_by(|a, b| b.total_cmp(a));
    if n >= 2 {
        let i2 = abs[1];
        push("implausibility I₂".into(), i2, stats::second_largest_tail(i2, n), format!("second-largest |z| = {i2:.2} (> 3: no base parameter set matches)"));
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
        push(format!("mean z of {}", o.name()), stat, stats::normal_two_sided(stat), format!("mean z = {zm:+.2} over {} data", idx.len()));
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
                push(format!("slope of z({}) on {}", o.name(), cond.name), t, stats::normal_two_sided(t), format!("dz/d{} = {:+.3} ± {:.3}", scale_name(cond), coef[1], se[1]));
            }
            if levels.len() >= 3
                && let Some((coef, se)) = stats::regression(&x, &y, true)
            {
                let t = coef[2] / se[2];
                push(format!("curvature of z({}) on {}", o.name(), cond.name), t, stats::normal_two_sided(t), format!("d²z/d{}² = {:+.3} ± {:.3}", scale_name(cond), 2.0 * coef[2], 2.0 * se[2]));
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
            push(format!("contrast of {} against {}", oa.name(), ob.name()), stat, stats::normal_two_sided(stat), format!("mean z {za:+.2} against {zb:+.2}"));
        }
    }
    let drift = drift_map(s, &fit.x);
    for d in &drift {
        push(format!("drift of {} with {}", d.parameter, d.condition), d.slope / d.slope_sd, d.p, d.sentence.clone());
    }
    for c in screened.iter().filter(|c| c.visible) {
        push(format!("library score of {}", c.effect), c.score, c.p, format!("T = {:.2} on {} dof (its signature less what the base mimics)", c.score, c.dof));
    }
    (checks, drift)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discrepancy::{data, design, model, simulator::Simulator, study};

    /// The closed-form lab study's surrogate on its template's conditions.
    fn lab_surrogate(st: &study::Study) -> model::Surrogate<'_> {
        let sim = crate::discrepancy::closed_form::ClosedForm::new(st).unwrap();
        let all = data::read(&st.measured, st, &sim.defaults(st).unwrap()).unwrap();
        let (fit, _) = data::split(st, &all).unwrap();
        let plan = design::Plan::new(st, &sim, &fit);
        let recs = sim.run_progress(&plan.jobs(st), false, "design").unwrap();
        let records = design::Records::sort(&plan, recs);
        let models = design::surrogates(st, &plan, &records, &fit).unwrap();
        model::Surrogate::new(st, fit, models)
    }

    /// The family's false-alarm rate is its level: data sets drawn from a base model (its
    /// fitted parameters, packing offsets from their prior, unit-variance errors), each
    /// refitted and tested in full, fire at α under max-T within the binomial scatter; Holm,
    /// valid but conservative, fires less.
    #[test]
    fn max_t_holds_its_level_on_data_from_the_null() {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("analysis/discrepancy/closed-form/lab.toml");
        let st = study::load(&file).unwrap();
        let mut s = lab_surrogate(&st);
        let base = model::Spec::base();
        let lay = s.layout(&base);
        let x_true = s.fit(&base, &s.used).x;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        // BPM_NULL_CHECK="α,sets,draws" runs it larger (the note's α = 0.01 figure).
        let knobs: Vec<f64> = std::env::var("BPM_NULL_CHECK").map_or(vec![0.1, 150.0, 200.0], |v| v.split(',').map(|x| x.parse().unwrap()).collect());
        let (alpha, sets) = (knobs[0], knobs[1] as u64);
        let mut rules = st.rules.clone();
        rules.alpha = alpha;
        rules.null_draws = knobs[2] as usize;
        rules.family = FamilyCorrection::MaxT;
        let mut holm_rules = rules.clone();
        holm_rules.family = FamilyCorrection::Holm;
        let (mut fired, mut fired_holm) = (0, 0);
        for d in 0..sets {
            let mut x = x_true.clone();
            let delta = s.draw_offsets(&mut rng);
            x[lay.offset_at..lay.offset_at + delta.len()].copy_from_slice(&delta);
            s.y = (0..s.data.len()).map(|i| s.predict(&base, &lay, &x, i) + s.s[i] * stats::gauss(&mut rng)).collect();
            let f = s.fit(&base, &s.used);
            let scr = screen::screen(&s, &f.x, &[]);
            fired += detect(&s, f.clone(), &scr, &rules, d, &[]).fired as usize;
            fired_holm += detect(&s, f, &scr, &holm_rules, d, &[]).fired as usize;
        }
        let rate = fired as f64 / sets as f64;
        let sd = (alpha * (1.0 - alpha) / sets as f64).sqrt();
        eprintln!("false alarms at α = {alpha}: max-T {fired}/{sets}, Holm {fired_holm}/{sets}");
        assert!((rate - alpha).abs() < 3.0 * sd, "max-T fires {rate} on null data, α = {alpha} ± {sd:.3}");
        assert!(fired_holm <= fired, "Holm {fired_holm} should not fire more than max-T {fired}");
    }
}
