//! The simulation design and the surrogate built on it. The design depends on the points of
//! the fit data and the base point only — not on the measured values — so every data set of
//! the same conditions (`--data`, the twins of a suite) reuses its cached simulations:
//!
//! - the base: a Latin hypercube over the base parameters in a box of ±`span` (ln θ) about
//!   the base point, plus the centre; the centre also on every replicate packing;
//! - each physics candidate that touches an observable of the data, at two levels (typical
//!   and twice typical, or ± typical for a two-sided effect) at the base point;
//! - after a first naming, a level where a candidate's fit put it far beyond its levels
//!   ([`levels_to_add`]): its signature is then simulated where the data need it instead of
//!   extrapolated from a level a third of the way there.
//!
//! Per datum the surrogate is a regression of the transformed observable on the base design
//! (linear or with diagonal quadratic terms, whichever predicts its left-out points better),
//! plus each effect's signature through its levels (common random numbers: the same packing
//! everywhere, so a signature is a difference on one specimen), plus the replicate offset.
//! Its variance (DESIGN §4.10): lab sd² + replicate spread² / n + surrogate LOO error².

use super::data::{Datum, Point};
use super::effects::{Kind, PointInfo};
use super::observable::Transform;
use super::simulator::{Job, Record, Simulator};
use super::study::Study;
use anyhow::{Result, bail};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use std::collections::BTreeMap;

/// Where each design run sits.
#[derive(Clone, Debug)]
pub struct Plan {
    pub points: Vec<Point>,
    /// Base coordinates ξ of the base design (index 0: the centre).
    pub base_xi: Vec<Vec<f64>>,
    /// Replicates at the centre (including replicate 0).
    pub replicates: Vec<usize>,
    /// Physics candidates simulated and their levels.
    pub levels: Vec<(usize, Vec<f64>)>,
    /// Small shifts of the base coordinates (the first is zero): each effect level runs at
    /// all of them and its signature is their mean against the surface, so that one run's
    /// chaotic scatter is averaged down.
    pub jitter: Vec<Vec<f64>>,
    /// Levels added after a first naming: (candidate, level, the fitted value that asked for it).
    pub added: Vec<(usize, f64, f64)>,
}

/// Jitter of the base coordinates that decorrelates a DEM's chaotic response (a 1 % change of
/// σ̄c moves σc by ~2 % on the small UCS cylinder) without moving the mean response.
pub const JITTER: f64 = 0.01;

/// `n` deterministic jitter vectors of dimension p (the first zero).
pub fn jitters(n: usize, p: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x1177);
    (0..n).map(|k| (0..p).map(|_| if k == 0 { 0.0 } else { JITTER * super::stats::gauss(&mut rng) }).collect()).collect()
}

impl Plan {
    pub fn new(study: &Study, sim: &dyn Simulator, fit: &[Datum]) -> Plan {
        let points = super::data::points(fit);
        let p = study.params.len();
        let n_b = study.design.base_samples.unwrap_or(2 * p + 3);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(study.seed);
        let boxes: Vec<(f64, f64)> = study.params.iter().map(|b| b.box_xi(study.design.span)).collect();
        // Latin hypercube: one sample per stratum of every axis.
        let mut base_xi = vec![vec![0.0; p]];
        let mut lhs = vec![vec![0.0; p]; n_b];
        for (d, (lo, hi)) in boxes.iter().enumerate() {
            let mut perm: Vec<usize> = (0..n_b).collect();
            for k in (1..n_b).rev() {
                perm.swap(k, rng.random_range(0..=k));
            }
            for (s, q) in perm.iter().enumerate() {
                let u = (*q as f64 + rng.random::<f64>()) / n_b as f64;
                lhs[s][d] = lo + u * (hi - lo);
            }
        }
        base_xi.extend(lhs);
        let reps = points.iter().map(|q| sim.replicates(q.test, false)).max().unwrap_or(1);
        let r = study.design.replicates.unwrap_or(reps).min(reps).max(1);
        let observed: Vec<_> = fit.iter().map(|d| d.observable).collect();
        let mut levels = Vec::new();
        for (k, c) in study.candidates.iter().enumerate() {
            if c.effect.kind() != Kind::Physics || !c.effect.touches().iter().any(|o| observed.contains(o)) {
                continue;
            }
            let (null, typ) = (c.null()[0], c.typical[0]);
            let two_sided = c.lower[0] < null && c.upper[0] > null;
            let l = if two_sided {
                vec![(null + (typ - null)).clamp(c.lower[0], c.upper[0]), (null - (typ - null)).clamp(c.lower[0], c.upper[0])]
            } else {
                vec![typ, (null + 2.0 * (typ - null)).clamp(c.lower[0], c.upper[0])]
            };
            let mut l: Vec<f64> = l.into_iter().filter(|v| *v != null).take(study.design.effect_levels).collect();
            l.dedup();
            levels.push((k, l));
        }
        Plan { points, base_xi, replicates: (0..r).collect(), levels, jitter: jitters(study.design.effect_runs.max(1), p, study.seed), added: Vec::new() }
    }

    /// Adds levels (candidate, level, fitted value) to the design.
    pub fn add_levels(&mut self, extra: &[(usize, f64, f64)]) {
        for &(k, level, fitted) in extra {
            if let Some((_, ls)) = self.levels.iter_mut().find(|(kk, _)| *kk == k) {
                ls.push(level);
                self.added.push((k, level, fitted));
            }
        }
    }

    fn base_values(study: &Study, xi: &[f64]) -> Vec<f64> {
        study.params.iter().zip(xi).map(|(p, x)| p.at(*x)).collect()
    }

    /// Every job of the design, in a fixed order: base design, centre replicates, effects.
    pub fn jobs(&self, study: &Study) -> Vec<Job> {
        let mut jobs = Vec::new();
        for pt in &self.points {
            for xi in &self.base_xi {
                jobs.push(Job { point: pt.clone(), base: Self::base_values(study, xi), effects: vec![], replicate: 0, truth: false });
            }
            for &r in &self.replicates[1..] {
                jobs.push(Job { point: pt.clone(), base: Self::base_values(study, &self.base_xi[0]), effects: vec![], replicate: r, truth: false });
            }
            for (k, ls) in &self.levels {
                for l in ls {
                    for j in &self.jitter {
                        jobs.push(Job { point: pt.clone(), base: Self::base_values(study, j), effects: vec![(study.candidates[*k].clone(), vec![*l])], replicate: 0, truth: false });
                    }
                }
            }
        }
        jobs
    }
}

/// An effect's signature on one datum: Δy through its levels.
#[derive(Clone, Debug)]
pub struct Curve {
    /// (φ, Δy), sorted by φ, including (null, 0).
    pub pts: Vec<(f64, f64)>,
    /// The effect's null φ.
    pub null: f64,
}

impl Curve {
    /// Quadratic through the three points (linear through two), linear beyond the ends with
    /// the end slope. With more points (a level added where the data put the effect), the
    /// quadratic through the null and its two neighbours holds between those neighbours, the
    /// curve runs straight from point to point beyond them, and on past the outermost point
    /// with its last segment's slope: continuous, and through every simulated level.
    pub fn at(&self, phi: f64) -> f64 {
        let p = &self.pts;
        if p.len() > 3 {
            let z = p.iter().position(|q| q.0 == self.null).unwrap_or(0);
            let first = z.saturating_sub(1).min(p.len() - 3);
            let core = Curve { pts: p[first..first + 3].to_vec(), null: self.null };
            let (lo, hi) = (p[first].0, p[first + 2].0);
            if (lo..=hi).contains(&phi) {
                return core.at(phi);
            }
            let line = |a: (f64, f64), b: (f64, f64)| a.1 + (phi - a.0) * (b.1 - a.1) / (b.0 - a.0);
            // The segment holding φ, or the outermost one on its side.
            return if phi > hi {
                let k = (first + 2..p.len() - 1).find(|&k| phi <= p[k + 1].0).unwrap_or(p.len() - 2);
                if k < first + 2 { core.at(phi) } else { line(p[k], p[k + 1]) }
            } else {
                let k = (1..=first).rev().find(|&k| phi >= p[k - 1].0).unwrap_or(1);
                if first == 0 { core.at(phi) } else { line(p[k - 1], p[k]) }
            };
        }
        match p.len() {
            0 => 0.0,
            1 => p[0].1,
            2 => p[0].1 + (phi - p[0].0) * (p[1].1 - p[0].1) / (p[1].0 - p[0].0),
            _ => {
                let (a, b, c) = (p[0], p[1], p[2]);
                let quad = |x: f64| {
                    a.1 * (x - b.0) * (x - c.0) / ((a.0 - b.0) * (a.0 - c.0)) + b.1 * (x - a.0) * (x - c.0) / ((b.0 - a.0) * (b.0 - c.0)) + c.1 * (x - a.0) * (x - b.0) / ((c.0 - a.0) * (c.0 - b.0))
                };
                let slope = |x: f64| {
                    a.1 * (2.0 * x - b.0 - c.0) / ((a.0 - b.0) * (a.0 - c.0)) + b.1 * (2.0 * x - a.0 - c.0) / ((b.0 - a.0) * (b.0 - c.0)) + c.1 * (2.0 * x - a.0 - b.0) / ((c.0 - a.0) * (c.0 - b.0))
                };
                if phi < a.0 {
                    a.1 + (phi - a.0) * slope(a.0)
                } else if phi > c.0 {
                    c.1 + (phi - c.0) * slope(c.0)
                } else {
                    quad(phi)
                }
            }
        }
    }
}

/// The surrogate of one datum.
#[derive(Clone, Debug)]
pub struct DatumModel {
    pub transform: Transform,
    /// Regression coefficients in ξ: [1, ξ…, (ξ²…)].
    pub coef: Vec<f64>,
    pub quadratic: bool,
    /// Mean over the centre replicates minus replicate 0.
    pub offset: f64,
    /// Per candidate: its signature (physics effects simulated), else None.
    pub curves: Vec<Option<Curve>>,
    /// d(passing)/d ln x at the centre (curve data).
    pub slope: f64,
    pub info: PointInfo,
    /// Variance parts, transformed units: lab, replicate spread (of one packing), and the
    /// scatter of one simulation about the response surface (its leave-one-out error: the
    /// DEM's response to a small parameter change is chaotic at the few-% level).
    pub sd_lab: f64,
    pub sd_rep: f64,
    pub sd_surr: f64,
    /// Leverage of the surface's prediction at the base point: the surface, fitted to all the
    /// base runs, predicts the chaos-averaged response with variance sd_surr² × h0.
    pub h0: f64,
    /// Jittered runs averaged into each signature level.
    pub signature_runs: usize,
    pub n_rep: usize,
    /// Each replicate packing's deviation from the replicates' mean (transformed units; empty
    /// unless every replicate reports): which way each packing moved this datum, so that
    /// the offsets of one test's observables can be correlated as the packings move them.
    pub rep_dev: Vec<f64>,
    /// The datum's point index in the plan.
    pub point: usize,
}

impl DatumModel {
    /// Independent part of the variance of a surrogate prediction: lab and the surface's
    /// estimation error (the packing part is a shared offset, model.rs).
    pub fn sd_independent(&self) -> f64 {
        (self.sd_lab.powi(2) + self.sd_surr.powi(2) * self.h0).sqrt()
    }

    /// The scatter of one effect signature: the mean of `runs` jittered runs against the
    /// surface.
    pub fn sd_signature(&self) -> f64 {
        self.sd_surr * (1.0 / self.signature_runs as f64 + self.h0).sqrt()
    }

    /// Lab and one simulation's scatter: a real single-run prediction.
    pub fn sd_single(&self) -> f64 {
        (self.sd_lab.powi(2) + self.sd_surr.powi(2)).sqrt()
    }

    /// All of it, for a prediction judged on its own (held-out): lab, replicate mean, the
    /// scatter of the mean of `signature_runs` runs.
    pub fn sd(&self) -> f64 {
        (self.sd_lab.powi(2) + self.sd_rep.powi(2) / self.n_rep as f64 + self.sd_surr.powi(2) / self.signature_runs as f64).sqrt()
    }

    pub fn base(&self, xi: &[f64]) -> f64 {
        features(xi, self.quadratic).iter().zip(&self.coef).map(|(f, c)| f * c).sum::<f64>() + self.offset
    }
}

fn features(xi: &[f64], quadratic: bool) -> Vec<f64> {
    let mut f = vec![1.0];
    f.extend_from_slice(xi);
    if quadratic {
        f.extend(xi.iter().map(|x| x * x));
    }
    f
}

/// Regression with leave-one-out residuals e_i/(1 − h_ii): (coef, LOO residuals, leverage of
/// the prediction at ξ = 0).
fn regress(rows: &[(Vec<f64>, f64)], quadratic: bool) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let nf = features(&rows.first()?.0, quadratic).len();
    if rows.len() < nf + 1 {
        return None;
    }
    let a = DMatrix::from_fn(rows.len(), nf, |r, c| features(&rows[r].0, quadratic)[c]);
    let y = DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
    let ata = a.transpose() * &a;
    let inv = ata.try_inverse()?;
    let coef = &inv * a.transpose() * &y;
    let fitted = &a * &coef;
    let mut loo = Vec::new();
    for r in 0..rows.len() {
        let h = (a.row(r) * &inv * a.row(r).transpose())[(0, 0)];
        if h >= 1.0 - 1e-9 {
            return None;
        }
        loo.push((y[r] - fitted[r]) / (1.0 - h));
    }
    let h0 = inv[(0, 0)];
    Some((coef.iter().copied().collect(), loo, h0))
}

/// Design records in the plan's job order, sorted back into their places.
pub struct Records {
    /// [point][base design run]
    pub base: Vec<Vec<Record>>,
    /// [point][replicate]
    pub reps: Vec<Vec<Record>>,
    /// [point][level list index][level][jitter]
    pub effects: Vec<Vec<Vec<Vec<Record>>>>,
}

impl Records {
    pub fn sort(plan: &Plan, recs: Vec<Record>) -> Records {
        let mut it = recs.into_iter();
        let mut out = Records { base: Vec::new(), reps: Vec::new(), effects: Vec::new() };
        for _ in &plan.points {
            let base: Vec<Record> = (0..plan.base_xi.len()).map(|_| it.next().expect("record")).collect();
            let mut reps = vec![base[0].clone()];
            reps.extend((1..plan.replicates.len()).map(|_| it.next().expect("record")));
            let eff = plan.levels.iter().map(|(_, ls)| ls.iter().map(|_| plan.jitter.iter().map(|_| it.next().expect("record")).collect()).collect()).collect();
            out.base.push(base);
            out.reps.push(reps);
            out.effects.push(eff);
        }
        out
    }
}

/// A single-effect fit beyond this many times the candidate's farthest simulated level on
/// that side of the null asks for a level at the fitted value. Two, not less: up to twice
/// its reach a signature's end slope carries the noise of its levels about twice, no worse
/// than one more replicate's scatter, while a new level of a DEM study brings scatter of its
/// own (on the tiny DEM twin a level added at 1.78× moved the rate coefficient from 0.178 to
/// 0.133, away from the hidden 0.2); at 3× (the crusher's head spin against levels ±0.01)
/// the extrapolation named the wrong effect.
pub const EXTRAPOLATION_LIMIT: f64 = 2.0;

/// The same for a candidate that already got a level added and whose refit lies beyond it.
pub const REFIT_EXTRAPOLATION_LIMIT: f64 = 1.25;

/// A single is within reach of the best single when its held-out gain over the base is at
/// least this share of the best's…
pub const REACH_FRACTION: f64 = 0.5;
/// …or falls short of it by no more than this many nats. A better-simulated signature moves a
/// fit's gain by a few nats (the crusher's head spin +0.03 extrapolated from ±0.01 sat 4–8
/// nats behind a wrong leader, with 72–84 % of its gain); a candidate thousands of nats and
/// two thirds of the gain behind (the head spin pinned at −0.05 on an idle-power twin) cannot
/// be brought level by its signature's shape, and a level for it is a run for nothing.
pub const REACH_NATS: f64 = 20.0;

/// Levels to add after a first naming (candidate, level, fitted value): for each fitted
/// single-effect model within reach of the best single ([`REACH_FRACTION`], [`REACH_NATS`])
/// whose parameter lies more than [`EXTRAPOLATION_LIMIT`] × beyond its
/// farthest level on that side ([`REFIT_EXTRAPOLATION_LIMIT`] × once a level was added for
/// it), one at the fitted value, to two significant digits (so that
/// near data sets share the runs) and within the bounds. Measurement effects are applied to
/// predictions exactly and need none.
pub fn levels_to_add(study: &Study, plan: &Plan, models: &[super::name::Ranked]) -> Vec<(usize, f64, f64)> {
    let mut out: Vec<(usize, f64, f64)> = Vec::new();
    let singles = || models.iter().filter(|m| m.spec.effects.len() == 1 && !m.spec.trend);
    let best = singles().map(|m| m.gain).fold(f64::NEG_INFINITY, f64::max);
    for m in singles().filter(|m| within_reach(m.gain, best)) {
        let k = m.spec.effects[0];
        let (Some((_, levels)), Some(&(_, v, ..))) = (plan.levels.iter().find(|(kk, _)| *kk == k), m.effect_parameters.first()) else {
            continue;
        };
        let c = &study.candidates[k];
        let null = c.null()[0];
        let side = (v - null).signum();
        let reach = levels.iter().map(|l| (l - null) * side).fold(0.0, f64::max);
        // A fit that moved on past a level added for it shows a signature bending there, so
        // even a short extrapolation of it is not trusted.
        let limit = if plan.added.iter().any(|a| a.0 == k) { REFIT_EXTRAPOLATION_LIMIT } else { EXTRAPOLATION_LIMIT };
        if !((v - null).abs() > limit * reach) {
            continue;
        }
        let level = two_significant(v).clamp(c.lower[0], c.upper[0]);
        if level != null && !levels.contains(&level) {
            out.push((k, level, v));
        }
    }
    out
}

/// Added levels as text: "head_spin at 0.031 (fitted 0.0306), …".
pub fn describe_levels(study: &Study, levels: &[(usize, f64, f64)]) -> String {
    levels.iter().map(|(k, l, v)| format!("{} at {l} (fitted {v:.4})", study.candidates[*k].name())).collect::<Vec<_>>().join(", ")
}

/// Whether a single with held-out gain `gain` over the base is within reach of the best
/// single's `best`.
fn within_reach(gain: f64, best: f64) -> bool {
    gain >= REACH_FRACTION * best || best - gain <= REACH_NATS
}

fn two_significant(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    // Scaled by an exact power of ten on the side that keeps the result exact (0.94, not
    // 0.9400000000000001).
    let e = v.abs().log10().floor() as i32 - 1;
    if e < 0 {
        let m = 10f64.powi(-e);
        (v * m).round() / m
    } else {
        let u = 10f64.powi(e);
        (v / u).round() * u
    }
}

/// Transformed value of a datum's observable in a record.
pub fn observe(rec: &Record, d: &Datum, t: Transform) -> Option<f64> {
    rec.value(d.observable, d.x).filter(|v| t == Transform::Identity || *v > 0.0).map(|v| t.apply(v))
}

/// Builds the surrogate of every datum (fit data; their points must be in the plan).
pub fn surrogates(study: &Study, plan: &Plan, recs: &Records, data: &[Datum]) -> Result<Vec<DatumModel>> {
    // Per datum first, then pool the spreads per (test, observable).
    let mut out = Vec::new();
    let mut loo_pool: BTreeMap<(usize, String), Vec<f64>> = BTreeMap::new();
    let mut rep_pool: BTreeMap<(usize, String), Vec<f64>> = BTreeMap::new();
    for d in data {
        let t = study.transform(d.observable);
        let Some(pi) = plan.points.iter().position(|p| p.same(&Point::of(d))) else { bail!("datum of row {} has no design point", d.row) };
        let rows: Vec<(Vec<f64>, f64)> = plan.base_xi.iter().zip(&recs.base[pi]).filter_map(|(xi, r)| observe(r, d, t).map(|y| (xi.clone(), y))).collect();
        let centre = match observe(&recs.base[pi][0], d, t) {
            Some(y) => y,
            None => bail!("the simulation at the base point does not report {} for row {} (test {}): check the scenario's machine", d.observable.name(), d.row, study.tests[d.test].name),
        };
        let fits: Vec<(bool, Vec<f64>, Vec<f64>, f64)> = [false, true].iter().filter_map(|&q| regress(&rows, q).map(|(c, l, h)| (q, c, l, h))).collect();
        let rms = |l: &[f64]| (l.iter().map(|e| e * e).sum::<f64>() / l.len() as f64).sqrt();
        let (quadratic, coef, loo, h0) = match fits.into_iter().min_by(|a, b| rms(&a.2).total_cmp(&rms(&b.2))) {
            Some(f) => f,
            None => bail!("too few base design runs report {} for row {} ({} of {}): raise design.base_samples", d.observable.name(), d.row, rows.len(), plan.base_xi.len()),
        };
        let key = part_key(d);
        loo_pool.entry(key.clone()).or_default().extend(loo);
        let reps: Vec<f64> = recs.reps[pi].iter().filter_map(|r| observe(r, d, t)).collect();
        let mean = reps.iter().sum::<f64>() / reps.len() as f64;
        let rep_dev: Vec<f64> = if reps.len() > 1 && reps.len() == recs.reps[pi].len() { reps.iter().map(|v| v - mean).collect() } else { vec![] };
        if reps.len() > 1 {
            let var = reps.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (reps.len() - 1) as f64;
            rep_pool.entry(key).or_default().push(var);
        }
        // Signatures against the surface (not the single centre run), averaged over the
        // jittered runs, so that a signature carries a fraction of one run's scatter.
        let curves = study
            .candidates
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let li = plan.levels.iter().position(|(kk, _)| *kk == k)?;
                let mut pts = vec![(c.null()[0], 0.0)];
                for (l, runs) in plan.levels[li].1.iter().zip(&recs.effects[pi][li]) {
                    if runs.iter().any(|r| r.error.is_some()) {
                        return None;
                    }
                    let dev: Vec<f64> =
                        runs.iter().zip(&plan.jitter).filter_map(|(r, j)| Some(observe(r, d, t)? - features(j, quadratic).iter().zip(&coef).map(|(f, c)| f * c).sum::<f64>())).collect();
                    if dev.is_empty() {
                        return None;
                    }
                    pts.push((*l, dev.iter().sum::<f64>() / dev.len() as f64));
                }
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Some(Curve { pts, null: c.null()[0] })
            })
            .collect();
        let slope = d.x.map_or(0.0, |x| recs.base[pi][0].passing_slope(x));
        let info = PointInfo { conditions: super::data::named_conditions(study, &plan.points[pi]), keys: recs.base[pi][0].keys.clone() };
        out.push(DatumModel {
            transform: t,
            coef,
            quadratic,
            offset: mean - centre,
            curves,
            slope,
            info,
            sd_lab: t.sd(d.value, d.sd_of_value()),
            sd_rep: 0.0,
            sd_surr: 0.0,
            h0,
            signature_runs: plan.jitter.len(),
            n_rep: reps.len().max(1),
            rep_dev,
            point: pi,
        });
    }
    for (d, m) in data.iter().zip(out.iter_mut()) {
        let key = part_key(d);
        let loo = &loo_pool[&key];
        m.sd_surr = (loo.iter().map(|e| e * e).sum::<f64>() / loo.len() as f64).sqrt();
        m.sd_rep = rep_pool.get(&key).map_or(0.0, |v| (v.iter().sum::<f64>() / v.len() as f64).sqrt());
    }
    Ok(out)
}

/// Pooled variance parts by (test, observable, x) for data without a surrogate (held-out).
pub fn pooled_parts(data: &[Datum], models: &[DatumModel]) -> BTreeMap<(usize, String), (f64, f64, usize)> {
    let mut m = BTreeMap::new();
    for (d, dm) in data.iter().zip(models) {
        m.insert(part_key(d), (dm.sd_rep, dm.sd_surr, dm.n_rep));
    }
    m
}

/// (test, observable@x): the data that share a packing offset and pool their spreads.
pub fn part_key(d: &Datum) -> (usize, String) {
    (d.test, format!("{}@{:?}", d.observable.name(), d.x.map(|x| (x * 1e6).round())))
}

/// [`part_key`]'s group as a reader sees it: the observable, and its size in mm if it has one.
pub fn part_label(d: &Datum) -> String {
    match d.x {
        Some(x) => format!("{}@{} mm", d.observable.name(), (x * 1e6).round() * 1e-3),
        None => d.observable.name().to_string(),
    }
}

/// design.csv: every design simulation with its point, base parameters, effect level and
/// what it reported (for a look at the surrogate's raw material).
pub fn write_csv(out: &std::path::Path, study: &Study, plan: &Plan, recs: &Records) -> Result<()> {
    use std::fmt::Write as _;
    let obs: Vec<super::observable::Observable> = super::observable::Observable::ALL.iter().copied().filter(|o| recs.base.iter().flatten().any(|r| r.values.contains_key(o.name()))).collect();
    let mut t = String::from("point,test");
    for c in &study.conditions {
        write!(t, ",{}", c.name)?;
    }
    t.push_str(",run,replicate");
    for p in &study.params {
        write!(t, ",{}", p.name)?;
    }
    t.push_str(",effect,level");
    for o in &obs {
        write!(t, ",{}", o.name())?;
    }
    t.push_str(",wall_time_s\n");
    for (pi, pt) in plan.points.iter().enumerate() {
        let mut rows: Vec<(String, usize, &Vec<f64>, String, String, &Record)> = Vec::new();
        for (k, (xi, r)) in plan.base_xi.iter().zip(&recs.base[pi]).enumerate() {
            rows.push((if k == 0 { "centre".into() } else { format!("base{k}") }, 0, xi, String::new(), String::new(), r));
        }
        for (r, rec) in recs.reps[pi].iter().enumerate().skip(1) {
            rows.push(("centre".into(), r, &plan.base_xi[0], String::new(), String::new(), rec));
        }
        for (li, (k, levels)) in plan.levels.iter().enumerate() {
            for (l, runs) in levels.iter().zip(&recs.effects[pi][li]) {
                for (rec, j) in runs.iter().zip(&plan.jitter) {
                    rows.push(("effect".into(), 0, j, study.candidates[*k].name().into(), l.to_string(), rec));
                }
            }
        }
        for (run, rep, xi, eff, level, rec) in rows {
            write!(t, "{pi},{}", study.tests[pt.test].name)?;
            for c in &pt.conditions {
                write!(t, ",{}", c.map_or(String::new(), |v| v.to_string()))?;
            }
            write!(t, ",{run},{rep}")?;
            for (p, x) in study.params.iter().zip(xi) {
                write!(t, ",{:e}", p.at(*x))?;
            }
            write!(t, ",{eff},{level}")?;
            for o in &obs {
                write!(t, ",{}", rec.values.get(o.name()).map_or(String::new(), |v| v.to_string()))?;
            }
            writeln!(t, ",{:.3}", rec.wall_time_s)?;
        }
    }
    std::fs::write(out.join("design.csv"), t)?;
    Ok(())
}

/// Candidates whose effect simulations failed somewhere, with the first message.
pub fn failed_effects(study: &Study, plan: &Plan, recs: &Records) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for per_point in &recs.effects {
        for ((k, _), levels) in plan.levels.iter().zip(per_point) {
            if let Some(e) = levels.iter().flatten().find_map(|r| r.error.clone()) {
                let name = study.candidates[*k].name().to_string();
                if !out.iter().any(|(n, _)| *n == name) {
                    out.push((name, e));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{Curve, two_significant, within_reach};

    #[test]
    fn added_levels_carry_two_significant_digits_exactly() {
        assert_eq!(two_significant(0.93748), 0.94);
        assert_eq!(two_significant(-0.02247), -0.022);
        assert_eq!(two_significant(1523.0), 1500.0);
        assert_eq!(two_significant(0.0), 0.0);
    }

    #[test]
    fn levels_go_to_the_singles_that_compete() {
        // Gains measured on the closed-form crusher twins: the head spin +0.03 behind a wrong
        // leader (seeds 1, 3) is in reach; the spin pinned at −0.05 on an idle-power twin, 35 %
        // of the idle power's gain and 3000 nats behind, is not.
        assert!(within_reach(20.10, 24.06));
        assert!(within_reach(20.29, 28.33));
        assert!(!within_reach(1617.85, 4677.0));
        // The leader itself, and a small gain near a small best (within 20 nats).
        assert!(within_reach(4677.0, 4677.0));
        assert!(within_reach(3.0, 22.0));
        assert!(!within_reach(3.0, 24.0));
        // A single worse than the base is out of reach of a best that gained.
        assert!(!within_reach(-30.0, 5.0));
    }

    #[test]
    fn three_points_keep_the_quadratic_and_more_pass_through_every_level() {
        // Δy = φ² + φ through (−1, 0, 1): the quadratic itself, and its end slope beyond.
        let three = Curve { pts: vec![(-1.0, 0.0), (0.0, 0.0), (1.0, 2.0)], null: 0.0 };
        assert!((three.at(0.5) - 0.75).abs() < 1e-12);
        assert!((three.at(3.0) - (2.0 + 2.0 * 3.0)).abs() < 1e-12);
        // A level added at 3 where the response flattens: the curve meets it, runs straight
        // from 1 to 3, and on with that slope; inside (−1, 1) the quadratic is unchanged.
        let four = Curve { pts: vec![(-1.0, 0.0), (0.0, 0.0), (1.0, 2.0), (3.0, 4.0)], null: 0.0 };
        for (phi, want) in [(-1.0, 0.0), (0.0, 0.0), (1.0, 2.0), (3.0, 4.0), (0.5, 0.75), (2.0, 3.0), (5.0, 6.0), (-2.0, three.at(-2.0))] {
            assert!((four.at(phi) - want).abs() < 1e-12, "φ = {phi}: {} against {want}", four.at(phi));
        }
        // Continuous at the knots.
        for k in [1.0, 3.0] {
            assert!((four.at(k - 1e-9) - four.at(k + 1e-9)).abs() < 1e-6);
        }
        // A one-sided effect (null at the lower end) with a level added below the null's
        // neighbours' span on the far side, and one beyond: the segments on both sides.
        let one_sided = Curve { pts: vec![(0.0, 0.0), (0.1, 1.0), (0.2, 1.5), (0.5, 2.0), (1.0, 2.2)], null: 0.0 };
        assert!((one_sided.at(0.35) - 1.75).abs() < 1e-12);
        assert!((one_sided.at(0.75) - 2.1).abs() < 1e-12);
        assert!((one_sided.at(1.5) - 2.4).abs() < 1e-12);
    }
}
