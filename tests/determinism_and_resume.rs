//! Reproducibility: the same scenario and seed give identical results (for 1 and 2 threads),
//! and a run killed midway resumes from its checkpoint to the same final state as an
//! uninterrupted run.

mod common;
use common::bpm;

use std::path::{Path, PathBuf};

const SCENARIO: &str = r#"
[simulation]
name = "determinism"
seed = 99
duration = 0.02
time_step = 5e-6

[output]
interval = 0.001
vtk_interval = 0.01
checkpoint_interval = 0.004

[[material]]
name = "rock"
density = 2650.0
youngs_modulus = 5.0e7
poisson_ratio = 0.25

[[interaction]]
model = "hertz_mindlin"
materials = ["rock", "rock"]
restitution = 0.5
friction = 0.5
rolling_friction = 0.02

[[wall]]
kind = "box"
min = [0.0, 0.0, 0.0]
max = [0.015, 0.015, 0.05]
material = "rock"

[[wall]]
kind = "mesh"
file = "ramp.stl"
unit = "mm"
closed = false
material = "rock"

[[insert]]
material = "rock"
count = 300
region = { min = [0.0, 0.0, 0.004], max = [0.015, 0.015, 0.02] }
radius_min = 0.0006
radius_max = 0.0009
velocity = [0.0, 0.0, -0.2]

[[inlet]]
material = "rock"
rate = 5000.0
count = 60
region = { min = [0.0, 0.0, 0.025], max = [0.015, 0.015, 0.03] }
radius = 0.0007
"#;

fn dir(name: &str) -> PathBuf {
    let d = common::fresh_dir(name);
    // A tilted open plate (mm) inside the box, as a mesh wall.
    let mut m = bpm::geometry::TriMesh::grid_rectangle(1.0, 14.0, 1.0, 14.0, 0.0, 6, 6);
    for v in &mut m.vertices {
        v.z = 1.0 + 0.2 * v.x;
    }
    m.write_stl(&d.join("ramp.stl"), 1.0).unwrap();
    std::fs::write(d.join("scenario.toml"), SCENARIO).unwrap();
    d
}

fn run(d: &Path, out: &str, extra: &[&str]) -> std::process::Output {
    let scenario = d.join("scenario.toml");
    let out = d.join(out);
    let mut args = vec!["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    bpm(&args)
}

fn read(p: PathBuf) -> String {
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// summary.json without the fields that measure the machine rather than the physics.
fn physics_summary(p: PathBuf) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&read(p)).unwrap();
    for k in ["wall_time_s", "particle_steps_per_s", "peak_memory_bytes", "threads", "resumed_from_step", "neighbour_list_builds"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

#[test]
fn same_seed_same_result_for_any_thread_count() {
    let d = dir("determinism");
    for (out, threads) in [("a", "2"), ("b", "2"), ("c", "1")] {
        let o = run(&d, out, &["--threads", threads]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let a = read(d.join("a/particles.csv"));
    assert!(a.lines().count() > 300, "particles were written");
    assert_eq!(a, read(d.join("b/particles.csv")), "two runs with the same seed differ");
    assert_eq!(a, read(d.join("c/particles.csv")), "1 and 2 threads differ");
    assert_eq!(read(d.join("a/timeseries.csv")), read(d.join("c/timeseries.csv")));
    assert_eq!(physics_summary(d.join("a/summary.json")), physics_summary(d.join("b/summary.json")));
    let s: serde_json::Value = serde_json::from_str(&read(d.join("a/summary.json"))).unwrap();
    assert_eq!(s["particles"], 360, "inlet spheres all created");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn killed_run_resumes_to_the_identical_final_state() {
    let d = dir("resume");
    let full = run(&d, "full", &[]);
    assert!(full.status.success(), "{}", String::from_utf8_lossy(&full.stderr));
    // 4000 steps in all; checkpoints every 800; stop at 2000 (after the one at 1600).
    let halted = run(&d, "part", &["--halt-at-step", "2000"]);
    assert!(!halted.status.success());
    assert!(!d.join("part/summary.json").exists(), "an interrupted run must not look complete");
    assert!(d.join("part/INCOMPLETE").exists());
    assert!(d.join("part/checkpoint.json").exists());
    let resumed = run(&d, "part", &["--resume", "--threads", "1"]);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    assert!(!d.join("part/INCOMPLETE").exists());
    assert_eq!(read(d.join("full/particles.csv")), read(d.join("part/particles.csv")), "resumed final state differs");
    assert_eq!(read(d.join("full/timeseries.csv")), read(d.join("part/timeseries.csv")));
    assert_eq!(read(d.join("full/walls.csv")), read(d.join("part/walls.csv")));
    assert_eq!(physics_summary(d.join("full/summary.json")), physics_summary(d.join("part/summary.json")));
    let s: serde_json::Value = serde_json::from_str(&read(d.join("part/summary.json"))).unwrap();
    assert_eq!(s["resumed_from_step"], 1600);
    let _ = std::fs::remove_dir_all(&d);
}
