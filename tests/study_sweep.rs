//! `bpm study` (issue 17 part 1): a 2 × 2 factorial sweep of a tiny scenario writes the table
//! it should (the first key fastest; spheres falling freely, so the gravitational energy
//! scales exactly with the density at the same positions and time step), resumes after being killed without
//! rerunning what finished, and refuses bad studies with the key named.

mod common;
use common::{TINY_STUDY_VARY as VARY, bpm, fresh_dir, tiny_study as study};
use std::path::Path;

fn table(out: &Path) -> Vec<Vec<String>> {
    let mut rd = csv::Reader::from_path(out.join("study.csv")).unwrap();
    let mut rows = vec![rd.headers().unwrap().iter().map(str::to_string).collect()];
    rows.extend(rd.records().map(|r| r.unwrap().iter().map(str::to_string).collect()));
    rows
}

#[test]
fn a_factorial_sweep_tabulates_resumes_and_scales() {
    let d = fresh_dir("study");
    let f = study(&d, VARY);
    let (full, part) = (d.join("full"), d.join("part"));
    let o = bpm(&["study", f.to_str().unwrap(), "--out", full.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = table(&full);
    assert_eq!(t[0][..5], ["scenario", "insert.0.count", "material.rock.density", "particles", "energy.gravitational"]);
    assert_eq!(t.len(), 5, "four runs");
    let col = |r: usize, c: usize| t[r][c].parse::<f64>().unwrap();
    // The first key varies fastest; each run has the spheres it asked for.
    for (r, (n, rho)) in [(10.0, 2000.0), (20.0, 2000.0), (10.0, 3000.0), (20.0, 3000.0)].iter().enumerate() {
        assert_eq!((col(r + 1, 1), col(r + 1, 2)), (*n, *rho));
        assert_eq!(col(r + 1, 3), *n);
    }
    // The same seed places the spheres alike and they fall alike: E_grav ∝ ρ.
    for n in 0..2 {
        let ratio = col(n + 3, 4) / col(n + 1, 4);
        assert!((ratio - 1.5).abs() < 1e-9, "E_grav(3000)/E_grav(2000) = {ratio}");
    }
    // Each figure against each key: the first key's plot, then one per other key.
    for png in ["particles.png", "energy_gravitational.png", "particles_vs_material_rock_density.png", "energy_gravitational_vs_material_rock_density.png"] {
        assert!(full.join(png).is_file(), "{png}");
    }

    // Killed after two runs, then resumed: only the other two are simulated, same table.
    let halted = bpm(&["study", f.to_str().unwrap(), "--out", part.to_str().unwrap(), "--quiet", "--halt-after-runs", "2"]);
    assert!(!halted.status.success());
    assert!(!part.join("study.csv").exists(), "a halted study must not leave a table");
    let resumed = bpm(&["study", f.to_str().unwrap(), "--out", part.to_str().unwrap(), "--quiet"]);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    let said = String::from_utf8_lossy(&resumed.stdout);
    assert!(said.contains("2 simulated now, 2 from earlier runs"), "{said}");
    assert_eq!(table(&part), t);
    // Once more: nothing to simulate.
    let again = bpm(&["study", f.to_str().unwrap(), "--out", part.to_str().unwrap(), "--quiet"]);
    assert!(String::from_utf8_lossy(&again.stdout).contains("0 simulated now, 4 from earlier runs"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_latin_hypercube_stays_in_its_bounds() {
    let d = fresh_dir("study-lhs");
    let f = study(&d, "[[vary]]\nkey = \"material.rock.density\"\nlower = 2000.0\nupper = 3000.0\n\n[design]\nkind = \"latin_hypercube\"\nsamples = 3\nseed = 2\n");
    let out = d.join("out");
    let o = bpm(&["study", f.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = table(&out);
    let mut rho: Vec<f64> = t[1..].iter().map(|r| r[1].parse().unwrap()).collect();
    rho.sort_by(f64::total_cmp);
    assert_eq!(rho.len(), 3);
    // One sample in each third of the range.
    for (k, v) in rho.iter().enumerate() {
        assert!(*v >= 2000.0 + 1000.0 * k as f64 / 3.0 && *v <= 2000.0 + 1000.0 * (k + 1) as f64 / 3.0, "{rho:?}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_studies_name_the_key() {
    let d = fresh_dir("study-bad");
    for (body, key) in [
        (VARY.replace("material.rock.density", "material.rock.densty"), "vary[1].key"),
        (VARY.replace("levels = [10, 20]", "levels = []"), "vary[0].levels"),
        (
            format!(
                "{}\n[design]\nkind = \"latin_hypercube\"\nsamples = 0\n",
                VARY.replace("levels = [10, 20]", "lower = 10.0\nupper = 20.0").replace("levels = [2000.0, 3000.0]", "lower = 2000.0\nupper = 3000.0")
            ),
            "design.samples",
        ),
        (VARY.replace("levels = [2000.0, 3000.0]", "levels = [2000.0, -1.0]"), "density"),
    ] {
        let f = study(&d, &body);
        let o = bpm(&["study", f.to_str().unwrap(), "--out", d.join("o").to_str().unwrap(), "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(key), "{key}: {err}");
    }
    // A figure no summary has: named after the runs (which stay cached).
    let f = study(&d, VARY);
    std::fs::write(&f, std::fs::read_to_string(&f).unwrap().replace("\"particles\"", "\"particle\"")).unwrap();
    let o = bpm(&["study", f.to_str().unwrap(), "--out", d.join("o").to_str().unwrap(), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("study.figures[0]"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// The shipped example: b90-quick over 3 CSS × 3 speeds, every run's scenario valid.
#[test]
fn the_shipped_b90_study_loads_nine_runs() {
    let s = bpm::study::load(&common::repo().join("analysis/studies/b90-css-speed.toml")).unwrap();
    assert_eq!(s.runs.len(), 9);
    assert_eq!(s.keys, ["crusher.css", "crusher.eccentric_speed_hz"]);
    assert_eq!((s.runs[1].values.clone(), s.runs[3].values.clone()), (vec![2.2, 10.0], vec![1.8, 15.0]));
    assert!(s.runs.iter().all(|r| r.text().contains("[crusher]")));
}

/// `--emit-slurm`: a job array over the runs not yet finished, each task one run into the same
/// cache; run here task by task as Slurm would (SLURM_ARRAY_TASK_ID), then `bpm study
/// --collect` writes the same table as a local study, simulating nothing more — and refuses,
/// naming them, while runs are missing.
#[test]
fn the_slurm_array_runs_each_unfinished_run_once() {
    let d = fresh_dir("study-slurm");
    let f = study(&d, VARY);
    let (local, cluster) = (d.join("local"), d.join("cluster"));
    assert!(bpm(&["study", f.to_str().unwrap(), "--out", local.to_str().unwrap(), "--quiet"]).status.success());
    // One run finished before the array is written.
    assert!(!bpm(&["study", f.to_str().unwrap(), "--out", cluster.to_str().unwrap(), "--quiet", "--halt-after-runs", "1"]).status.success());
    let o = bpm(&["study", f.to_str().unwrap(), "--out", cluster.to_str().unwrap(), "--emit-slurm"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = cluster.join("slurm/study.sbatch");
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=0-2"), "{text}");
    let runs: Vec<String> = std::fs::read_to_string(cluster.join("slurm/runs.txt")).unwrap().lines().map(str::to_string).collect();
    assert_eq!(runs, ["1", "2", "3"], "each unfinished run once");
    let check = std::process::Command::new("bash").args(["-n", script.to_str().unwrap()]).output().unwrap();
    assert!(check.status.success(), "not valid bash: {}", String::from_utf8_lossy(&check.stderr));
    // Before the array has run, --collect names what is missing and writes no table.
    let early = bpm(&["study", f.to_str().unwrap(), "--out", cluster.to_str().unwrap(), "--quiet", "--collect"]);
    let err = String::from_utf8_lossy(&early.stderr);
    assert!(!early.status.success() && err.contains("3 of 4 runs have not finished") && err.contains("1 (insert.0.count = 20"), "{err}");
    assert!(!cluster.join("study.csv").exists());
    // The script can go to a folder of its own (`--emit-slurm DIR`): the same runs.
    let elsewhere = d.join("array");
    assert!(bpm(&["study", f.to_str().unwrap(), "--out", cluster.to_str().unwrap(), "--emit-slurm", elsewhere.to_str().unwrap()]).status.success());
    assert_eq!(std::fs::read_to_string(elsewhere.join("runs.txt")).unwrap(), "1\n2\n3\n");
    for task in 0..3 {
        let o = std::process::Command::new("bash").arg(&script).env("SLURM_ARRAY_TASK_ID", task.to_string()).output().unwrap();
        assert!(o.status.success(), "task {task}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let collect = bpm(&["study", f.to_str().unwrap(), "--out", cluster.to_str().unwrap(), "--quiet", "--collect"]);
    assert!(String::from_utf8_lossy(&collect.stdout).contains("0 simulated now, 4 from earlier runs"), "{}", String::from_utf8_lossy(&collect.stderr));
    assert_eq!(table(&cluster), table(&local));
    // Nothing left: no script.
    let o = bpm(&["study", f.to_str().unwrap(), "--out", cluster.to_str().unwrap(), "--emit-slurm"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("every run has finished") && !script.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// A build without the `mpi` feature refuses `--mpi` and says how to get it.
#[cfg(not(feature = "mpi"))]
#[test]
fn mpi_without_the_feature_is_refused_with_the_fix_named() {
    let d = fresh_dir("study-no-mpi");
    let f = study(&d, VARY);
    let o = bpm(&["study", f.to_str().unwrap(), "--out", d.join("out").to_str().unwrap(), "--quiet", "--mpi"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--features mpi") && err.contains("mpirun"), "{err}");
    assert!(!d.join("out").exists(), "nothing written");
}
