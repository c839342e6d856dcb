//! UCS test machine (DESIGN §4.5): σc = F/(πD²/4) on the measured peak; an elastic
//! (unbreakable) specimen's modulus does not depend on the loading rate and scales with k̄n
//! (the unbonded contact springs are 50 × softer than a bond, so E ≈ k̄n·f(packing)); a
//! bonded cylinder's Poisson ratio lies in the physical range.

mod common;
use common::repo;

use std::process::Command;

/// The shipped small cylinder with edits (`from`, `to`) applied to its text.
fn run(name: &str, edits: &[(&str, String)]) -> serde_json::Value {
    let d = common::fresh_dir(&format!("ucs-{name}"));
    let mut text = std::fs::read_to_string(repo().join("scenarios/ucs-small.toml")).unwrap().replace("../rocks", &repo().join("rocks").display().to_string()).replace("vtk_interval = 0.0002\n", "");
    for (from, to) in edits {
        assert!(text.contains(from), "{from} not in the scenario");
        text = text.replace(from, to);
    }
    let scn = d.join("scenario.toml");
    std::fs::write(&scn, text).unwrap();
    let out = d.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_bpm")).args(["run", scn.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "1"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&d);
    s["ucs"].clone()
}

/// Unbreakable bonds, stopped at 0.2 % platen strain.
fn elastic(name: &str, kn: f64, speed: f64) -> serde_json::Value {
    run(
        name,
        &[
            ("normal_stiffness = 1.67e13", format!("normal_stiffness = {kn:e}")),
            ("shear_stiffness = 6.70e12", format!("shear_stiffness = {:e}", 0.4012 * kn)),
            ("tensile_strength = 18.0e6", "tensile_strength = 1e15".into()),
            ("shear_strength = 54.0e6", "shear_strength = 1e15".into()),
            ("platen_speed = 0.1\n", format!("platen_speed = {speed}\nmax_strain = 0.002\nrecovery_window = 0.0005\n")),
        ],
    )
}

fn modulus(s: &serde_json::Value) -> f64 {
    s["youngs_modulus_pa"].as_f64().expect("a modulus")
}

#[test]
fn elastic_modulus_is_rate_independent_and_scales_with_bond_stiffness() {
    let base = elastic("base", 1.67e13, 0.1);
    let slow = elastic("slow", 1.67e13, 0.05);
    let stiff = elastic("stiff", 3.34e13, 0.1);
    let (e, es, e2) = (modulus(&base), modulus(&slow), modulus(&stiff));
    eprintln!("E: {e:.4e} Pa at 0.1 m/s, {es:.4e} at 0.05 m/s, {e2:.4e} with 2 k̄n; ν {}", base["poisson_ratio"]);
    assert_eq!(base["bond_failures"].as_u64(), Some(0));
    assert!(base["end"].as_str().unwrap().contains("without failure"));
    assert!((es / e - 1.0).abs() < 0.02, "E changed by {:+.2} % at half the speed", 100.0 * (es / e - 1.0));
    assert!((e2 / e / 2.0 - 1.0).abs() < 0.05, "2 k̄n gave E × {:.4}", e2 / e);
    // The platen strain includes the platen contacts: a softer apparent modulus.
    assert!(base["youngs_modulus_platen_pa"].as_f64().unwrap() < e);
}

#[test]
fn bonded_cylinder_fails_with_a_physical_poisson_ratio() {
    let s = run("bonded", &[]);
    eprintln!("{}", serde_json::to_string_pretty(&s).unwrap());
    let (f, d, sc) = (s["peak_force_n"].as_f64().unwrap(), s["diameter_m"].as_f64().unwrap(), s["ucs_pa"].as_f64().unwrap());
    assert!((sc - f / (0.25 * std::f64::consts::PI * d * d)).abs() < 1e-9 * sc);
    assert!(s["end"].as_str().unwrap().contains("fell below"), "{}", s["end"]);
    let nu = s["poisson_ratio"].as_f64().unwrap();
    assert!(nu > 0.0 && nu < 0.5, "ν = {nu}");
    assert!(s["platen_force_imbalance_at_peak"].as_f64().unwrap() < 0.02);
    assert!(s["kinetic_over_work_at_peak"].as_f64().unwrap() < 0.01);
}
