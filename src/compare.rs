//! `bpm compare RUN_A RUN_B …`: side by side of finished crusher runs (BPM against a
//! replacement model, or two settings) of one machine — the cone crusher or the impact
//! crusher: a table (compare.csv, compare.md) and overlaid plots of the product size
//! distribution, power, collision energy spectra and particle counts; with `--measured`, cone
//! crusher runs' steady windows against a lab's data (compare_measured.csv).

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

/// Measured data beside the runs: a discrepancy-workflow data file (long format: `test`,
/// condition columns, `observable`, `value`, `sd`, …) and the condition the runs were made at.
pub struct Measured<'a> {
    pub file: &'a Path,
    /// (condition column, value) the rows must match, e.g. ("eccentric_speed_hz", 20).
    pub condition: Option<(String, f64)>,
}

/// One measured datum of a cone-crusher run's observables.
#[derive(Clone, Debug, PartialEq)]
struct Datum {
    observable: String,
    value: f64,
    sd: f64,
}

/// Where a run's value of a compared quantity is in its summary's `crusher` section: a field,
/// or the ratio of two (a derived quantity, from the same window as its parts).
#[derive(Clone, Copy)]
enum Source {
    At(&'static [&'static str]),
    Ratio(&'static [&'static str], &'static [&'static str]),
}

impl Source {
    fn read(self, c: &Value) -> Option<f64> {
        match self {
            Source::At(path) => at(c, path).and_then(Value::as_f64),
            Source::Ratio(a, b) => Some(at(c, a)?.as_f64()? / at(c, b)?.as_f64()?),
        }
    }
}

/// The cone crusher's observables that measured data can name, with the unit of the data file
/// (the workflow's: SI but P80 in mm) and the runs' values compared with each: label, the value
/// within the steady window and over the whole run.
const MEASURED: [(&str, &[(&str, Source, Source)]); 4] = [
    (
        "p80",
        &[
            ("P80, product with fines counted", Source::At(&["steady", "p80_mm"]), Source::At(&["p80_mm"])),
            ("P80, clusters ≥ 0.5 mm (seed 004's)", Source::At(&["steady", "p80_clusters_exact_mm"]), Source::At(&["p80_clusters_exact_mm"])),
        ],
    ),
    ("mass_flow", &[("mass flow (full machine)", Source::At(&["steady", "mass_flow_kg_s", "full_machine"]), Source::At(&["mass_flow_mean_kg_s", "full_machine"]))]),
    (
        "power",
        &[
            ("power F·v (full machine)", Source::At(&["steady", "power_fv_w", "full_machine"]), Source::At(&["power_fv_mean_w", "full_machine"])),
            ("power draw: radial torque + no-load (full machine)", Source::At(&["steady", "power_draw_w"]), Source::At(&["power_draw_w"])),
            ("power of the eccentric −ω T_z (full machine)", Source::At(&["steady", "power_eccentric_w", "full_machine"]), Source::At(&["power_eccentric_mean_w", "full_machine"])),
        ],
    ),
    // Σ F·v over the flow in both (mean power over mean flow; the whole run's
    // `specific_energy_j_kg` is the work over the discharged mass).
    (
        "specific_energy",
        &[(
            "specific energy, Σ F·v over flow",
            Source::Ratio(&["steady", "power_fv_w", "full_machine"], &["steady", "mass_flow_kg_s", "full_machine"]),
            Source::At(&["specific_energy_power_over_flow_j_kg"]),
        )],
    ),
];

/// Reads the rows of `m.file` at `m.condition` (all rows without one) whose observable the cone
/// crusher's runs report; a row that names another observable, or a missing or bad number, is
/// refused with the file, row and column.
fn read_measured(m: &Measured) -> Result<Vec<Datum>> {
    let f = m.file.display();
    let mut rd = csv::Reader::from_path(m.file).with_context(|| format!("{f}: cannot read"))?;
    let head: Vec<String> = rd.headers().with_context(|| format!("{f}: no header"))?.iter().map(str::to_string).collect();
    let col = |name: &str| head.iter().position(|h| h == name).with_context(|| format!("{f}: no `{name}` column (columns: {})", head.join(", ")));
    let (obs, val, sd) = (col("observable")?, col("value")?, col("sd")?);
    let cond = match &m.condition {
        Some((name, v)) => Some((col(name)?, name.as_str(), *v)),
        None => None,
    };
    let known: Vec<&str> = MEASURED.iter().map(|m| m.0).collect();
    let mut out = Vec::new();
    for (k, rec) in rd.records().enumerate() {
        let row = k + 2;
        let rec = rec.with_context(|| format!("{f}: row {row}"))?;
        let num = |c: usize, name: &str| -> Result<f64> {
            let t = rec.get(c).unwrap_or("").trim();
            t.parse::<f64>().map_err(|_| anyhow::anyhow!("{f}: row {row}, column `{name}`: not a number ({t:?})"))
        };
        if let Some((c, name, want)) = cond {
            if (num(c, name)? - want).abs() > 1e-9 * want.abs().max(1.0) {
                continue;
            }
        }
        let o = rec.get(obs).unwrap_or("").trim().to_string();
        if !known.contains(&o.as_str()) {
            bail!("{f}: row {row}, column `observable`: {o:?} is not one a cone-crusher run reports (allowed: {})", known.join(", "));
        }
        let (value, sd) = (num(val, "value")?, num(sd, "sd")?);
        if !(sd > 0.0) {
            bail!("{f}: row {row}, column `sd`: must be positive (got {sd})");
        }
        out.push(Datum { observable: o, value, sd });
    }
    if out.is_empty() {
        let at = m.condition.as_ref().map_or(String::new(), |(n, v)| format!(" at {n} = {v}"));
        bail!("{f}: no rows{at}");
    }
    Ok(out)
}

/// The measured table: each datum against each run's value in its steady window (the whole
/// run's where it found none, marked so) and the run's ratio to the datum.
fn measured_table(runs: &[Run], data: &[Datum]) -> Vec<Vec<String>> {
    // Four significant figures.
    let num = |x: f64| {
        if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-2) {
            format!("{x:.3e}")
        } else {
            let d = if x == 0.0 { 0 } else { (3 - x.abs().log10().floor() as i32).max(0) as usize };
            format!("{x:.d$}")
        }
    };
    let mut rows = Vec::new();
    for d in data {
        let Some((_, quantities)) = MEASURED.iter().find(|m| m.0 == d.observable) else { continue };
        for &(label, steady, whole) in quantities.iter() {
            let mut row = vec![format!("{} — {label}", d.observable), format!("{} ± {}", num(d.value), num(d.sd))];
            for r in runs {
                let c = &r.summary["crusher"];
                let (v, mark) = match steady.read(c) {
                    Some(v) => (Some(v), ""),
                    None if c["steady"].is_null() => (whole.read(c), " (whole run: not steady)"),
                    None => (None, ""),
                };
                match v {
                    Some(v) => {
                        row.push(format!("{}{mark}", num(v)));
                        row.push(format!("{:.3}", v / d.value));
                    }
                    None => row.extend(["–".to_string(), "–".to_string()]),
                }
            }
            rows.push(row);
        }
    }
    rows
}

pub fn run(dirs: &[PathBuf], out: &Path, measured: Option<&Measured>) -> Result<()> {
    if dirs.len() < 2 && measured.is_none() {
        bail!("bpm compare needs at least two run folders, or one with --measured (got {})", dirs.len());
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
    if let Some(m) = measured {
        if kind != Kind::Cone {
            bail!("--measured compares cone-crusher runs (their steady windows) with measured data; these are impact-crusher runs");
        }
        let data = read_measured(m)?;
        let table = measured_table(&runs, &data);
        let at = m.condition.as_ref().map_or(String::new(), |(n, v)| format!(" at {n} = {v}"));
        writeln!(md, "\n## Against the measured data ({}{at})\n", m.file.display())?;
        writeln!(md, "Each run's value in its steady window (the whole run's where it found none), and its ratio to the measured value.\n")?;
        let mut mw = csv::Writer::from_path(out.join("compare_measured.csv"))?;
        let mut head = vec!["quantity".to_string(), "measured".to_string()];
        for r in &runs {
            head.push(r.label.clone());
            head.push(format!("{} / measured", r.label));
        }
        mw.write_record(&head)?;
        writeln!(md, "| {} |\n|{}", head.join(" | "), "---|".repeat(head.len()))?;
        for row in &table {
            mw.write_record(row)?;
            writeln!(md, "| {} |", row.join(" | "))?;
        }
        mw.flush()?;
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn run(name: &str, crusher: Value) -> Run {
        Run { dir: PathBuf::from(name), label: name.into(), summary: serde_json::json!({ "crusher": crusher }), kind: Kind::Cone }
    }

    /// A steady run is read in its window, one without a window over the whole run (and says
    /// so); the ratio is to the measured value; rows at another condition are left out, and
    /// an observable a cone crusher does not report is refused with its row.
    #[test]
    fn measured_rows_against_steady_windows_and_whole_runs() {
        let dir = std::env::temp_dir().join(format!("bpm-compare-measured-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("measured.csv");
        std::fs::write(
            &f,
            "test,eccentric_speed_hz,observable,value,sd\ncrusher,10,mass_flow,0.12,0.006\ncrusher,20,mass_flow,0.11,0.0055\ncrusher,20,p80,1.72,0.086\ncrusher,20,specific_energy,27274,3700\n",
        )
        .unwrap();
        let m = Measured { file: &f, condition: Some(("eccentric_speed_hz".into(), 20.0)) };
        let data = read_measured(&m).unwrap();
        assert_eq!(data[..2], [Datum { observable: "mass_flow".into(), value: 0.11, sd: 0.0055 }, Datum { observable: "p80".into(), value: 1.72, sd: 0.086 }]);
        let steady = run(
            "steady",
            serde_json::json!({ "steady": { "mass_flow_kg_s": { "full_machine": 0.055 }, "p80_mm": 2.0, "power_fv_w": { "full_machine": 110.0 }, "specific_energy_j_kg": 700.0 }, "mass_flow_mean_kg_s": { "full_machine": 0.03 }, "p80_mm": 9.0 }),
        );
        let batch = run(
            "batch",
            serde_json::json!({ "steady": null, "mass_flow_mean_kg_s": { "full_machine": 0.022 }, "p80_mm": 3.44, "p80_clusters_exact_mm": 2.58, "specific_energy_power_over_flow_j_kg": 1500.0 }),
        );
        let t = measured_table(&[steady, batch], &data);
        assert_eq!(t[0], ["mass_flow — mass flow (full machine)", "0.1100 ± 5.500e-3", "0.05500", "0.500", "0.02200 (whole run: not steady)", "0.200"]);
        assert_eq!(t[1][2..], ["2.000", "1.163", "3.440 (whole run: not steady)", "2.000"]);
        assert_eq!(t[2][2..], ["–", "–", "2.580 (whole run: not steady)", "1.500"], "the clusters' P80 row");
        // Specific energy is Σ F·v over the flow in a window as over the whole run (110 W /
        // 0.055 kg/s), not the window's eccentric-power figure.
        assert_eq!(t[3][2..], ["2000", "0.073", "1500 (whole run: not steady)", "0.055"]);
        std::fs::write(&f, "test,eccentric_speed_hz,observable,value,sd\ncrusher,20,tensile_strength,9e6,1e6\n").unwrap();
        let e = read_measured(&m).unwrap_err().to_string();
        assert!(e.contains("row 2") && e.contains("tensile_strength") && e.contains("allowed: p80"), "{e}");
        let e = read_measured(&Measured { file: &f, condition: Some(("css".into(), 2.0)) }).unwrap_err().to_string();
        assert!(e.contains("no `css` column"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
