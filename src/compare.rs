//! `bpm compare RUN_A RUN_B …`: side by side of finished crusher runs (BPM against a
//! replacement model, or two settings) of one machine — the cone crusher or the impact
//! crusher: a table (compare.csv, compare.md) and overlaid plots of the product size
//! distribution, power, collision energy spectra and particle counts.

use crate::lab::loading::read_columns;
use crate::output::plot::{Axes, Series, line_plot};
use anyhow::{Context, Result, bail};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The machine a run was made on, by its summary section.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Cone,
    Impact,
}

struct Run {
    dir: PathBuf,
    label: String,
    summary: Value,
    kind: Kind,
}

fn load(dir: &Path) -> Result<Run> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("{}: no summary.json (an unfinished run cannot be compared)", dir.display()))?;
    let summary: Value = serde_json::from_str(&text).with_context(|| format!("{}: not a bpm summary", path.display()))?;
    let kind = match (summary.get("crusher"), summary.get("impact_crusher")) {
        (Some(_), _) => Kind::Cone,
        (None, Some(_)) => Kind::Impact,
        _ => bail!("{}: not a crusher run (no crusher or impact_crusher section)", path.display()),
    };
    let label = summary["scenario"]["simulation"]["name"].as_str().unwrap_or("run").to_string();
    Ok(Run { dir: dir.to_path_buf(), label, summary, kind })
}

/// The rows every machine's table ends with: breakage, particles, time step and wall time.
const COMMON_ROWS: [(&str, &str, &[&str]); 6] = [
    ("bond failures", "", &[]),
    ("replacement events", "", &["breakage", "breakage_events"]),
    ("particles at the end", "", &["particles"]),
    ("time step", "s", &["time_step"]),
    ("wall time", "s", &["wall_time_s"]),
    ("wall time per simulated second", "s/s", &[]),
];

/// The rows of the cone crusher's table: label, unit, where in summary.json.
const ROWS: [(&str, &str, &[&str]); 12] = [
    ("breakage model", "", &["breakage", "models"]),
    ("P80 (product)", "mm", &["crusher", "p80_mm"]),
    ("P50 (product)", "mm", &["crusher", "p50_mm"]),
    ("F80 (feed)", "mm", &["crusher", "f80_mm"]),
    ("reduction ratio F80/P80", "", &["crusher", "reduction_ratio"]),
    ("power F·v, mean (full machine)", "W", &["crusher", "power_fv_mean_w", "full_machine"]),
    ("power radial torque, mean (full machine)", "W", &["crusher", "power_radial_mean_w", "full_machine"]),
    ("specific energy (work/mass)", "J/kg", &["crusher", "specific_energy_j_kg"]),
    ("mass flow mean (full machine)", "kg/s", &["crusher", "mass_flow_mean_kg_s", "full_machine"]),
    ("mass flow peak (full machine)", "kg/s", &["crusher", "mass_flow_peak_kg_s", "full_machine"]),
    ("discharged / feed", "", &[]),
    ("unresolved fines (liberated spheres or accounted fines)", "% of product", &["crusher", "liberated_mass_percent"]),
];

/// The rows for impact-crusher runs (seed 002's measures and the product).
const IMPACT_ROWS: [(&str, &str, &[&str]); 11] = [
    ("breakage model", "", &["breakage", "models"]),
    ("P80 (chamber contents at the end)", "mm", &["impact_crusher", "p80_mm"]),
    ("P50 (chamber contents at the end)", "mm", &["impact_crusher", "p50_mm"]),
    ("F80 (feed)", "mm", &["impact_crusher", "f80_mm"]),
    ("finer than the feed's lower screen size", "% of mass", &["impact_crusher", "broken_percent"]),
    ("impacts per second", "1/s", &["impact_crusher", "impacts_per_s"]),
    ("useful impacts per second (above E_x0)", "1/s", &["impact_crusher", "useful_impacts_per_s"]),
    ("threshold energy E_x0", "J", &["impact_crusher", "threshold_energy_j"]),
    ("largest impact energy", "J", &["impact_crusher", "largest_impact_energy_j"]),
    ("rotor power, mean", "W", &["impact_crusher", "mean_power_w"]),
    ("specific energy (rotor work / feed mass)", "J/kg", &[]),
];

fn at<'a>(v: &'a Value, path: &[&str]) -> Option<&'a Value> {
    path.iter().try_fold(v, |v, k| v.get(k))
}

fn cell(r: &Run, label: &str, path: &[&str]) -> String {
    let s = &r.summary;
    let num = |x: f64| if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-2) { format!("{x:.4e}") } else { format!("{x:.4}") };
    match label {
        "discharged / feed" => {
            let d = at(s, &["crusher", "discharged_mass_kg", "section"]).and_then(Value::as_f64);
            let f = at(s, &["crusher", "feed_mass_kg", "section"]).and_then(Value::as_f64);
            match (d, f) {
                (Some(d), Some(f)) if f > 0.0 => num(d / f),
                _ => "–".into(),
            }
        }
        "specific energy (rotor work / feed mass)" => {
            let c = &s["impact_crusher"];
            match (c["mean_power_w"].as_f64(), c["simulated_time_s"].as_f64(), c["feed_mass_kg"].as_f64()) {
                (Some(p), Some(t), Some(m)) if m > 0.0 => num(p * t / m),
                _ => "–".into(),
            }
        }
        "wall time per simulated second" => match (s["wall_time_s"].as_f64(), s["simulated_time"].as_f64()) {
            (Some(w), Some(t)) if t > 0.0 => num(w / t),
            _ => "–".into(),
        },
        "breakage model" => match at(s, path) {
            Some(Value::Object(m)) => m.iter().map(|(k, v)| format!("{k}: {}", v.as_str().unwrap_or(""))).collect::<Vec<_>>().join(", "),
            _ => {
                if s["bonds"]["created"].as_u64().unwrap_or(0) > 0 {
                    "bpm (bonded clusters)".into()
                } else {
                    "none".into()
                }
            }
        },
        "bond failures" => {
            let t = s["bonds"]["failed_tension"].as_u64().unwrap_or(0) + s["bonds"]["failed_shear"].as_u64().unwrap_or(0);
            t.to_string()
        }
        _ => match at(s, path) {
            Some(Value::Number(n)) => num(n.as_f64().unwrap_or(f64::NAN)),
            Some(Value::Null) | None => "–".into(),
            Some(v) => v.to_string(),
        },
    }
}

pub fn run(dirs: &[PathBuf], out: &Path) -> Result<()> {
    if dirs.len() < 2 {
        bail!("bpm compare needs at least two run folders (got {})", dirs.len());
    }
    let runs: Vec<Run> = dirs.iter().map(|d| load(d)).collect::<Result<_>>()?;
    let kind = runs[0].kind;
    if let Some(other) = runs.iter().find(|r| r.kind != kind) {
        bail!("{} and {} are runs of different machines (a cone crusher and an impact crusher); compare runs of one machine", runs[0].dir.display(), other.dir.display());
    }
    let own: &[(&str, &str, &[&str])] = if kind == Kind::Cone { &ROWS } else { &IMPACT_ROWS };
    let rows: Vec<(&str, &str, &[&str])> = own.iter().chain(&COMMON_ROWS).copied().collect();
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    // Table.
    let mut w = csv::Writer::from_path(out.join("compare.csv"))?;
    let mut head = vec!["quantity".to_string(), "unit".to_string()];
    head.extend(runs.iter().map(|r| r.label.clone()));
    w.write_record(&head)?;
    let mut md = String::from("# Run comparison\n\n| quantity | unit |");
    for r in &runs {
        write!(md, " {} |", r.label)?;
    }
    writeln!(md, "\n|---|---|{}", "---|".repeat(runs.len()))?;
    for &(label, unit, path) in &rows {
        let cells: Vec<String> = runs.iter().map(|r| cell(r, label, path)).collect();
        let mut rec = vec![label.to_string(), unit.to_string()];
        rec.extend(cells.iter().cloned());
        w.write_record(&rec)?;
        writeln!(md, "| {label} | {unit} | {} |", cells.join(" | "))?;
    }
    w.flush()?;
    writeln!(md, "\nRuns: {}", runs.iter().map(|r| format!("`{}` = {}", r.label, r.dir.display())).collect::<Vec<_>>().join(", "))?;
    let power = if kind == Kind::Cone { "mantle F·v power, section" } else { "the rotors' F·v power" };
    writeln!(md, "\nPlots: `psd.png` (product passing), `power.png` ({power}), `spectrum.png` (collision energy spectra), `particles.png` (particle count).")?;
    std::fs::write(out.join("compare.md"), &md)?;

    // Plots.
    let series = |file: &str, x: &str, y: &str, fx: f64, fy: f64| -> Vec<(String, Vec<(f64, f64)>)> {
        runs.iter()
            .filter_map(|r| {
                let (h, c) = read_columns(&r.dir.join(file)).ok()?;
                let (i, j) = (h.iter().position(|n| n == x)?, h.iter().position(|n| n == y)?);
                Some((r.label.clone(), c[i].iter().zip(&c[j]).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(a, b)| (a * fx, b * fy)).collect()))
            })
            .collect()
    };
    let draw = |name: &str, title: &str, xl: &str, yl: &str, log_x: bool, s: Vec<(String, Vec<(f64, f64)>)>| -> Result<()> {
        let ss: Vec<Series> = s.iter().map(|(l, p)| Series { label: l, points: p.clone() }).collect();
        line_plot(&out.join(name), &Axes { title, x_label: xl, y_label: yl, log_x }, &ss)
    };
    draw("psd.png", "product size distribution", "sieve [mm]", "passing [%]", true, series("psd.csv", "sieve_mm", "product_passing_percent", 1.0, 1.0))?;
    match kind {
        Kind::Cone => draw("power.png", "mantle power (section)", "time [s]", "F·v power [W]", false, series("crusher.csv", "time", "power_fv_section", 1.0, 1.0))?,
        Kind::Impact => draw("power.png", "rotor power", "time [s]", "F·v power [W]", false, series("impact_crusher.csv", "time", "power", 1.0, 1.0))?,
    }
    let spectra: Vec<(String, Vec<(f64, f64)>)> =
        series("collision_spectrum.csv", "e_low", "particle_collisions", 1.0, 1.0).into_iter().map(|(l, p)| (l, p.into_iter().filter(|(e, n)| *n > 0.0 && *e > 0.0).collect())).collect();
    draw("spectrum.png", "particle collisions per energy bin", "impact energy [J]", "collisions", true, spectra)?;
    draw("particles.png", "particles in the scene", "time [s]", "particles", false, series("timeseries.csv", "time", "particles", 1.0, 1.0))?;
    print!("{md}");
    Ok(())
}
