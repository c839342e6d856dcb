//! Brazilian test machine (DESIGN §4.5): σt = 2F/(πDt) on the measured peak, the run ends
//! once the disc has split (force below half its peak and staying there), and the loading is
//! quasi-static (the two platens carry the same force, negligible kinetic energy).
//!
//! σt against the bond strengths: the model is homogeneous of degree one in (displacement,
//! force) while the strengths scale, so 2 × (σ̄c, τ̄c) must give 2 × σt once the loading is
//! quasi-static, provided the specimen starts unloaded (the jaws are placed clear of every
//! sphere: an initial overlap of 0.9 µm, the facets' sag, had put the ratio at 2.24).
//! Measured: ratio 2.079, halving the speed −0.36 %.

mod common;
use common::repo;

use std::path::{Path, PathBuf};

/// The shipped parallel-bond disc scenario, its packing path made absolute.
fn disc_text() -> String {
    std::fs::read_to_string(repo().join("scenarios/brazilian-disc.toml")).unwrap().replace("../rocks", &repo().join("rocks").display().to_string())
}

/// `text` as scenario.toml in a fresh temporary folder named after `name`; returns its path.
fn scenario_in_temp(name: &str, text: &str) -> PathBuf {
    let scn = common::fresh_dir(&format!("brazilian-{name}")).join("scenario.toml");
    std::fs::write(&scn, text).unwrap();
    scn
}

/// `bpm run SCENARIO --out OUT --quiet EXTRA…`.
fn bpm_run(scn: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    common::bpm(&[&["run", scn.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"], extra].concat())
}

/// The shipped disc scenario with the given bond strengths (MPa) and platen speed (m/s).
fn run(name: &str, sigma_mpa: f64, tau_mpa: f64, speed: f64) -> serde_json::Value {
    let text = disc_text()
        .replace("tensile_strength = 18.0e6", &format!("tensile_strength = {}e6", sigma_mpa))
        .replace("shear_strength = 54.0e6", &format!("shear_strength = {}e6", tau_mpa))
        .replace("platen_speed = 0.1\n", &format!("platen_speed = {speed}\n"))
        .replace("vtk_interval = 0.0002\n", "");
    let scn = scenario_in_temp(name, &text);
    let out = scn.with_file_name("out");
    let o = bpm_run(&scn, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut s = common::read_json(&out.join("summary.json"));
    s["out"] = serde_json::Value::String(out.display().to_string());
    s
}

/// The shipped disc (18 / 54 MPa at 0.1 m/s), run once for all tests of this file.
fn base() -> &'static serde_json::Value {
    static BASE: std::sync::OnceLock<serde_json::Value> = std::sync::OnceLock::new();
    BASE.get_or_init(|| run("base", 18.0, 54.0, 0.1))
}

fn sigma_t(s: &serde_json::Value) -> f64 {
    s["brazilian"]["tensile_strength_pa"].as_f64().unwrap()
}

fn curve_max(out: &Path) -> f64 {
    std::fs::read_to_string(out.join("brazilian.csv")).unwrap().lines().skip(1).map(|l| l.split(',').nth(4).unwrap().parse::<f64>().unwrap()).fold(0.0, f64::max)
}

#[test]
fn tensile_strength_follows_the_formula_on_the_measured_peak() {
    let base = base();
    let b = &base["brazilian"];
    eprintln!("base: {}", serde_json::to_string_pretty(b).unwrap());
    let (f, d, t) = (b["peak_force_n"].as_f64().unwrap(), b["diameter_m"].as_f64().unwrap(), b["thickness_m"].as_f64().unwrap());
    let st = b["tensile_strength_pa"].as_f64().unwrap();
    assert!((d - 8e-3).abs() < 1e-12 && (t - 3e-3).abs() < 1e-12);
    assert!((st - 2.0 * f / (std::f64::consts::PI * d * t)).abs() < 1e-9 * st);
    // The peak is the largest force seen; the sampled curve comes within a sample of it.
    let out = PathBuf::from(base["out"].as_str().unwrap());
    let sampled = curve_max(&out);
    assert!(sampled <= f * (1.0 + 1e-12) && sampled > 0.95 * f, "curve max {sampled} vs peak {f}");
    assert!(b["end"].as_str().unwrap().contains("fell below"), "the disc must split: {}", b["end"]);
    assert!(base["stopped_early"].is_string());
    assert!(b["bond_failures"].as_u64().unwrap() > b["bond_failures_at_peak"].as_u64().unwrap());
    assert!(b["platen_force_imbalance_at_peak"].as_f64().unwrap() < 0.02, "platens out of balance: not quasi-static");
    assert!(b["kinetic_over_work_at_peak"].as_f64().unwrap() < 0.01);
    assert!(out.join("brazilian.png").exists());
}

#[test]
fn tensile_strength_scales_with_the_bond_strengths() {
    let double = run("double", 36.0, 108.0, 0.1);
    let ratio = sigma_t(&double) / sigma_t(base());
    eprintln!("σt 18/54 MPa: {:.4e} Pa; 36/108 MPa: {:.4e} Pa; ratio {ratio:.4}", sigma_t(base()), sigma_t(&double));
    assert!(double["brazilian"]["end"].as_str().unwrap().contains("fell below"));
    assert!((ratio - 2.0).abs() < 0.1, "doubling the bond strengths gave σt × {ratio}");
}

#[test]
fn tensile_strength_does_not_depend_on_the_platen_speed_below_quasi_static() {
    let slow = run("slow", 18.0, 54.0, 0.05);
    let change = sigma_t(&slow) / sigma_t(base()) - 1.0;
    eprintln!("σt at 0.1 m/s: {:.4e} Pa; at 0.05 m/s: {:.4e} Pa ({:+.2} %)", sigma_t(base()), sigma_t(&slow), 100.0 * change);
    assert!(change.abs() < 0.05, "halving the platen speed changed σt by {:+.2} %", 100.0 * change);
    assert!(slow["brazilian"]["platen_force_imbalance_at_peak"].as_f64().unwrap() < 0.01);
}

/// The parallel-bond disc splits at its peak: the split reading equals the peak, although the
/// force fell 3 % at 168 N before it (a local failure of 15 bonds at the jaws, two in the
/// centre — a plain "first 2 % fall" rule reads σt there, a third low).
#[test]
fn a_parallel_bond_disc_splits_at_its_peak() {
    let b = &base()["brazilian"];
    let (peak, split) = (b["peak_force_n"].as_f64().unwrap(), b["split_force_n"].as_f64().expect("the disc split"));
    eprintln!("peak {peak:.1} N, split {split:.1} N, central bonds {}", b["central_bonds"]);
    assert_eq!(split, peak);
    // Found by the burst of central failures after the peak, not by the end-of-test rule.
    assert_eq!(b["split_found_by"], "burst");
    assert_eq!(b["strength_at"], "peak");
    // A quarter of the disc's area holds about a quarter of its bonds.
    let central = b["central_bonds"].as_u64().unwrap();
    assert!((300..=600).contains(&central), "central bonds {central}");
}

/// The granite disc on packing 25 splits at about 300 N (a burst of element failures across
/// the loading diameter while the force falls 6 %) and then, its halves held by the curved
/// jaws, takes load to about four times that. `strength_at = "split"` reads σt at the split, the peak reading stays
/// reported; the split comes before the peak in closure and in failures. A run halted after
/// the split (and its checkpoint) and resumed reads the same split and writes the same curve.
#[test]
fn a_flat_joint_disc_that_reloads_after_its_split_reads_sigma_t_at_the_split() {
    let scenarios = repo().join("scenarios");
    let text = std::fs::read_to_string(scenarios.join("granite-brazilian.toml"))
        .unwrap()
        .replace("../rocks/packed/disc-8x3mm/", &format!("{}/", repo().join("rocks/packed/disc-8x3mm-seed25").display()))
        .replace("\"bonds/", &format!("\"{}/bonds/", scenarios.display()))
        .replace("vtk_interval = 0.0002\n", "checkpoint_interval = 3.0e-4\n");
    assert!(text.contains("strength_at = \"split\""), "the granite disc reads σt at the split");
    let scn = scenario_in_temp("fj-split", &text);
    let out = scn.with_file_name("out");
    let o = bpm_run(&scn, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = common::read_json(&out.join("summary.json"));
    let b = &s["brazilian"];
    assert_eq!(b["split_found_by"], "burst");
    eprintln!("{}", serde_json::to_string_pretty(b).unwrap());
    let f = |k: &str| b[k].as_f64().unwrap();
    let (peak, split) = (f("peak_force_n"), f("split_force_n"));
    assert!(split < 0.5 * peak, "split {split:.1} N against peak {peak:.1} N");
    assert!(f("closure_at_split_m") < f("closure_at_peak_m"));
    assert!(b["bond_failures_at_split"].as_u64().unwrap() < b["bond_failures_at_peak"].as_u64().unwrap());
    let area = std::f64::consts::PI * f("diameter_m") * f("thickness_m");
    assert!((f("tensile_strength_pa") - 2.0 * split / area).abs() < 1e-9 * f("tensile_strength_pa"));
    assert!((f("split_tensile_strength_pa") - f("tensile_strength_pa")).abs() < 1e-9 * f("tensile_strength_pa"));
    assert!((f("peak_tensile_strength_pa") - 2.0 * peak / area).abs() < 1e-9 * f("peak_tensile_strength_pa"));
    // The split is a crack through the centre: of the failures within 2 µm of closure after
    // it, more than a third lie within D/4 of the disc's axis (a quarter of its area).
    let packing = std::fs::read_to_string(repo().join("rocks/packed/disc-8x3mm-seed25/packing.csv")).unwrap();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for l in packing.lines().skip(1) {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        for a in 0..2 {
            (lo[a], hi[a]) = (lo[a].min(v[a] - v[3]), hi[a].max(v[a] + v[3]));
        }
    }
    let (cx, cy) = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
    let c_split = f("closure_at_split_m");
    let failures = std::fs::read_to_string(out.join("bond_failures.csv")).unwrap();
    let speed = f("platen_speed_m_s");
    let near: Vec<(f64, f64)> = failures
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            let c = v[0].parse::<f64>().unwrap() * speed;
            (c >= c_split && c <= c_split + 2e-6).then(|| (v[4].parse().unwrap(), v[5].parse().unwrap()))
        })
        .collect();
    let r = 0.25 * f("diameter_m");
    let central = near.iter().filter(|p| (p.0 - cx).powi(2) + (p.1 - cy).powi(2) < r * r).count();
    eprintln!("{} failures within 2 µm after the split, {central} within D/4 of the axis", near.len());
    assert!(near.len() > 100 && central as f64 > near.len() as f64 / 3.0, "{central} of {}", near.len());

    // Halted after the checkpoint at 3e-4 s (30 µm of closure, past the split at ≈ 19 µm; steps
    // of 1.67e-8 s: step ≈ 18 000) and resumed: the split is kept, not found again later.
    assert!(c_split < 0.1 * 3.0e-4, "the split at {c_split:.2e} m comes before the checkpoint");
    let part = scn.with_file_name("part");
    assert!(!bpm_run(&scn, &part, &["--halt-at-step", "19000"]).status.success());
    let checkpoint = std::fs::read_to_string(part.join("checkpoint.json")).unwrap();
    assert!(checkpoint.contains("split_watch") && checkpoint.contains("found_by"), "the split watch is saved");
    let resumed = bpm_run(&scn, &part, &["--resume"]);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    let again = common::read_json(&part.join("summary.json"));
    assert_eq!(&again["brazilian"], b, "the resumed run reads another split");
    let curve = |o: &Path| std::fs::read_to_string(o.join("brazilian.csv")).unwrap();
    assert_eq!(curve(&out), curve(&part));
}

#[test]
fn split_keys_out_of_range_are_refused_with_the_key_named() {
    for (key, line, needle) in [
        ("split_window", "split_window = 0.05\n", "brazilian.split_window"),
        ("split_central_damage", "split_central_damage = 0.0\n", "brazilian.split_central_damage"),
        ("split_stall", "split_stall = 1.0\n", "brazilian.split_stall"),
        ("strength_at", "strength_at = \"first\"\n", "strength_at"),
    ] {
        let scn = scenario_in_temp(&format!("bad-{key}"), &disc_text().replace("[brazilian]\n", &format!("[brazilian]\n{line}")));
        let o = bpm_run(&scn, &scn.with_file_name("out"), &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{key}: accepted");
        assert!(err.contains(needle) && err.contains("scenario.toml"), "{key}: {err}");
    }
}
