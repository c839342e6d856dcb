//! `bpm calibrate` (issue 4): a twin calibration recovers a hidden parameter set (the targets
//! of calibration/twin-ucs.toml are what scenarios/ucs-small.toml gives with k̄n = 2.0e13 N/m³
//! and σ̄c = 25 MPa) by the design of experiments and by argmin's Nelder–Mead; a killed
//! calibration resumes without running any simulation twice and ends with the same result;
//! bad calibration files get errors that name the key.

mod common;
use common::repo;

use std::path::{Path, PathBuf};
use std::process::Command;

const HIDDEN_KN: f64 = 2.0e13;
const HIDDEN_SIGMA: f64 = 25.0e6;

/// calibration/twin-ucs.toml with its driver replaced, written into a fresh folder.
fn twin_file(name: &str, driver: &str) -> PathBuf {
    let d = common::fresh_dir(&format!("cal-{name}"));
    let text = std::fs::read_to_string(repo().join("calibration/twin-ucs.toml")).unwrap();
    let head = &text[..text.find("[driver]").unwrap()];
    let text = format!("{head}[driver]\n{driver}\n").replace("\"../scenarios/", &format!("\"{}/scenarios/", repo().display()));
    let f = d.join("twin.toml");
    std::fs::write(&f, text).unwrap();
    f
}

fn calibrate(file: &Path, out: &Path) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_bpm")).args(["calibrate", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

const DOE: &str = "doe = { design = \"latin_hypercube\", samples = 8 }";

fn doe_run() -> &'static (PathBuf, serde_json::Value) {
    static RUN: std::sync::OnceLock<(PathBuf, serde_json::Value)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let f = twin_file("doe", DOE);
        let out = f.parent().unwrap().join("out");
        let s = calibrate(&f, &out);
        (out, s)
    })
}

/// E within 3 % and σc within `ucs_tolerance` of the targets, both parameters within 10 % of the
/// hidden set.
fn assert_recovered(s: &serde_json::Value, label: &str, ucs_tolerance: f64) {
    let best = &s["best"];
    let (kn, sigma) = (best["params"][0].as_f64().unwrap(), best["params"][1].as_f64().unwrap());
    let e = best["props"]["youngs_modulus"]["mean"].as_f64().unwrap();
    let ucs = best["props"]["ucs"]["mean"].as_f64().unwrap();
    eprintln!(
        "{label}: k̄n {kn:.4e} ({:+.2} %), σ̄c {sigma:.4e} ({:+.2} %), E {e:.4e} ({:+.2} %), σc {ucs:.4e} ({:+.2} %), {} sets, {} simulations",
        100.0 * (kn / HIDDEN_KN - 1.0),
        100.0 * (sigma / HIDDEN_SIGMA - 1.0),
        100.0 * (e / 12.1552e9 - 1.0),
        100.0 * (ucs / 67.086e6 - 1.0),
        s["evaluations"],
        s["simulations_run"]
    );
    assert!((e / 12.1552e9 - 1.0).abs() < 0.03, "{label}: E {e}");
    assert!((ucs / 67.086e6 - 1.0).abs() < ucs_tolerance, "{label}: σc {ucs}");
    assert!((kn / HIDDEN_KN - 1.0).abs() < 0.10, "{label}: k̄n {kn}");
    assert!((sigma / HIDDEN_SIGMA - 1.0).abs() < 0.10, "{label}: σ̄c {sigma}");
}

#[test]
fn design_of_experiments_recovers_the_hidden_set() {
    let (out, s) = doe_run();
    // σc of one run of this 279-sphere cylinder is chaotic: at one parameter set a change of
    // the platen speed by 1e-6 (relative) moves it from 67.4 to 60.1 MPa, and so does a change
    // of summation order. The design's 8 single runs carry that scatter into its surrogate
    // (measured +6.9 % at the surrogate's optimum), so the design is held to 10 % on σc;
    // E is smooth (1e-4 between summation orders) and keeps 3 %.
    assert_recovered(s, "DOE", 0.10);
    for f in ["calibrated.toml", "history.csv", "report.md", "objective.png", "targets.png", "curves_test1_ucs.png", "response_surfaces.csv"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // The elasticities say which parameter moves which target.
    let el = &s["elasticities"];
    assert!(el["youngs_modulus"][0].as_f64().unwrap() > 0.8 && el["youngs_modulus"][1].as_f64().unwrap().abs() < 0.2);
    assert!(el["ucs"][1].as_f64().unwrap() > 0.8 && el["ucs"][0].as_f64().unwrap().abs() < 0.2);
    // calibrated.toml is a bond set a scenario includes by path, and it reproduces the result.
    let d = out.join("check");
    std::fs::create_dir_all(&d).unwrap();
    let scn = std::fs::read_to_string(repo().join("scenarios/ucs-small.toml")).unwrap().replace("\"../rocks", &format!("\"{}/rocks", repo().display()));
    let start = scn.find("[[bond]]").unwrap();
    let end = scn.find("[ucs]").unwrap();
    let included = format!("{}[[bond]]\nmaterial = \"rock\"\nrule = \"contact_radius\"\ncontact_radius_factor = 1.15\ninclude = \"../calibrated.toml\"\n\n{}", &scn[..start], &scn[end..]);
    std::fs::write(d.join("scenario.toml"), included).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_bpm")).args(["run", d.join("scenario.toml").to_str().unwrap(), "--out", d.join("run").to_str().unwrap(), "--quiet", "--threads", "1"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("run/summary.json")).unwrap()).unwrap();
    let ucs = run["ucs"]["ucs_pa"].as_f64().unwrap();
    assert_eq!(ucs, s["best"]["props"]["ucs"]["mean"].as_f64().unwrap(), "the included set must give the calibrated σc");
}

#[test]
fn nelder_mead_recovers_the_hidden_set() {
    let f = twin_file("nm", "optimiser = { method = \"nelder_mead\", max_evaluations = 30 }");
    let s = calibrate(&f, &f.parent().unwrap().join("out"));
    assert_recovered(&s, "Nelder–Mead", 0.03);
    assert!(s["evaluations"].as_u64().unwrap() <= 32);
    // argmin's reason for stopping reaches the summary and the report.
    let stop = s["optimiser_stop"].as_str().unwrap_or_default().to_string();
    assert!(stop == "Solver converged" || stop == "Maximum number of iterations reached", "{stop:?}");
    let report = std::fs::read_to_string(f.parent().unwrap().join("out/report.md")).unwrap();
    assert!(report.contains(&format!("The optimiser stopped: {stop}.")));
}

#[test]
fn a_killed_calibration_resumes_without_running_anything_twice() {
    let f = twin_file("resume", DOE);
    let out = f.parent().unwrap().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_bpm")).args(["calibrate", f.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).spawn().unwrap();
    let cached = |out: &Path| std::fs::read_dir(out.join("cache")).map(|d| d.filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "json")).count()).unwrap_or(0);
    let t0 = std::time::Instant::now();
    while cached(&out) < 3 && t0.elapsed().as_secs() < 300 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done_before = cached(&out);
    assert!(done_before >= 3 && !out.join("summary.json").exists(), "killed before the end: {done_before} simulations cached");
    let s = calibrate(&f, &out);
    let log = std::fs::read_to_string(out.join("simulations.log")).unwrap();
    let mut keys: Vec<&str> = log.lines().collect();
    let n = keys.len();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), n, "a simulation ran twice");
    assert_eq!(s["simulations_cached"].as_u64().unwrap() as usize, done_before);
    let (_, reference) = doe_run();
    assert_eq!(s["best"]["params"], reference["best"]["params"], "resumed result differs from an uninterrupted one");
    assert_eq!(s["best"]["objective"], reference["best"]["objective"]);
    assert_eq!(s["simulations_run"].as_u64().unwrap() as usize + done_before, reference["simulations_run"].as_u64().unwrap() as usize);
}

fn load_error(edit: impl Fn(String) -> String) -> String {
    let f = twin_file("bad", DOE);
    std::fs::write(&f, edit(std::fs::read_to_string(&f).unwrap())).unwrap();
    format!("{}", bpm::calibrate::load(&f).unwrap_err())
}

#[test]
fn bad_calibration_files_name_the_key() {
    let e = load_error(|t| t.replacen("uncertainty = 0.12e9\n", "", 1));
    assert!(e.contains("target[0].uncertainty") && e.contains("missing"), "{e}");
    let e = load_error(|t| t.replacen("lower = 5.0e12\nupper = 8.0e13", "lower = 8.0e13\nupper = 5.0e12", 1));
    assert!(e.contains("parameter[0].lower") && e.contains("lower < upper"), "{e}");
    let e = load_error(|t| t.replacen("name = \"bond.tensile_strength\"", "name = \"bond.tensile_strenght\"", 1));
    assert!(e.contains("parameter[1].name") && e.contains("unknown parameter") && e.contains("bond.tensile_strength"), "{e}");
    let e = load_error(|t| t.replacen("property = \"ucs\"", "property = \"tensile_strength\"", 1));
    assert!(e.contains("target[1].property") && e.contains("brazilian"), "{e}");
    let e = load_error(|t| t.replacen("samples = 8", "samples = 2", 1));
    assert!(e.contains("driver.doe.samples"), "{e}");
    // A fixed value must be positive; 0 only for a flat joint's angle, slit or gap
    // (calibration/granite-fj-4.toml pins its φb = 0 so, and loads in shipped_scenarios.rs).
    let e = load_error(|t| format!("{t}\n[set]\n\"bond.stiffness_ratio\" = 0.0\n"));
    assert!(e.contains("set.\"bond.stiffness_ratio\"") && e.contains("must be positive (got 0)"), "{e}");
}

/// A triaxial series as a calibration test: the friction angle, cohesion and mᵢ of the
/// evaluated set are the Mohr–Coulomb and Hoek–Brown fits of its runs' own peaks, and a
/// `confining` list that is no series is refused with the key.
#[test]
fn a_triaxial_series_gives_the_envelope_properties() {
    let d = common::fresh_dir("cal-triaxial");
    let ucs = "[ucs]\nlength_unit = \"mm\"\ndiameter = 4.0\nheight = 8.0\nplaten_material = \"steel\"\nplaten_speed = 0.1\nstop_fraction = 0.7\n";
    let text = std::fs::read_to_string(repo().join("scenarios/ucs-small.toml")).unwrap().replace("../rocks", &repo().join("rocks").display().to_string());
    assert!(text.contains(ucs));
    let triaxial = ucs.replace("[ucs]", "[triaxial]") + "confining_stress = 0.0\n";
    std::fs::write(d.join("tri.toml"), text.replace(ucs, &triaxial)).unwrap();
    let cal =
        "[calibration]\nname = \"tri\"\nparallel = 2\n\n[[test]]\nscenario = \"tri.toml\"\nconfining = [0.0, 10.0e6]\n\n[[target]]\nproperty = \"friction_angle\"\nvalue = 30.0\nuncertainty = 5.0\n";
    let file = d.join("cal.toml");
    std::fs::write(&file, cal).unwrap();
    let out = d.join("out");
    let s = calibrate(&file, &out);
    let props = &s["best"]["props"];
    eprintln!("{}", serde_json::to_string_pretty(props).unwrap());
    // The two runs' peaks, from their own summaries.
    let mut peaks = Vec::new();
    for run in s["best"]["runs"].as_array().unwrap() {
        let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(PathBuf::from(run.as_str().unwrap()).join("summary.json")).unwrap()).unwrap();
        peaks.push((r["triaxial"]["confining_stress_pa"].as_f64().unwrap(), r["triaxial"]["peak_axial_stress_pa"].as_f64().unwrap()));
    }
    peaks.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(peaks.iter().map(|p| p.0).collect::<Vec<_>>(), vec![0.0, 10.0e6]);
    let k = (peaks[1].1 - peaks[0].1) / 10.0e6;
    let phi = ((k - 1.0) / (k + 1.0)).asin().to_degrees();
    let c = peaks[0].1 / (2.0 * k.sqrt());
    let mi = ((peaks[1].1 - 10.0e6).powi(2) - peaks[0].1.powi(2)) / 10.0e6 / peaks[0].1;
    let got = |p: &str| props[p]["mean"].as_f64().unwrap_or_else(|| panic!("no {p}"));
    assert!((got("friction_angle") - phi).abs() < 1e-9, "φ {} against {phi}", got("friction_angle"));
    assert!((got("cohesion") / c - 1.0).abs() < 1e-9);
    assert!((got("hoek_brown_mi") / mi - 1.0).abs() < 1e-9);
    let chi2 = ((phi - 30.0) / 5.0).powi(2);
    assert!((s["best"]["objective"].as_f64().unwrap() / chi2 - 1.0).abs() < 1e-9);
    assert!(out.join("curves_test1_triaxial.png").is_file());
    // A single σ3 is no series; confining on a UCS test is refused.
    for (edit, key) in [("confining = [0.0, 10.0e6]", "confining = [5.0e6]"), ("scenario = \"tri.toml\"", "scenario = \"ucs.toml\"")] {
        std::fs::write(d.join("ucs.toml"), text.clone()).unwrap();
        std::fs::write(&file, cal.replace(edit, key)).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_bpm")).args(["calibrate", file.to_str().unwrap(), "--out", d.join("bad").to_str().unwrap(), "--quiet"]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains("test[0].confining"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
