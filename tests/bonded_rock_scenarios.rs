//! End to end: a packed, bonded rock dropped on a plate breaks into clusters that conserve its
//! mass, logs every failure with its energy, and closes the energy balance; rock instancing
//! makes separate, non-overlapping meta-particles.

mod common;
use common::repo;

use std::path::PathBuf;
use std::process::Command;

fn run(scenario: &str, out: &str, extra: &[&str]) -> serde_json::Value {
    let out = common::fresh_dir(out);
    let mut args = vec!["run".to_string(), repo().join(scenario).display().to_string(), "--out".into(), out.display().to_string(), "--quiet".into()];
    args.extend(extra.iter().map(|s| s.to_string()));
    let o = Command::new(env!("CARGO_BIN_EXE_bpm")).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    s["out"] = serde_json::Value::String(out.display().to_string());
    s
}

#[test]
fn dropped_bonded_rock_breaks_and_accounts_for_mass_and_energy() {
    let s = run("scenarios/bonded-drop.toml", "drop", &[]);
    let out = PathBuf::from(s["out"].as_str().unwrap());
    let b = &s["bonds"];
    let created = b["created"].as_u64().unwrap();
    let intact = b["intact"].as_u64().unwrap();
    let failed = b["failed_tension"].as_u64().unwrap() + b["failed_shear"].as_u64().unwrap();
    eprintln!("bonded drop: {b}");
    assert!(created > 300 && failed > 0 && created == intact + failed);
    assert!(b["clusters"].as_u64().unwrap() >= 2, "the rock must break into pieces");
    // Every failure is in the CSV, and their energies add up to the ledger's.
    let csv = std::fs::read_to_string(out.join("bond_failures.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len() as u64, failed);
    let energy: f64 = rows.iter().map(|r| r.split(',').nth(8).unwrap().parse::<f64>().unwrap()).sum();
    let ledger = b["released_energy"].as_f64().unwrap();
    assert!((energy - ledger).abs() <= 1e-9 * ledger, "{energy} vs {ledger}");
    assert!(s["energy"]["relative_residual"].as_f64().unwrap() < 0.05);
    // The ledger's split adds up: dissipation by particle contacts, wall contacts (their
    // per-wall parts too), local damping, bond dashpots, bond failures and breakage; elastic
    // energy by particle contacts, wall contacts and bonds.
    let e = &s["energy"];
    let f = |k: &str| e[k].as_f64().unwrap();
    let by_wall: f64 = e["dissipated_wall_contacts_by_wall"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum();
    assert!((by_wall - f("dissipated_wall_contacts")).abs() <= 1e-12 * f("dissipated"));
    assert!(f("dissipated_wall_contacts") > 0.0, "the rock hits the plate");
    let parts = f("dissipated_particle_contacts") + f("dissipated_wall_contacts") + f("dissipated_local_damping") + f("dissipated_bond_damping") + f("released_bond_failure") + f("released_breakage");
    assert!((parts - f("dissipated")).abs() <= 1e-12 * f("dissipated"), "{parts} vs {}", f("dissipated"));
    let elastic = f("elastic_particle_contacts") + f("elastic_wall_contacts") + f("elastic_bond");
    assert!((elastic - f("elastic")).abs() <= 1e-12 * f("elastic").max(1e-300), "{elastic} vs {}", f("elastic"));
    // clusters.csv: the pieces, whose masses add up to the rock's.
    let cl = std::fs::read_to_string(out.join("clusters.csv")).unwrap();
    let masses: Vec<f64> = cl.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse().unwrap()).collect();
    let pieces = masses.len();
    assert!(pieces >= b["clusters"].as_u64().unwrap() as usize);
    let total: f64 = masses.iter().sum();
    let p = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let n = p.lines().count() - 1;
    let rock_mass: f64 = p
        .lines()
        .skip(1)
        .map(|l| {
            let r: f64 = l.split(',').nth(4).unwrap().parse().unwrap();
            2650.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
        })
        .sum();
    assert!((total - rock_mass).abs() < 1e-9 * rock_mass, "{total} vs {rock_mass} over {n} spheres");
    // The bonds file has every bond as a line with its state.
    let last = std::fs::read_to_string(out.join("bonds.pvd")).unwrap();
    assert!(last.contains("bonds_00015.vtu"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn rock_instances_are_separate_clusters() {
    // The batch scenario, cut to a few steps: only the set-up is checked here.
    let text = std::fs::read_to_string(repo().join("scenarios/rock-batch.toml")).unwrap();
    let short = text.replace("duration = 0.01 ", "duration = 0.00001 ").replace("../rocks/", &format!("{}/rocks/", repo().display()));
    assert_ne!(short, text);
    let file = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bpm-rock-batch.toml");
    std::fs::write(&file, short).unwrap();
    let s = run(file.to_str().unwrap(), "batch", &[]);
    let _ = std::fs::remove_file(&file);
    assert_eq!(s["bonds"]["clusters"], 20);
    let out = PathBuf::from(s["out"].as_str().unwrap());
    let csv = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let mut per_cluster = std::collections::BTreeMap::new();
    for line in csv.lines().skip(1) {
        let c: i64 = line.rsplit(',').next().unwrap().parse().unwrap();
        *per_cluster.entry(c).or_insert(0) += 1;
    }
    let sizes: Vec<i32> = per_cluster.values().copied().collect();
    let a = std::fs::read_to_string(repo().join("rocks/packed/rock-7mm-a/packing.csv")).unwrap().lines().count() as i32 - 1;
    let b = std::fs::read_to_string(repo().join("rocks/packed/rock-7mm-b/packing.csv")).unwrap().lines().count() as i32 - 1;
    assert_eq!(sizes.len(), 20);
    assert_eq!(sizes.iter().filter(|&&n| n == a).count(), 10);
    assert_eq!(sizes.iter().filter(|&&n| n == b).count(), 10);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bonded_run_resumes_to_the_identical_state() {
    resumes_identically("parallel", |t| t);
}

#[test]
fn flat_jointed_run_resumes_to_the_identical_state() {
    // The same rock joined by flat joints (10 % slit): element failures, friction and the
    // interfaces' state all come back from the checkpoint.
    resumes_identically("flat-joint", |t| {
        let t = t.replace("shear_strength = 24.0e6        # Pa", "shear_strength = 24.0e6\nmodel = \"flat_joint\"\nelements_angular = 4\nslit_fraction = 0.1");
        assert!(t.contains("flat_joint"));
        t
    });
}

fn resumes_identically(tag: &str, edit: impl Fn(String) -> String) {
    let text = std::fs::read_to_string(repo().join("scenarios/bonded-drop.toml")).unwrap();
    let text = edit(text.replace("../rocks/", &format!("{}/rocks/", repo().display())).replace("vtk_interval = 0.0002", "vtk_interval = 0.0002\ncheckpoint_interval = 0.0005"));
    let file = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bpm-drop-resume-{tag}.toml"));
    std::fs::write(&file, &text).unwrap();
    let base = common::fresh_dir(&format!("drop-resume-out-{tag}"));
    let bpm = |out: &str, extra: &[&str]| {
        let mut args = vec!["run".to_string(), file.display().to_string(), "--out".into(), base.join(out).display().to_string(), "--quiet".into()];
        args.extend(extra.iter().map(|s| s.to_string()));
        Command::new(env!("CARGO_BIN_EXE_bpm")).args(&args).output().unwrap()
    };
    assert!(bpm("full", &[]).status.success());
    // The rock hits the plate after ~0.1 ms; halt well into the breakage (step 12 000 ≈ 2 ms).
    assert!(!bpm("part", &["--halt-at-step", "12000"]).status.success());
    let r = bpm("part", &["--resume", "--threads", "1"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for f in ["particles.csv", "bond_failures.csv", "clusters.csv", "timeseries.csv"] {
        let a = std::fs::read_to_string(base.join("full").join(f)).unwrap();
        let b = std::fs::read_to_string(base.join("part").join(f)).unwrap();
        assert_eq!(a, b, "{f} differs after resume");
    }
    let failures = std::fs::read_to_string(base.join("full/bond_failures.csv")).unwrap().lines().count() - 1;
    assert!(failures > 0);

    // A finished run extended with --resume --until: the first part ends at 1.3 ms (off the
    // output interval, so its end row is one a straight run does not have), keeps its end
    // state's checkpoint, and the extension reaches the straight run's state bit for bit.
    let short = bpm("extended", &["--until", "0.0013"]);
    assert!(short.status.success(), "{}", String::from_utf8_lossy(&short.stderr));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(base.join("extended/summary.json")).unwrap()).unwrap();
    assert!((summary["simulated_time"].as_f64().unwrap() - 0.0013).abs() < 1e-6, "{}", summary["simulated_time"]);
    assert_eq!(summary["until"].as_f64(), Some(0.0013));
    assert!(base.join("extended/checkpoint.json").exists(), "the end state's checkpoint is kept");
    let end_row = std::fs::read_to_string(base.join("extended/timeseries.csv")).unwrap().lines().last().unwrap().split(',').next().unwrap().to_string();
    let straight = std::fs::read_to_string(base.join("full/timeseries.csv")).unwrap();
    assert!(!straight.lines().any(|l| l.starts_with(&format!("{end_row},"))), "the first part's end row (t = {end_row} s) is one the straight run does not have");
    let back = bpm("extended", &["--resume", "--until", "0.001"]);
    let err = String::from_utf8_lossy(&back.stderr);
    assert!(!back.status.success() && err.contains("--until") && err.contains("nothing to run"), "{err}");
    assert!(base.join("extended/summary.json").exists(), "a refused resume leaves the finished run as it was");
    let on = bpm("extended", &["--resume", "--threads", "1"]);
    assert!(on.status.success(), "{}", String::from_utf8_lossy(&on.stderr));
    for f in ["particles.csv", "bond_failures.csv", "clusters.csv", "timeseries.csv", "walls.csv"] {
        let a = std::fs::read_to_string(base.join("full").join(f)).unwrap();
        let b = std::fs::read_to_string(base.join("extended").join(f)).unwrap();
        assert_eq!(a, b, "{f} differs after extending the run");
    }
    let _ = std::fs::remove_dir_all(&base);
    let _ = std::fs::remove_file(&file);
}
