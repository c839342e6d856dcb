//! One evaluation = one micro-parameter set run through every test and replicate packing.
//! Each simulation is cached on disk under the hash of its scenario text, written atomically
//! once it has finished, so an interrupted calibration resumes without redoing any run.

use super::config::{Calibration, Property, Test};
use crate::runner::{self, RunOptions};
use anyhow::{Context, Result, anyhow};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Mean, standard deviation and count of a property over the replicates.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Stat {
    pub mean: f64,
    pub sd: f64,
    pub n: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    pub index: usize,
    pub stage: String,
    /// Normalised coordinates and physical values of the free parameters.
    pub u: Vec<f64>,
    pub params: Vec<f64>,
    pub props: BTreeMap<Property, Stat>,
    pub objective: f64,
    /// Simulations run now and taken from the cache.
    pub fresh: usize,
    pub cached: usize,
    /// Run folders of this set (test, replicate) for its curves.
    pub runs: Vec<PathBuf>,
}

/// What the cache keeps of one simulation: the machine's summary section.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Cached {
    machine: String,
    section: serde_json::Value,
    wall_time_s: f64,
}

pub struct Evaluator<'a> {
    pub cal: &'a Calibration,
    pub out: PathBuf,
    pub history: Mutex<Vec<Evaluation>>,
    pub fresh_runs: AtomicUsize,
    pub cached_runs: AtomicUsize,
}

/// Sets `key` of a TOML table, keeping integers out of float keys.
fn set(t: &mut toml::Table, key: &str, v: f64) {
    t.insert(key.to_string(), toml::Value::Float(v));
}

fn get(t: &toml::Table, key: &str) -> Option<f64> {
    match t.get(key) {
        Some(toml::Value::Float(f)) => Some(*f),
        Some(toml::Value::Integer(i)) => Some(*i as f64),
        _ => None,
    }
}

/// The scenario text of one simulation: the test's scenario with the parameter set applied
/// to every `[[bond]]` (and the bonded material's own contact law), the replicate packing in
/// place of the first `[[particles_csv]]`, and no VTK frames.
pub fn scenario_text(cal: &Calibration, test: &Test, packing: Option<&Path>, params: &[f64]) -> Result<String> {
    scenario_text_at(cal, test, packing, params, None)
}

/// As [`scenario_text`], with a triaxial test's confining stress set to `confining` (Pa).
pub fn scenario_text_at(cal: &Calibration, test: &Test, packing: Option<&Path>, params: &[f64], confining: Option<f64>) -> Result<String> {
    let text = std::fs::read_to_string(&test.scenario).with_context(|| format!("cannot read {}", test.scenario.display()))?;
    // A [[bond]] that includes a calibrated.toml (or the test's own bond set): its values are
    // the ones to start from.
    let mut doc = test.resolved_doc(&text).map_err(|e| anyhow!("{e}"))?;
    let free = |n: &str| cal.parameters.iter().position(|p| p.name == n).map(|k| params[k]).or_else(|| cal.fixed.iter().find(|(f, _)| f == n).map(|(_, v)| *v));
    let mut materials = Vec::new();
    if let Some(toml::Value::Array(bonds)) = doc.get_mut("bond") {
        for b in bonds.iter_mut() {
            let toml::Value::Table(b) = b else { continue };
            if let Some(toml::Value::String(m)) = b.get("material") {
                materials.push(m.clone());
            }
            let (kn0, ks0) = (get(b, "normal_stiffness").unwrap_or(1.0), get(b, "shear_stiffness").unwrap_or(1.0));
            let (s0, t0) = (get(b, "tensile_strength").unwrap_or(1.0), get(b, "shear_strength").unwrap_or(1.0));
            let kn = free("bond.normal_stiffness").unwrap_or(kn0);
            let ks = match free("bond.stiffness_ratio") {
                Some(r) => r * kn,
                None => ks0 * kn / kn0,
            };
            let sc = free("bond.tensile_strength").unwrap_or(s0);
            let tc = match (free("bond.shear_strength"), free("bond.strength_ratio")) {
                (Some(t), _) => t,
                (_, Some(r)) => r * sc,
                _ => t0 * sc / s0,
            };
            set(b, "normal_stiffness", kn);
            set(b, "shear_stiffness", ks);
            set(b, "tensile_strength", sc);
            set(b, "shear_strength", tc);
            if let Some(l) = free("bond.radius_multiplier") {
                set(b, "radius_multiplier", l);
            }
            for key in super::config::model_parameters() {
                if let Some(v) = free(&format!("bond.{}", key.name)) {
                    set(b, key.name, v);
                }
            }
        }
    }
    if let (Some(mu), Some(toml::Value::Array(laws))) = (free("contact.friction"), doc.get_mut("interaction")) {
        for l in laws.iter_mut() {
            let toml::Value::Table(l) = l else { continue };
            let own = match l.get("materials") {
                Some(toml::Value::Array(m)) if m.len() == 2 => m[0] == m[1] && materials.iter().any(|x| Some(x.as_str()) == m[0].as_str()),
                _ => false,
            };
            if own {
                set(l, "friction", mu);
            }
        }
    }
    // `scenario:` parameters: the key wherever this test's scenario has it.
    let keyed = cal.parameters.iter().zip(params).map(|(p, v)| (p.name.as_str(), *v)).chain(cal.fixed.iter().map(|(n, v)| (n.as_str(), *v)));
    for (name, v) in keyed {
        if let Some(path) = name.strip_prefix(super::config::SCENARIO_KEY)
            && crate::config::edit::get_number(&mut doc, path).is_some()
        {
            crate::config::edit::set_number(&mut doc, path, v).map_err(|e| anyhow!("{}: {e}", test.scenario.display()))?;
        }
    }
    if let Some(p) = packing
        && let Some(toml::Value::Array(csvs)) = doc.get_mut("particles_csv")
        && let Some(toml::Value::Table(first)) = csvs.first_mut()
    {
        first.insert("file".into(), toml::Value::String(p.display().to_string()));
    }
    if let Some(toml::Value::Table(o)) = doc.get_mut("output") {
        o.remove("vtk_interval");
        o.remove("checkpoint_interval");
    }
    if let Some(s3) = confining {
        crate::config::edit::set_value(&mut doc, "triaxial.confining_stress", toml::Value::Float(s3)).map_err(|e| anyhow!("{}: {e}", test.scenario.display()))?;
    }
    Ok(toml::to_string(&doc)?)
}

/// One calibration simulation of `text` (a scenario read relative to `scenario`), from
/// OUT/cache/<key>.json when it has run before, else run in OUT/runs/<key>/ and cached
/// (atomically: a killed run leaves no cache entry). Returns the summary's `machine` section
/// and whether it was simulated now. Also what a cluster rank runs ([`crate::cluster::Job`]).
pub fn simulate_into_cache(scenario: &Path, machine: &str, text: &str, key: &str, out: &Path) -> Result<(serde_json::Value, bool)> {
    let cache = out.join("cache").join(format!("{key}.json"));
    if let Ok(s) = std::fs::read_to_string(&cache)
        && let Ok(c) = serde_json::from_str::<Cached>(&s)
    {
        return Ok((c.section, false));
    }
    let run_dir = out.join("runs").join(key);
    let loaded = crate::config::parse(text, scenario).map_err(|e| anyhow!("{e}"))?;
    let opts = RunOptions { threads: Some(1), ..RunOptions::new(run_dir.clone()) };
    let summary = runner::run(&loaded, &opts).with_context(|| format!("simulation {key} of {}", scenario.display()))?;
    let section = summary.machine.get(machine).cloned().ok_or_else(|| anyhow!("{}: no {machine} section in the summary", run_dir.display()))?;
    let c = Cached { machine: machine.into(), section: section.clone(), wall_time_s: summary.wall_time_s };
    let tmp = cache.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&c)?)?;
    std::fs::rename(&tmp, &cache)?;
    // One line per simulation actually run: a resumed calibration adds none twice.
    use std::io::Write;
    let mut log = std::fs::OpenOptions::new().create(true).append(true).open(out.join("simulations.log"))?;
    writeln!(log, "{key}")?;
    Ok((section, true))
}

impl<'a> Evaluator<'a> {
    pub fn new(cal: &'a Calibration, out: &Path) -> Result<Evaluator<'a>> {
        std::fs::create_dir_all(out.join("cache"))?;
        std::fs::create_dir_all(out.join("runs"))?;
        Ok(Evaluator { cal, out: out.to_path_buf(), history: Mutex::new(Vec::new()), fresh_runs: AtomicUsize::new(0), cached_runs: AtomicUsize::new(0) })
    }

    /// One simulation, from the cache when it has run before. Returns (section, fresh).
    fn simulate(&self, test: &Test, text: &str, key: &str) -> Result<(serde_json::Value, bool)> {
        simulate_into_cache(&test.scenario, test.machine, text, key, &self.out)
    }

    /// Evaluates parameter sets (normalised coordinates) with their simulations in parallel;
    /// books them in the history under `stage`.
    pub fn evaluate(&self, stage: &str, us: &[Vec<f64>]) -> Result<Vec<Evaluation>> {
        let cal = self.cal;
        // (set, test, text, run folder, replicate, σ3 of a triaxial series)
        let mut jobs: Vec<(usize, usize, String, String, usize, Option<f64>)> = Vec::new();
        for (s, u) in us.iter().enumerate() {
            let params: Vec<f64> = cal.parameters.iter().zip(u).map(|(p, x)| p.value(*x)).collect();
            for (t, test) in cal.tests.iter().enumerate() {
                let series: Vec<Option<f64>> = if test.confining.is_empty() { vec![None] } else { test.confining.iter().map(|s3| Some(*s3)).collect() };
                for (r, packing) in test.packings.iter().enumerate() {
                    for &s3 in &series {
                        let text = scenario_text_at(cal, test, packing.as_deref(), &params, s3)?;
                        let key = cache_key(&text, packing.as_deref());
                        jobs.push((s, t, text, key, r, s3));
                    }
                }
            }
        }
        // Each distinct simulation once (a swarm clamped to a corner repeats sets).
        let mut unique: Vec<usize> = Vec::new();
        for (k, job) in jobs.iter().enumerate() {
            if !unique.iter().any(|&u| jobs[u].3 == job.3) {
                unique.push(k);
            }
        }
        // On a cluster (`--mpi`) its ranks run them into the cache first; the pass below then
        // reads every one from there, and takes "simulated now" from the ranks' replies.
        let mut on_cluster = std::collections::HashMap::new();
        if crate::cluster::active() {
            let todo: Vec<crate::cluster::Job> = unique
                .iter()
                .map(|&k| {
                    let test = &cal.tests[jobs[k].1];
                    crate::cluster::Job::Simulation {
                        scenario: crate::cluster::shared_path(&test.scenario),
                        text: jobs[k].2.clone(),
                        key: jobs[k].3.clone(),
                        out: crate::cluster::shared_path(&self.out),
                        machine: test.machine.into(),
                    }
                })
                .collect();
            for (&k, r) in unique.iter().zip(crate::cluster::dispatch(&todo, &|| {})) {
                let fresh = r.map_err(|e| anyhow!("simulation {} of {}: {e}", jobs[k].3, cal.tests[jobs[k].1].scenario.display()))?;
                on_cluster.insert(jobs[k].3.clone(), fresh);
            }
        }
        let ran: Vec<Result<(serde_json::Value, bool)>> = runner::on_workers(unique.len(), cal.parallel, |u| {
            let k = unique[u];
            let (section, fresh) = self.simulate(&cal.tests[jobs[k].1], &jobs[k].2, &jobs[k].3)?;
            Ok((section, fresh || on_cluster.get(&jobs[k].3).copied().unwrap_or(false)))
        });
        let mut done: std::collections::HashMap<String, (serde_json::Value, bool)> = std::collections::HashMap::new();
        for (&k, r) in unique.iter().zip(ran) {
            done.insert(jobs[k].3.clone(), r?);
        }
        let mut first_use = std::collections::HashSet::new();
        let results: Vec<Result<(serde_json::Value, bool)>> = jobs
            .iter()
            .map(|j| {
                let (section, fresh) = done[&j.3].clone();
                Ok((section, fresh && first_use.insert(j.3.clone())))
            })
            .collect();
        let mut per_set: Vec<(BTreeMap<Property, Vec<f64>>, usize, usize, Vec<PathBuf>, bool)> = (0..us.len()).map(|_| (BTreeMap::new(), 0, 0, Vec::new(), false)).collect();
        // A triaxial series' peaks by (set, test, replicate): (σ3, σ1).
        let mut peaks: BTreeMap<(usize, usize, usize), Vec<(f64, f64)>> = BTreeMap::new();
        for ((s, t, _, key, rep, s3), r) in jobs.iter().zip(results) {
            let (section, fresh) = r?;
            let entry = &mut per_set[*s];
            if fresh {
                entry.1 += 1;
            } else {
                entry.2 += 1;
            }
            entry.3.push(self.out.join("runs").join(key));
            if let Some(s3) = s3 {
                match section.get("peak_axial_stress_pa").and_then(|v| v.as_f64()) {
                    Some(s1) => peaks.entry((*s, *t, *rep)).or_default().push((*s3, s1)),
                    None => entry.4 = true,
                }
                continue;
            }
            for prop in Property::ALL {
                let (machine, key) = prop.source();
                if machine != cal.tests[*t].machine {
                    continue;
                }
                match section.get(key).and_then(|v| v.as_f64()) {
                    Some(v) => entry.0.entry(prop).or_default().push(v),
                    // e.g. no modulus: the curve never reached 50 % of its peak
                    None if cal.targets.iter().any(|t| t.property == prop) => entry.4 = true,
                    None => {}
                }
            }
        }
        // One envelope fit per replicate (src/lab/envelope.rs); a fit that does not exist
        // (k ≤ 1, mᵢ ≤ 0) leaves a targeted property missing.
        for ((s, _, _), pts) in &peaks {
            let fits = crate::lab::envelope::Fits::of(pts);
            let entry = &mut per_set[*s];
            let values = [
                (Property::FrictionAngle, fits.mohr_coulomb.map(|m| m.friction_angle_deg)),
                (Property::Cohesion, fits.mohr_coulomb.map(|m| m.cohesion_pa)),
                (Property::HoekBrownMi, fits.hoek_brown.map(|h| h.m_i)),
            ];
            for (prop, v) in values {
                match v {
                    Some(v) => entry.0.entry(prop).or_default().push(v),
                    None if cal.targets.iter().any(|t| t.property == prop) => entry.4 = true,
                    None => {}
                }
            }
        }
        self.fresh_runs.fetch_add(per_set.iter().map(|e| e.1).sum(), Ordering::Relaxed);
        self.cached_runs.fetch_add(per_set.iter().map(|e| e.2).sum(), Ordering::Relaxed);
        let mut history = self.history.lock().unwrap();
        let mut out = Vec::new();
        for (u, (values, fresh, cached, runs, missing)) in us.iter().zip(per_set) {
            let props: BTreeMap<Property, Stat> = values.iter().map(|(p, v)| (*p, stat(v))).collect();
            let objective = if missing { f64::INFINITY } else { objective(cal, &props) };
            let e = Evaluation {
                index: history.len(),
                stage: stage.to_string(),
                u: u.clone(),
                params: cal.parameters.iter().zip(u).map(|(p, x)| p.value(*x)).collect(),
                props,
                objective,
                fresh,
                cached,
                runs,
            };
            history.push(e.clone());
            out.push(e);
        }
        Ok(out)
    }

    pub fn best(&self) -> Option<Evaluation> {
        self.history.lock().unwrap().iter().filter(|e| e.objective.is_finite()).min_by(|a, b| a.objective.total_cmp(&b.objective)).cloned()
    }
}

/// The cache key of a simulation: its scenario text and the replicate packing it reads.
fn cache_key(text: &str, packing: Option<&Path>) -> String {
    let contents = packing.and_then(|p| std::fs::read_to_string(p).ok()).unwrap_or_default();
    format!("{:016x}", crate::output::fnv1a(&format!("{text}\n{contents}")))
}

pub fn stat(v: &[f64]) -> Stat {
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() } else { 0.0 };
    Stat { mean, sd, n }
}

/// χ² of the replicate means against the targets: Σ ((mean − target) / uncertainty)².
pub fn objective(cal: &Calibration, props: &BTreeMap<Property, Stat>) -> f64 {
    cal.targets.iter().map(|t| props.get(&t.property).map_or(f64::INFINITY, |s| ((s.mean - t.value) / t.uncertainty).powi(2))).sum()
}

#[cfg(test)]
mod tests {
    use super::super::config::{Calibration, Parameter, Test};
    use crate::calibrate::config::Scale;

    #[test]
    fn a_calibration_frees_flat_joint_keys_on_every_bond_table() {
        let dir = std::env::temp_dir().join(format!("bpm-cal-fj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("s.toml");
        std::fs::write(&file, "[[bond]]\nmaterial = \"rock\"\nmodel = \"flat_joint\"\nnormal_stiffness = 1e12\nshear_stiffness = 4e11\ntensile_strength = 2e7\nshear_strength = 4e7\n").unwrap();
        let p = |n: &str| Parameter { name: n.into(), lower: 0.0, upper: 60.0, scale: Scale::Linear };
        let cal = Calibration {
            file: dir.join("c.toml"),
            name: "fj".into(),
            seed: 1,
            parallel: 1,
            source: None,
            tests: vec![Test { name: "ucs".into(), scenario: file.clone(), machine: "ucs", packings: vec![None], confining: Vec::new(), bonds: None, set: toml::Table::new() }],
            targets: vec![],
            parameters: vec![p("bond.friction_angle"), p("bond.slit_fraction")],
            fixed: vec![],
            doe: None,
            optimiser: None,
        };
        let text = super::scenario_text(&cal, &cal.tests[0], None, &[35.0, 0.2]).unwrap();
        let doc: toml::Table = text.parse().unwrap();
        let b = &doc["bond"].as_array().unwrap()[0];
        assert_eq!(b["friction_angle"].as_float(), Some(35.0));
        assert_eq!(b["slit_fraction"].as_float(), Some(0.2));
        assert_eq!(b["tensile_strength"].as_float(), Some(2e7), "the other keys as they were");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
