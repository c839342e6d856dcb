//! Measured data (CSV, long format, one row per datum): `test`, one column per condition
//! variable (empty where it does not apply), `observable`, optional `x` (abscissa of a curve
//! point, e.g. sieve size in mm), `value`, `sd` (required, > 0), optional `n`, `source`.
//!
//! `sd` is the lab's standard deviation of one specimen and `n` the number of specimens
//! averaged into `value` (default 1), so the uncertainty of `value` is sd/√n. Every error
//! names the file, the row (line number) and the column.

use super::observable::Observable;
use super::study::Study;
use anyhow::{Context, Result, anyhow, bail};
use std::collections::BTreeMap;
use std::path::Path;

/// The columns that are not conditions.
pub const FIXED_COLUMNS: [&str; 7] = ["test", "observable", "x", "value", "sd", "n", "source"];

#[derive(Clone, Debug)]
pub struct Datum {
    /// Line number in the file (the header is line 1).
    pub row: usize,
    pub test: usize,
    /// Value of every condition mapped for this test (the scenario's own value where the row
    /// leaves it empty), in the study's condition order.
    pub conditions: Vec<Option<f64>>,
    pub observable: Observable,
    pub x: Option<f64>,
    pub value: f64,
    pub sd: f64,
    pub n: f64,
    pub source: Option<String>,
}

impl Datum {
    /// Uncertainty of `value`: sd/√n.
    pub fn sd_of_value(&self) -> f64 {
        self.sd / self.n.sqrt()
    }
}

/// One simulated setting: a test at its condition levels (every observable of that test at
/// those levels comes from the same simulation).
#[derive(Clone, Debug, PartialEq, PartialOrd)]
pub struct Point {
    pub test: usize,
    pub conditions: Vec<Option<f64>>,
}

impl Point {
    pub fn of(d: &Datum) -> Point {
        Point { test: d.test, conditions: d.conditions.clone() }
    }
    pub fn same(&self, other: &Point) -> bool {
        self.test == other.test && self.conditions.len() == other.conditions.len() && self.conditions.iter().zip(&other.conditions).all(|(a, b)| close(*a, *b))
    }
    /// The condition group (for leave-one-condition-out): the levels regardless of test.
    pub fn group_key(&self) -> Vec<Option<f64>> {
        self.conditions.clone()
    }
}

pub fn close(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(x), Some(y)) => (x - y).abs() <= 1e-9 * x.abs().max(y.abs()),
        (None, None) => true,
        _ => false,
    }
}

/// The scenario value of each condition per test (the level a row that leaves it empty gets).
pub type Defaults = Vec<Vec<Option<f64>>>;

pub fn read(path: &Path, study: &Study, defaults: &Defaults) -> Result<Vec<Datum>> {
    let file = path.display().to_string();
    let mut r = csv::ReaderBuilder::new().trim(csv::Trim::All).from_path(path).with_context(|| format!("{file}: cannot read the measured data"))?;
    let header: Vec<String> = r.headers().with_context(|| format!("{file}: no header row"))?.iter().map(str::to_string).collect();
    let col = |name: &str| header.iter().position(|h| h == name);
    for req in ["test", "observable", "value", "sd"] {
        if col(req).is_none() {
            bail!("{file}: column `{req}` is missing (required: test, observable, value, sd; optional: x, n, source and one column per condition)");
        }
    }
    let mut cond_cols = Vec::new();
    for (k, h) in header.iter().enumerate() {
        if FIXED_COLUMNS.contains(&h.as_str()) {
            continue;
        }
        let Some(c) = study.conditions.iter().position(|c| &c.name == h) else {
            bail!(
                "{file}: column `{h}` is neither a standard column ({}) nor a condition of the study ({})",
                FIXED_COLUMNS.join(", "),
                study.conditions.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
            );
        };
        cond_cols.push((k, c));
    }
    let mut data = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let row = i + 2;
        let rec = rec.with_context(|| format!("{file}: row {row}: not CSV"))?;
        let get = |name: &str| col(name).and_then(|k| rec.get(k)).map(str::trim).filter(|s| !s.is_empty());
        let number = |name: &str| -> Result<Option<f64>> {
            match get(name) {
                None => Ok(None),
                Some(s) => s.parse::<f64>().map(Some).map_err(|_| anyhow!("{file}: row {row}, column `{name}`: \"{s}\" is not a number")),
            }
        };
        let tname = get("test").ok_or_else(|| anyhow!("{file}: row {row}, column `test`: empty"))?;
        let test = study
            .test_index(tname)
            .ok_or_else(|| anyhow!("{file}: row {row}, column `test`: unknown test \"{tname}\"; the study's tests: {}", study.tests.iter().map(|t| t.name.as_str()).collect::<Vec<_>>().join(", ")))?;
        let oname = get("observable").ok_or_else(|| anyhow!("{file}: row {row}, column `observable`: empty"))?;
        let observable =
            Observable::parse(oname).ok_or_else(|| anyhow!("{file}: row {row}, column `observable`: unknown observable \"{oname}\"; allowed: {}", Observable::ALL.map(|o| o.name()).join(", ")))?;
        if study.observables_listed && !study.observables.contains_key(&observable) {
            bail!("{file}: row {row}, column `observable`: {oname} is not one of the study's [[observable]] ({})", study.observables.keys().map(|o| o.name()).collect::<Vec<_>>().join(", "));
        }
        let machine = &study.tests[test].machine;
        if observable.machine() != machine && observable != Observable::T10 {
            bail!("{file}: row {row}, column `observable`: {oname} is measured by a {} test; test \"{tname}\" is a {machine} test", observable.machine());
        }
        let value = number("value")?.ok_or_else(|| anyhow!("{file}: row {row}, column `value`: empty"))?;
        let transform = study.transform(observable);
        if !value.is_finite() || (transform == super::observable::Transform::Log && value <= 0.0) {
            bail!("{file}: row {row}, column `value`: {value} must be finite{}", if transform == super::observable::Transform::Log { " and positive (log transform)" } else { "" });
        }
        let sd = number("sd")?.ok_or_else(|| anyhow!("{file}: row {row}, column `sd`: missing; every datum needs the lab's own standard deviation (> 0)"))?;
        if !(sd > 0.0 && sd.is_finite()) {
            bail!("{file}: row {row}, column `sd`: must be positive (got {sd})");
        }
        let n = match number("n")? {
            None => 1.0,
            Some(n) if n >= 1.0 && n.fract() == 0.0 => n,
            Some(n) => bail!("{file}: row {row}, column `n`: must be a whole number ≥ 1 (got {n})"),
        };
        let x = number("x")?;
        match (observable.curve(), x) {
            (true, None) => bail!("{file}: row {row}, column `x`: {oname} is a curve point and needs its abscissa (sieve size, mm)"),
            (true, Some(v)) if !(v > 0.0) => bail!("{file}: row {row}, column `x`: must be positive (got {v})"),
            (false, Some(_)) => bail!("{file}: row {row}, column `x`: only curve observables (psd_passing) take an abscissa"),
            _ => {}
        }
        let mut conditions = defaults[test].clone();
        for &(k, c) in &cond_cols {
            let cname = &study.conditions[c].name;
            let Some(s) = rec.get(k).map(str::trim).filter(|s| !s.is_empty()) else { continue };
            let v: f64 = s.parse().map_err(|_| anyhow!("{file}: row {row}, column `{cname}`: \"{s}\" is not a number"))?;
            if study.conditions[c].keys[test].is_none() {
                bail!("{file}: row {row}, column `{cname}`: condition {cname} is mapped to no scenario key for test \"{tname}\" (add it to [[condition]] keys, or leave the cell empty)");
            }
            if !(v.is_finite() && (study.conditions[c].scale == crate::calibrate::config::Scale::Linear || v > 0.0)) {
                bail!("{file}: row {row}, column `{cname}`: {v} must be finite (and positive on a log scale)");
            }
            conditions[c] = Some(v);
        }
        data.push(Datum { row, test, conditions, observable, x, value, sd, n, source: get("source").map(str::to_string) });
    }
    if data.is_empty() {
        bail!("{file}: no data rows");
    }
    Ok(data)
}

/// Splits the data into (fit, held-out) by the study's `split.heldout`; every held-out level
/// must match some datum, and something must be left to fit.
pub fn split(study: &Study, data: &[Datum]) -> Result<(Vec<Datum>, Vec<Datum>)> {
    let file = study.file.display();
    let mut held = vec![false; data.len()];
    for (cname, levels) in &study.heldout {
        let c = study.conditions.iter().position(|x| &x.name == cname).expect("validated");
        for level in levels {
            let mut matched = false;
            for (k, d) in data.iter().enumerate() {
                if close(d.conditions[c], Some(*level)) {
                    held[k] = true;
                    matched = true;
                }
            }
            if !matched {
                bail!("{file}: key `split.heldout.{cname}`: level {level} matches no datum of the measured file");
            }
        }
    }
    let fit: Vec<Datum> = data.iter().zip(&held).filter(|(_, h)| !**h).map(|(d, _)| d.clone()).collect();
    let out: Vec<Datum> = data.iter().zip(&held).filter(|(_, h)| **h).map(|(d, _)| d.clone()).collect();
    if fit.iter().filter(|d| !d.observable.derived()).count() == 0 {
        bail!("{file}: key `split.heldout`: the split leaves nothing to fit (every datum is held out)");
    }
    Ok((fit, out))
}

/// The distinct points of a data set, in first-seen order.
pub fn points(data: &[Datum]) -> Vec<Point> {
    let mut pts: Vec<Point> = Vec::new();
    for d in data {
        let p = Point::of(d);
        if !pts.iter().any(|q| q.same(&p)) {
            pts.push(p);
        }
    }
    pts
}

/// Condition values of a point by name (for measurement effects and reports).
pub fn named_conditions(study: &Study, p: &Point) -> BTreeMap<String, f64> {
    study.conditions.iter().zip(&p.conditions).filter_map(|(c, v)| v.map(|v| (c.name.clone(), v))).collect()
}
