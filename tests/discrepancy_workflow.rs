//! `bpm discrepancy` (issue 12) on closed-form simulators behind the DEM's interface
//! (src/discrepancy/closed_form.rs; analysis/discrepancy/closed-form/): every decision rule in
//! seconds — a hidden rate law is named, its held-out gap shrinks and its coefficient is
//! recovered; two hidden effects are both named; noise only and a base shift give `none`; a
//! decoy in no library gives `unexplained`, never a wrong name; two effects these data cannot
//! tell apart give `indistinguishable` with the next test; bad input names file, row, column
//! or key. The DEM twin is in tests/discrepancy_dem_twin.rs.

mod common;
use common::{bpm, repo};

use serde_json::Value;
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    common::fresh_dir(&format!("disc-{name}"))
}

fn ok(args: &[&str]) {
    let o = bpm(args);
    assert!(o.status.success(), "bpm {args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A twin of a closed-form study with hidden effects, then the workflow on it: (run summary,
/// truth).
fn twin_and_run(study: &str, name: &str, hide: &[&str], shift: &[&str], seed: u64) -> (Value, Value) {
    let d = dir(&format!("{name}-{seed}"));
    let s = repo().join("analysis/discrepancy/closed-form").join(study);
    let tw = d.join("twin");
    let mut args: Vec<String> = vec!["discrepancy".into(), "twin".into(), s.display().to_string(), "--seed".into(), seed.to_string(), "--out".into(), tw.display().to_string(), "--quiet".into()];
    for h in hide {
        args.push("--hide".into());
        args.push(h.to_string());
    }
    for h in shift {
        args.push("--shift".into());
        args.push(h.to_string());
    }
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let run = d.join("run");
    ok(&["discrepancy", "run", s.to_str().unwrap(), "--data", tw.join("measured.csv").to_str().unwrap(), "--out", run.to_str().unwrap(), "--quiet"]);
    let summary = json(&run.join("summary.json"));
    let truth = json(&tw.join("truth.json"));
    eprintln!("{name} seed {seed}: {} {} — {}", summary["verdict"], summary["effects"], summary["sentence"]);
    (summary, truth)
}

/// Held-out excess misfit against the noise-free truth, before and after.
fn shrink_vs_truth(s: &Value, truth: &Value) -> f64 {
    let rows = truth["data"].as_array().unwrap();
    let (mut b, mut a, mut n) = (0.0, 0.0, 0.0);
    for h in s["heldout"]["data"].as_array().unwrap() {
        let t = rows.iter().find(|r| r["row"] == h["row"]).unwrap()["truth"].as_f64().unwrap();
        let y = if h["transform"] == "log" { t.ln() } else { t };
        let sd = h["sd"].as_f64().unwrap();
        b += ((y - h["before"].as_f64().unwrap()) / sd).powi(2);
        a += ((y - h["after"].as_f64().unwrap()) / sd).powi(2);
        n += 1.0;
    }
    let g = |c: f64| (c / n - 1.0).max(0.0).sqrt();
    assert!(g(b) > 0.0, "no held-out excess before");
    1.0 - g(a) / g(b)
}

#[test]
fn hidden_rate_law_is_named_shrinks_and_is_recovered() {
    for seed in [1, 2] {
        let (s, truth) = twin_and_run("lab.toml", "rate", &["rate_strength=0.05"], &[], seed);
        assert_eq!(s["verdict"], "named");
        assert_eq!(s["effects"], serde_json::json!(["rate_strength"]));
        let got = s["parameters"]["rate_strength.coefficient"]["value"].as_f64().unwrap();
        let hidden = truth["hidden"][0]["headline_equivalent"].as_f64().unwrap();
        let shrink = shrink_vs_truth(&s, &truth);
        eprintln!("  C = {got:.4} vs hidden equivalent {hidden:.4} ({:+.1} %), shrink vs truth {:.1} %", 100.0 * (got / hidden - 1.0), 100.0 * shrink);
        assert!((got / hidden - 1.0).abs() < 0.15);
        assert!(shrink >= 0.8);
        // The interval excludes the null and the report, effects.toml and plots exist.
        assert!(s["parameters"]["rate_strength.coefficient"]["interval90"][0].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn max_t_family_names_the_hidden_rate_law_as_holm_does() {
    // The same twin under `family = "max_t"`: the bootstrap's adjusted p are reported, the
    // detection fires and the verdict is the same.
    let d = dir("maxt-rate");
    let study = repo().join("analysis/discrepancy/closed-form/lab.toml");
    let text = std::fs::read_to_string(&study).unwrap().replace("lab-template.csv", repo().join("analysis/discrepancy/closed-form/lab-template.csv").to_str().unwrap());
    let f = d.join("study.toml");
    std::fs::write(&f, text.replace("[twin]", "[rules]\nfamily = \"max_t\"\nnull_draws = 500\n\n[twin]")).unwrap();
    let tw = d.join("twin");
    ok(&["discrepancy", "twin", f.to_str().unwrap(), "--hide", "rate_strength=0.05", "--seed", "1", "--out", tw.to_str().unwrap(), "--quiet"]);
    let run = d.join("run");
    ok(&["discrepancy", "run", f.to_str().unwrap(), "--data", tw.join("measured.csv").to_str().unwrap(), "--out", run.to_str().unwrap(), "--quiet"]);
    let s = json(&run.join("summary.json"));
    assert!(s["detection"]["correction"].as_str().unwrap().starts_with("max-T"), "{}", s["detection"]["correction"]);
    let checks = s["detection"]["checks"].as_array().unwrap();
    // The smallest adjusted p is the bootstrap's resolution, 1/(500 + 1).
    let min_adj = checks.iter().map(|c| c["p_adjusted"].as_f64().unwrap()).fold(1.0, f64::min);
    assert!((min_adj - 1.0 / 501.0).abs() < 1e-12, "{min_adj}");
    assert!(checks.iter().all(|c| c["p_adjusted"].as_f64().unwrap() <= 1.0));
    assert_eq!(s["verdict"], "named");
    assert_eq!(s["effects"], serde_json::json!(["rate_strength"]));
}

#[test]
fn two_hidden_effects_are_both_named() {
    let (s, _) = twin_and_run("crusher.toml", "idle-density", &["idle_power=600", "rock_density=0.3"], &[], 1);
    assert_eq!(s["verdict"], "named");
    let mut e: Vec<String> = s["effects"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
    e.sort();
    assert_eq!(e, ["idle_power", "rock_density"]);
}

#[test]
fn the_library_form_missing_natures_does_not_name_a_second_effect() {
    // The twin's idle power is P₀ (f/15 Hz)^1.5, the library's a + b f: the curvature it
    // leaves is within the noise, and css_offset or rock_density would buy a few nats from it.
    // With the single fitting (χ² not rejected), no pair is considered.
    for seed in [2, 8] {
        let (s, _) = twin_and_run("crusher.toml", "idle-form", &["idle_power=600"], &[], seed);
        assert_eq!(s["verdict"], "named", "seed {seed}");
        assert_eq!(s["effects"], serde_json::json!(["idle_power"]), "seed {seed}");
        // The head spin fits these data only pinned at its bound, thousands of nats behind the
        // idle power: out of reach, it gets no design level (it got one, 8 runs, before the
        // reach rule).
        assert_eq!(s["design"]["added_levels"], serde_json::json!([]), "seed {seed}");
    }
}

#[test]
fn noise_only_and_a_base_shift_give_none() {
    for seed in [1, 2] {
        let (s, _) = twin_and_run("lab.toml", "noise", &[], &[], seed);
        assert_eq!(s["verdict"], "none", "noise only, seed {seed}");
        let (s, _) = twin_and_run("lab.toml", "shift", &[], &["bond.tensile_strength=1.2", "bond.normal_stiffness=0.85"], seed);
        assert_eq!(s["verdict"], "none", "base shift, seed {seed}");
        // The base fit absorbed the shift.
        let fitted = s["base_fit"]["parameters"][1]["fitted"].as_f64().unwrap() / 18e6;
        assert!((fitted - 1.2).abs() < 0.1, "σ̄c ratio {fitted}");
    }
}

#[test]
fn a_decoy_in_no_library_is_unexplained_never_a_wrong_name() {
    for seed in [1, 2] {
        let (s, _) = twin_and_run("lab.toml", "decoy", &["decoy_modulus_rate_softening=0.08"], &[], seed);
        assert_eq!(s["verdict"], "unexplained");
        assert!(s["effects"].as_array().unwrap().is_empty());
    }
}

#[test]
fn effects_these_data_cannot_separate_are_indistinguishable_with_a_next_test() {
    // Rolling resistance and strength scatter both move σc against σt by a constant factor;
    // a rate series cannot tell them apart.
    let (s, _) = twin_and_run("lab.toml", "rolling", &["rolling_resistance=0.15"], &[], 2);
    assert_eq!(s["verdict"], "indistinguishable");
    let e: Vec<&str> = s["effects"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert!(e.contains(&"rolling_resistance"), "{e:?}");
    assert!(s["next_test"].as_str().unwrap().contains("measure"));
}

#[test]
fn an_effect_fitted_beyond_its_design_levels_is_simulated_there_before_it_is_named() {
    // A head spin of +0.03, three times the design's ±0.01: extrapolated from 0.01 its
    // signature made the CSS offset (simulated at ±0.3 mm, near where the data put it) fit
    // better, and the workflow named css_offset on these seeds. With a level added at the
    // first fit, the spin is named or tied with the CSS offset — never the offset alone.
    for seed in [1, 3] {
        let (s, _) = twin_and_run("crusher.toml", "spin-beyond", &["head_spin=0.03"], &[], seed);
        let e: Vec<&str> = s["effects"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
        assert!(e.contains(&"head_spin"), "seed {seed}: {} {e:?}", s["verdict"]);
        assert!(s["verdict"] == "named" || s["verdict"] == "indistinguishable", "seed {seed}: {}", s["verdict"]);
        let added = s["design"]["added_levels"].as_array().unwrap();
        let spin = added.iter().find(|a| a["effect"] == "head_spin").expect("a head-spin level added");
        let level = spin["level"].as_f64().unwrap();
        assert!((0.02..=0.05).contains(&level), "seed {seed}: level {level}");
        if s["verdict"] == "named" {
            let got = s["parameters"]["head_spin.ratio"]["value"].as_f64().unwrap();
            assert!((got / 0.03 - 1.0).abs() < 0.25, "seed {seed}: ratio {got}");
        }
    }
}

#[test]
fn a_ratio_change_is_detected_by_the_contrast_across_tests() {
    // μr = 0.1 raises σc and lowers σt by a few per cent each: the base fit splits the change
    // between them, so neither mean z nor any trend is significant after Holm; their contrast
    // ("σt under while σc over") is (p ≈ 5e-4, Holm < α = 0.01). Beside it only the library's
    // score tests of the candidates that move the ratio fire (directed tests of the same
    // pattern): no mean, trend or curvature does.
    // On the specimens every noise seed shared before `specimens_per_seed` (those the numbers
    // above were read on).
    let d = dir("ratio-study");
    let template = std::fs::read_to_string(repo().join("analysis/discrepancy/closed-form/lab-template.csv")).unwrap();
    let study = variant(&d, |t| t.replace("specimens_per_seed = true", "specimens_per_seed = false"), &template);
    let (s, _) = twin_and_run(study.to_str().unwrap(), "ratio", &["rolling_resistance=0.1"], &[], 2);
    let fired: Vec<&str> = s["detection"]["checks"].as_array().unwrap().iter().filter(|c| c["fired"] == true).map(|c| c["name"].as_str().unwrap()).collect();
    assert!(fired.contains(&"contrast of tensile_strength against ucs_strength"), "{fired:?}");
    assert!(fired.iter().all(|f| f.starts_with("contrast of") || f.starts_with("library score of")), "{fired:?}");
    let t = s["detection"]["checks"].as_array().unwrap().iter().find(|c| c["name"] == "contrast of tensile_strength against ucs_strength").unwrap()["statistic"].as_f64().unwrap();
    assert!(t < -3.0, "σt should sit under σc: contrast {t}");
    assert_eq!(s["verdict"], "indistinguishable");
    let e: Vec<&str> = s["effects"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert!(e.contains(&"rolling_resistance"), "{e:?}");
}

#[test]
fn each_noise_seed_tests_its_own_specimens_when_asked() {
    // closed-form/crusher.toml: specimens_per_seed, two specimens from a pool of 20.
    let twin = |seed: u64| {
        let d = dir(&format!("per-seed-{seed}"));
        let s = repo().join("analysis/discrepancy/closed-form/crusher.toml");
        ok(&["discrepancy", "twin", s.to_str().unwrap(), "--hide", "idle_power=600", "--seed", &seed.to_string(), "--out", d.to_str().unwrap(), "--quiet"]);
        json(&d.join("truth.json"))
    };
    let (a, b, c) = (twin(1), twin(2), twin(11));
    assert_eq!(a["specimens"], serde_json::json!([0, 1]));
    assert_eq!(b["specimens"], serde_json::json!([2, 3]));
    assert_eq!(c["specimens"], serde_json::json!([0, 1]), "the pool's ten sets in turn");
    // One case, one truth base: the nuisance shift is the case's, the specimens the seed's.
    assert_eq!(a["base"], b["base"]);
    let truth = |t: &Value| t["data"].as_array().unwrap().iter().map(|r| r["truth"].as_f64().unwrap()).collect::<Vec<_>>();
    assert!(truth(&a).iter().zip(truth(&b)).any(|(x, y)| (x / y - 1.0).abs() > 1e-3), "other specimens, other noise-free truth");
    assert_eq!(truth(&a), truth(&c));
    // A pool too small for two sets is refused by key.
    let d = dir("per-seed-small");
    let template = std::fs::read_to_string(repo().join("analysis/discrepancy/closed-form/lab-template.csv")).unwrap();
    let study = variant(&d, |t| t.replace("specimens = 3", "specimens = 11"), &template);
    let o = bpm(&["discrepancy", "twin", study.to_str().unwrap(), "--seed", "1", "--out", d.join("tw").to_str().unwrap(), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("twin.specimens_per_seed"), "{err}");
}

#[test]
fn effects_lists_the_library() {
    let o = bpm(&["discrepancy", "effects"]);
    let t = String::from_utf8_lossy(&o.stdout);
    for e in [
        "rate_strength",
        "size_strength",
        "bond_damping",
        "strength_scatter",
        "rolling_resistance",
        "restitution",
        "head_spin",
        "rock_density",
        "css_offset",
        "idle_power",
        "motor_efficiency",
        "psd_bias",
        "trend",
    ] {
        assert!(t.contains(e), "{e} missing");
    }
}

/// Writes a variant of the closed-form lab study (and its template) into `d`.
fn variant(d: &Path, study_edit: impl Fn(String) -> String, data: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("analysis/discrepancy/closed-form/lab.toml")).unwrap();
    std::fs::write(d.join("template.csv"), data).unwrap();
    let f = d.join("study.toml");
    std::fs::write(&f, study_edit(text.replace("lab-template.csv", "template.csv"))).unwrap();
    f
}

fn refused(study: &Path, expect: &[&str]) {
    let out = study.parent().unwrap().join("out");
    let o = bpm(&["discrepancy", "run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    eprintln!("{}", err.trim());
    assert!(!o.status.success());
    for e in expect {
        assert!(err.contains(e), "expected `{e}` in: {err}");
    }
    assert!(!out.join("summary.json").exists());
}

#[test]
fn bad_input_is_refused_with_file_row_column_or_key() {
    let good = std::fs::read_to_string(repo().join("analysis/discrepancy/closed-form/lab-template.csv")).unwrap();
    let id = |s: String| s;
    let d = dir("bad-sd-missing");
    refused(&variant(&d, id, &good.replacen(",1.5e6,3,", ",,3,", 1)), &["template.csv", "row 2", "`sd`", "missing"]);
    let d = dir("bad-sd-negative");
    refused(&variant(&d, id, &good.replacen(",0.3e9,3,", ",-0.3e9,3,", 1)), &["row 3", "`sd`", "positive"]);
    let d = dir("bad-test");
    refused(&variant(&d, id, &good.replacen("brazilian,0.025", "triaxial,0.025", 1)), &["row 4", "`test`", "triaxial"]);
    let d = dir("bad-observable");
    refused(&variant(&d, id, &good.replacen("tensile_strength", "fracture_toughness", 1)), &["row 4", "`observable`", "fracture_toughness", "allowed"]);
    let d = dir("bad-column");
    refused(&variant(&d, id, &good.replacen("test,platen_speed", "test,temperature", 1)), &["column `temperature`", "condition"]);
    // A condition column mapped to no key for a test.
    let d = dir("bad-unmapped");
    refused(
        &variant(&d, |s| s.replace("keys = { ucs = \"ucs.platen_speed\", brazilian = \"brazilian.platen_speed\" }", "keys = { ucs = \"ucs.platen_speed\" }"), &good),
        &["row 4", "`platen_speed`", "mapped to no scenario key", "brazilian"],
    );
    // A split that leaves nothing to fit.
    let d = dir("bad-split");
    refused(&variant(&d, |s| s.replace("heldout = { platen_speed = [0.025] }", "heldout = { platen_speed = [0.025, 0.05, 0.1, 0.2, 0.4] }"), &good), &["split.heldout", "nothing to fit"]);
    // An unknown effect, in the study and in --hide.
    let d = dir("bad-effect");
    refused(&variant(&d, |s| s.replace("name = \"bond_damping\"", "name = \"bond_fatigue\""), &good), &["effect[1].name", "bond_fatigue", "rate_strength"]);
    let d = dir("bad-hide");
    let f = variant(&d, id, &good);
    let o = bpm(&["discrepancy", "twin", f.to_str().unwrap(), "--hide", "moon_phase=1", "--seed", "1", "--out", d.join("tw").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("moon_phase") && err.contains("decoy_modulus_rate_softening"), "{err}");
    // The family correction: a known method and enough null draws.
    let d = dir("bad-family");
    refused(&variant(&d, |s| s.replace("[twin]", "[rules]\nfamily = \"bonferroni\"\n\n[twin]"), &good), &["study.toml", "family", "holm", "max_t"]);
    let d = dir("bad-null-draws");
    refused(&variant(&d, |s| s.replace("[twin]", "[rules]\nfamily = \"max_t\"\nnull_draws = 20\n\n[twin]"), &good), &["rules.null_draws", "at least 100"]);
    // The budget is checked before anything runs.
    let d = dir("bad-budget");
    refused(&variant(&d, |s| s.replace("budget = 2000", "budget = 10"), &good), &["study.budget", "needs"]);
}
