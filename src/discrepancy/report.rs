//! What `bpm discrepancy run` leaves in OUT: summary.json (written last), report.md (the
//! verdict in one sentence, the evidence table per candidate, the detection family, the
//! held-out check), effects.toml (includable like calibrated.toml), residuals.csv and
//! residual plots against each condition before and after.

use super::design::Plan;
use super::detect::Detection;
use super::model::{Spec, Surrogate};
use super::name::Naming;
use super::screen::Screened;
use super::show::Shown;
use super::study::Study;
use crate::output::plot::{Axes, Series, line_plot};
use anyhow::Result;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

pub struct Inputs<'a> {
    pub study: &'a Study,
    pub measured: &'a Path,
    pub s: &'a Surrogate<'a>,
    pub plan: &'a Plan,
    pub det: &'a Detection,
    pub screen: &'a [Screened],
    pub naming: &'a Naming,
    pub shown: &'a Shown,
    pub simulations: (usize, usize),
    /// Distinct crusher simulations (design, added levels, refits and held-out runs) read in
    /// their steady window, and over the whole run (none found). Chosen per run, as `bpm
    /// compare` does: a study whose runs only sometimes reach a window mixes both.
    pub crusher_windows: (usize, usize),
    pub wall_time_s: f64,
}

fn sentence(i: &Inputs) -> String {
    let n = i.naming;
    let h = &i.shown.heldout;
    match n.verdict.as_str() {
        "none" => "No misfit was detected: the base model, refitted, matches these data within their uncertainty (see the detectability table for what these data could have seen).".into(),
        "named" => {
            let params: Vec<String> = i.shown.named.as_ref().map(|r| r.effect_parameters.iter().map(|(k, v)| format!("{k} = {v:.4}")).collect()).unwrap_or_default();
            let shrink = match (h.misfit_before, h.misfit_after, h.shrink) {
                (Some(b), Some(a), Some(s)) => format!("; on the held-out conditions the excess misfit went from {b:.2} to {a:.2} (shrink {:.0} %)", 100.0 * s),
                (Some(b), Some(a), None) => format!("; on the held-out conditions the excess misfit is {b:.2} before and {a:.2} after (no excess to shrink)"),
                _ => String::new(),
            };
            format!("The data name {} ({}){shrink}.", n.effects.join(" + "), params.join(", "))
        }
        "indistinguishable" => format!("A misfit was detected and {} explain it equally well; {}.", n.effects.join(" and "), n.next_test.clone().unwrap_or_default()),
        _ => "A misfit was detected that no candidate of the library explains better than a generic trend: something is missing that is not in the library.".into(),
    }
}

fn fmt_p(p: f64) -> String {
    if p < 1e-4 { format!("{p:.1e}") } else { format!("{p:.4}") }
}

pub fn write(out: &Path, i: &Inputs) -> Result<serde_json::Value> {
    let study = i.study;
    let s = i.s;
    let verdict_sentence = sentence(i);
    // residuals.csv: fit data (real refits) and held-out data, before and after.
    let base_pred = &i.shown.base.fit_predictions;
    let named_pred = i.shown.named.as_ref().map(|r| &r.fit_predictions);
    let mut csv = String::from("row,set,test,observable,x");
    for c in &study.conditions {
        write!(csv, ",{}", c.name)?;
    }
    csv.push_str(",measured,sd_transformed,z_before,z_after,sd_lab,sd_one_run,packing_offset_sd\n");
    let mut plot_rows: Vec<(String, Vec<Option<f64>>, f64, Option<f64>, bool)> = Vec::new();
    for (k, d) in s.data.iter().enumerate() {
        let m = &s.models[k];
        // Real single runs: judged with one run's scatter.
        let sd1 = m.sd_single();
        let zb = (s.y[k] - base_pred[k]) / sd1;
        let za = named_pred.map(|p| (s.y[k] - p[k]) / sd1);
        write!(csv, "{},fit,{},{},{}", d.row, study.tests[d.test].name, d.observable.name(), d.x.map_or(String::new(), |x| x.to_string()))?;
        for c in &d.conditions {
            write!(csv, ",{}", c.map_or(String::new(), |v| v.to_string()))?;
        }
        writeln!(csv, ",{},{},{zb},{},{},{},{}", d.value, sd1, za.map_or(String::new(), |v| v.to_string()), m.sd_lab, m.sd_surr, m.sd_rep / (m.n_rep as f64).sqrt())?;
        if !d.observable.derived() {
            plot_rows.push((d.observable.name().into(), d.conditions.clone(), zb, za, false));
        }
    }
    for h in &i.shown.heldout.data {
        let y = if h.transform == "log" { h.measured.ln() } else { h.measured };
        let zb = (y - h.before) / h.sd;
        let za = h.after.map(|a| (y - a) / h.sd);
        write!(csv, "{},heldout,{},{},{}", h.row, h.test, h.observable, h.x.map_or(String::new(), |x| x.to_string()))?;
        let mut conds = Vec::new();
        for c in &study.conditions {
            let v = h.conditions.get(&c.name).copied();
            conds.push(v);
            write!(csv, ",{}", v.map_or(String::new(), |v| v.to_string()))?;
        }
        writeln!(csv, ",{},{},{zb},{},,,", h.measured, h.sd, za.map_or(String::new(), |v| v.to_string()))?;
        plot_rows.push((h.observable.clone(), conds, zb, za, true));
    }
    std::fs::write(out.join("residuals.csv"), csv)?;
    // One plot per condition: z before and after, per observable, fit and held-out.
    let mut plots = Vec::new();
    for (c, cond) in study.conditions.iter().enumerate() {
        let mut obs: Vec<String> = plot_rows.iter().map(|r| r.0.clone()).collect();
        obs.sort();
        obs.dedup();
        let mut series = Vec::new();
        let mut labels = Vec::new();
        for o in &obs {
            for (after, tag) in [(false, "before"), (true, "after")] {
                let mut pts: Vec<(f64, f64)> = plot_rows.iter().filter(|r| &r.0 == o).filter_map(|r| Some((r.1[c]?, if after { r.3? } else { r.2 }))).collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                if !pts.is_empty() {
                    labels.push(format!("{o} {tag}"));
                    series.push(pts);
                }
            }
        }
        if series.is_empty() {
            continue;
        }
        let ss: Vec<Series> = labels.iter().zip(series).map(|(l, p)| Series { label: l, points: p }).collect();
        let name = format!("residuals_{}.png", cond.name);
        let title = format!("standardised residuals against {} (held-out levels included)", cond.name);
        let xl = format!("{} [{}]", cond.name, cond.unit);
        line_plot(&out.join(&name), &Axes { title: &title, x_label: &xl, y_label: "z = (measured − model)/sd", log_x: cond.scale == crate::calibrate::config::Scale::Log }, &ss)?;
        plots.push(name);
    }
    // effects.toml
    write_effects_toml(out, i)?;
    // summary.json
    let named = i.naming.models.iter().find(|m| i.naming.chosen.as_ref() == Some(&m.spec));
    let mut parameters = serde_json::Map::new();
    if let (Some(r), Some(m)) = (&i.shown.named, named) {
        for ((name, v), (_, sv, lo, hi, pinned)) in r.effect_parameters.iter().zip(&m.effect_parameters) {
            // The real refit's value with the surrogate fit's 90 % half-widths.
            parameters.insert(name.clone(), json!({ "value": v, "interval90": [v - (sv - lo), v + (hi - sv)], "surrogate_fit": sv, "pinned": pinned }));
        }
    }
    let held = &i.shown.heldout;
    let summary = json!({
        "status": "complete",
        "study": study.name,
        "study_file": study.file.display().to_string(),
        "measured": i.measured.display().to_string(),
        "simulator": format!("{:?}", study.simulator.kind).to_lowercase(),
        "verdict": i.naming.verdict,
        "sentence": verdict_sentence,
        "effects": i.naming.effects,
        "parameters": parameters,
        "heldout": held,
        "simulations": { "run": i.simulations.0, "cached": i.simulations.1, "design_jobs": i.plan.jobs(study).len(), "budget": study.budget, "crusher_steady_window": i.crusher_windows.0, "crusher_whole_run": i.crusher_windows.1 },
        "base_fit": {
            "parameters": study.params.iter().zip(&i.det.fit.x).map(|(p, x)| json!({ "name": p.name, "base_point": p.value, "fitted": p.at(*x), "design_coordinate": x })).collect::<Vec<_>>(),
            "chi2": i.det.chi2, "dof": i.det.dof,
            "real_refit": i.shown.base,
        },
        "named_refit": i.shown.named,
        "base_parameters_moved": i.shown.moved.iter().map(|(n, b, a, r)| json!({ "name": n, "base_fit": b, "with_effect": a, "relative_change": r })).collect::<Vec<_>>(),
        "detection": { "fired": i.det.fired, "alpha": study.rules.alpha, "correction": i.det.correction, "checks": i.det.checks, "drift": i.det.drift },
        "screen": i.screen,
        "models": i.naming.models,
        "inclusion": i.naming.inclusion,
        "next_test": i.naming.next_test,
        "reasons": i.naming.reasons,
        "design": { "fit_points": i.plan.points.len(), "base_runs": i.plan.base_xi.len(), "replicates": i.plan.replicates.len(), "effect_levels": i.plan.levels.iter().map(|(k, l)| json!({ "effect": study.candidates[*k].name(), "levels": l })).collect::<Vec<_>>(), "added_levels": i.plan.added.iter().map(|(k, l, v)| json!({ "effect": study.candidates[*k].name(), "level": l, "fitted_before": v })).collect::<Vec<_>>() },
        "plots": plots,
        "wall_time_s": i.wall_time_s,
    });
    std::fs::write(out.join("report.md"), report_md(i, &verdict_sentence, &plots)?)?;
    crate::output::write_atomic(&out.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(summary)
}

fn report_md(i: &Inputs, verdict: &str, plots: &[String]) -> Result<String> {
    let study = i.study;
    let s = i.s;
    let mut r = String::new();
    writeln!(r, "# Discrepancy study: {}\n", study.name)?;
    writeln!(r, "**Verdict: {}** — {verdict}\n", i.naming.verdict)?;
    writeln!(
        r,
        "Measured data: `{}` ({} fit data at {} points, {} held-out data). Study `{}`. Simulations: {} run, {} from the cache (budget {}). Wall time {:.0} s.\n",
        i.measured.display(),
        s.used.len(),
        i.plan.points.len(),
        i.shown.heldout.n,
        study.file.display(),
        i.simulations.0,
        i.simulations.1,
        study.budget,
        i.wall_time_s
    )?;
    let (steady, whole) = i.crusher_windows;
    if steady + whole > 0 {
        writeln!(
            r,
            "Crusher simulations: {steady} read in their steady window (crusher/steady.rs), {whole} over the whole run (no steady window found); the product curve is always the whole run's.\n"
        )?;
    }
    writeln!(r, "## Base fit (fit conditions only)\n\n| parameter | base point | fitted |\n|---|---|---|")?;
    for (p, x) in study.params.iter().zip(&i.det.fit.x) {
        writeln!(r, "| {} | {:.4e} | {:.4e} |", p.name, p.value, p.at(*x))?;
    }
    writeln!(
        r,
        "\nχ² = {:.2} on {} degrees of freedom. Per-datum variance = lab sd² + the response surface's estimation error (one run's scatter about it, its leave-one-out error, times the leverage), plus one signature's scatter per effect, plus one packing offset per test and observable with prior sd = replicate spread/√n (every prediction uses the same packings), correlated across a test's observables as its replicate packings move them; residuals.csv has each part.\n",
        i.det.chi2, i.det.dof
    )?;
    for b in &i.s.blocks {
        let o = &i.s.offsets;
        let c = &b.chol * b.chol.transpose();
        let mut pairs: Vec<String> = Vec::new();
        for a in 0..b.groups.len() {
            for d in 0..a {
                pairs.push(format!("{}–{} {:+.2}", o[b.groups[d]].label, o[b.groups[a]].label, c[(a, d)]));
            }
        }
        if !pairs.is_empty() && b.shrinkage < 1.0 {
            writeln!(
                r,
                "Packing offsets of test {}: prior correlation (1 − λ) R̂ + λ I with λ = {:.2} (R̂ from {} replicates): {}.\n",
                study.tests[o[b.groups[0]].key.0].name,
                b.shrinkage,
                o[b.groups[0]].dev.len(),
                pairs.join(", ")
            )?;
        }
    }
    writeln!(r, "## Detection (family-wise α = {}; {})\n\n| check | statistic | p | p (adjusted) | fired | detail |\n|---|---|---|---|---|---|", study.rules.alpha, i.det.correction)?;
    for c in &i.det.checks {
        writeln!(r, "| {} | {:.3} | {} | {} | {} | {} |", c.name, c.statistic, fmt_p(c.p), fmt_p(c.p_adjusted), if c.fired { "**yes**" } else { "no" }, c.detail)?;
    }
    if !i.det.drift.is_empty() {
        writeln!(r, "\nDrift map:\n")?;
        for d in &i.det.drift {
            writeln!(r, "- {}", d.sentence)?;
        }
    }
    if !i.plan.added.is_empty() {
        writeln!(
            r,
            "\nLevels added to the design after a first naming, where a competing candidate's fit lay beyond {}× its farthest simulated level ({}× once a level had been added for it; its signature was extrapolated there); the analysis below is on the design with them: {}.",
            super::design::EXTRAPOLATION_LIMIT,
            super::design::REFIT_EXTRAPOLATION_LIMIT,
            super::design::describe_levels(study, &i.plan.added)
        )?;
    }
    writeln!(
        r,
        "\n## Screen: what each candidate could explain, and what these data can see\n\n| effect | visible | score T | dof | p | absorbability | detectability (typical) | smallest detectable | survivor | note |\n|---|---|---|---|---|---|---|---|---|---|"
    )?;
    for x in i.screen {
        writeln!(
            r,
            "| {} | {} | {:.2} | {} | {} | {:.2} | {:.2} | {:.3e} | {} | {} |",
            x.effect,
            x.visible,
            x.score,
            x.dof,
            fmt_p(x.p),
            x.absorbability,
            x.detectability,
            x.min_detectable,
            if x.survivor { "**yes**" } else { "no" },
            x.note
        )?;
    }
    if !i.naming.models.is_empty() {
        writeln!(
            r,
            "\n## Evidence per candidate model\n\nleave-one-condition-out log predictive density (elpd), gain over the base with its paired standard error, Laplace log evidence, bootstrap wins.\n\n| model | χ² | parameters | elpd | gain ± se | ln Z | bootstrap | effect parameters (90 %) |\n|---|---|---|---|---|---|---|---|"
        )?;
        let mut models = i.naming.models.clone();
        models.sort_by(|a, b| b.elpd.total_cmp(&a.elpd));
        for m in &models {
            let ep: Vec<String> = m.effect_parameters.iter().map(|(n, v, lo, hi, pinned)| format!("{n} = {v:.4} [{lo:.4}, {hi:.4}]{}", if *pinned { " pinned" } else { "" })).collect();
            writeln!(
                r,
                "| {} | {:.2} | {} | {:.2} | {:+.2} ± {:.2} | {:.2} | {:.0} % | {} |",
                m.model,
                m.chi2,
                m.parameters,
                m.elpd,
                m.gain,
                m.gain_se,
                m.log_evidence,
                100.0 * m.bootstrap_wins,
                ep.join("; ")
            )?;
        }
    }
    if !i.naming.reasons.is_empty() {
        writeln!(r, "\nWhy not others:\n")?;
        for x in &i.naming.reasons {
            writeln!(r, "- {x}")?;
        }
    }
    if let Some(t) = &i.naming.next_test {
        writeln!(r, "\n**Next test**: {t}.")?;
    }
    writeln!(r, "\n## Refit by real simulation\n")?;
    for rf in std::iter::once(&i.shown.base).chain(i.shown.named.iter()) {
        writeln!(
            r,
            "- {}: real χ² per iterate {:?}; base {}; effects {}",
            rf.model,
            rf.chi2_real.iter().map(|c| format!("{c:.2}")).collect::<Vec<_>>(),
            rf.base_parameters.iter().map(|(n, v)| format!("{n} = {v:.4e}")).collect::<Vec<_>>().join(", "),
            rf.effect_parameters.iter().map(|(n, v)| format!("{n} = {v:.4}")).collect::<Vec<_>>().join(", ")
        )?;
    }
    for (n, b, a, rel) in &i.shown.moved {
        writeln!(r, "- base parameter {n} moved {b:.4e} → {a:.4e} ({:+.1} %) when the effect was added", 100.0 * rel)?;
    }
    let h = &i.shown.heldout;
    writeln!(r, "\n## Held-out conditions (never used for fitting or naming)\n")?;
    if h.n == 0 {
        writeln!(r, "No held-out data.")?;
    } else {
        writeln!(
            r,
            "Excess misfit g = √max(χ²/n − 1, 0) over {} data: before {}, after {}; shrink {}.\n",
            h.n,
            h.misfit_before.map_or("–".into(), |v| format!("{v:.3}")),
            h.misfit_after.map_or("–".into(), |v| format!("{v:.3}")),
            h.shrink.map_or("–".into(), |v| format!("{:.1} %", 100.0 * v))
        )?;
        writeln!(r, "| row | test | conditions | observable | measured | before | after |\n|---|---|---|---|---|---|---|")?;
        for d in &h.data {
            let inv = |y: f64| if d.transform == "log" { y.exp() } else { y };
            writeln!(
                r,
                "| {} | {} | {} | {} | {:.4e} | {:.4e} | {} |",
                d.row,
                d.test,
                d.conditions.iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", "),
                d.observable,
                d.measured,
                inv(d.before),
                d.after.map_or("–".into(), |a| format!("{:.4e}", inv(a)))
            )?;
        }
    }
    writeln!(
        r,
        "\n## Files\n\n- `residuals.csv`: every datum, z before and after, its variance parts\n- `effects.toml`: the refitted base and the named effects, includable by `[[bond]] include = \"…/effects.toml\"`"
    )?;
    for p in plots {
        writeln!(r, "- `{p}`")?;
    }
    Ok(r)
}

/// effects.toml: a `[bond]` table (the refitted base bond values and the named physics
/// effects' bond keys) that a scenario includes like calibrated.toml, plus every other edit
/// the named effects make, as documentation.
fn write_effects_toml(out: &Path, i: &Inputs) -> Result<()> {
    let study = i.study;
    let mut t = format!("# bpm discrepancy: study \"{}\", verdict {}.\n", study.name, i.naming.verdict);
    let (refit, spec) = match &i.shown.named {
        Some(r) => (r, r.spec.clone()),
        None => (&i.shown.base, Spec::base()),
    };
    writeln!(
        t,
        "# {}\n# Include the [bond] table with `[[bond]] include = \"…/effects.toml\"`.\n",
        if spec.effects.is_empty() { "No effect named: the refitted base parameters." } else { "The named effects with the base refitted alongside." }
    )?;
    let mut bond = toml::Table::new();
    if let Some(cal) = &study.base {
        let p = study.params.len();
        let base: Vec<f64> = study.params.iter().zip(&refit.x[..p]).map(|(b, v)| b.at(*v)).collect();
        let text = crate::calibrate::evaluate::scenario_text(cal, &cal.tests[0], None, &base)?;
        let mut doc: toml::Table = text.parse()?;
        let effects = super::show::effect_values(study, &spec, &refit.x);
        for (c, v) in &effects {
            if c.effect.kind() == super::effects::Kind::Physics {
                let settings = |k: &str| c.setting(k);
                c.effect.edit(&mut doc, v, &settings, false).map_err(|e| anyhow::anyhow!(e))?;
            }
        }
        if let Some(toml::Value::Array(b)) = doc.get("bond")
            && let Some(toml::Value::Table(b)) = b.first()
        {
            for (k, v) in b {
                if !["material", "rule", "contact_radius_factor", "gap", "include"].contains(&k.as_str()) {
                    bond.insert(k.clone(), v.clone());
                }
            }
        }
    }
    let mut doc = toml::Table::new();
    if !bond.is_empty() {
        doc.insert("bond".into(), toml::Value::Table(bond));
    }
    let mut eff = toml::Table::new();
    for (c, v) in super::show::effect_values(study, &spec, &refit.x) {
        let mut e = toml::Table::new();
        for (p, val) in c.effect.parameters().iter().zip(&v) {
            e.insert(p.name.into(), toml::Value::Float(*val));
        }
        e.insert("kind".into(), toml::Value::String(format!("{:?}", c.effect.kind()).to_lowercase()));
        e.insert("summary".into(), toml::Value::String(c.effect.summary().into()));
        eff.insert(c.name().into(), toml::Value::Table(e));
    }
    if !eff.is_empty() {
        doc.insert("effects".into(), toml::Value::Table(eff));
    }
    t.push_str(&toml::to_string(&doc)?);
    std::fs::write(out.join("effects.toml"), t)?;
    Ok(())
}
