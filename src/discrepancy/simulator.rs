//! The simulators behind the workflow: one interface, a job in and a record of what the
//! machine reports out. [`Dem`] runs the base model's scenarios with `bpm run` (each run
//! cached on disk under the hash of its scenario text, written atomically, so a study
//! resumes and studies sharing a cache never run a simulation twice); the closed-form models
//! of `closed_form.rs` exercise every decision rule in seconds.

use super::data::Point;
use super::effects::{self, Effect};
use super::observable::Observable;
use super::study::{Candidate, Study};
use anyhow::{Context, Result, anyhow};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// One simulation: a point, the base parameters (physical values, the study's order), the
/// physics effects switched on with their values, which replicate packing, and whether it is
/// a twin's truth (its packings, its forms of the effects, its smaller step).
#[derive(Clone, Debug)]
pub struct Job {
    pub point: Point,
    pub base: Vec<f64>,
    pub effects: Vec<(Candidate, Vec<f64>)>,
    pub replicate: usize,
    pub truth: bool,
}

/// What one simulation reports.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Record {
    /// Observable name → value (SI, as the data).
    pub values: BTreeMap<String, f64>,
    /// Product passing curve (sieve mm, passing 0–1), crusher runs.
    #[serde(default)]
    pub psd: Vec<(f64, f64)>,
    /// Scenario keys the measurement effects read, at this point.
    #[serde(default)]
    pub keys: BTreeMap<String, f64>,
    /// Median bond strain rate at failure, 1/s (runs with a rate law).
    #[serde(default)]
    pub failure_rate: Option<f64>,
    /// Equivalent diameter (6V/π)^⅓ of every bonded body the run started with, m.
    #[serde(default)]
    pub cluster_diameters: Vec<f64>,
    #[serde(default)]
    pub wall_time_s: f64,
    /// The steady window (start, end s) a crusher run's power, mass flow and P80 were read in;
    /// None: over the whole run (no crusher, or no steady window found).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<(f64, f64)>,
    /// Why the simulation failed (never cached; the caller decides whether that is fatal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The records, or the first failure among them.
pub fn all_ok(recs: Vec<Record>) -> Result<Vec<Record>> {
    if let Some(e) = recs.iter().find_map(|r| r.error.clone()) {
        return Err(anyhow!(e));
    }
    Ok(recs)
}

impl Record {
    pub fn value(&self, o: Observable, x: Option<f64>) -> Option<f64> {
        match (o, x) {
            (Observable::PsdPassing, Some(x)) => super::observable::passing_at(&self.psd, x),
            _ => self.values.get(o.name()).copied().filter(|v| v.is_finite()),
        }
    }

    /// d(passing)/d ln(x) of the product curve at x (for the image-PSD bias).
    pub fn passing_slope(&self, x: f64) -> f64 {
        let h: f64 = 0.05;
        match (super::observable::passing_at(&self.psd, x * h.exp()), super::observable::passing_at(&self.psd, x * (-h).exp())) {
            (Some(a), Some(b)) => (a - b) / (2.0 * h),
            _ => 0.0,
        }
    }
}

pub trait Simulator: Sync {
    /// Runs the jobs (in parallel where it can) and returns their records in order; a
    /// simulation that fails gives a record with its `error`.
    fn run(&self, jobs: &[Job]) -> Result<Vec<Record>>;
    /// What identifies a job's simulation (two jobs with one key are one run).
    fn job_key(&self, job: &Job) -> Result<String>;
    /// As `run`, with a progress bar (simulations done, ETA) when asked.
    fn run_progress(&self, jobs: &[Job], progress: bool, label: &str) -> Result<Vec<Record>> {
        if !progress || jobs.len() < 2 {
            return self.run(jobs);
        }
        let bar = indicatif::ProgressBar::new(jobs.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} simulations  ETA {eta}  {msg}").unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_message(label.to_string());
        let mut out = Vec::with_capacity(jobs.len());
        for chunk in jobs.chunks(8) {
            out.extend(self.run(chunk)?);
            bar.inc(chunk.len() as u64);
        }
        bar.finish_and_clear();
        Ok(out)
    }
    /// Replicate packings of a test (the study's, or the twin's truth).
    fn replicates(&self, test: usize, truth: bool) -> usize;
    /// Whether this job's record is cached already.
    fn cached(&self, job: &Job) -> bool;
    /// Simulations run now and taken from the cache.
    fn counts(&self) -> (usize, usize);
    /// Distinct crusher simulations handed out so far, read in their steady window and over
    /// the whole run (none found).
    fn crusher_windows(&self) -> (usize, usize) {
        (0, 0)
    }
    /// Scenario values of the conditions per test (what a row leaving a cell empty gets).
    fn defaults(&self, study: &Study) -> Result<super::data::Defaults>;
}

/// Scenario keys any effect (library or decoy) reads at a point.
pub fn effect_keys() -> Vec<&'static str> {
    let mut k: Vec<&'static str> = effects::library().iter().chain(effects::decoys::all()).flat_map(|e| e.keys().iter().copied()).collect();
    k.sort();
    k.dedup();
    k
}

/// `bpm run` on the base model's scenarios.
pub struct Dem<'a> {
    study: &'a Study,
    cache: PathBuf,
    scratch: PathBuf,
    parallel: usize,
    fresh: AtomicUsize,
    reused: AtomicUsize,
    /// Wall time seen per (test, point), to start the longest simulations first.
    seen: std::sync::Mutex<BTreeMap<String, f64>>,
    /// Per crusher simulation handed out (by key): read in a steady window or not.
    windows: std::sync::Mutex<BTreeMap<String, bool>>,
}

/// Bumped whenever a change of the simulation code changes what a scenario gives, so that
/// no cache hands back a result of older code (the key hashes the scenario text only).
const CACHE_EPOCH: u32 = 3;

impl<'a> Dem<'a> {
    pub fn new(study: &'a Study, cache: &Path, scratch: &Path, parallel: usize) -> Result<Dem<'a>> {
        std::fs::create_dir_all(cache).with_context(|| format!("cannot create {}", cache.display()))?;
        std::fs::create_dir_all(scratch)?;
        Ok(Dem {
            study,
            cache: cache.to_path_buf(),
            scratch: scratch.to_path_buf(),
            parallel: parallel.max(1),
            fresh: AtomicUsize::new(0),
            reused: AtomicUsize::new(0),
            seen: Default::default(),
            windows: Default::default(),
        })
    }

    /// The scenario text of a job: the base model's edits (parameters, packing, no VTK), the
    /// condition levels, the physics effects, the truth's smaller step.
    pub fn scenario_text(&self, job: &Job) -> Result<(String, Option<PathBuf>)> {
        let study = self.study;
        let cal = study.base.as_ref().expect("a DEM study has a base model");
        let spec = &study.tests[job.point.test];
        let (packs, seeds) = if job.truth { (&spec.truth_packings, &spec.truth_seeds) } else { (&spec.packings, &spec.seeds) };
        if job.truth && packs.is_empty() && seeds.is_empty() {
            return Err(anyhow!("{}: key `twin.packings.{1}` or `twin.seeds.{1}`: the twin's truth needs other packings or seeds than the study's for this test", study.file.display(), spec.name));
        }
        let packing = if packs.is_empty() { None } else { packs[job.replicate % packs.len()].clone() };
        let text = crate::calibrate::evaluate::scenario_text(cal, &cal.tests[job.point.test], packing.as_deref(), &job.base)?;
        let mut doc: toml::Table = text.parse()?;
        if !seeds.is_empty() {
            crate::config::edit::set_number(&mut doc, "simulation.seed", seeds[job.replicate % seeds.len()] as f64).map_err(|e| anyhow!(e))?;
        }
        for (c, v) in study.conditions.iter().zip(&job.point.conditions) {
            if let (Some(key), Some(v)) = (&c.keys[job.point.test], v) {
                crate::config::edit::set_number(&mut doc, key, *v).map_err(|e| anyhow!("{}: condition {}: {e}", study.file.display(), c.name))?;
            }
        }
        for (cand, phi) in &job.effects {
            let settings = |k: &str| cand.setting(k);
            cand.effect.edit(&mut doc, phi, &settings, job.truth).map_err(|e| anyhow!("effect {}: {e}", cand.name()))?;
        }
        if job.truth {
            let sim = doc.get_mut("simulation").and_then(|s| s.as_table_mut()).ok_or_else(|| anyhow!("no [simulation]"))?;
            let f = study.twin.time_step_factor;
            match sim.get("time_step").and_then(|v| v.as_float()) {
                Some(dt) => sim.insert("time_step".into(), toml::Value::Float(dt * f)),
                None => {
                    let s = sim.get("time_step_safety").and_then(|v| v.as_float()).unwrap_or(0.2);
                    sim.insert("time_step_safety".into(), toml::Value::Float(s * f))
                }
            };
        }
        Ok((toml::to_string(&doc)?, packing))
    }

    fn key(&self, job: &Job) -> Result<String> {
        let (text, packing) = self.scenario_text(job)?;
        let contents = packing.and_then(|p| std::fs::read_to_string(p).ok()).unwrap_or_default();
        Ok(format!("{:016x}", crate::output::fnv1a(&format!("{CACHE_EPOCH} {}\n{text}\n{contents}", env!("CARGO_PKG_VERSION")))))
    }

    fn simulate(&self, job: &Job) -> Result<Record> {
        let key = self.key(job)?;
        if let Some(r) = cached_record(&self.cache, &key) {
            self.reused.fetch_add(1, Ordering::Relaxed);
            return Ok(r);
        }
        let (text, _) = self.scenario_text(job)?;
        let spec = &self.study.tests[job.point.test];
        let scenario = spec.scenario.as_ref().expect("DEM test has a scenario");
        let rec = simulate_record(scenario, &text, &key, &self.cache, &self.scratch, &spec.name)?;
        self.fresh.fetch_add(1, Ordering::Relaxed);
        Ok(rec)
    }

    /// [`Simulator::run`] on a cluster's ranks ([`crate::cluster`]): the uncached simulations
    /// go to the ranks, which write their records into the cache; every record is then read
    /// from there.
    fn run_on_cluster(&self, jobs: &[Job], keys: &[String], unique: &[usize]) -> Result<BTreeMap<String, Record>> {
        let cached = |k: &str| cached_record(&self.cache, k);
        let mut by_key = BTreeMap::new();
        let mut todo = Vec::new();
        let mut work = Vec::new();
        for &k in unique {
            if let Some(r) = cached(&keys[k]) {
                self.reused.fetch_add(1, Ordering::Relaxed);
                by_key.insert(keys[k].clone(), r);
                continue;
            }
            let spec = &self.study.tests[jobs[k].point.test];
            let scenario = spec.scenario.as_ref().expect("DEM test has a scenario");
            let shared = crate::cluster::shared_path;
            work.push(crate::cluster::Job::Record {
                scenario: shared(scenario),
                text: self.scenario_text(&jobs[k])?.0,
                key: keys[k].clone(),
                cache: shared(&self.cache),
                scratch: shared(&self.scratch),
                test: spec.name.clone(),
            });
            todo.push(k);
        }
        for (k, r) in todo.into_iter().zip(crate::cluster::dispatch(&work, &|| {})) {
            let rec = match r.map_err(|e| anyhow!(e)).and_then(|_| cached(&keys[k]).ok_or_else(|| anyhow!("simulation {}: no record in the cache after its run", keys[k]))) {
                Ok(rec) => {
                    self.fresh.fetch_add(1, Ordering::Relaxed);
                    rec
                }
                Err(e) => Record { error: Some(format!("{e:#}")), ..Default::default() },
            };
            by_key.insert(keys[k].clone(), rec);
        }
        Ok(by_key)
    }
}

impl Dem<'_> {
    /// Books which crusher records (those with a mass flow) were read in a steady window.
    fn note_windows(&self, by_key: &BTreeMap<String, Record>) {
        let mut w = self.windows.lock().unwrap();
        for (k, r) in by_key {
            if r.error.is_none() && r.values.contains_key(Observable::MassFlow.name()) {
                w.insert(k.clone(), r.window.is_some());
            }
        }
    }
}

/// The record CACHE/<key>.json holds, if it holds a readable one (else the simulation is due).
pub fn cached_record(cache: &Path, key: &str) -> Option<Record> {
    let text = std::fs::read_to_string(cache.join(format!("{key}.json"))).ok()?;
    serde_json::from_str(&text).ok()
}

/// One DEM simulation of `text` (a scenario read relative to `scenario`, a test of the
/// study named `test`), run in SCRATCH/<key>/ and kept as its [`Record`] in CACHE/<key>.json
/// (written atomically; the run's own files go). Also what a cluster rank runs
/// ([`crate::cluster::Job::Record`]).
pub fn simulate_record(scenario: &Path, text: &str, key: &str, cache: &Path, scratch: &Path, test: &str) -> Result<Record> {
    let loaded = crate::config::parse(text, scenario).map_err(|e| anyhow!("{e}"))?;
    let run_dir = scratch.join(key);
    let opts = crate::runner::RunOptions { threads: Some(1), ..crate::runner::RunOptions::new(run_dir.clone()) };
    let summary = crate::runner::run(&loaded, &opts).with_context(|| format!("simulation {key} of {}", scenario.display()))?;
    let json = serde_json::to_value(&summary)?;
    let (values, window) = summary_values(&json);
    let mut rec = Record { wall_time_s: summary.wall_time_s, values, window, ..Default::default() };
    if let Some(t10) = mean_t10(&run_dir.join("breakage.csv")) {
        rec.values.insert(Observable::T10.name().into(), t10);
    }
    rec.psd = read_psd(&run_dir.join("psd.csv"));
    rec.cluster_diameters = cluster_diameters(&loaded);
    rec.failure_rate = json.get("bonds").and_then(|b| b.get("failure_strain_rate_median")).and_then(|v| v.as_f64());
    let mut doc: toml::Table = text.parse()?;
    for k in effect_keys() {
        if let Some(v) = crate::config::edit::get_number(&mut doc, k) {
            rec.keys.insert(k.to_string(), v);
        }
    }
    let file = cache.join(format!("{key}.json"));
    let tmp = file.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&rec)?)?;
    std::fs::rename(&tmp, &file)?;
    // The record is what the study uses; the run's own files go.
    let _ = std::fs::remove_dir_all(&run_dir);
    use std::io::Write;
    let mut log = std::fs::OpenOptions::new().create(true).append(true).open(cache.join("simulations.log"))?;
    writeln!(log, "{key} {test} {:.2} s", rec.wall_time_s)?;
    Ok(rec)
}

/// The observables a run's summary holds. A crusher run with a steady window is read in it
/// (its start and end are returned), one without over the whole run — as `bpm compare` reads
/// runs against measured data. No fallback per observable: a window without a P80 (nothing
/// discharged in it) leaves P80 missing, as in `bpm compare`.
fn summary_values(json: &serde_json::Value) -> (BTreeMap<String, f64>, Option<(f64, f64)>) {
    let at = |path: &[&str]| path.iter().try_fold(json, |j, k| j.get(k)).and_then(|v| v.as_f64());
    let window = at(&["crusher", "steady", "window", "start_s"]).zip(at(&["crusher", "steady", "window", "end_s"]));
    let mut values = BTreeMap::new();
    for o in Observable::ALL {
        let path = match (window, o.steady_path()) {
            (Some(_), Some(steady)) => Some(steady),
            _ => o.summary_path(),
        };
        if let Some(v) = path.and_then(at) {
            values.insert(o.name().into(), v);
        }
    }
    (values, window)
}

/// Equivalent diameters of the clusters of the scenario's particle CSVs (specimens, rocks).
fn cluster_diameters(loaded: &crate::config::LoadedScenario) -> Vec<f64> {
    let mut volume: BTreeMap<(usize, u32), f64> = BTreeMap::new();
    for (k, c) in loaded.scenario.csv.iter().enumerate() {
        let Ok(spheres) = crate::output::particle_csv::read(&loaded.base_dir().join(&c.file)) else { continue };
        for s in spheres {
            *volume.entry((k, c.cluster.unwrap_or(s.cluster))).or_insert(0.0) += 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3);
        }
    }
    volume.values().map(|v| crate::bond::laws::equivalent_diameter(*v)).collect()
}

fn mean_t10(path: &Path) -> Option<f64> {
    let mut r = csv::Reader::from_path(path).ok()?;
    let col = r.headers().ok()?.iter().position(|h| h == "t10")?;
    let v: Vec<f64> = r.records().filter_map(|x| x.ok()?.get(col)?.parse().ok()).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn read_psd(path: &Path) -> Vec<(f64, f64)> {
    let Ok(mut r) = csv::Reader::from_path(path) else { return Vec::new() };
    let Ok(h) = r.headers() else { return Vec::new() };
    let (Some(s), Some(p)) = (h.iter().position(|x| x == "sieve_mm"), h.iter().position(|x| x == "product_passing_percent")) else { return Vec::new() };
    r.records()
        .filter_map(|x| {
            let x = x.ok()?;
            Some((x.get(s)?.parse().ok()?, x.get(p)?.parse::<f64>().ok()? / 100.0))
        })
        .collect()
}

impl Simulator for Dem<'_> {
    fn job_key(&self, job: &Job) -> Result<String> {
        self.key(job)
    }

    fn run(&self, jobs: &[Job]) -> Result<Vec<Record>> {
        // Each distinct simulation once, even when several jobs ask for it.
        let keys: Vec<String> = jobs.iter().map(|j| self.key(j)).collect::<Result<_>>()?;
        let mut unique: Vec<usize> = Vec::new();
        for (k, key) in keys.iter().enumerate() {
            if !unique.iter().any(|&u| &keys[u] == key) {
                unique.push(k);
            }
        }
        if crate::cluster::active() {
            let by_key = self.run_on_cluster(jobs, &keys, &unique)?;
            self.note_windows(&by_key);
            return Ok(keys.iter().map(|k| by_key[k].clone()).collect());
        }
        // Longest first (by what this point has taken so far; unknown points lead), each worker
        // taking the next job when it is free: a batch ends with short jobs, not one long one
        // on one core.
        let slot = |j: &Job| format!("{}|{:?}", j.point.test, j.point.conditions);
        let remaining = std::sync::Mutex::new(unique.clone());
        let results: std::sync::Mutex<BTreeMap<usize, Result<Record>>> = Default::default();
        std::thread::scope(|sc| {
            for _ in 0..self.parallel.min(unique.len()) {
                sc.spawn(|| {
                    loop {
                        let k = {
                            let mut left = remaining.lock().unwrap();
                            if left.is_empty() {
                                break;
                            }
                            let seen = self.seen.lock().unwrap();
                            let est = |k: usize| seen.get(&slot(&jobs[k])).copied().unwrap_or(f64::INFINITY);
                            let pick = (0..left.len()).fold(0, |best, n| if est(left[n]) > est(left[best]) { n } else { best });
                            left.remove(pick)
                        };
                        let r = self.simulate(&jobs[k]);
                        if let Ok(rec) = &r {
                            let mut seen = self.seen.lock().unwrap();
                            let e = seen.entry(slot(&jobs[k])).or_insert(0.0);
                            *e = e.max(rec.wall_time_s);
                        }
                        results.lock().unwrap().insert(k, r);
                    }
                });
            }
        });
        let mut results = results.into_inner().unwrap();
        let ran: Vec<Result<Record>> = unique.iter().map(|k| results.remove(k).expect("every job ran")).collect();
        let mut by_key: BTreeMap<String, Record> = BTreeMap::new();
        for (&k, r) in unique.iter().zip(ran) {
            by_key.insert(keys[k].clone(), r.unwrap_or_else(|e| Record { error: Some(format!("{e:#}")), ..Default::default() }));
        }
        self.note_windows(&by_key);
        Ok(keys.iter().map(|k| by_key[k].clone()).collect())
    }

    fn replicates(&self, test: usize, truth: bool) -> usize {
        self.study.tests[test].replicates(truth)
    }

    fn cached(&self, job: &Job) -> bool {
        self.key(job).is_ok_and(|k| self.cache.join(format!("{k}.json")).is_file())
    }

    fn counts(&self) -> (usize, usize) {
        (self.fresh.load(Ordering::Relaxed), self.reused.load(Ordering::Relaxed))
    }

    fn crusher_windows(&self) -> (usize, usize) {
        let w = self.windows.lock().unwrap();
        let steady = w.values().filter(|&&s| s).count();
        (steady, w.len() - steady)
    }

    fn defaults(&self, study: &Study) -> Result<super::data::Defaults> {
        let mut out = Vec::new();
        for (t, spec) in study.tests.iter().enumerate() {
            let text = std::fs::read_to_string(spec.scenario.as_ref().expect("DEM"))?;
            // As the base calibration's test resolves it (its `bonds` and `set`), where it has one.
            let mut doc: toml::Table = match study.base.as_ref().and_then(|b| b.tests.get(t)) {
                Some(test) => test.resolved_doc(&text).map_err(|e| anyhow::anyhow!("{e}"))?,
                None => text.parse()?,
            };
            out.push(study.conditions.iter().map(|c| c.keys[t].as_ref().and_then(|k| crate::config::edit::get_number(&mut doc, k))).collect());
        }
        Ok(out)
    }
}

/// A candidate with the library's bounds and default settings (for effects a twin hides that
/// the study does not list, and for decoys).
pub fn bare_candidate(effect: &'static dyn Effect) -> Candidate {
    Candidate {
        effect,
        lower: effect.parameters().iter().map(|p| p.lower).collect(),
        upper: effect.parameters().iter().map(|p| p.upper).collect(),
        typical: effect.parameters().iter().map(|p| p.typical).collect(),
        settings: BTreeMap::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A crusher summary as the runner writes it (the keys the study reads), with or without a
    /// steady window.
    fn crusher_summary(steady: bool) -> serde_json::Value {
        let window = serde_json::json!({
            "window": { "start_s": 0.15, "end_s": 0.65, "cycles": 10 },
            "power_fv_w": { "section": 1.0, "full_machine": 9.0 },
            "mass_flow_kg_s": { "section": 0.001, "full_machine": 0.009 },
            "p80_mm": 2.5,
            "specific_energy_j_kg": 1000.0,
        });
        serde_json::json!({ "crusher": {
            "power_fv_mean_w": { "section": 2.0, "full_machine": 18.0 },
            "mass_flow_mean_kg_s": { "section": 0.002, "full_machine": 0.018 },
            "p80_mm": 3.0,
            "specific_energy_power_over_flow_j_kg": 1500.0,
            "steady": if steady { window } else { serde_json::Value::Null },
        }})
    }

    #[test]
    fn crusher_runs_are_read_in_their_steady_window() {
        let (v, window) = summary_values(&crusher_summary(true));
        assert_eq!(window, Some((0.15, 0.65)));
        assert_eq!((v["power"], v["mass_flow"], v["p80"], v["specific_energy"]), (9.0, 0.009, 2.5, 1000.0));
        // Without a window: the whole run's means, and no window recorded.
        let (v, window) = summary_values(&crusher_summary(false));
        assert_eq!(window, None);
        assert_eq!((v["power"], v["mass_flow"], v["p80"], v["specific_energy"]), (18.0, 0.018, 3.0, 1500.0));
        // A lab test's summary has no crusher section: its own keys, no window.
        let (v, window) = summary_values(&serde_json::json!({ "ucs": { "ucs_pa": 5e7, "youngs_modulus_pa": 2e10 } }));
        assert_eq!((window, v["ucs_strength"], v.len()), (None, 5e7, 2));
    }
}
