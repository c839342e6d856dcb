//! Naming (DESIGN §4.10): the screen's survivors, their pairs, the base and the generic trend
//! are each fitted jointly with the base parameters and ranked by leave-one-condition-out
//! predictive log density (with its paired standard error against the base) and by Laplace
//! evidence; a bootstrap over the data counts how often each effect is in the winning model.
//!
//! Rules: `named` only when the winner beats the base clearly on the held-out folds (gain >
//! `clear_nats` and either > `clear_se` paired standard errors or > `decisive_nats`), its 90 % interval excludes the null
//! and it is not pinned to a bound, and the generic trend is not separated from it (clearly
//! better on the folds, or by 2 `tie_nats` of evidence); the winner is the passing model
//! separated from every other passing one (clearly better on the folds, or by 2 `tie_nats`
//! of Laplace evidence — where it is behind on the folds only if within `tie_nats` there and
//! with fewer parameters);
//! `indistinguishable` when no passing model is separated from all the others — then the
//! best by the folds and those it is not separated from are listed, with the next test that
//! best separates them; `unexplained` when detection fired but no physical candidate
//! passes. A second effect is named only if the pair beats the single by the same rules.

use super::model::{Layout, Spec, Surrogate};
use super::stats::Fit;
use rand::{RngExt, SeedableRng};
use serde::Serialize;

/// One fitted model.
#[derive(Clone, Debug, Serialize)]
pub struct Ranked {
    pub model: String,
    #[serde(skip)]
    pub spec: Spec,
    pub chi2: f64,
    pub parameters: usize,
    /// Leave-one-condition-out log predictive density, summed over the folds.
    pub elpd: f64,
    /// Per fold.
    pub elpd_folds: Vec<f64>,
    /// Per datum (in `Surrogate::used` order), each predicted from the fold that left it out.
    #[serde(skip)]
    pub elpd_points: Vec<f64>,
    /// Gain over the base and its paired standard error.
    pub gain: f64,
    pub gain_se: f64,
    pub log_evidence: f64,
    /// Effect parameters: (name, value, 90 % low, 90 % high, pinned to a bound).
    pub effect_parameters: Vec<(String, f64, f64, f64, bool)>,
    /// Base parameters (physical values) at this fit.
    pub base_parameters: Vec<(String, f64)>,
    pub bootstrap_wins: f64,
    #[serde(skip)]
    pub fit: Option<Fit>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Naming {
    pub verdict: String,
    pub effects: Vec<String>,
    pub models: Vec<Ranked>,
    /// Share of bootstrap resamples whose winner contains each effect.
    pub inclusion: Vec<(String, f64)>,
    pub next_test: Option<String>,
    pub reasons: Vec<String>,
    #[serde(skip)]
    pub chosen: Option<Spec>,
}

/// The held-out folds: the used data grouped by their condition levels (leave one condition
/// out); with fewer than three levels there is nothing to hold out that way, and each datum is
/// its own fold.
fn groups(s: &Surrogate) -> Vec<Vec<usize>> {
    let by_condition = condition_groups(s);
    if by_condition.len() >= 3 { by_condition } else { s.used.iter().map(|&i| vec![i]).collect() }
}

fn condition_groups(s: &Surrogate) -> Vec<Vec<usize>> {
    let mut keys: Vec<Vec<Option<f64>>> = Vec::new();
    let mut out: Vec<Vec<usize>> = Vec::new();
    for &i in &s.used {
        let k = s.data[i].conditions.clone();
        match keys.iter().position(|x| x.len() == k.len() && x.iter().zip(&k).all(|(a, b)| super::data::close(*a, *b))) {
            Some(g) => out[g].push(i),
            None => {
                keys.push(k);
                out.push(vec![i]);
            }
        }
    }
    out
}

/// Predictive variance of datum i from the fit's parameter covariance.
fn pred_var(s: &Surrogate, spec: &Spec, lay: &Layout, fit: &Fit, i: usize) -> f64 {
    let n = fit.x.len();
    let y0 = s.predict(spec, lay, &fit.x, i);
    let mut g = vec![0.0; n];
    for k in 0..n {
        let span = (lay.upper[k] - lay.lower[k]).abs().max(1e-12);
        let mut h = 1e-6 * span.clamp(1e-9, 1.0);
        if fit.x[k] + h > lay.upper[k] {
            h = -h;
        }
        let mut x = fit.x.clone();
        x[k] += h;
        g[k] = (s.predict(spec, lay, &x, i) - y0) / h;
    }
    let mut v = 0.0;
    for a in 0..n {
        for b in 0..n {
            v += g[a] * fit.cov[(a, b)] * g[b];
        }
    }
    // An unidentified direction (pseudo-inverse dropped it) leaves the prediction unsupported.
    v.max(0.0)
}

/// A model's data χ² at its fit and the probability of one at least as large under its noise.
fn misfit(s: &Surrogate, m: &Ranked) -> (f64, f64, f64) {
    let (_, chi2, dof) = s.data_misfit(&m.spec, m.fit.as_ref().expect("fitted"));
    (chi2, dof, super::stats::chi2_sf(chi2, dof))
}

/// Does the model fit the data to their noise (its χ² not rejected at the detection's α)?
fn fits(s: &Surrogate, m: &Ranked) -> bool {
    misfit(s, m).2 >= s.study.rules.alpha
}

pub fn evaluate(s: &Surrogate, spec: &Spec, folds: &[Vec<usize>]) -> Ranked {
    let study = s.study;
    let lay = s.layout(spec);
    let fit = s.fit(spec, &s.used);
    let mut elpd_folds = Vec::new();
    let mut elpd_points = vec![0.0; s.used.len()];
    for g in folds {
        let train: Vec<usize> = s.used.iter().copied().filter(|i| !g.contains(i)).collect();
        let f = s.fit(spec, &train);
        let mut lpd = 0.0;
        for &i in g {
            let mu = s.predict(spec, &lay, &f.x, i);
            let var = s.s_of(spec, i).powi(2) + pred_var(s, spec, &lay, &f, i);
            let r = s.y[i] - mu;
            let l = if r.is_finite() { -0.5 * (2.0 * std::f64::consts::PI * var).ln() - 0.5 * r * r / var } else { -1e6 };
            lpd += l;
            elpd_points[s.used.iter().position(|&u| u == i).expect("used")] = l;
        }
        elpd_folds.push(lpd);
    }
    // Laplace evidence with uniform priors over the bounds.
    // (The offsets' Gaussian priors are in χ² and the normalisation already.)
    let log_prior: f64 = lay.lower[..lay.flat].iter().zip(&lay.upper[..lay.flat]).map(|(a, b)| -(b - a).ln()).sum();
    let log_evidence = -0.5 * fit.chi2 + s.log_norm(spec, &s.used) + 0.5 * fit.log_det_2pi_cov + log_prior;
    let mut effect_parameters = Vec::new();
    for (e, &k) in spec.effects.iter().enumerate() {
        let c = &study.candidates[k];
        for (j, par) in c.effect.parameters().iter().enumerate() {
            let at = lay.effect_at[e] + j;
            let v = fit.x[at];
            let sd = fit.cov[(at, at)].max(0.0).sqrt();
            let k = s.coverage_factor(&lay, &fit, at);
            let (lo, hi) = ((v - k * sd).max(lay.lower[at]), (v + k * sd).min(lay.upper[at]));
            let range = lay.upper[at] - lay.lower[at];
            let pinned = (v - lay.lower[at]).abs() < 1e-3 * range && par.null != lay.lower[at] || (lay.upper[at] - v).abs() < 1e-3 * range && par.null != lay.upper[at];
            effect_parameters.push((format!("{}.{}", c.name(), par.name), v, lo, hi, pinned));
        }
    }
    let base_parameters = study.params.iter().enumerate().map(|(j, b)| (b.name.clone(), b.at(fit.x[j]))).collect();
    Ranked {
        model: spec.name(study),
        spec: spec.clone(),
        chi2: fit.chi2,
        parameters: fit.x.len(),
        elpd: elpd_folds.iter().sum(),
        elpd_folds,
        elpd_points,
        gain: 0.0,
        gain_se: 0.0,
        log_evidence,
        effect_parameters,
        base_parameters,
        bootstrap_wins: 0.0,
        fit: Some(fit),
    }
}

/// Gain of `a` over `b` on the held-out folds and its paired standard error √(n var(dᵢ)) over
/// the pointwise differences (as `loo` computes it; a handful of folds gives too rough a
/// variance).
fn paired(a: &Ranked, b: &Ranked) -> (f64, f64) {
    let d: Vec<f64> = a.elpd_points.iter().zip(&b.elpd_points).map(|(x, y)| x - y).collect();
    let g = d.len() as f64;
    let mean = d.iter().sum::<f64>() / g;
    let var = if d.len() > 1 { d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (g - 1.0) } else { 0.0 };
    (d.iter().sum(), (g * var).sqrt())
}

/// Whether a model's effects all have intervals that exclude their null and sit off the
/// bounds.
fn identified(s: &Surrogate, r: &Ranked) -> Result<(), String> {
    let study = s.study;
    let mut k = 0;
    for &e in &r.spec.effects {
        let c = &study.candidates[e];
        let nulls = c.null();
        let mut excludes = false;
        for (j, _) in c.effect.parameters().iter().enumerate() {
            let (name, v, lo, hi, pinned) = &r.effect_parameters[k + j];
            if *pinned {
                return Err(format!("{name} = {v:.4} is pinned to a bound"));
            }
            excludes |= !(*lo <= nulls[j] && nulls[j] <= *hi);
        }
        if !excludes {
            return Err(format!("the 90 % interval of {} includes its null", c.name()));
        }
        k += c.effect.parameters().len();
    }
    Ok(())
}

pub fn name(s: &Surrogate, survivors: &[usize], seed: u64) -> Naming {
    let study = s.study;
    let rules = &study.rules;
    let folds = groups(s);
    let mut specs = vec![Spec::base()];
    if !s.trend.is_empty() {
        specs.push(Spec { effects: vec![], trend: true });
    }
    for &k in survivors {
        specs.push(Spec { effects: vec![k], trend: false });
    }
    for a in 0..survivors.len() {
        for b in a + 1..survivors.len() {
            specs.push(Spec { effects: vec![survivors[a], survivors[b]], trend: false });
        }
    }
    let mut models: Vec<Ranked> = specs.iter().map(|sp| evaluate(s, sp, &folds)).collect();
    let base = models[0].clone();
    for m in models.iter_mut() {
        let (g, se) = paired(m, &base);
        m.gain = g;
        m.gain_se = se;
    }
    bootstrap(s, &mut models, seed);
    let inclusion: Vec<(String, f64)> =
        survivors.iter().map(|&k| (study.candidates[k].name().to_string(), models.iter().filter(|m| m.spec.effects.contains(&k)).map(|m| m.bootstrap_wins).sum())).collect();
    // Clearly better: a gain beyond its paired standard error and a few nats, or a decisive
    // gain whatever the (heavy-tailed, few-fold) standard error says: an effect that lives in
    // the conditions at the edges concentrates its gain in a few data.
    let clear = |a: &Ranked, b: &Ranked| {
        let (g, se) = paired(a, b);
        g > rules.clear_nats && (g > rules.clear_se * se || g > rules.decisive_nats)
    };
    // Separated: clearly better on the held-out folds, or by a Bayes factor of e^(2 tie_nats).
    let separated = |a: &Ranked, b: &Ranked| clear(a, b) || a.log_evidence - b.log_evidence >= 2.0 * rules.tie_nats;
    let mut reasons = Vec::new();
    let trend = models.iter().find(|m| m.spec.trend && m.spec.effects.is_empty()).cloned();
    // Singles that pass the rules against the base and the trend; `clear_singles`: those
    // clear of the base and identified, before the trend's comparison.
    let mut passing: Vec<&Ranked> = Vec::new();
    let mut clear_singles: Vec<&Ranked> = Vec::new();
    for m in models.iter().filter(|m| m.spec.effects.len() == 1 && !m.spec.trend) {
        if !clear(m, &base) {
            reasons.push(format!("{}: held-out gain over the base {:+.2} ± {:.2} nats is not clear", m.model, m.gain, m.gain_se));
            continue;
        }
        if let Err(e) = identified(s, m) {
            reasons.push(format!("{}: {e}", m.model));
            continue;
        }
        clear_singles.push(m);
        // The catch-all beats a single only where the single leaves a misfit: one that fits
        // the data to their noise is not rejected for the library's form being a little off
        // nature's at the edges of the conditions.
        if let Some(t) = &trend
            && separated(t, m)
            && !fits(s, m)
        {
            reasons.push(format!("{}: the generic trend explains the data clearly better (elpd {:.2} vs {:.2}, ln Z {:.2} vs {:.2})", m.model, t.elpd, m.elpd, t.log_evidence, m.log_evidence));
            continue;
        }
        passing.push(m);
    }
    passing.sort_by(|a, b| b.elpd.total_cmp(&a.elpd));
    clear_singles.sort_by(|a, b| b.elpd.total_cmp(&a.elpd));
    let mut naming = Naming { verdict: "unexplained".into(), effects: vec![], models: vec![], inclusion, next_test: None, reasons, chosen: None };
    // A second effect is looked for only where the best single leaves the data misfit (its
    // χ² rejected against χ²(n − p) at α, as detection did for the base): with a single
    // that fits, any other effect that bends the same observables buys a few nats from the
    // difference between the library's form and nature's, and would be named falsely.
    // (The best single clear of the base, whether or not the trend beats it: a pair must not
    // be named for closing the gap between the library's form and nature's.)
    let single_fits = clear_singles.first().map(|m| {
        let (chi2, dof, p) = misfit(s, m);
        let fits = p >= rules.alpha;
        if fits {
            naming.reasons.push(format!("pairs not considered: {} alone fits the data (χ² = {chi2:.2} on {dof} degrees of freedom, p = {p:.3} ≥ α = {})", m.model, rules.alpha));
        }
        fits
    });
    // Pairs pass the same rules, and must clearly beat each of their own singles (both
    // effects needed) and the best passing single.
    let single_of = |k: usize| models.iter().find(|m| m.spec.effects == [k] && !m.spec.trend);
    let mut pairs: Vec<&Ranked> = Vec::new();
    for pr in models.iter().filter(|m| m.spec.effects.len() == 2 && single_fits != Some(true)) {
        if !clear(pr, &base) {
            continue;
        }
        if let Err(e) = identified(s, pr) {
            naming.reasons.push(format!("{}: {e}", pr.model));
            continue;
        }
        if let Some(t) = &trend
            && separated(t, pr)
        {
            continue;
        }
        if let Some(weaker) = pr.spec.effects.iter().filter_map(|&k| single_of(k)).find(|m| !clear(pr, m)) {
            let (g, se) = paired(pr, weaker);
            naming.reasons.push(format!("{}: no clear gain over {} alone ({g:+.2} ± {se:.2} nats)", pr.model, weaker.model));
            continue;
        }
        if let Some(best) = passing.first()
            && !clear(pr, best)
        {
            continue;
        }
        pairs.push(pr);
    }
    pairs.sort_by(|a, b| b.elpd.total_cmp(&a.elpd));
    let (pool, what): (&[&Ranked], &str) = if pairs.is_empty() { (&passing, "single") } else { (&pairs, "pair") };
    if let Some(first) = pool.first().copied() {
        // The winner is separated from every other: by the folds, or by the evidence — for the
        // best on the folds as `separated` says, and for one behind it only where their folds
        // tie (within `tie_nats`) and it has fewer parameters (Occam: it predicts as well with
        // less; between models of one size a Laplace evidence gap of a few nats is mostly the
        // priors' widths, and must not overturn the folds). Otherwise the best by elpd and
        // its ties.
        let occam = |a: &Ranked, b: &Ranked| a.elpd >= b.elpd || (a.elpd >= b.elpd - rules.tie_nats && a.parameters < b.parameters);
        let (w, tied) = winner(pool, |a, b| clear(a, b) || (a.log_evidence - b.log_evidence >= 2.0 * rules.tie_nats && occam(a, b)));
        let best = pool[w];
        let ties: Vec<&Ranked> = tied.iter().map(|&k| pool[k]).collect();
        debug_assert!(std::ptr::eq(best, first) || ties.is_empty());
        if ties.is_empty() {
            naming.verdict = "named".into();
            naming.effects = best.spec.effects.iter().map(|&e| study.candidates[e].name().to_string()).collect();
            naming.chosen = Some(best.spec.clone());
        } else {
            naming.verdict = "indistinguishable".into();
            naming.effects = std::iter::once(best).chain(ties.iter().copied()).map(|m| m.model.clone()).collect();
            naming.next_test = Some(next_test(s, best, ties[0]));
            naming.reasons.push(format!("{} {what} models explain the data equally well", 1 + ties.len()));
        }
    } else if let Some(t) = &trend {
        naming.reasons.push(format!("trend term: held-out gain over the base {:+.2} ± {:.2} nats", t.gain, t.gain_se));
    }
    naming.models = models;
    naming
}

/// Bootstrap over data rows: the winner of each resample by BIC (χ² + q ln n).
fn bootstrap(s: &Surrogate, models: &mut [Ranked], seed: u64) {
    let b = s.study.rules.bootstrap;
    if b == 0 {
        return;
    }
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xB007);
    let n = s.used.len();
    let mut wins = vec![0usize; models.len()];
    for _ in 0..b {
        let sample: Vec<usize> = (0..n).map(|_| s.used[rng.random_range(0..n)]).collect();
        let mut best = (f64::INFINITY, 0usize);
        for (k, m) in models.iter().enumerate() {
            let f = s.fit(&m.spec, &sample);
            let bic = f.chi2 + f.x.len() as f64 * (n as f64).ln();
            if bic < best.0 {
                best = (bic, k);
            }
        }
        wins[best.1] += 1;
    }
    for (m, w) in models.iter_mut().zip(wins) {
        m.bootstrap_wins = w as f64 / b as f64;
    }
}

/// The winner of a pool ranked best first: the first model separated from every other, else
/// the first; and the models the winner is not separated from (its ties).
fn winner<T>(pool: &[T], separated: impl Fn(&T, &T) -> bool) -> (usize, Vec<usize>) {
    let w = (0..pool.len()).find(|&a| (0..pool.len()).all(|b| a == b || separated(&pool[a], &pool[b]))).unwrap_or(0);
    (w, (0..pool.len()).filter(|&b| b != w && !separated(&pool[w], &pool[b])).collect())
}

/// The datum (existing test and condition, or the fit range's edges) where the two fitted
/// models' predictions differ most in units of the datum's sd.
fn next_test(s: &Surrogate, a: &Ranked, b: &Ranked) -> String {
    let (la, lb) = (s.layout(&a.spec), s.layout(&b.spec));
    let (fa, fb) = (a.fit.as_ref().expect("fitted"), b.fit.as_ref().expect("fitted"));
    let mut best: Option<(f64, usize)> = None;
    for i in 0..s.data.len() {
        let d = (s.predict(&a.spec, &la, &fa.x, i) - s.predict(&b.spec, &lb, &fb.x, i)).abs() / s.s[i];
        if d.is_finite() && best.is_none_or(|x| d > x.0) {
            best = Some((d, i));
        }
    }
    let Some((sep, i)) = best else { return "no datum separates them".into() };
    let d = &s.data[i];
    let conds = super::data::named_conditions(s.study, &super::data::Point::of(d));
    format!(
        "measure {} on test {} at {} more precisely or at levels beyond: there the fitted {} and {} differ by {sep:.2} sd (the largest separation among the fitted points); a condition outside the fitted range separates them further if their forms diverge",
        d.observable.name(),
        s.study.tests[d.test].name,
        conds.iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", "),
        a.model,
        b.model
    )
}

#[cfg(test)]
mod tests {
    use super::winner;

    /// (elpd, ln Z, parameters): separated = better on the folds by 2, or by 2 of evidence
    /// when ahead on the folds or within 1 there with fewer parameters (as `name` calls it with
    /// the default rules).
    fn sep(a: &(f64, f64, usize), b: &(f64, f64, usize)) -> bool {
        a.0 - b.0 > 2.0 || (a.1 - b.1 >= 2.0 && (a.0 >= b.0 || (a.0 >= b.0 - 1.0 && a.2 < b.2)))
    }

    #[test]
    fn a_fold_tie_goes_to_the_smaller_model_the_evidence_clearly_prefers() {
        // The best by the folds (two parameters) ties there with a one-parameter model the
        // evidence prefers by 8 nats.
        let pool = [(53.3, 41.9, 2), (53.1, 49.9, 1), (40.0, 30.0, 1)];
        assert_eq!(winner(&pool, sep), (1, vec![]));
        // Of one size, the evidence does not overturn the folds: a tie.
        let pool = [(27.82, 18.64, 1), (27.78, 20.71, 1)];
        assert_eq!(winner(&pool, sep), (0, vec![1]));
    }

    #[test]
    fn a_tie_on_both_is_a_tie_and_a_clear_best_wins_alone() {
        let pool = [(53.3, 45.0, 1), (53.1, 44.5, 1), (40.0, 30.0, 1)];
        assert_eq!(winner(&pool, sep), (0, vec![1]));
        let pool = [(60.0, 45.0, 1), (53.1, 44.5, 1)];
        assert_eq!(winner(&pool, sep), (0, vec![]));
        // The best on the folds wins by the evidence as before.
        let pool = [(27.82, 20.71, 1), (27.78, 18.64, 1)];
        assert_eq!(winner(&pool, sep), (0, vec![]));
        // The evidence does not overturn a lead on the folds beyond `tie_nats`: a tie.
        let pool = [(13.0, 1.91, 2), (11.5, 3.94, 1)];
        assert_eq!(winner(&pool, sep), (0, vec![1]));
        // Nobody separated from all: the first and everything it does not beat.
        let pool = [(53.3, 41.0, 1), (53.1, 42.0, 1), (53.0, 40.0, 1)];
        assert_eq!(winner(&pool, sep), (0, vec![1, 2]));
    }
}
