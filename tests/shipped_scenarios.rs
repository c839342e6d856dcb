//! Every shipped scenario is valid (`bpm check`), so a scenario edited for one issue cannot
//! silently break; the crusher scenarios' feed report holds their stated F80 and the fraction
//! spheres below the CSS.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn every_shipped_scenario_passes_check() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut checked = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let o = Command::new(env!("CARGO_BIN_EXE_bpm")).args(["check", p.to_str().unwrap()]).output().unwrap();
        assert!(o.status.success(), "{}: {}", p.display(), String::from_utf8_lossy(&o.stderr));
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} scenarios found");
}

#[test]
fn b90_scenarios_have_the_lab_feed() {
    // Seed 004 table 2: F80 7.697 mm; the feed report rounds to 0.01 mm.
    for name in ["b90-10hz", "b90-20hz"] {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml"));
        let o = Command::new(env!("CARGO_BIN_EXE_bpm")).args(["check", p.to_str().unwrap()]).output().unwrap();
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(o.status.success() && out.contains("F80 7.70 mm"), "{name}: {out}");
        assert!(out.contains("mass correction: density"), "{name}: {out}");
        let per_rock: f64 = out.split("fraction spheres: ").nth(1).unwrap().split(" per rock").next().unwrap().parse().unwrap();
        assert!(per_rock > 250.0, "{name}: {per_rock} spheres per rock");
    }
}

/// The replacement-model B90 cases run on the BPM cases' footing (issue 14 item 6): the same
/// batch of rocks by count and mass, and the same F80.
#[test]
fn b90_replacement_cases_share_the_bpm_feed() {
    let feed = |name: &str| -> (String, f64) {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml"));
        let o = Command::new(env!("CARGO_BIN_EXE_bpm")).args(["check", p.to_str().unwrap()]).output().unwrap();
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(o.status.success(), "{name}: {out}");
        let line = out.lines().find(|l| l.starts_with("feed: ")).unwrap_or_else(|| panic!("{name}: no feed line in {out}")).to_string();
        let mass: f64 = line.split(" rocks, ").nth(1).unwrap().split(" kg").next().unwrap().parse().unwrap();
        (line, mass)
    };
    for hz in ["10", "20"] {
        let (bpm_line, bpm_mass) = feed(&format!("b90-{hz}hz"));
        for model in ["tavares", "ab-t10"] {
            let (line, mass) = feed(&format!("b90-{hz}hz-{model}"));
            assert!((mass - bpm_mass).abs() < 1e-3 * bpm_mass, "{model} {hz} Hz: {line} vs {bpm_line}");
            assert!(line.starts_with("feed: 17 rocks") && line.contains("F80 7.70 mm"), "{line}");
        }
    }
    // The main job and its batch form, each with its replacement siblings: 16 rocks, one mass.
    for job in ["b90-quick", "b90-batch"] {
        let (bpm_line, bpm_mass) = feed(job);
        assert!(bpm_line.starts_with("feed: 16 rocks"), "{bpm_line}");
        for model in ["tavares", "ab-t10"] {
            let (line, mass) = feed(&format!("{job}-{model}"));
            assert!((mass - bpm_mass).abs() < 1e-3 * bpm_mass && line.starts_with("feed: 16 rocks"), "{job}-{model}: {line} vs {bpm_line}");
        }
    }
}

/// Every shipped calibration, discrepancy study and sweep loads (their scenarios, keys and
/// bounds are checked at load), so an edit of a scenario cannot silently break one.
#[test]
fn every_shipped_calibration_study_and_sweep_loads() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let tomls = |dir: &str| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(root.join(dir)).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
        v.sort();
        v
    };
    let calibrations = tomls("calibration");
    assert!(calibrations.len() >= 5);
    for p in &calibrations {
        bpm::calibrate::load(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
    let studies: Vec<PathBuf> = std::fs::read_dir(root.join("analysis/discrepancy")).unwrap().map(|e| e.unwrap().path().join("study.toml")).filter(|p| p.is_file()).collect();
    assert!(studies.len() >= 4);
    for p in &studies {
        bpm::discrepancy::study::load(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
    for p in tomls("analysis/studies") {
        bpm::study::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
}
