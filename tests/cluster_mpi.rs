//! The MPI back-end of the execution layer (issue 17, `src/cluster.rs`; built with
//! `--features mpi`, run by `.ci/run` after installing OpenMPI): the 2 × 2 study of
//! `study_sweep.rs` and a four-point Latin-hypercube calibration of calibration/twin-ucs.toml,
//! each under `mpirun -n 3` (rank 0 dispatches, two ranks simulate), give byte for byte the
//! study.csv and calibrated.toml of the same command run locally, with every simulation run
//! once.
#![cfg(feature = "mpi")]

mod common;
use common::{TINY_STUDY_VARY, bpm, fresh_dir, repo, tiny_study};
use std::path::Path;
use std::process::Command;

/// `mpirun -n 3 bpm ARGS --mpi` (oversubscribed: CI has 2 cores; root allowed: CI runs as root).
fn mpirun(args: &[&str]) -> std::process::Output {
    Command::new("mpirun")
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .args(["--oversubscribe", "-n", "3", env!("CARGO_BIN_EXE_bpm")])
        .args(args)
        .arg("--mpi")
        .output()
        .expect("mpirun is installed (.ci/run installs openmpi-bin)")
}

fn same_file(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(x == y, "{} and {} differ:\n{}\n---\n{}", a.display(), b.display(), String::from_utf8_lossy(&x), String::from_utf8_lossy(&y));
}

#[test]
fn a_study_on_three_ranks_writes_the_local_table() {
    let d = fresh_dir("mpi-study");
    let f = tiny_study(&d, TINY_STUDY_VARY);
    let (local, ranks) = (d.join("local"), d.join("ranks"));
    let o = bpm(&["study", f.to_str().unwrap(), "--out", local.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = mpirun(&["study", f.to_str().unwrap(), "--out", ranks.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // One driver (not three copies of the study), two ranks simulating.
    let said = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(said.matches("study sweep:").count() == 1 && said.contains("4 runs (4 simulated now on 2 MPI ranks, 0 from earlier runs)"), "{said}");
    same_file(&local.join("study.csv"), &ranks.join("study.csv"));
    // Run again on the ranks: everything is read from the runs' folders.
    let o = mpirun(&["study", f.to_str().unwrap(), "--out", ranks.to_str().unwrap(), "--quiet"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("(0 simulated now on 2 MPI ranks, 4 from earlier runs)"), "{}", String::from_utf8_lossy(&o.stdout));
    same_file(&local.join("study.csv"), &ranks.join("study.csv"));
}

#[test]
fn a_calibration_on_three_ranks_gives_the_local_result() {
    let d = fresh_dir("mpi-cal");
    let text = std::fs::read_to_string(repo().join("calibration/twin-ucs.toml")).unwrap();
    let head = &text[..text.find("[driver]").unwrap()];
    let text = format!("{head}[driver]\ndoe = {{ design = \"latin_hypercube\", samples = 4 }}\n").replace("\"../scenarios/", &format!("\"{}/scenarios/", repo().display()));
    let f = d.join("twin.toml");
    std::fs::write(&f, text).unwrap();
    let (local, ranks) = (d.join("local"), d.join("ranks"));
    let o = bpm(&["calibrate", f.to_str().unwrap(), "--out", local.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = mpirun(&["calibrate", f.to_str().unwrap(), "--out", ranks.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same_file(&local.join("calibrated.toml"), &ranks.join("calibrated.toml"));
    // Each simulation once, on some rank: the same count as the local run's.
    let lines = |p: &Path| std::fs::read_to_string(p.join("simulations.log")).unwrap().lines().count();
    assert_eq!(lines(&ranks), lines(&local));
    let said = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(said.matches("calibration ").count() == 1 && said.contains(&format!("{} simulations run on 2 MPI ranks, 0 from the cache", lines(&local))), "{said}");
}
