//! What a calibration leaves in OUT: calibrated.toml (a `[bond]` table that scenarios include
//! with `include = "…/calibrated.toml"` in their `[[bond]]`), history.csv of every evaluation,
//! objective.png, targets.png, the best set's curves, report.md and summary.json (written last:
//! its presence means the calibration finished).

use super::Outcome;
use super::config::{Calibration, Property};
use super::design::Surface;
use super::evaluate::{self, Evaluation};
use crate::lab::loading::read_columns;
use crate::output::plot::{Axes, Series, line_plot};
use anyhow::Result;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub fn write_surfaces(out: &Path, cal: &Calibration, s: &BTreeMap<Property, Surface>) -> Result<()> {
    let mut t = String::from("property,log,quadratic,r2,coefficients\n");
    for (p, f) in s {
        let c: Vec<String> = f.coef.iter().map(|c| format!("{c:e}")).collect();
        writeln!(t, "{},{},{},{:.6},{}", p.name(), f.log, f.quadratic, f.r2, c.join(" "))?;
    }
    let _ = cal;
    std::fs::write(out.join("response_surfaces.csv"), t)?;
    Ok(())
}

/// The bond values of a parameter set as the scenario's first bond would get them.
fn bond_values(cal: &Calibration, e: &Evaluation) -> Result<toml::Table> {
    let text = evaluate::scenario_text(cal, &cal.tests[0], None, &e.params)?;
    let doc: toml::Table = text.parse()?;
    let mut out = toml::Table::new();
    if let Some(toml::Value::Array(b)) = doc.get("bond")
        && let Some(toml::Value::Table(b)) = b.first()
    {
        // With the model and the model's own keys too (a flat joint's elements), so that the
        // set includes as it was calibrated.
        let common = ["normal_stiffness", "shear_stiffness", "tensile_strength", "shear_strength", "radius_multiplier", "model"];
        for k in common.into_iter().chain(crate::bond::ModelLaw::all_keys().map(|(_, m)| m.name)) {
            if let Some(v) = b.get(k) {
                out.insert(k.into(), v.clone());
            }
        }
    }
    Ok(out)
}

fn fmt(p: Property, v: f64) -> String {
    let (u, s) = p.unit();
    if u.is_empty() { format!("{:.4}", v * s) } else { format!("{:.4} {u}", v * s) }
}

pub fn write(out: &Path, cal: &Calibration, history: &[Evaluation], o: &Outcome) -> Result<()> {
    let best = &o.best;
    // history.csv
    let mut h = String::from("evaluation,stage");
    for p in &cal.parameters {
        write!(h, ",{}", p.name)?;
    }
    for t in &cal.targets {
        write!(h, ",{0}_mean,{0}_sd,{0}_n", t.property.name())?;
    }
    h.push_str(",objective,simulations_run,simulations_cached\n");
    for e in history {
        write!(h, "{},{}", e.index, e.stage)?;
        for v in &e.params {
            write!(h, ",{v:e}")?;
        }
        for t in &cal.targets {
            match e.props.get(&t.property) {
                Some(s) => write!(h, ",{:e},{:e},{}", s.mean, s.sd, s.n)?,
                None => h.push_str(",,,0"),
            }
        }
        writeln!(h, ",{:e},{},{}", e.objective, e.fresh, e.cached)?;
    }
    std::fs::write(out.join("history.csv"), h)?;

    // calibrated.toml
    let bond = bond_values(cal, best)?;
    let mut c = format!("# Bond micro-parameters calibrated by `bpm calibrate {}`.\n", cal.file.display());
    writeln!(c, "# Include them in a scenario's [[bond]] with include = \"<path to this file>\" (keys given")?;
    writeln!(c, "# in the scenario's [[bond]] win). χ² = {:.4} after {} parameter sets.", best.objective, o.evaluations)?;
    for t in &cal.targets {
        let s = best.props[&t.property];
        writeln!(
            c,
            "# {}: {} ± {} over {} replicate(s); target {} ± {}",
            t.property.name(),
            fmt(t.property, s.mean),
            fmt(t.property, s.sd),
            s.n,
            fmt(t.property, t.value),
            fmt(t.property, t.uncertainty)
        )?;
    }
    let mut doc = toml::Table::new();
    doc.insert("bond".into(), toml::Value::Table(bond.clone()));
    if let Some(k) = cal.parameters.iter().position(|p| p.name == "contact.friction") {
        let mut t = toml::Table::new();
        t.insert("friction".into(), toml::Value::Float(best.params[k]));
        doc.insert("contact".into(), toml::Value::Table(t));
        writeln!(c, "# [contact].friction is the bonded material's own contact friction: copy it into its [[interaction]].")?;
    }
    c.push_str(&toml::to_string(&doc)?);
    std::fs::write(out.join("calibrated.toml"), c)?;

    // Plots.
    let obj: Vec<(f64, f64)> = history.iter().filter(|e| e.objective.is_finite()).map(|e| (e.index as f64, e.objective.max(1e-12).log10())).collect();
    let mut running = f64::INFINITY;
    let best_so_far: Vec<(f64, f64)> = history
        .iter()
        .filter_map(|e| {
            running = running.min(e.objective);
            running.is_finite().then(|| (e.index as f64, running.max(1e-12).log10()))
        })
        .collect();
    line_plot(
        &out.join("objective.png"),
        &Axes { title: "calibration: objective per evaluation", x_label: "evaluation", y_label: "log10 χ²", log_x: false },
        &[Series { label: "χ²", points: obj }, Series { label: "best so far", points: best_so_far }],
    )?;
    let series: Vec<(String, Vec<(f64, f64)>)> =
        cal.targets.iter().map(|t| (t.property.name().to_string(), history.iter().filter_map(|e| e.props.get(&t.property).map(|s| (e.index as f64, s.mean / t.value))).collect())).collect();
    let mut ss: Vec<Series> = series.iter().map(|(l, p)| Series { label: l, points: p.clone() }).collect();
    ss.push(Series { label: "target", points: vec![(0.0, 1.0), (history.len().max(1) as f64 - 1.0, 1.0)] });
    line_plot(&out.join("targets.png"), &Axes { title: "simulated / target per evaluation", x_label: "evaluation", y_label: "simulated / target", log_x: false }, &ss)?;
    let mut curves = Vec::new();
    let mut k = 0;
    for (t, test) in cal.tests.iter().enumerate() {
        let mut s = Vec::new();
        let series_len = test.confining.len().max(1);
        for r in 0..test.packings.len() {
            for q in 0..series_len {
                let dir = &best.runs[k];
                k += 1;
                let Ok((_, c)) = read_columns(&dir.join(format!("{}.csv", test.machine))) else { continue };
                let pts: Vec<(f64, f64)> = match test.machine {
                    "ucs" => c[7].iter().zip(&c[5]).map(|(e, s)| (e * 1e3, s * 1e-6)).collect(),
                    // Deviator against the gauge axial strain.
                    "triaxial" => c[8].iter().zip(&c[6]).map(|(e, s)| (e * 1e3, s * 1e-6)).collect(),
                    _ => c[1].iter().zip(&c[5]).map(|(d, s)| (d * 1e3, s * 1e-6)).collect(),
                };
                let label = if test.confining.is_empty() { format!("replicate {}", r + 1) } else { format!("replicate {}, σ3 = {:.1} MPa", r + 1, test.confining[q] * 1e-6) };
                s.push((label, pts));
            }
        }
        let name = format!("curves_test{}_{}.png", t + 1, test.machine);
        let (title, xl) = match test.machine {
            "ucs" => ("best set: UCS stress vs axial strain", "axial strain [1e-3]"),
            "triaxial" => ("best set: triaxial deviator σ1 − σ3 vs axial strain", "axial strain [1e-3]"),
            _ => ("best set: Brazilian 2F/(πDt) vs closure", "closure [mm]"),
        };
        let series: Vec<Series> = s.iter().map(|(l, p)| Series { label: l, points: p.clone() }).collect();
        line_plot(&out.join(&name), &Axes { title, x_label: xl, y_label: "stress [MPa]", log_x: false }, &series)?;
        curves.push(name);
    }

    // report.md
    let mut m = format!("# Calibration `{}`\n\n", cal.name);
    writeln!(m, "Calibration file: `{}`.", cal.file.display())?;
    if let Some(s) = &cal.source {
        writeln!(m, "\nSource of the targets: {s}")?;
    }
    writeln!(m, "\n## Result\n\nχ² = {:.4} (Σ ((replicate mean − target)/uncertainty)²), reached at evaluation {} ({}).\n", best.objective, best.index, best.stage)?;
    writeln!(m, "| property | target | simulated (mean ± sd) | replicates | deviation |\n|---|---|---|---|---|")?;
    for t in &cal.targets {
        let s = best.props[&t.property];
        writeln!(
            m,
            "| {} | {} ± {} | {} ± {} | {} | {:+.2} % |",
            t.property.name(),
            fmt(t.property, t.value),
            fmt(t.property, t.uncertainty),
            fmt(t.property, s.mean),
            fmt(t.property, s.sd),
            s.n,
            100.0 * (s.mean / t.value - 1.0)
        )?;
    }
    let untargeted: Vec<(&Property, &evaluate::Stat)> = best.props.iter().filter(|(p, _)| !cal.targets.iter().any(|t| t.property == **p)).collect();
    if !untargeted.is_empty() {
        writeln!(m, "\nAlso measured (not targeted):\n")?;
        for (p, s) in untargeted {
            writeln!(m, "- {}: {} ± {}", p.name(), fmt(*p, s.mean), fmt(*p, s.sd))?;
        }
    }
    writeln!(m, "\n| parameter | bounds | calibrated |\n|---|---|---|")?;
    for (p, v) in cal.parameters.iter().zip(&best.params) {
        writeln!(m, "| {} | {:e} … {:e} ({:?}) | {:.5e} |", p.name, p.lower, p.upper, p.scale, v)?;
    }
    writeln!(m, "\nBond set written to `calibrated.toml`: {}", toml::to_string(&bond)?.replace('\n', "; "))?;
    writeln!(
        m,
        "\n## Cost\n\n{} parameter sets, {} simulations run and {} taken from the cache, {:.1} s wall time on {} parallel simulation(s).",
        o.evaluations, o.simulations_run, o.simulations_cached, o.wall_time_s, cal.parallel
    )?;
    if let Some(stop) = &o.optimiser_stop {
        writeln!(m, "The optimiser stopped: {stop}.")?;
    }
    writeln!(
        m,
        "\n## Identifiability\n\nElasticities d ln(property) / d ln(parameter) at the result ({}):\n",
        if cal.doe.is_some() { "from the response surfaces" } else { "one-sided steps of 0.1 in the normalised parameters" }
    )?;
    write!(m, "| property |")?;
    for p in &cal.parameters {
        write!(m, " {} |", p.name)?;
    }
    writeln!(m, "\n|---|{}", "---|".repeat(cal.parameters.len()))?;
    for (p, row) in &o.elasticities {
        write!(m, "| {} |", p.name())?;
        for v in row {
            write!(m, " {v:+.3} |")?;
        }
        writeln!(m)?;
    }
    writeln!(
        m,
        "\nA parameter moves a target when its elasticity is large (|e| ≳ 0.2); one that moves no target is not identifiable from these tests and stays where the optimiser left it; two parameters that move the targets in fixed proportion are identifiable only in combination."
    )?;
    for (i, p) in cal.parameters.iter().enumerate() {
        let moved: Vec<&str> = o.elasticities.iter().filter(|(_, r)| r[i].abs() >= 0.2).map(|(q, _)| q.name()).collect();
        writeln!(m, "- {}: {}", p.name, if moved.is_empty() { "moves no target: not identifiable here".to_string() } else { format!("moves {}", moved.join(", ")) })?;
    }
    writeln!(
        m,
        "\n## Files\n\n`history.csv` (every evaluation), `objective.png`, `targets.png`, {}, `calibrated.toml`, `summary.json`; simulations under `runs/`, cached results under `cache/`.",
        curves.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", ")
    )?;
    std::fs::write(out.join("report.md"), m)?;
    let tmp = out.join("summary.json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(o)?)?;
    std::fs::rename(&tmp, out.join("summary.json"))?;
    Ok(())
}
