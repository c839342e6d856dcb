//! `bpm discrepancy` on the DEM (issue 12): a tiny twin (analysis/discrepancy/tiny-dem: the
//! small UCS cylinder at five platen speeds) hides a power law of rate (n = 0.2) on packings
//! the study never sees, at a smaller time step, with 2 % noise and a nuisance shift of the
//! base; the workflow must name rate_strength, its held-out gap (0.05 m/s, below the fitted
//! range) must shrink by ≥ 80 % against the noise-free truth, and the reported 90 % interval
//! of the coefficient must hold the library equivalent of the hidden law and exclude zero (the
//! estimate within 15 % of it). About three minutes on two cores.
//!
//! It hid n = 0.12 until the bonds' normal increment became the change of the centre distance
//! (2026-12-18): with the corrected bonds the cylinder's own strength rises more with platen
//! speed, and 0.12 then scored T = 10.4 against the library's rate law (Holm p = 0.016 > α),
//! a test of detection power rather than of naming; n = 0.2 scores T = 56.

mod common;
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn json(p: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn tiny_dem_twin_with_a_hidden_rate_law_is_named_and_its_gap_shrinks() {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let study = repo.join("analysis/discrepancy/tiny-dem/study.toml");
    let d = common::fresh_dir("disc-dem");
    let cache = d.join("cache");
    let start = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_bpm"))
        .args(["discrepancy", "twin", study.to_str().unwrap(), "--hide", "rate_strength=0.2", "--seed", "1", "--out", d.join("twin").to_str().unwrap(), "--cache", cache.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(env!("CARGO_BIN_EXE_bpm"))
        .args([
            "discrepancy",
            "run",
            study.to_str().unwrap(),
            "--data",
            d.join("twin/measured.csv").to_str().unwrap(),
            "--out",
            d.join("run").to_str().unwrap(),
            "--cache",
            cache.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json(&d.join("run/summary.json"));
    let truth = json(&d.join("twin/truth.json"));
    eprintln!("{} {} — {} ({:.0} s)", s["verdict"], s["effects"], s["sentence"], start.elapsed().as_secs_f64());
    assert_eq!(s["verdict"], "named");
    assert_eq!(s["effects"], serde_json::json!(["rate_strength"]));
    // The coefficient against the library equivalent of the hidden power law.
    let got = s["parameters"]["rate_strength.coefficient"]["value"].as_f64().unwrap();
    let hidden = truth["hidden"][0]["headline_equivalent"].as_f64().unwrap();
    let iv: Vec<f64> = s["parameters"]["rate_strength.coefficient"]["interval90"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    eprintln!("C = {got:.4} [{:.4}, {:.4}] vs hidden equivalent {hidden:.4} ({:+.1} %)", iv[0], iv[1], 100.0 * (got / hidden - 1.0));
    // The reported 90 % interval holds the hidden value and excludes zero (the effect is
    // resolved), and the estimate is within the 15 % (measured −3.5 %).
    assert!(iv[0] <= hidden && hidden <= iv[1], "hidden {hidden} outside the 90 % interval {iv:?}");
    assert!(iv[0] > 0.0);
    assert!((got / hidden - 1.0).abs() < 0.15);
    // Held-out excess misfit against the noise-free truth.
    let rows = truth["data"].as_array().unwrap();
    let (mut b, mut a, mut n) = (0.0, 0.0, 0.0);
    for h in s["heldout"]["data"].as_array().unwrap() {
        let t = rows.iter().find(|r| r["row"] == h["row"]).unwrap()["truth"].as_f64().unwrap().ln();
        let sd = h["sd"].as_f64().unwrap();
        b += ((t - h["before"].as_f64().unwrap()) / sd).powi(2);
        a += ((t - h["after"].as_f64().unwrap()) / sd).powi(2);
        n += 1.0;
    }
    let g = |c: f64| (c / n - 1.0).max(0.0).sqrt();
    eprintln!("held-out excess misfit vs truth: {:.3} → {:.3}", g(b), g(a));
    assert!(g(b) > 0.0);
    assert!(1.0 - g(a) / g(b) >= 0.8);
    for f in ["report.md", "effects.toml", "residuals.csv", "design.csv", "residuals_platen_speed.png"] {
        assert!(d.join("run").join(f).exists(), "{f} missing");
    }
    // effects.toml is a [bond] table a scenario includes, with the named rate law.
    let e: toml::Table = std::fs::read_to_string(d.join("run/effects.toml")).unwrap().parse().unwrap();
    assert!(e["bond"]["rate_strength"]["coefficient"].as_float().is_some());
}
