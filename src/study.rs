//! `bpm study STUDY.toml`: a sweep over scenario keys (issue 17 part 1). Each run is one
//! scenario with the study's values set at dotted key paths ([`crate::config::edit`]), run by
//! `bpm run` into `OUT/runs/<hash of its scenario text and folder>/`; a folder that holds a
//! finished run of the same text is read, not rerun, and an interrupted one resumes from its
//! checkpoint, so a killed study resumes without redoing anything that finished. The figures
//! asked for (dotted paths into each run's summary.json) go into `study.csv`, one row per run,
//! and one plot per figure against the first varied key (one line per level of the others).
//!
//! ```toml
//! [study]
//! name = "b90-css-speed"
//! figures = ["crusher.p80_mm", "crusher.power_fv_mean_w.full_machine"]
//! parallel = 2          # runs at once (default: all cores), each on `threads` threads (1)
//!
//! [[scenario]]
//! file = "../../scenarios/b90-batch.toml"
//!
//! [[vary]]
//! key = "crusher.css"
//! levels = [1.8, 2.2, 2.6]
//!
//! [design]              # factorial over the levels (default), latin_hypercube over
//! kind = "factorial"    # [lower, upper] with `samples` and `seed`, or list = [[…], …]
//! ```

use crate::config::{self, edit};
use crate::output::plot::{Axes, Series, line_plot};
use crate::runner::{self, RunOptions};
use anyhow::{Context, Result, anyhow, bail};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    study: Meta,
    #[serde(rename = "scenario", default)]
    scenarios: Vec<ScenarioRef>,
    #[serde(rename = "vary", default)]
    vary: Vec<Vary>,
    #[serde(default)]
    design: DesignCfg,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Meta {
    name: String,
    /// Dotted paths into summary.json (`crusher.p80_mm`, `energy.residual`).
    figures: Vec<String>,
    /// Runs at once (default: all cores).
    parallel: Option<usize>,
    /// Threads per run (default 1).
    threads: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioRef {
    file: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Vary {
    /// A dotted scenario key (`crusher.css`, `material.granite.density`, `insert.0.count`).
    key: String,
    /// The levels of a factorial design.
    levels: Option<Vec<f64>>,
    /// The range of a Latin hypercube.
    lower: Option<f64>,
    upper: Option<f64>,
}

#[derive(Debug, Default, Deserialize, PartialEq, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum DesignKind {
    #[default]
    Factorial,
    LatinHypercube,
    List,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct DesignCfg {
    #[serde(default)]
    kind: DesignKind,
    /// Latin hypercube: number of runs per scenario.
    samples: Option<usize>,
    /// Latin hypercube: its seed (default 1).
    seed: Option<u64>,
    /// List: one row of values (in `[[vary]]` order) per run.
    list: Option<Vec<Vec<f64>>>,
}

/// A checked study: the runs it consists of.
#[derive(Debug)]
pub struct Study {
    pub name: String,
    pub file: PathBuf,
    pub figures: Vec<String>,
    pub keys: Vec<String>,
    pub parallel: usize,
    pub threads: usize,
    pub runs: Vec<Run>,
}

/// One run: which scenario, the values of the varied keys, its scenario as parsed.
#[derive(Debug, Clone)]
pub struct Run {
    pub scenario: PathBuf,
    pub values: Vec<f64>,
    pub loaded: config::LoadedScenario,
}

impl Run {
    /// Its scenario text.
    pub fn text(&self) -> &str {
        &self.loaded.text
    }

    /// Its folder name: the hash of its text and of the scenario's folder (relative paths in
    /// the text resolve against it).
    pub fn key(&self) -> String {
        let dir = self.scenario.parent().map(|d| d.display().to_string()).unwrap_or_default();
        format!("{:016x}", crate::output::fnv1a(&format!("{dir}\n{}", self.text())))
    }
}

pub fn load(file: &Path) -> Result<Study> {
    let text = std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let raw: StudyFile = toml::from_str(&text).map_err(|e| anyhow!("{}: {}", file.display(), e.to_string().trim_end()))?;
    let bad = |key: &str, msg: String| anyhow!("{}: key `{key}`: {msg}", file.display());
    if raw.study.figures.is_empty() {
        return Err(bad("study.figures", "name at least one summary figure (a dotted path into summary.json, e.g. \"crusher.p80_mm\")".into()));
    }
    if raw.scenarios.is_empty() {
        return Err(bad("scenario", "at least one [[scenario]] file = … is needed".into()));
    }
    if raw.vary.is_empty() {
        return Err(bad("vary", "at least one [[vary]] key = … is needed".into()));
    }
    for (k, v) in raw.vary.iter().enumerate() {
        if raw.vary[..k].iter().any(|w| w.key == v.key) {
            return Err(bad(&format!("vary[{k}].key"), format!("`{}` is varied twice", v.key)));
        }
    }
    // The points, in [[vary]] order.
    let n = raw.vary.len();
    let points: Vec<Vec<f64>> = match raw.design.kind {
        DesignKind::Factorial => {
            let mut levels = Vec::new();
            for (k, v) in raw.vary.iter().enumerate() {
                match &v.levels {
                    Some(l) if !l.is_empty() && l.iter().all(|x| x.is_finite()) => levels.push(l.clone()),
                    Some(l) if l.is_empty() => return Err(bad(&format!("vary[{k}].levels"), "is empty: give at least one level".into())),
                    Some(_) => return Err(bad(&format!("vary[{k}].levels"), "every level must be a finite number".into())),
                    None => return Err(bad(&format!("vary[{k}].levels"), "missing: a factorial design needs the levels of every key".into())),
                }
            }
            // The first key varies fastest.
            let total: usize = levels.iter().map(Vec::len).product();
            (0..total)
                .map(|mut r| {
                    levels
                        .iter()
                        .map(|l| {
                            let x = l[r % l.len()];
                            r /= l.len();
                            x
                        })
                        .collect()
                })
                .collect()
        }
        DesignKind::LatinHypercube => {
            let samples = raw.design.samples.ok_or_else(|| bad("design.samples", "missing: a Latin hypercube needs its number of runs".into()))?;
            if samples == 0 {
                return Err(bad("design.samples", "must be at least 1 (a study over zero runs)".into()));
            }
            let mut bounds = Vec::new();
            for (k, v) in raw.vary.iter().enumerate() {
                match (v.lower, v.upper) {
                    (Some(a), Some(b)) if a.is_finite() && b.is_finite() && a < b => bounds.push((a, b)),
                    _ => return Err(bad(&format!("vary[{k}].lower"), "a Latin hypercube needs lower < upper for every key".into())),
                }
            }
            crate::calibrate::design::latin_hypercube(samples, n, raw.design.seed.unwrap_or(1)).into_iter().map(|u| u.iter().zip(&bounds).map(|(x, (a, b))| a + x * (b - a)).collect()).collect()
        }
        DesignKind::List => {
            let list = raw.design.list.clone().ok_or_else(|| bad("design.list", "missing: a list design needs its rows of values".into()))?;
            if list.is_empty() {
                return Err(bad("design.list", "is empty (a study over zero runs)".into()));
            }
            for (r, row) in list.iter().enumerate() {
                if row.len() != n || row.iter().any(|x| !x.is_finite()) {
                    return Err(bad(&format!("design.list[{r}]"), format!("needs {n} finite values, one per [[vary]] key (got {row:?})")));
                }
            }
            list
        }
    };
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut runs = Vec::new();
    for (s, sc) in raw.scenarios.iter().enumerate() {
        let path = dir.join(&sc.file);
        let base = config::load(&path).map_err(|e| bad(&format!("scenario[{s}].file"), e.to_string()))?;
        let doc: toml::Table = base.text.parse().map_err(|e| bad(&format!("scenario[{s}].file"), format!("{e}")))?;
        for p in &points {
            let mut d = doc.clone();
            for (k, (v, x)) in raw.vary.iter().zip(p).enumerate() {
                edit::set_number(&mut d, &v.key, *x).map_err(|e| bad(&format!("vary[{k}].key"), format!("{e} in {}", path.display())))?;
            }
            let text = toml::to_string(&d)?;
            // Every run's scenario must load: a value out of its key's range fails here, before
            // anything runs.
            let scenario = std::path::absolute(&path).unwrap_or(path.clone());
            let loaded = config::parse(&text, &scenario).map_err(|e| anyhow!("run with {}: {e}", describe(&raw.vary.iter().map(|v| v.key.clone()).collect::<Vec<_>>(), p)))?;
            runs.push(Run { scenario, values: p.clone(), loaded });
        }
    }
    let parallel = raw.study.parallel.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
    Ok(Study {
        name: raw.study.name,
        file: file.to_path_buf(),
        figures: raw.study.figures,
        keys: raw.vary.into_iter().map(|v| v.key).collect(),
        parallel,
        threads: raw.study.threads.unwrap_or(1).max(1),
        runs,
    })
}

fn describe(keys: &[String], values: &[f64]) -> String {
    keys.iter().zip(values).map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ")
}

/// Writes DIR/study.sbatch (DIR: `slurm`, default OUT/slurm/), a Slurm job array with one task
/// per run not yet finished (DIR/runs.txt: their indices in the study, one per line), each task
/// running that run with this binary into the same OUT/runs/ cache; `bpm study --collect`
/// afterwards (every run then read from its folder) writes the table. Returns the number of
/// tasks.
pub fn emit_slurm(study: &Study, out: &Path, slurm: Option<&Path>) -> Result<usize> {
    let dir = slurm.map_or_else(|| out.join("slurm"), Path::to_path_buf);
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    std::fs::create_dir_all(out.join("runs"))?;
    let pending: Vec<usize> = (0..study.runs.len()).filter(|&k| !finished(&study.runs[k], out)).collect();
    if pending.is_empty() {
        // Nothing to submit: no script (a stale one would rerun nothing, but would say it did).
        let _ = std::fs::remove_file(dir.join("study.sbatch"));
        return Ok(0);
    }
    let list: String = pending.iter().map(|k| format!("{k}\n")).collect();
    crate::output::write_atomic(&dir.join("runs.txt"), list.as_bytes())?;
    let exe = std::env::current_exe()?;
    let abs = |p: &Path| std::path::absolute(p).unwrap_or(p.to_path_buf()).display().to_string();
    let quote = |s: String| format!("'{}'", s.replace('\'', "'\\''"));
    let script = format!(
        "#!/bin/bash\n\
         # {name}: {n} runs not yet finished, one array task each (bpm study --emit-slurm).\n\
         # Submit with `sbatch {script}`; afterwards `bpm study {file} --out {out} --collect` writes the table.\n\
         #SBATCH --job-name=bpm-{name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task={threads}\n\
         #SBATCH --output={logs}/%a.log\n\
         set -euo pipefail\n\
         RUN=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" {runs})\n\
         exec {exe} study {file} --out {out} --quiet --only-run \"$RUN\"\n",
        name = study.name,
        n = pending.len(),
        script = quote(abs(&dir.join("study.sbatch"))),
        file = quote(abs(&study.file)),
        out = quote(abs(out)),
        last = pending.len().saturating_sub(1),
        threads = study.threads,
        logs = abs(&dir),
        runs = quote(abs(&dir.join("runs.txt"))),
        exe = quote(exe.display().to_string()),
    );
    crate::output::write_atomic(&dir.join("study.sbatch"), script.as_bytes())?;
    Ok(pending.len())
}

/// Runs the study's run `k` alone (a Slurm array task, a cluster rank's job), unless it has
/// finished already; returns whether it simulated.
pub fn run_one(study: &Study, out: &Path, k: usize) -> Result<bool> {
    let r = study.runs.get(k).ok_or_else(|| anyhow!("--only-run {k}: the study has {} runs (0 to {})", study.runs.len(), study.runs.len().saturating_sub(1)))?;
    if finished(r, out) {
        return Ok(false);
    }
    std::fs::create_dir_all(out.join("runs"))?;
    execute(study, out, k)?;
    Ok(true)
}

/// Whether run `r` has a finished folder of the same scenario text.
fn finished(r: &Run, out: &Path) -> bool {
    runner::finished(&out.join("runs").join(r.key()), r.text())
}

/// `bpm run` of run `k` into its folder, resuming from its checkpoint where it has one.
fn execute(study: &Study, out: &Path, k: usize) -> Result<()> {
    let r = &study.runs[k];
    let dir = out.join("runs").join(r.key());
    let loaded = &r.loaded;
    let resume = dir.join("checkpoint.json").is_file();
    let opts = RunOptions { threads: Some(study.threads), resume, ..RunOptions::new(dir.clone()) };
    let attempt = runner::run(loaded, &opts);
    // A checkpoint of other code or text is refused: start that run afresh.
    if resume && attempt.is_err() {
        runner::run(loaded, &RunOptions { resume: false, ..opts }).with_context(|| format!("run {} ({})", dir.display(), describe(&study.keys, &r.values)))?;
    } else {
        attempt.with_context(|| format!("run {} ({})", dir.display(), describe(&study.keys, &r.values)))?;
    }
    Ok(())
}

/// What a study ends with.
pub struct Outcome {
    /// One row per run: its figures (None where the summary has no number at that path).
    pub rows: Vec<Vec<Option<f64>>>,
    pub ran: usize,
    pub reused: usize,
}

/// A number at a dotted path of a JSON value.
pub fn figure(v: &serde_json::Value, path: &str) -> Option<f64> {
    path.split('.').try_fold(v, |v, seg| v.get(seg)).and_then(|v| v.as_f64())
}

/// Runs (or reads) every run of the study, then writes OUT/study.csv and one PNG per figure.
/// `halt_after` stops with an error once that many runs have been simulated (tests of resume).
pub fn run(study: &Study, out: &Path, progress: bool, halt_after: Option<usize>) -> Result<Outcome> {
    std::fs::create_dir_all(out.join("runs")).with_context(|| format!("cannot create {}", out.display()))?;
    let todo: Vec<usize> = (0..study.runs.len()).filter(|&k| !finished(&study.runs[k], out)).collect();
    let reused = study.runs.len() - todo.len();
    let bar = if progress && !todo.is_empty() {
        let b = indicatif::ProgressBar::new(todo.len() as u64);
        b.set_style(indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs  ETA {eta}  {msg}").unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()));
        b.set_message(study.name.clone());
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    // On a cluster (`--mpi`) the ranks run them; else plain worker threads
    // (runner::on_workers): every run builds its own rayon pool.
    let simulated = AtomicUsize::new(0);
    let results: Vec<Result<()>> = if crate::cluster::active() {
        let jobs: Vec<crate::cluster::Job> =
            todo.iter().map(|&k| crate::cluster::Job::StudyRun { study: crate::cluster::shared_path(&study.file), out: crate::cluster::shared_path(out), run: k }).collect();
        let inc = || bar.inc(1);
        crate::cluster::dispatch(&jobs, &inc).into_iter().zip(&todo).map(|(r, &k)| r.map(|_| ()).map_err(|e| anyhow!("run {k} ({}): {e}", describe(&study.keys, &study.runs[k].values)))).collect()
    } else {
        runner::on_workers(todo.len(), study.parallel, |t| {
            if halt_after.is_some_and(|h| simulated.load(Ordering::SeqCst) >= h) {
                bail!("halted after {} runs (--halt-after-runs)", halt_after.unwrap_or(0));
            }
            execute(study, out, todo[t])?;
            simulated.fetch_add(1, Ordering::SeqCst);
            bar.inc(1);
            Ok(())
        })
    };
    bar.finish_and_clear();
    for r in results {
        r?;
    }
    let ran = todo.len();
    table(study, out, ran, reused)
}

/// `--collect`: the table of a study whose runs were run elsewhere (a Slurm array, another
/// machine); refused, naming them, while any run has not finished — nothing is simulated.
pub fn collect(study: &Study, out: &Path) -> Result<Outcome> {
    let missing: Vec<usize> = (0..study.runs.len()).filter(|&k| !finished(&study.runs[k], out)).collect();
    if !missing.is_empty() {
        let list: Vec<String> = missing.iter().take(10).map(|&k| format!("{k} ({})", describe(&study.keys, &study.runs[k].values))).collect();
        bail!(
            "--collect: {} of {} runs have not finished in {}: {}{} (run them: `--emit-slurm`, `--only-run K`, or `bpm study` without --collect)",
            missing.len(),
            study.runs.len(),
            out.join("runs").display(),
            list.join(", "),
            if missing.len() > 10 { ", …" } else { "" }
        );
    }
    table(study, out, 0, study.runs.len())
}

/// Reads every run's summary and writes OUT/study.csv and the plots.
fn table(study: &Study, out: &Path, ran: usize, reused: usize) -> Result<Outcome> {
    // The table.
    let mut rows = Vec::new();
    for r in &study.runs {
        let dir = out.join("runs").join(r.key());
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
        rows.push(study.figures.iter().map(|f| figure(&s, f)).collect::<Vec<_>>());
    }
    for (k, f) in study.figures.iter().enumerate() {
        if rows.iter().all(|row| row[k].is_none()) {
            bail!("{}: key `study.figures[{k}]`: no run's summary.json has a number at `{f}` (the runs are kept: fix the path and rerun)", study.file.display());
        }
    }
    write(study, out, &rows)?;
    Ok(Outcome { rows, ran, reused })
}

fn write(study: &Study, out: &Path, rows: &[Vec<Option<f64>>]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["scenario".to_string()];
    header.extend(study.keys.iter().cloned());
    header.extend(study.figures.iter().cloned());
    header.push("run".into());
    w.write_record(&header)?;
    for (r, row) in study.runs.iter().zip(rows) {
        let mut rec = vec![r.scenario.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default()];
        rec.extend(r.values.iter().map(|v| format!("{v}")));
        rec.extend(row.iter().map(|v| v.map_or(String::new(), |x| format!("{x:e}"))));
        rec.push(format!("runs/{}", r.key()));
        w.write_record(&rec)?;
    }
    crate::output::write_atomic(&out.join("study.csv"), &w.into_inner()?)?;
    // Per figure and key: against the key, one line per scenario and level of the other keys
    // (FIGURE.png against the first key, FIGURE_vs_KEY.png against each other).
    for (f, name) in study.figures.iter().enumerate() {
        for x in 0..study.keys.len() {
            figure_plot(study, out, rows, f, name, x)?;
        }
    }
    Ok(())
}

/// One figure's plot against key `x`.
fn figure_plot(study: &Study, out: &Path, rows: &[Vec<Option<f64>>], f: usize, name: &str, x: usize) -> Result<()> {
    let plain = |s: &str| s.replace(['.', '/'], "_");
    {
        let mut lines: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for (r, row) in study.runs.iter().zip(rows) {
            let Some(y) = row[f] else { continue };
            let (other_keys, other_values): (Vec<String>, Vec<f64>) = study.keys.iter().zip(&r.values).enumerate().filter(|(k, _)| *k != x).map(|(_, (k, v))| (k.clone(), *v)).unzip();
            let others = describe(&other_keys, &other_values);
            let scenario = r.scenario.file_stem().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            let label = match (study.runs.iter().any(|o| o.scenario != r.scenario), others.is_empty()) {
                (true, true) => scenario,
                (true, false) => format!("{scenario}: {others}"),
                (false, true) => name.to_string(),
                (false, false) => others,
            };
            match lines.iter_mut().find(|l| l.0 == label) {
                Some(l) => l.1.push((r.values[x], y)),
                None => lines.push((label, vec![(r.values[x], y)])),
            }
        }
        for l in &mut lines {
            l.1.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let series: Vec<Series> = lines.iter().map(|(l, p)| Series { label: l, points: p.clone() }).collect();
        let file = if x == 0 { format!("{}.png", plain(name)) } else { format!("{}_vs_{}.png", plain(name), plain(&study.keys[x])) };
        line_plot(&out.join(file), &Axes { title: &format!("{}: {name}", study.name), x_label: &study.keys[x], y_label: name, log_x: false }, &series)?;
    }
    Ok(())
}
