//! A model of the data: the base parameters, some candidate effects and, optionally, the
//! generic trend term, evaluated on the surrogate. Parameters are laid out as
//! [ξ (base, design coordinates) | φ of each effect | trend | δ packing offsets].
//!
//! Packing offsets: every prediction of one (test, observable) comes from the same replicate
//! packings (common random numbers), so their packing error is one shared offset, not an
//! independent error per datum; the lab's specimens may share one too (a series cut from one
//! block). It enters as a parameter δ with the prior N(0, τ²), τ² = replicate spread² ×
//! (1/replicates + 1/specimens per datum) — the generalised least squares of a block
//! covariance, written so that leave-one-condition-out folds learn it from their training
//! data. Each datum keeps its independent variance (lab², the surface's error).
//!
//! One packing moves all of a test's observables at once (a denser specimen is stiffer and
//! stronger; a feed that packs tighter draws more power and passes more mass), so the
//! offsets of one test are correlated a priori: correlation = (1 − λ) R̂ + λ I, with R̂ the
//! replicate packings' sample correlation of the groups (their deviations from the
//! replicates' mean, averaged over the group's conditions) and λ the shrinkage towards
//! independence of Schäfer & Strimmer (2005, Stat. Appl. Genet. Mol. Biol. 4(1) 32, eq. for
//! λ* with target "diagonal, unit variance"), floored at `MIN_SHRINKAGE`, from three
//! replicates on: two give R̂ = ±1 from one difference, which says which way the packings
//! moved the observables but not how tightly, and keep independent offsets. Independent
//! offsets price a shift common to every observable — the study's packings against the
//! lab's specimens — once per group, and the base and effect parameters, whose priors are
//! flat, take it instead.
//!
//! The trend term is the catch-all that keeps "something is missing that is not in the
//! library" a real verdict: per observable a free level and, for every condition variable
//! with at least two levels in the fit data, a slope on the condition's trend scale (Dakota's
//! residual-on-condition discrepancy model; Brynjarsdóttir & O'Hagan 2014 on why it cannot
//! name an effect).

use super::data::Datum;
use super::design::DatumModel;
use super::effects::Kind;
use super::observable::Observable;
use super::stats::{self, Fit};
use super::study::Study;
use nalgebra::DMatrix;

/// The least shrinkage of the replicates' correlation towards independence: at most half
/// of the sample correlation enters the prior (Schäfer–Strimmer's λ* rests on few
/// replicates too). At half, a shift along the packings' direction costs (1 + (k − 1)/2)/k
/// of its independent price over k groups, one against it at most twice.
pub const MIN_SHRINKAGE: f64 = 0.5;

/// Which terms a model has.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Spec {
    /// Indices into the study's candidates.
    pub effects: Vec<usize>,
    pub trend: bool,
}

impl Spec {
    pub fn base() -> Spec {
        Spec { effects: vec![], trend: false }
    }
    pub fn name(&self, study: &Study) -> String {
        let mut parts: Vec<String> = self.effects.iter().map(|&k| study.candidates[k].name().to_string()).collect();
        if self.trend {
            parts.push("trend".into());
        }
        if parts.is_empty() { "base".into() } else { parts.join(" + ") }
    }
}

/// A trend term: a level of an observable (`condition` None) or its slope on a condition
/// (index, the condition's mean on its trend scale).
#[derive(Clone, Debug)]
pub struct TrendTerm {
    pub observable: Observable,
    pub condition: Option<usize>,
    pub centre: f64,
}

/// A shared packing offset: the data of one (test, observable, x), the prior sd τ and the
/// degrees of freedom of the replicate spread it rests on (replicates − 1: the replicates are
/// the same packings at every condition, so pooling over conditions adds none).
#[derive(Clone, Debug)]
pub struct OffsetGroup {
    pub key: (usize, String),
    /// The group as report.md names it ([`super::design::part_label`]).
    pub label: String,
    pub tau: f64,
    pub dof: f64,
    /// The replicate packings' deviations, averaged over the group's data (empty if unknown).
    pub dev: Vec<f64>,
}

/// The offsets of one test with their prior correlation's lower Cholesky factor.
#[derive(Clone, Debug)]
pub struct OffsetBlock {
    pub groups: Vec<usize>,
    pub chol: DMatrix<f64>,
    /// ln det of the prior correlation.
    pub log_det: f64,
    /// λ: 1 = independent offsets.
    pub shrinkage: f64,
}

impl OffsetBlock {
    /// Builds the block of `groups` (indices into `all`).
    pub fn new(groups: Vec<usize>, all: &[OffsetGroup]) -> OffsetBlock {
        let k = groups.len();
        let devs: Vec<&[f64]> = groups.iter().map(|&g| all[g].dev.as_slice()).collect();
        // Every replicate deviation vector has one entry per replicate: the groups that have them.
        let n = devs.iter().map(|d| d.len()).max().unwrap_or(0);
        // Two packings give one difference: its sign pattern is no estimate of a correlation
        // (measured: taken at half weight it cost the two-packing suites as much as it gave),
        // so they, and a single packing, keep independent offsets.
        if n < 3 {
            return OffsetBlock { groups, chol: DMatrix::identity(k, k), log_det: 0.0, shrinkage: 1.0 };
        }
        let usable = |d: &[f64]| d.len() == n && n >= 2 && d.iter().any(|v| *v != 0.0);
        // Standardised deviations x_ri (unit sample variance, n − 1 denominator).
        let x: Vec<Option<Vec<f64>>> = devs
            .iter()
            .map(|d| {
                usable(d).then(|| {
                    let sd = (d.iter().map(|v| v * v).sum::<f64>() / (n as f64 - 1.0)).sqrt();
                    d.iter().map(|v| v / sd).collect()
                })
            })
            .collect();
        let mut r = DMatrix::<f64>::identity(k, k);
        let (mut var_sum, mut r2_sum) = (0.0, 0.0);
        for i in 0..k {
            for j in 0..i {
                let (Some(xi), Some(xj)) = (&x[i], &x[j]) else { continue };
                let w: Vec<f64> = xi.iter().zip(xj).map(|(a, b)| a * b).collect();
                let wbar = w.iter().sum::<f64>() / n as f64;
                let rij = n as f64 / (n as f64 - 1.0) * wbar;
                r[(i, j)] = rij.clamp(-1.0, 1.0);
                r[(j, i)] = r[(i, j)];
                var_sum += n as f64 / (n as f64 - 1.0).powi(3) * w.iter().map(|v| (v - wbar).powi(2)).sum::<f64>();
                r2_sum += rij * rij;
            }
        }
        // λ* = Σ Var(r_ij) / Σ r_ij² (Schäfer & Strimmer 2005, table 1 target D), which needs
        // three replicates at least; floored (see MIN_SHRINKAGE).
        let lambda = if r2_sum > 0.0 { (var_sum / r2_sum).clamp(MIN_SHRINKAGE, 1.0) } else { 1.0 };
        let c = DMatrix::<f64>::identity(k, k) * lambda + r * (1.0 - lambda);
        let chol = c.clone().cholesky().map(|ch| ch.l()).unwrap_or_else(|| DMatrix::identity(k, k));
        let log_det = 2.0 * chol.diagonal().iter().map(|v| v.ln()).sum::<f64>();
        OffsetBlock { groups, chol, log_det, shrinkage: lambda }
    }
}

/// The fit data with their surrogates and standardisation.
#[derive(Clone)]
pub struct Surrogate<'a> {
    pub study: &'a Study,
    pub data: Vec<Datum>,
    pub models: Vec<DatumModel>,
    /// Transformed measured values and their total sd.
    pub y: Vec<f64>,
    pub s: Vec<f64>,
    pub trend: Vec<TrendTerm>,
    /// Data in the likelihood (derived observables excluded).
    pub used: Vec<usize>,
    pub offsets: Vec<OffsetGroup>,
    /// The offsets by test, with their prior correlation.
    pub blocks: Vec<OffsetBlock>,
    /// Offset group of each datum.
    pub group: Vec<Option<usize>>,
}

/// Parameter names, bounds, null point and prior widths of a spec.
pub struct Layout {
    pub names: Vec<String>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub null: Vec<f64>,
    /// Where each effect's parameters start (parallel to `Spec::effects`); the trend's and the
    /// packing offsets' starts.
    pub effect_at: Vec<usize>,
    pub trend_at: usize,
    pub offset_at: usize,
    /// Uniform-prior widths of the parameters with a bounded flat prior (all but offsets).
    pub flat: usize,
}

impl<'a> Surrogate<'a> {
    pub fn new(study: &'a Study, data: Vec<Datum>, models: Vec<DatumModel>) -> Surrogate<'a> {
        let y: Vec<f64> = data.iter().zip(&models).map(|(d, m)| m.transform.apply(d.value)).collect();
        let s: Vec<f64> = models.iter().map(|m| m.sd_independent()).collect();
        let used: Vec<usize> = (0..data.len()).filter(|&i| !data[i].observable.derived()).collect();
        let mut trend = Vec::new();
        let mut obs: Vec<Observable> = used.iter().map(|&i| data[i].observable).collect();
        obs.sort();
        obs.dedup();
        for o in obs {
            trend.push(TrendTerm { observable: o, condition: None, centre: 0.0 });
            for (c, cond) in study.conditions.iter().enumerate() {
                let mut levels: Vec<f64> = used.iter().filter(|&&i| data[i].observable == o).filter_map(|&i| data[i].conditions[c]).map(|v| cond.t(v)).collect();
                levels.sort_by(f64::total_cmp);
                levels.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
                if levels.len() >= 2 {
                    let centre = levels.iter().sum::<f64>() / levels.len() as f64;
                    trend.push(TrendTerm { observable: o, condition: Some(c), centre });
                }
            }
        }
        let mut offsets: Vec<OffsetGroup> = Vec::new();
        let mut group = vec![None; data.len()];
        // Per group: the summed replicate deviations and how many data gave them (None once
        // one datum lacks them).
        let mut dev_sum: Vec<Option<(Vec<f64>, usize)>> = Vec::new();
        for &i in &used {
            let m = &models[i];
            // The model's packings are shared by every prediction of the group; the lab's
            // specimens may be too (one block, one batch): allow both.
            let tau = m.sd_rep * (1.0 / m.n_rep as f64 + 1.0 / data[i].n).sqrt();
            if !(tau > 0.0) {
                continue;
            }
            let key = super::design::part_key(&data[i]);
            let g = match offsets.iter().position(|o| o.key == key) {
                Some(g) => g,
                None => {
                    offsets.push(OffsetGroup { key, label: super::design::part_label(&data[i]), tau, dof: (m.n_rep as f64 - 1.0).max(1.0), dev: vec![] });
                    dev_sum.push(Some((vec![0.0; m.rep_dev.len()], 0)));
                    offsets.len() - 1
                }
            };
            group[i] = Some(g);
            dev_sum[g] = dev_sum[g].take().filter(|(v, _)| !m.rep_dev.is_empty() && v.len() == m.rep_dev.len()).map(|(mut v, c)| {
                v.iter_mut().zip(&m.rep_dev).for_each(|(a, b)| *a += b);
                (v, c + 1)
            });
        }
        for (o, d) in offsets.iter_mut().zip(dev_sum) {
            if let Some((v, c)) = d {
                o.dev = v.iter().map(|x| x / c as f64).collect();
            }
        }
        let mut tests: Vec<usize> = offsets.iter().map(|o| o.key.0).collect();
        tests.sort();
        tests.dedup();
        let blocks = tests.into_iter().map(|t| OffsetBlock::new((0..offsets.len()).filter(|&g| offsets[g].key.0 == t).collect(), &offsets)).collect();
        Surrogate { study, data, models, y, s, trend, used, offsets, blocks, group }
    }

    /// The offsets' prior residuals (`whiten_offsets`).
    pub fn offset_rows(&self, delta: &[f64]) -> Vec<f64> {
        whiten_offsets(&self.offsets, &self.blocks, delta)
    }

    /// Packing offsets drawn from their prior (`draw_offsets`).
    pub fn draw_offsets(&self, rng: &mut impl rand::Rng) -> Vec<f64> {
        draw_offsets(&self.offsets, &self.blocks, rng)
    }

    /// The offset group a datum (e.g. a held-out one) shares with the fit data, if any.
    pub fn group_of(&self, d: &Datum) -> Option<usize> {
        let key = super::design::part_key(d);
        self.offsets.iter().position(|o| o.key == key)
    }

    /// The two-sided 90 % coverage factor of parameter `at` of a fit: the packing offsets'
    /// prior sd τ is itself estimated from a few replicates, so the part of the parameter's
    /// variance that comes through the offsets is known only to their degrees of freedom;
    /// Welch–Satterthwaite gives the effective dof and Student's t the factor (1.645 when
    /// the offsets do not matter to it, 6.31 on one replicate dof when they are all of it).
    pub fn coverage_factor(&self, lay: &Layout, fit: &Fit, at: usize) -> f64 {
        let p = 0.95;
        let total = fit.cov[(at, at)].max(0.0);
        if self.offsets.is_empty() || at >= lay.offset_at {
            return stats::normal_quantile(p);
        }
        let known = stats::variance_with_rest_known(fit, lay.offset_at, at);
        let through_offsets = (total - known).max(0.0);
        let dof = self.offsets.iter().map(|o| o.dof).fold(f64::INFINITY, f64::min);
        stats::t_quantile(p, stats::welch_satterthwaite(total, through_offsets, dof))
    }

    pub fn layout(&self, spec: &Spec) -> Layout {
        let mut l = Layout { names: vec![], lower: vec![], upper: vec![], null: vec![], effect_at: vec![], trend_at: 0, offset_at: 0, flat: 0 };
        for p in &self.study.params {
            let (lo, hi) = p.box_xi(self.study.design.span);
            l.names.push(p.name.clone());
            l.lower.push(lo);
            l.upper.push(hi);
            l.null.push(0.0f64.clamp(lo, hi));
        }
        for &k in &spec.effects {
            let c = &self.study.candidates[k];
            l.effect_at.push(l.names.len());
            for (j, p) in c.effect.parameters().iter().enumerate() {
                l.names.push(format!("{}.{}", c.name(), p.name));
                l.lower.push(c.lower[j]);
                l.upper.push(c.upper[j]);
                l.null.push(p.null);
            }
        }
        l.trend_at = l.names.len();
        if spec.trend {
            for t in &self.trend {
                l.names.push(match t.condition {
                    Some(c) => format!("trend.{}.{}", t.observable.name(), self.study.conditions[c].name),
                    None => format!("trend.{}.level", t.observable.name()),
                });
                l.lower.push(-5.0);
                l.upper.push(5.0);
                l.null.push(0.0);
            }
        }
        l.flat = l.names.len();
        l.offset_at = l.names.len();
        for o in &self.offsets {
            l.names.push(format!("offset.{}.{}", self.study.tests[o.key.0].name, o.key.1));
            l.lower.push(-5.0 * o.tau);
            l.upper.push(5.0 * o.tau);
            l.null.push(0.0);
        }
        l
    }

    /// Prediction (transformed) of datum i by the surrogate.
    pub fn predict(&self, spec: &Spec, lay: &Layout, x: &[f64], i: usize) -> f64 {
        let p = self.study.params.len();
        let m = &self.models[i];
        let mut y = m.base(&x[..p]);
        for (e, &k) in spec.effects.iter().enumerate() {
            if let Some(c) = &m.curves[k] {
                y += c.at(x[lay.effect_at[e]]);
            }
        }
        self.finish(spec, lay, x, i, y)
    }

    /// Applies the packing offset, the measurement effects and the trend to a physical
    /// prediction `y` of datum i.
    pub fn finish(&self, spec: &Spec, lay: &Layout, x: &[f64], i: usize, y: f64) -> f64 {
        finish_datum(self.study, &self.data[i], &self.models[i], spec, lay, x, y, &self.trend, self.group[i])
    }

    /// The sd of datum i under a spec: the base surrogate's, plus one signature's scatter for
    /// every physics effect of the spec that moves this datum.
    pub fn s_of(&self, spec: &Spec, i: usize) -> f64 {
        let m = &self.models[i];
        let n = spec.effects.iter().filter(|&&k| m.curves.get(k).is_some_and(|c| c.as_ref().is_some_and(|c| c.pts.iter().any(|p| p.1 != 0.0)))).count();
        (self.s[i].powi(2) + n as f64 * m.sd_signature().powi(2)).sqrt()
    }

    /// Standardised residuals of the subset, then the offsets' prior residuals δ/τ.
    pub fn residuals(&self, spec: &Spec, lay: &Layout, x: &[f64], subset: &[usize]) -> Vec<f64> {
        self.residuals_with(spec, lay, x, subset, None)
    }

    /// As `residuals`, with a correction added to each datum's prediction (a surrogate
    /// corrected by real simulations).
    pub fn residuals_with(&self, spec: &Spec, lay: &Layout, x: &[f64], subset: &[usize], correction: Option<&[f64]>) -> Vec<f64> {
        let mut r: Vec<f64> = subset
            .iter()
            .map(|&i| {
                let v = (self.y[i] - self.predict(spec, lay, x, i) - correction.map_or(0.0, |c| c[i])) / self.s_of(spec, i);
                if v.is_finite() { v } else { 1e3 }
            })
            .collect();
        r.extend(self.offset_rows(&x[lay.offset_at..lay.offset_at + self.offsets.len()]));
        r
    }

    /// Data part of a residual vector over `used`.
    pub fn data_part<'r>(&self, r: &'r [f64]) -> &'r [f64] {
        &r[..self.used.len()]
    }

    /// The data part of a spec's misfit at a fit over `used`: the standardised residuals, their
    /// χ² and its degrees of freedom (n − the base and effect parameters; the packing offsets
    /// come with their own priors).
    pub fn data_misfit(&self, spec: &Spec, fit: &Fit) -> (Vec<f64>, f64, f64) {
        let lay = self.layout(spec);
        let mut z = self.residuals(spec, &lay, &fit.x, &self.used);
        z.truncate(self.used.len());
        let chi2: f64 = z.iter().map(|v| v * v).sum();
        let dof = (z.len() as f64 - lay.flat as f64).max(1.0);
        (z, chi2, dof)
    }

    /// Fits a spec on a subset of the data (starts: the null point, and each effect at its
    /// typical value).
    pub fn fit(&self, spec: &Spec, subset: &[usize]) -> Fit {
        let lay = self.layout(spec);
        let mut starts = vec![lay.null.clone()];
        for (e, &k) in spec.effects.iter().enumerate() {
            let mut s = lay.null.clone();
            for (j, t) in self.study.candidates[k].typical.iter().enumerate() {
                s[lay.effect_at[e] + j] = *t;
            }
            starts.push(s);
            let mut s2 = lay.null.clone();
            for (j, t) in self.study.candidates[k].typical.iter().enumerate() {
                let n = self.study.candidates[k].null()[j];
                s2[lay.effect_at[e] + j] = (n - (t - n)).clamp(lay.lower[lay.effect_at[e] + j], lay.upper[lay.effect_at[e] + j]);
            }
            starts.push(s2);
        }
        let res = |x: &[f64]| self.residuals(spec, &lay, x, subset);
        stats::least_squares(&res, &starts, &lay.lower, &lay.upper)
    }

    /// The likelihood's and the offsets' priors' normalisation over a subset.
    pub fn log_norm(&self, spec: &Spec, subset: &[usize]) -> f64 {
        let root = (2.0 * std::f64::consts::PI).sqrt();
        subset.iter().map(|&i| -(self.s_of(spec, i) * root).ln()).sum::<f64>() + self.offsets.iter().map(|o| -(o.tau * root).ln()).sum::<f64>()
            - 0.5 * self.blocks.iter().map(|b| b.log_det).sum::<f64>()
    }
}

/// The offsets' prior residuals: δ/τ whitened by each test's prior correlation, one per
/// group (their squares sum to δᵀ Σ⁻¹ δ).
pub fn whiten_offsets(offsets: &[OffsetGroup], blocks: &[OffsetBlock], delta: &[f64]) -> Vec<f64> {
    // Row i of a block goes where its group i is (independent offsets: δ_g/τ_g in place).
    let mut rows = vec![0.0; offsets.len()];
    for b in blocks {
        let v: Vec<f64> = b.groups.iter().map(|&g| delta[g] / offsets[g].tau).collect();
        // Forward substitution L w = v.
        let mut w = vec![0.0; v.len()];
        for i in 0..v.len() {
            let s: f64 = (0..i).map(|j| b.chol[(i, j)] * w[j]).sum();
            w[i] = (v[i] - s) / b.chol[(i, i)];
        }
        for (&g, wi) in b.groups.iter().zip(w) {
            rows[g] = wi;
        }
    }
    rows
}

/// Packing offsets drawn from their prior (δ = τ L z), by group.
pub fn draw_offsets(offsets: &[OffsetGroup], blocks: &[OffsetBlock], rng: &mut impl rand::Rng) -> Vec<f64> {
    // One normal per group, in group order.
    let z: Vec<f64> = offsets.iter().map(|_| stats::gauss(rng)).collect();
    let mut delta = vec![0.0; offsets.len()];
    for b in blocks {
        for (i, &g) in b.groups.iter().enumerate() {
            delta[g] = offsets[g].tau * (0..=i).map(|j| b.chol[(i, j)] * z[b.groups[j]]).sum::<f64>();
        }
    }
    delta
}

/// The packing offset (transformed), the measurement effects (raw scale) and the trend
/// (transformed) on a physical prediction.
#[allow(clippy::too_many_arguments)]
pub fn finish_datum(study: &Study, d: &Datum, m: &DatumModel, spec: &Spec, lay: &Layout, x: &[f64], y: f64, trend: &[TrendTerm], group: Option<usize>) -> f64 {
    let mut y = y;
    if let Some(g) = group {
        y += x[lay.offset_at + g];
    }
    let measurement: Vec<(usize, usize)> = spec.effects.iter().enumerate().filter(|(_, k)| study.candidates[**k].effect.kind() == Kind::Measurement).map(|(e, k)| (e, *k)).collect();
    if !measurement.is_empty() {
        let mut raw = m.transform.invert(y);
        for (e, k) in measurement {
            let c = &study.candidates[k];
            let n = c.effect.parameters().len();
            let phi = &x[lay.effect_at[e]..lay.effect_at[e] + n];
            let settings = |key: &str| c.setting(key);
            raw = c.effect.measure(d.observable, raw, m.slope, &m.info, phi, &settings, false);
        }
        y = if m.transform == super::observable::Transform::Log && raw <= 0.0 { f64::NAN } else { m.transform.apply(raw) };
    }
    if spec.trend {
        for (j, t) in trend.iter().enumerate() {
            if t.observable != d.observable {
                continue;
            }
            match t.condition {
                None => y += x[lay.trend_at + j],
                Some(c) => {
                    if let Some(v) = d.conditions[c] {
                        y += x[lay.trend_at + j] * (study.conditions[c].t(v) - t.centre);
                    }
                }
            }
        }
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    fn group(dev: &[f64]) -> OffsetGroup {
        OffsetGroup { key: (0, String::new()), label: String::new(), tau: 1.0, dof: dev.len() as f64 - 1.0, dev: dev.to_vec() }
    }

    fn correlation(b: &OffsetBlock) -> DMatrix<f64> {
        &b.chol * b.chol.transpose()
    }

    /// Two packings keep independent offsets (identity prior, δ/τ in place).
    #[test]
    fn two_packings_keep_independent_offsets() {
        let all: Vec<OffsetGroup> = (0..3).map(|i| OffsetGroup { tau: 0.5 + i as f64, ..group(if i == 2 { &[0.01, -0.01] } else { &[-0.02, 0.02] }) }).collect();
        let b = OffsetBlock::new(vec![0, 1, 2], &all);
        assert_eq!((b.shrinkage, b.log_det), (1.0, 0.0));
        assert_eq!(whiten_offsets(&all, &[b], &[1.0, 3.0, -5.0]), vec![2.0, 2.0, -2.0]);
    }

    /// Packings that move the groups in step (three replicates, deviations proportional up
    /// to sign): the correlation is the sign of each pair's product, shrunk by the floor's
    /// half; a shift along the packings' direction then costs 1.8 (not 9) over nine groups,
    /// one against it at most twice its independent price; a group without replicate
    /// deviations stays independent.
    #[test]
    fn packings_in_step_give_the_direction_shrunk_by_half() {
        let mut all: Vec<OffsetGroup> = (0..9).map(|i| group(if i % 3 == 2 { &[0.01, -0.02, 0.01] } else { &[-0.02, 0.04, -0.02] })).collect();
        all.push(group(&[]));
        let b = OffsetBlock::new((0..10).collect(), &all);
        assert_eq!(b.shrinkage, MIN_SHRINKAGE);
        let c = correlation(&b);
        assert!((c[(0, 1)] - 0.5).abs() < 1e-12 && (c[(0, 2)] + 0.5).abs() < 1e-12 && c[(0, 9)].abs() < 1e-12 && (c[(9, 9)] - 1.0).abs() < 1e-12, "{c}");
        let blocks = vec![b.clone()];
        let along: Vec<f64> = (0..9).map(|i| if i % 3 == 2 { -1.0 } else { 1.0 }).chain([0.0]).collect();
        let cost = |d: &[f64]| whiten_offsets(&all, &blocks, d).iter().map(|r| r * r).sum::<f64>();
        assert!((cost(&along) - 9.0 / 5.0).abs() < 1e-9, "{}", cost(&along));
        let mut against = vec![0.0; 10];
        against[0] = 1.0;
        against[1] = -1.0;
        assert!((cost(&against) - 4.0).abs() < 1e-9, "{}", cost(&against));
        // ln det: (1 − ρ)^(k−1) (1 − ρ + kρ) on the nine, ρ = 1/2.
        assert!((b.log_det - (8.0 * 0.5f64.ln() + 5.0f64.ln())).abs() < 1e-9);
    }

    /// Four packings whose deviations are unrelated: Schäfer–Strimmer's λ* is near one;
    /// whatever it is, the prior is positive definite and within the floor.
    #[test]
    fn unrelated_packings_shrink_towards_independence() {
        let all = vec![group(&[1.0, -1.0, 1.0, -1.0]), group(&[1.0, 1.0, -1.0, -1.0]), group(&[1.0, -1.0, -1.0, 1.0])];
        let b = OffsetBlock::new(vec![0, 1, 2], &all);
        assert!(b.shrinkage >= MIN_SHRINKAGE && b.shrinkage <= 1.0);
        let c = correlation(&b);
        for i in 0..3 {
            for j in 0..3 {
                assert!((c[(i, j)] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12, "{c}");
            }
        }
        // Strongly related ones keep (1 − λ) of their correlation, λ ≥ the floor.
        let all = vec![group(&[1.0, -1.0, 0.5, -0.5]), group(&[1.1, -0.9, 0.5, -0.7]), group(&[2.0, -2.1, 0.9, -0.8])];
        let b = OffsetBlock::new(vec![0, 1, 2], &all);
        let c = correlation(&b);
        assert!(c[(0, 1)] > 0.45 && c[(0, 1)] <= 0.5 && b.shrinkage >= MIN_SHRINKAGE, "{c} λ = {}", b.shrinkage);
        assert!(c.clone().cholesky().is_some());
    }

    /// Drawn offsets have the prior's covariance.
    #[test]
    fn drawn_offsets_have_the_prior_covariance() {
        use rand::SeedableRng;
        let all = vec![group(&[-0.02, 0.03, -0.01]), group(&[0.01, -0.01, 0.0]), group(&[-0.03, 0.03, 0.001])];
        let b = OffsetBlock::new(vec![0, 1, 2], &all);
        assert!(b.shrinkage < 1.0);
        let blocks = vec![b.clone()];
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let n = 20000;
        let mut cov = DMatrix::<f64>::zeros(3, 3);
        for _ in 0..n {
            let d = draw_offsets(&all, &blocks, &mut rng);
            for i in 0..3 {
                for j in 0..3 {
                    cov[(i, j)] += d[i] * d[j] / n as f64;
                }
            }
        }
        let c = correlation(&b);
        for i in 0..3 {
            for j in 0..3 {
                // sd of a sample covariance of unit-variance normals over n draws ≲ √2/√n.
                assert!((cov[(i, j)] - c[(i, j)]).abs() < 4.0 * (2.0 / n as f64).sqrt(), "{cov} vs {c}");
            }
        }
    }
}
