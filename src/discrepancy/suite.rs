//! `bpm discrepancy suite SUITE.toml`: many twins, each run through the workflow and scored
//! against its truth — correct names (singles and combinations), false names (negative
//! controls: noise only, a base shift only, a decoy in no library), held-out shrink against
//! the noise-free truth, recovered parameters against the hidden equivalent, wall time.
//! All cases share one simulation cache, so the design of a study is simulated once.

use super::RunArgs;
use super::twin::TwinArgs;
use anyhow::{Context, Result, anyhow, bail};
use serde::Deserialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SuiteFile {
    suite: Meta,
    #[serde(rename = "case")]
    cases: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Meta {
    name: String,
    /// Noise seeds of every case.
    seeds: Vec<u64>,
    /// Simulations at once (default: all cores).
    parallel: Option<usize>,
}

#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    /// A study file (relative to the suite file).
    study: String,
    /// EFFECT=VALUE… hidden in the truth (twin forms).
    #[serde(default)]
    hide: Vec<String>,
    /// NAME=FACTOR base shifts of the truth.
    #[serde(default)]
    shift: Vec<String>,
    /// The verdict a correct workflow gives: `named`, `none` or `unexplained`.
    expect: String,
    /// For `named`: the effects it must name (in any order).
    #[serde(default)]
    effects: Vec<String>,
}

/// One scored twin.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Scored {
    pub case: String,
    pub seed: u64,
    pub kind: String,
    pub expect: String,
    pub expected_effects: Vec<String>,
    pub verdict: String,
    pub effects: Vec<String>,
    pub correct: bool,
    pub false_name: bool,
    pub shrink_vs_truth: Option<f64>,
    pub misfit_before_vs_truth: Option<f64>,
    pub misfit_after_vs_truth: Option<f64>,
    /// (effect, recovered headline, hidden equivalent headline, relative error).
    pub parameters: Vec<(String, f64, f64, f64)>,
    /// Per named one-parameter effect: does its reported 90 % interval hold the hidden value?
    pub covered: Vec<(String, bool)>,
    pub wall_time_s: f64,
    pub simulations_run: u64,
}

fn kind_of(c: &Case) -> String {
    match c.expect.as_str() {
        "named" if c.effects.len() > 1 => "combination".into(),
        "named" => "single".into(),
        "indistinguishable" => "look-alike".into(),
        _ => "control".into(),
    }
}

pub fn run(file: &Path, out: &Path, threads: Option<usize>, progress: bool) -> Result<serde_json::Value> {
    let start = std::time::Instant::now();
    let text = std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let raw: SuiteFile = toml::from_str(&text).map_err(|e| anyhow!("{}: {}", file.display(), e.to_string().trim_end()))?;
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    if raw.suite.seeds.is_empty() {
        bail!("{}: key `suite.seeds`: give at least one noise seed", file.display());
    }
    for (k, c) in raw.cases.iter().enumerate() {
        if !["named", "none", "unexplained", "indistinguishable"].contains(&c.expect.as_str()) {
            bail!("{}: key `case[{k}].expect`: must be \"named\", \"none\", \"unexplained\" or \"indistinguishable\" (got \"{}\")", file.display(), c.expect);
        }
        let wants_effects = c.expect == "named" || c.expect == "indistinguishable";
        if wants_effects == c.effects.is_empty() {
            bail!(
                "{}: key `case[{k}].effects`: give the expected effects exactly when expect = \"named\" (all of them) or \"indistinguishable\" (the hidden ones, which must be among the look-alikes)",
                file.display()
            );
        }
        if !dir.join(&c.study).is_file() {
            bail!("{}: key `case[{k}].study`: {} does not exist", file.display(), dir.join(&c.study).display());
        }
    }
    std::fs::create_dir_all(out)?;
    let _ = std::fs::remove_file(out.join("summary.json"));
    let cache = out.join("cache");
    let threads = threads.or(raw.suite.parallel);
    let mut scored = Vec::new();
    let total = raw.cases.len() * raw.suite.seeds.len();
    for c in &raw.cases {
        for &seed in &raw.suite.seeds {
            let t0 = std::time::Instant::now();
            let case_dir = out.join("cases").join(&c.name).join(format!("seed{seed}"));
            let study = dir.join(&c.study);
            if progress {
                eprintln!("[{}/{total}] {} seed {seed}", scored.len() + 1, c.name);
            }
            let truth = super::twin::twin(&TwinArgs {
                study: study.clone(),
                hide: c.hide.clone(),
                shift: c.shift.clone(),
                seed,
                out: case_dir.join("twin"),
                cache: Some(cache.clone()),
                threads,
                progress: false,
            })?;
            let summary = super::run(&RunArgs { study, data: Some(case_dir.join("twin/measured.csv")), out: case_dir.join("run"), threads, cache: Some(cache.clone()), progress: false })?;
            scored.push(score(c, seed, &truth, &summary, t0.elapsed().as_secs_f64()));
        }
    }
    write(out, &raw.suite.name, &scored, start.elapsed().as_secs_f64())
}

fn score(c: &Case, seed: u64, truth: &serde_json::Value, s: &serde_json::Value, wall: f64) -> Scored {
    let verdict = s["verdict"].as_str().unwrap_or("").to_string();
    let effects: Vec<String> = s["effects"].as_array().map(|a| a.iter().filter_map(|v| v.as_str().map(str::to_string)).collect()).unwrap_or_default();
    let mut want = c.effects.clone();
    want.sort();
    let mut got = effects.clone();
    got.sort();
    // A look-alike case is right when the verdict is `indistinguishable` and the hidden
    // effects are among the candidates it could not separate.
    let correct = verdict == c.expect
        && match c.expect.as_str() {
            "named" => got == want,
            "indistinguishable" => want.iter().all(|w| got.contains(w)),
            _ => true,
        };
    let false_name = verdict == "named" && got.iter().any(|e| !want.contains(e));
    // Held-out misfit against the noise-free truth.
    let truth_rows = truth["data"].as_array().cloned().unwrap_or_default();
    let held = s["heldout"]["data"].as_array().cloned().unwrap_or_default();
    let (mut cb, mut ca, mut n, mut have_after) = (0.0, 0.0, 0usize, true);
    for h in &held {
        let Some(t) = truth_rows.iter().find(|t| t["row"] == h["row"]).and_then(|t| t["truth"].as_f64()) else { continue };
        let y = if h["transform"] == "log" { t.ln() } else { t };
        let sd = h["sd"].as_f64().unwrap_or(f64::NAN);
        cb += ((y - h["before"].as_f64().unwrap_or(f64::NAN)) / sd).powi(2);
        match h["after"].as_f64() {
            Some(a) => ca += ((y - a) / sd).powi(2),
            None => have_after = false,
        }
        n += 1;
    }
    let g = |chi2: f64| super::show::excess(chi2, n);
    let (mb, ma) = if n > 0 { (Some(g(cb)), have_after.then(|| g(ca))) } else { (None, None) };
    let shrink = match (mb, ma) {
        (Some(b), Some(a)) if b > 0.0 => Some(1.0 - a / b),
        _ => None,
    };
    // Recovered against hidden, as each effect's headline number.
    let mut parameters = Vec::new();
    let mut covered = Vec::new();
    for h in truth["hidden"].as_array().into_iter().flatten() {
        let name = h["effect"].as_str().unwrap_or("");
        let (Some(hidden), Some(effect)) = (h["headline_equivalent"].as_f64(), super::effects::find(name)) else { continue };
        if !effects.iter().any(|e| e == name) {
            continue;
        }
        let vals: Vec<f64> = effect.parameters().iter().map(|p| s["parameters"][format!("{name}.{}", p.name)]["value"].as_f64().unwrap_or(f64::NAN)).collect();
        let ctx = super::effects::EquivCtx { points: held_points(truth), failure_rates: vec![], cluster_diameters: vec![] };
        let defaults = |k: &str| effect.settings().iter().find(|x| x.0 == k).map_or(f64::NAN, |x| x.1);
        let got = effect.headline(&vals, &ctx, &defaults);
        if let [p] = &effect.parameters()[..] {
            let iv = &s["parameters"][format!("{name}.{}", p.name)]["interval90"];
            if let (Some(lo), Some(hi)) = (iv[0].as_f64(), iv[1].as_f64()) {
                let (a, b) = (effect.headline(&[lo], &ctx, &defaults), effect.headline(&[hi], &ctx, &defaults));
                covered.push((name.to_string(), a.min(b) <= hidden && hidden <= a.max(b)));
            }
        }
        parameters.push((name.to_string(), got, hidden, if hidden != 0.0 { got / hidden - 1.0 } else { f64::NAN }));
    }
    Scored {
        case: c.name.clone(),
        seed,
        kind: kind_of(c),
        expect: c.expect.clone(),
        expected_effects: c.effects.clone(),
        verdict,
        effects,
        correct,
        false_name,
        shrink_vs_truth: shrink,
        misfit_before_vs_truth: mb,
        misfit_after_vs_truth: ma,
        parameters,
        covered,
        wall_time_s: wall,
        simulations_run: s["simulations"]["run"].as_u64().unwrap_or(0),
    }
}

/// The points of the truth's data, as the headline of an effect reads them (speeds etc.).
fn held_points(truth: &serde_json::Value) -> Vec<super::effects::PointInfo> {
    truth["data"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|d| {
            let conditions: std::collections::BTreeMap<String, f64> =
                d["conditions"].as_object().map(|o| o.iter().filter_map(|(k, v)| v.as_f64().map(|v| (k.clone(), v))).collect()).unwrap_or_default();
            let keys = conditions.iter().filter(|(k, _)| k.as_str() == "eccentric_speed_hz").map(|(_, v)| ("crusher.eccentric_speed_hz".to_string(), *v)).collect();
            super::effects::PointInfo { conditions, keys }
        })
        .collect()
}

fn write(out: &Path, name: &str, rows: &[Scored], wall: f64) -> Result<serde_json::Value> {
    let mut csv = String::from("case,seed,kind,expect,expected_effects,verdict,effects,correct,false_name,shrink_vs_truth,misfit_before,misfit_after,parameter_errors,wall_time_s,simulations_run\n");
    for r in rows {
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{:.1},{}",
            r.case,
            r.seed,
            r.kind,
            r.expect,
            r.expected_effects.join("+"),
            r.verdict,
            r.effects.join("+"),
            r.correct,
            r.false_name,
            r.shrink_vs_truth.map_or(String::new(), |v| format!("{v:.4}")),
            r.misfit_before_vs_truth.map_or(String::new(), |v| format!("{v:.4}")),
            r.misfit_after_vs_truth.map_or(String::new(), |v| format!("{v:.4}")),
            r.parameters.iter().map(|p| format!("{}:{:+.4}", p.0, p.3)).collect::<Vec<_>>().join(" "),
            r.wall_time_s,
            r.simulations_run
        )?;
    }
    std::fs::write(out.join("suite.csv"), csv)?;
    let share = |f: &dyn Fn(&Scored) -> bool, g: &dyn Fn(&Scored) -> bool| {
        let sel: Vec<&Scored> = rows.iter().filter(|r| f(r)).collect();
        (sel.iter().filter(|r| g(r)).count(), sel.len())
    };
    let names = share(&|r| r.kind == "single" || r.kind == "combination", &|r| r.correct);
    let lookalikes = share(&|r| r.kind == "look-alike", &|r| r.correct);
    let cover: Vec<bool> = rows.iter().flat_map(|r| r.covered.iter().map(|c| c.1)).collect();
    let cover_ok = cover.iter().filter(|c| **c).count();
    let controls = share(&|r| r.kind == "control", &|r| r.correct);
    let false_names = share(&|r| r.kind == "control", &|r| r.false_name);
    let shrinks: Vec<f64> = rows.iter().filter(|r| (r.kind == "single" || r.kind == "combination") && r.correct).filter_map(|r| r.shrink_vs_truth).collect();
    let shrink_ok = shrinks.iter().filter(|s| **s >= 0.8).count();
    let params: Vec<f64> = rows.iter().flat_map(|r| r.parameters.iter().map(|p| p.3.abs())).filter(|v| v.is_finite()).collect();
    let params_ok = params.iter().filter(|e| **e <= 0.15).count();
    let mut md = format!("# Discrepancy suite: {name}\n\n");
    writeln!(md, "- correct names on singles and combinations: {}/{} ({:.0} %)", names.0, names.1, 100.0 * names.0 as f64 / names.1.max(1) as f64)?;
    writeln!(md, "- negative controls with the right verdict: {}/{}; false names on controls: {}/{}", controls.0, controls.1, false_names.0, false_names.1)?;
    writeln!(md, "- held-out shrink ≥ 80 % against the noise-free truth: {shrink_ok}/{} of the correctly named twins with a held-out excess", shrinks.len())?;
    if lookalikes.1 > 0 {
        writeln!(md, "- look-alikes reported `indistinguishable` with the hidden effect among them: {}/{}", lookalikes.0, lookalikes.1)?;
    }
    writeln!(md, "- recovered parameters within 15 % of the hidden equivalent: {params_ok}/{}", params.len())?;
    writeln!(md, "- hidden value inside the reported 90 % interval (one-parameter effects): {cover_ok}/{}", cover.len())?;
    writeln!(md, "- wall time {:.0} s in all\n", wall)?;
    // Per case over its noise seeds.
    writeln!(md, "| case | expected | correct | median shrink vs truth | median \\|parameter error\\| | in 90 % interval | verdicts |\n|---|---|---|---|---|---|---|")?;
    let mut cases: Vec<&str> = rows.iter().map(|r| r.case.as_str()).collect();
    cases.dedup();
    let median = |mut v: Vec<f64>| -> Option<f64> {
        v.retain(|x| x.is_finite());
        v.sort_by(f64::total_cmp);
        (!v.is_empty()).then(|| if v.len() % 2 == 1 { v[v.len() / 2] } else { 0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2]) })
    };
    for case in cases {
        let sel: Vec<&Scored> = rows.iter().filter(|r| r.case == case).collect();
        let mut verdicts: std::collections::BTreeMap<String, usize> = std::collections::BTreeMap::new();
        for r in &sel {
            let v = if r.effects.is_empty() { r.verdict.clone() } else { format!("{} {}", r.verdict, r.effects.join("+")) };
            *verdicts.entry(v).or_default() += 1;
        }
        let cov: Vec<bool> = sel.iter().flat_map(|r| r.covered.iter().map(|c| c.1)).collect();
        writeln!(
            md,
            "| {case} | {} {} | {}/{} | {} | {} | {} | {} |",
            sel[0].expect,
            sel[0].expected_effects.join(" + "),
            sel.iter().filter(|r| r.correct).count(),
            sel.len(),
            median(sel.iter().filter(|r| r.correct).filter_map(|r| r.shrink_vs_truth).collect()).map_or("–".into(), |v| format!("{:.0} %", 100.0 * v)),
            median(sel.iter().flat_map(|r| r.parameters.iter().map(|p| p.3.abs())).collect()).map_or("–".into(), |v| format!("{:.1} %", 100.0 * v)),
            if cov.is_empty() { "–".into() } else { format!("{}/{}", cov.iter().filter(|c| **c).count(), cov.len()) },
            verdicts.iter().map(|(v, n)| format!("{v} ×{n}")).collect::<Vec<_>>().join(", ")
        )?;
    }
    writeln!(md, "\nEvery twin:\n")?;
    writeln!(md, "| case | seed | kind | expected | verdict | named | correct | shrink vs truth | parameter error | wall s | simulations run |\n|---|---|---|---|---|---|---|---|---|---|---|")?;
    for r in rows {
        writeln!(
            md,
            "| {} | {} | {} | {} {} | {} | {} | {} | {} | {} | {:.0} | {} |",
            r.case,
            r.seed,
            r.kind,
            r.expect,
            r.expected_effects.join(" + "),
            r.verdict,
            r.effects.join(" + "),
            if r.correct { "yes" } else { "**no**" },
            r.shrink_vs_truth.map_or("–".into(), |v| format!("{:.0} %", 100.0 * v)),
            r.parameters.iter().map(|p| format!("{} {:+.1} %", p.0, 100.0 * p.3)).collect::<Vec<_>>().join(", "),
            r.wall_time_s,
            r.simulations_run
        )?;
    }
    std::fs::write(out.join("report.md"), &md)?;
    let summary = json!({
        "status": "complete",
        "suite": name,
        "correct_names": { "correct": names.0, "of": names.1 },
        "controls": { "correct": controls.0, "of": controls.1, "false_names": false_names.0 },
        "shrink_at_least_80_percent": { "count": shrink_ok, "of": shrinks.len() },
        "parameters_within_15_percent": { "count": params_ok, "of": params.len() },
        "look_alikes": { "correct": lookalikes.0, "of": lookalikes.1 },
        "hidden_in_interval90": { "count": cover_ok, "of": cover.len() },
        "wall_time_s": wall,
        "cases": rows,
    });
    crate::output::write_atomic(&out.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(summary)
}
