//! Add and show (DESIGN §4.10): refit by real simulation (Gauss–Newton steps on the
//! surrogate's Jacobian, correcting it by what the simulation says at the current point),
//! for the base and for the named model; re-simulate the held-out conditions with and
//! without the effect, on every replicate packing; excess misfit g = √max(χ²/n − 1, 0) and
//! shrink = 1 − g_after/g_before; how far the base parameters moved.

use super::data::{Datum, Point};
use super::design::{DatumModel, Plan, observe, part_key};
use super::effects::{Kind, PointInfo};
use super::model::{Spec, Surrogate, finish_datum};
use super::simulator::{Job, Record, Simulator};
use super::stats;
use super::study::Study;
use anyhow::Result;
use serde::Serialize;

/// One model after its real-simulation refit.
#[derive(Clone, Debug, Serialize)]
pub struct Refit {
    pub model: String,
    #[serde(skip)]
    pub spec: Spec,
    /// Parameter vector (ξ | φ).
    pub x: Vec<f64>,
    /// χ² of the fit data by real simulation at each iterate (the first: the surrogate fit).
    pub chi2_real: Vec<f64>,
    /// Real predictions (transformed) of the fit data at the chosen iterate.
    #[serde(skip)]
    pub fit_predictions: Vec<f64>,
    pub base_parameters: Vec<(String, f64)>,
    pub effect_parameters: Vec<(String, f64)>,
}

#[derive(Clone, Debug, Serialize)]
pub struct HeldDatum {
    pub row: usize,
    pub test: String,
    pub conditions: std::collections::BTreeMap<String, f64>,
    pub observable: String,
    pub x: Option<f64>,
    pub measured: f64,
    /// Total sd in transformed units.
    pub sd: f64,
    /// Transformed predictions.
    pub before: f64,
    pub after: Option<f64>,
    pub transform: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Heldout {
    pub misfit_before: Option<f64>,
    pub misfit_after: Option<f64>,
    pub shrink: Option<f64>,
    pub chi2_before: Option<f64>,
    pub chi2_after: Option<f64>,
    pub n: usize,
    pub data: Vec<HeldDatum>,
}

pub struct Shown {
    pub base: Refit,
    pub named: Option<Refit>,
    pub heldout: Heldout,
    /// Base parameters, named vs base fit: (name, base, named, relative change).
    pub moved: Vec<(String, f64, f64, f64)>,
}

/// Excess misfit √max(χ²/n − 1, 0).
pub fn excess(chi2: f64, n: usize) -> f64 {
    if n == 0 { 0.0 } else { (chi2 / n as f64 - 1.0).max(0.0).sqrt() }
}

fn jobs_at(study: &Study, spec: &Spec, x: &[f64], points: &[Point], replicates: &[usize]) -> Vec<Job> {
    let p = study.params.len();
    let base: Vec<f64> = study.params.iter().zip(&x[..p]).map(|(b, v)| b.at(*v)).collect();
    let lay_effects = effect_values(study, spec, x);
    let physics: Vec<_> = lay_effects.into_iter().filter(|(c, _)| c.effect.kind() == Kind::Physics).collect();
    let mut jobs = Vec::new();
    for pt in points {
        for &r in replicates {
            jobs.push(Job { point: pt.clone(), base: base.clone(), effects: physics.clone(), replicate: r, truth: false });
        }
    }
    jobs
}

/// (candidate, values) of each effect of a spec at parameter vector x.
pub fn effect_values(study: &Study, spec: &Spec, x: &[f64]) -> Vec<(super::study::Candidate, Vec<f64>)> {
    let mut at = study.params.len();
    let mut out = Vec::new();
    for &k in &spec.effects {
        let c = &study.candidates[k];
        let n = c.effect.parameters().len();
        out.push((c.clone(), x[at..at + n].to_vec()));
        at += n;
    }
    out
}

/// The stand-in surrogate of a datum without one (held-out): only what the measurement
/// effects read.
fn bare_model(study: &Study, d: &Datum, rec: &Record, pool: &std::collections::BTreeMap<(usize, String), (f64, f64, usize)>) -> DatumModel {
    let t = study.transform(d.observable);
    let (sd_rep, sd_surr, n_rep) = pool.get(&part_key(d)).copied().unwrap_or((0.0, 0.0, 1));
    DatumModel {
        transform: t,
        coef: vec![],
        quadratic: false,
        offset: 0.0,
        curves: vec![],
        slope: d.x.map_or(0.0, |x| rec.passing_slope(x)),
        info: PointInfo { conditions: super::data::named_conditions(study, &Point::of(d)), keys: rec.keys.clone() },
        sd_lab: t.sd(d.value, d.sd_of_value()),
        sd_rep,
        sd_surr,
        h0: 0.0,
        signature_runs: 1,
        n_rep,
        rep_dev: vec![],
        point: 0,
    }
}

/// Real predictions of the fit data from the records of `plan.points` at x (replicate 0 plus
/// the surrogate's replicate offset).
fn real_fit_predictions(s: &Surrogate, recs: &[Record], spec: &Spec, x: &[f64]) -> Vec<Option<f64>> {
    let lay = s.layout(spec);
    s.data
        .iter()
        .zip(&s.models)
        .enumerate()
        .map(|(i, (d, m))| {
            let y = observe(&recs[m.point], d, m.transform)? + m.offset;
            let y = finish_datum(s.study, d, m, spec, &lay, x, y, &s.trend, s.group[i]);
            y.is_finite().then_some(y)
        })
        .collect()
}

/// χ² of real predictions, with the offsets' prior terms of x.
fn chi2_of(s: &Surrogate, lay: &super::model::Layout, x: &[f64], pred: &[Option<f64>]) -> f64 {
    // Real runs: one simulation's scatter, not the surface's.
    let data: f64 = s.used.iter().map(|&i| pred[i].map_or(1e6, |p| ((s.y[i] - p) / s.models[i].sd_single()).powi(2))).sum();
    data + s.offset_rows(&x[lay.offset_at..lay.offset_at + s.offsets.len()]).iter().map(|r| r * r).sum::<f64>()
}

/// Refits models by real simulation, each from its surrogate fit, in lockstep so that every
/// iteration's simulations of all models run as one batch.
pub fn refit(s: &Surrogate, sim: &dyn Simulator, plan: &Plan, models: &[(Spec, Vec<f64>)], iterations: usize) -> Result<Vec<Refit>> {
    let study = s.study;
    let lays: Vec<_> = models.iter().map(|(spec, _)| s.layout(spec)).collect();
    let mut xs: Vec<Vec<f64>> = models.iter().map(|(_, x)| x.clone()).collect();
    let mut best: Vec<Option<(f64, Vec<f64>, Vec<Option<f64>>)>> = vec![None; models.len()];
    let mut chi2s = vec![Vec::new(); models.len()];
    let np = plan.points.len();
    for it in 0..=iterations {
        let jobs: Vec<Job> = models.iter().zip(&xs).flat_map(|((spec, _), x)| jobs_at(study, spec, x, &plan.points, &[0])).collect();
        let recs = super::simulator::all_ok(sim.run(&jobs)?)?;
        for (m, (spec, _)) in models.iter().enumerate() {
            let x = xs[m].clone();
            let pred = real_fit_predictions(s, &recs[m * np..(m + 1) * np], spec, &x);
            let c = chi2_of(s, &lays[m], &x, &pred);
            chi2s[m].push(c);
            if best[m].as_ref().is_none_or(|b| c < b.0) {
                best[m] = Some((c, x.clone(), pred.clone()));
            }
            if it < iterations {
                // Correct the surrogate by the simulation's answer at x and refit.
                let lay = &lays[m];
                let delta: Vec<f64> = (0..s.data.len()).map(|i| pred[i].map_or(0.0, |p| p - s.predict(spec, lay, &x, i))).collect();
                let res = |t: &[f64]| s.residuals_with(spec, lay, t, &s.used, Some(&delta));
                xs[m] = stats::least_squares(&res, &[x], &lay.lower, &lay.upper).x;
            }
        }
    }
    let p = study.params.len();
    Ok(models
        .iter()
        .zip(best)
        .zip(chi2s)
        .map(|(((spec, _), b), chi2_real)| {
            let (_, x, pred) = b.expect("one iterate");
            Refit {
                model: spec.name(study),
                spec: spec.clone(),
                base_parameters: study.params.iter().zip(&x[..p]).map(|(b, v)| (b.name.clone(), b.at(*v))).collect(),
                effect_parameters: effect_values(study, spec, &x)
                    .iter()
                    .flat_map(|(c, v)| c.effect.parameters().iter().zip(v).map(|(pp, val)| (format!("{}.{}", c.name(), pp.name), *val)).collect::<Vec<_>>())
                    .collect(),
                x,
                chi2_real,
                fit_predictions: pred.iter().map(|p| p.unwrap_or(f64::NAN)).collect(),
            }
        })
        .collect())
}

/// Mean replicate offset (mean over the replicates minus replicate 0) of the fit data that
/// share a datum's packing group.
fn group_offset(s: &Surrogate, d: &Datum) -> f64 {
    let key = part_key(d);
    let v: Vec<f64> = s.data.iter().zip(&s.models).filter(|(x, _)| part_key(x) == key).map(|(_, m)| m.offset).collect();
    if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 }
}

/// Held-out predictions of refitted models (one batch).
fn held_predictions(s: &Surrogate, sim: &dyn Simulator, refits: &[&Refit], held: &[Datum]) -> Result<(Vec<Vec<Option<f64>>>, Vec<DatumModel>)> {
    let study = s.study;
    let points = super::data::points(held);
    // Replicate 0 plus the group's mean replicate offset, as the fit data are predicted; the
    // mean of `heldout_runs` runs at jittered base parameters.
    let jit = super::design::jitters(study.design.heldout_runs, study.params.len(), study.seed ^ 0x4e1d);
    let p = study.params.len();
    let jobs: Vec<Job> = refits
        .iter()
        .flat_map(|r| {
            jit.iter()
                .flat_map(|j| {
                    let mut x = r.x.clone();
                    for (k, v) in j.iter().enumerate().take(p) {
                        x[k] += v;
                    }
                    jobs_at(study, &r.spec, &x, &points, &[0])
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let all = super::simulator::all_ok(sim.run(&jobs)?)?;
    let pool = super::design::pooled_parts(&s.data, &s.models);
    let nrep = 1;
    let nj = jit.len();
    let per_model = points.len() * nrep * nj;
    let mut out = Vec::new();
    let mut models = Vec::new();
    for (m, r) in refits.iter().enumerate() {
        let recs = &all[m * per_model..(m + 1) * per_model];
        let lay = s.layout(&r.spec);
        let mut preds = Vec::new();
        for d in held {
            let pi = points.iter().position(|p| p.same(&Point::of(d))).expect("point");
            let runs: Vec<&Record> = (0..nj).map(|k| &recs[k * points.len() + pi]).collect();
            let mut dm = bare_model(study, d, runs[0], &pool);
            dm.signature_runs = nj;
            let offset = group_offset(s, d);
            let ys: Vec<f64> = runs.iter().filter_map(|rec| observe(rec, d, dm.transform)).collect();
            let y = (!ys.is_empty()).then(|| ys.iter().sum::<f64>() / ys.len() as f64 + offset);
            preds.push(y.map(|y| finish_datum(study, d, &dm, &r.spec, &lay, &r.x, y, &s.trend, s.group_of(d))).filter(|v| v.is_finite()));
            if m == 0 {
                models.push(dm);
            }
        }
        out.push(preds);
    }
    Ok((out, models))
}

pub fn show(s: &Surrogate, sim: &dyn Simulator, plan: &Plan, base_x: &[f64], chosen: Option<(&Spec, &[f64])>, held: &[Datum]) -> Result<Shown> {
    let study = s.study;
    let iterations = study.design.refits;
    let mut wanted = vec![(Spec::base(), base_x.to_vec())];
    if let Some((spec, x)) = chosen {
        wanted.push((spec.clone(), x.to_vec()));
    }
    let mut refits = refit(s, sim, plan, &wanted, iterations)?.into_iter();
    let base = refits.next().expect("base refit");
    let named = refits.next();
    let mut heldout = Heldout { misfit_before: None, misfit_after: None, shrink: None, chi2_before: None, chi2_after: None, n: 0, data: vec![] };
    let held: Vec<Datum> = held.iter().filter(|d| !d.observable.derived()).cloned().collect();
    if !held.is_empty() {
        let refs: Vec<&Refit> = std::iter::once(&base).chain(named.iter()).collect();
        let (mut preds, models) = held_predictions(s, sim, &refs, &held)?;
        let after = (preds.len() > 1).then(|| preds.remove(1));
        let before = preds.remove(0);
        let mut cb = 0.0;
        let mut ca = 0.0;
        for (k, d) in held.iter().enumerate() {
            let m = &models[k];
            let y = m.transform.apply(d.value);
            let sd = m.sd();
            let b = before[k].unwrap_or(f64::NAN);
            cb += ((y - b) / sd).powi(2);
            let a = after.as_ref().map(|a| a[k].unwrap_or(f64::NAN));
            if let Some(a) = a {
                ca += ((y - a) / sd).powi(2);
            }
            heldout.data.push(HeldDatum {
                row: d.row,
                test: study.tests[d.test].name.clone(),
                conditions: super::data::named_conditions(study, &Point::of(d)),
                observable: d.observable.name().into(),
                x: d.x,
                measured: d.value,
                sd,
                before: b,
                after: a,
                transform: m.transform.name().into(),
            });
        }
        let n = held.len();
        heldout.n = n;
        heldout.chi2_before = Some(cb);
        heldout.misfit_before = Some(excess(cb, n));
        if after.is_some() {
            heldout.chi2_after = Some(ca);
            heldout.misfit_after = Some(excess(ca, n));
            let gb = excess(cb, n);
            heldout.shrink = (gb > 0.0).then(|| 1.0 - excess(ca, n) / gb);
        }
    }
    let moved = match &named {
        Some(n) => base.base_parameters.iter().zip(&n.base_parameters).map(|((name, b), (_, a))| (name.clone(), *b, *a, a / b - 1.0)).collect(),
        None => vec![],
    };
    Ok(Shown { base, named, heldout, moved })
}

/// Jobs the show stage will need (for the budget check): refits and held-out runs.
pub fn planned_simulations(plan: &Plan, held_points: usize, refits: usize, heldout_runs: usize, models: usize) -> usize {
    models * ((refits + 1) * plan.points.len() + held_points * heldout_runs)
}
