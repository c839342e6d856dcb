//! Triaxial test machine (src/lab/triaxial.rs) and the strength envelope (src/lab/envelope.rs):
//! the membrane puts exactly σ3 on the curved surface and nothing on the core; with σ3 = 0 the
//! test is the UCS test to the bit; under confinement the specimen is first compressed
//! isotropically (lateral strain ≈ axial strain) and then carries more than σc + σ3; the
//! membrane's work closes the energy balance; a killed run resumes to the same curve; and
//! `bpm envelope` fits what its runs found.

mod common;
use common::{bpm, repo};

use bpm::Vec3;
use bpm::lab::triaxial::Membrane;
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    common::fresh_dir(&format!("triaxial-{name}"))
}

/// scenarios/ucs-small.toml (parallel bonds, 279 spheres) with its [ucs] table turned into
/// `table`, written into `d`.
fn scenario(d: &Path, name: &str, table: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("scenarios/ucs-small.toml")).unwrap().replace("../rocks", &repo().join("rocks").display().to_string()).replace("vtk_interval = 0.0002\n", "");
    let ucs = "[ucs]\nlength_unit = \"mm\"\ndiameter = 4.0\nheight = 8.0\nplaten_material = \"steel\"\nplaten_speed = 0.1\nstop_fraction = 0.7\n";
    assert!(text.contains(ucs), "the [ucs] table of ucs-small.toml changed");
    let file = d.join(format!("{name}.toml"));
    std::fs::write(&file, text.replace(ucs, table)).unwrap();
    file
}

fn triaxial_table(s3: f64, extra: &str) -> String {
    format!("[triaxial]\nlength_unit = \"mm\"\ndiameter = 4.0\nheight = 8.0\nplaten_material = \"steel\"\nplaten_speed = 0.1\nstop_fraction = 0.7\nconfining_stress = {s3:e}\n{extra}")
}

fn run(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "1"];
    args.extend_from_slice(extra);
    bpm(&args)
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn column(csv: &Path, name: &str) -> Vec<f64> {
    let mut rd = csv::Reader::from_path(csv).unwrap();
    let k = rd.headers().unwrap().iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    rd.records().map(|r| r.unwrap()[k].parse().unwrap()).collect()
}

/// A cylinder of radius R built from rings of spheres (radius r) whose outer edges lie on R,
/// with a core of smaller rings inside: the membrane must load only the outer rings, with
/// Σ|F| = p·2πR·H and no net force (the rings are symmetric).
#[test]
fn membrane_puts_the_pressure_on_the_surface_spheres_only() {
    let (big_r, r, layers, per_ring) = (2.0e-3, 0.2e-3, 10usize, 24usize);
    let h = 2.0 * r * layers as f64;
    let mut spheres = Vec::new();
    for l in 0..layers {
        let z = r + 2.0 * r * l as f64;
        for (ring_r, n) in [(big_r - r, per_ring), (big_r - 3.0 * r, per_ring / 2), (0.5 * r, 3)] {
            for k in 0..n {
                let a = std::f64::consts::TAU * (k as f64 + 0.1 + 0.25 * (l % 2) as f64) / n as f64;
                spheres.push((Vec3::new(ring_r * a.cos(), ring_r * a.sin(), z), Vec3::zeros(), r));
            }
        }
    }
    let mut scene = common::scene(&spheres, vec![], common::hertz_table(5e7, 0.5, 0.0), common::settings(1e-7, Vec3::zeros()));
    // Cells of about 2 sphere diameters: 16 sectors × 5 layers, each holding outer spheres.
    let m = Membrane::new((0.0, 0.0), 2.0 * big_r, h, 4.0 * r, r);
    assert_eq!((m.sectors, m.layers), (16, 5));
    let p = 10.0e6;
    let load = m.apply(&mut scene, p, 0.0, h);
    assert_eq!(load.coverage, 1.0);
    let area = std::f64::consts::TAU * big_r * h;
    assert!((load.area / area - 1.0).abs() < 1e-12, "area {} against 2πRH = {area}", load.area);
    let (mut sum, mut net) = (0.0, Vec3::zeros());
    for (k, f) in scene.applied_loads.iter().enumerate() {
        let x = scene.particles.pos[k];
        let rho = x.x.hypot(x.y);
        if rho + r < big_r - 1e-12 {
            assert_eq!(*f, Vec3::zeros(), "sphere {k} inside the surface was loaded");
        } else {
            // Inward and radial.
            assert!(f.z == 0.0 && f.dot(&Vec3::new(x.x, x.y, 0.0)) < 0.0);
            assert!((f.norm() * rho - (f.x * x.x + f.y * x.y).abs()).abs() < 1e-9 * f.norm() * rho);
        }
        sum += f.norm();
        net += f;
    }
    assert!((sum / (p * area) - 1.0).abs() < 1e-12, "Σ|F| = {sum} against p·2πRH = {}", p * area);
    assert!(net.norm() < 1e-9 * sum, "net force {net:?}");
    // No pressure: no loads at all.
    m.apply(&mut scene, 0.0, 0.0, h);
    assert!(scene.applied_loads.is_empty());
}

/// σ3 = 0: the membrane carries nothing and the test is the UCS test, bit for bit.
#[test]
fn zero_confinement_is_the_ucs_test_to_the_bit() {
    let d = dir("zero");
    let ucs_file = scenario(&d, "ucs", "[ucs]\nlength_unit = \"mm\"\ndiameter = 4.0\nheight = 8.0\nplaten_material = \"steel\"\nplaten_speed = 0.1\nstop_fraction = 0.7\n");
    let tri_file = scenario(&d, "tri", &triaxial_table(0.0, ""));
    for (f, o) in [(&ucs_file, "u"), (&tri_file, "t")] {
        let out = run(f, &d.join(o), &[]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let (u, t) = (summary(&d.join("u")), summary(&d.join("t")));
    let (u, t) = (&u["ucs"], &t["triaxial"]);
    eprintln!("UCS {} Pa, triaxial at σ3 = 0: {} Pa", u["ucs_pa"], t["peak_axial_stress_pa"]);
    assert_eq!(u["ucs_pa"].as_f64().unwrap().to_bits(), t["peak_axial_stress_pa"].as_f64().unwrap().to_bits());
    assert_eq!(u["youngs_modulus_pa"], t["youngs_modulus_pa"]);
    assert_eq!(u["poisson_ratio"], t["poisson_ratio"]);
    assert_eq!(u["bond_failures"], t["bond_failures"]);
    assert_eq!(column(&d.join("u/ucs.csv"), "force_top"), column(&d.join("t/triaxial.csv"), "force_top"));
    let _ = std::fs::remove_dir_all(&d);
}

/// Under σ3 = 10 MPa: the isotropic phase strains the cylinder alike in every direction; the
/// peak σ1 exceeds σc + σ3 by a friction-like margin; the ledger closes with the membrane's
/// work in it; a run killed after a checkpoint resumes to the same curve.
#[test]
fn confined_specimen_is_stronger_and_its_energy_balances() {
    let d = dir("confined");
    let s3 = 10.0e6;
    let ucs_file = scenario(&d, "zero", &triaxial_table(0.0, ""));
    let file = scenario(&d, "tri", &triaxial_table(s3, ""));
    // Checkpoints for the resume check.
    let text = std::fs::read_to_string(&file).unwrap().replace("interval = 0.000005\n", "interval = 0.000005\ncheckpoint_interval = 0.0004\n");
    assert!(text.contains("checkpoint_interval"));
    std::fs::write(&file, text).unwrap();
    for (f, o) in [(&ucs_file, "zero"), (&file, "full")] {
        let out = run(f, &d.join(o), &[]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let (s0, s) = (summary(&d.join("zero")), summary(&d.join("full")));
    let (t0, t) = (&s0["triaxial"], &s["triaxial"]);
    let (sc, s1) = (t0["peak_axial_stress_pa"].as_f64().unwrap(), t["peak_axial_stress_pa"].as_f64().unwrap());
    eprintln!("σc = {:.1} MPa, σ1 at σ3 = 10 MPa: {:.1} MPa; {}", sc * 1e-6, s1 * 1e-6, serde_json::to_string(t).unwrap());
    assert_eq!(t["confining_stress_pa"].as_f64(), Some(s3));
    assert!((t["peak_deviator_pa"].as_f64().unwrap() + s3 - s1).abs() < 1e-6 * s1);
    // A frictional, cohesive solid: dσ1/dσ3 = k = (1 + sin φ)/(1 − sin φ) > 1.5 for φ > 11.5°
    // (these parallel bonds give k ≈ 2; without the membrane σ1 would stay near σc).
    assert!(s1 > sc + 1.5 * s3, "σ1 = {:.1} MPa is not above σc + 1.5σ3 = {:.1} MPa", s1 * 1e-6, (sc + 1.5 * s3) * 1e-6);
    assert!(t["membrane_coverage_min"].as_f64().unwrap() >= 0.9);
    assert!(t["end"].as_str().unwrap().contains("fell below"), "{}", t["end"]);

    // Isotropic phase: at the row where σm first equals σ3, −ε_lateral ≈ ε_axial (the same
    // stress each way on a near-isotropic packing; a membrane at twice the pressure would
    // give a ratio near 2·(1 − ν)/(1 − 2ν) − 1 ≈ 2.5, none at all ≈ −ν/(1 − 2ν) < 0).
    let csv = d.join("full/triaxial.csv");
    let (conf, ea, el) = (column(&csv, "confining_stress"), column(&csv, "strain_axial"), column(&csv, "strain_lateral"));
    let k = conf.iter().position(|c| *c >= s3).expect("the confinement reached σ3");
    let ratio = -el[k] / ea[k];
    eprintln!("at σm = σ3: ε_axial {:.3e}, ε_lateral {:.3e}, ratio {ratio:.3}", ea[k], el[k]);
    assert!(ratio > 0.6 && ratio < 1.6, "isotropic phase: −ε_lat/ε_ax = {ratio:.3}");
    // Every row after that: the membrane holds σ3 on its loaded area.
    let (force, area) = (column(&csv, "membrane_force"), column(&csv, "membrane_area"));
    for j in k + 1..conf.len() {
        assert!((force[j] / area[j] / s3 - 1.0).abs() < 1e-12 && area[j] > 0.8 * std::f64::consts::PI * 4e-3 * 8e-3 * 0.9);
    }

    // The ledger: the membrane's work is booked, and the balance closes within 1 % of the
    // work done on the specimen (platens and membrane).
    let e = &s["energy"];
    let (wall, applied, residual) = (e["wall_work"].as_f64().unwrap(), e["applied_load_work"].as_f64().unwrap(), e["residual"].as_f64().unwrap());
    eprintln!("platen work {wall:.4e} J, membrane work {applied:.4e} J, residual {residual:.3e} J");
    assert!(applied.abs() > 0.01 * wall, "the membrane did no work");
    assert!(residual.abs() < 0.01 * (wall.abs() + applied.abs()), "residual {residual:e} J");

    // Killed near the end (after a checkpoint), resumed: the same curve and result.
    let halt = (0.9 * s["steps"].as_f64().unwrap()) as u64;
    let halted = run(&file, &d.join("part"), &["--halt-at-step", &halt.to_string()]);
    assert!(!halted.status.success());
    assert!(!d.join("part/summary.json").exists());
    let resumed = run(&file, &d.join("part"), &["--resume"]);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    assert_eq!(std::fs::read_to_string(d.join("full/triaxial.csv")).unwrap(), std::fs::read_to_string(d.join("part/triaxial.csv")).unwrap());
    let part = summary(&d.join("part"));
    assert!(part["resumed_from_step"].as_u64().unwrap() > 0, "no checkpoint before step {halt}");
    assert_eq!(s["triaxial"], part["triaxial"]);
    let _ = std::fs::remove_dir_all(&d);
}

/// `bpm envelope` runs one test per σ3, fits the peaks it found, and reuses finished runs.
#[test]
fn envelope_fits_the_peaks_of_its_runs() {
    let d = dir("envelope");
    let file = scenario(&d, "tri", &triaxial_table(5.0e6, ""));
    let out = d.join("env");
    let args = ["envelope", file.to_str().unwrap(), "--confining-mpa", "0,10", "--lab-hoek-brown", "200,28", "--out", out.to_str().unwrap(), "--quiet", "--threads", "1"];
    let o = bpm(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    eprintln!("{text}");
    let env: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("envelope.json")).unwrap()).unwrap();
    let pts = env["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    let (p0, p1) = (pts[0]["peak_axial_stress_pa"].as_f64().unwrap(), pts[1]["peak_axial_stress_pa"].as_f64().unwrap());
    // Two points: the Mohr–Coulomb line passes through both.
    let mc = &env["pooled"]["mohr_coulomb"];
    assert!((mc["intercept_pa"].as_f64().unwrap() / p0 - 1.0).abs() < 1e-9);
    assert!((mc["slope"].as_f64().unwrap() - (p1 - p0) / 10.0e6).abs() < 1e-9 * mc["slope"].as_f64().unwrap());
    // … and Hoek–Brown through both: σci = σ1(0).
    let hb = &env["pooled"]["hoek_brown"];
    assert!((hb["sigma_ci_pa"].as_f64().unwrap() / p0 - 1.0).abs() < 1e-9);
    // The runs' own summaries are the points.
    let run0 = summary(&out.join("s3-000.0MPa"));
    assert_eq!(run0["triaxial"]["peak_axial_stress_pa"].as_f64(), Some(p0));
    assert!(out.join("envelope.csv").is_file() && out.join("envelope.png").is_file());
    // The lab curve's Mohr–Coulomb line over the same σ3: through σci = 200 MPa and σ1(10 MPa).
    let lab = &env["lab"]["mohr_coulomb"];
    let lab_s1 = 10e6 + 200e6 * (28.0f64 * 10.0 / 200.0 + 1.0).sqrt();
    assert!((lab["slope"].as_f64().unwrap() - (lab_s1 - 200e6) / 10e6).abs() < 1e-6);
    // One run at a time on two threads each: the same peaks, bit for bit.
    let serial = d.join("serial");
    let o = bpm(&["envelope", file.to_str().unwrap(), "--confining-mpa", "0,10", "--out", serial.to_str().unwrap(), "--quiet", "--parallel", "1", "--threads", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let env2: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(serial.join("envelope.json")).unwrap()).unwrap();
    for (a, b) in pts.iter().zip(env2["points"].as_array().unwrap()) {
        assert_eq!(a["peak_axial_stress_pa"], b["peak_axial_stress_pa"]);
    }
    // Rerun: nothing is simulated again.
    let before = std::fs::metadata(out.join("s3-010.0MPa/summary.json")).unwrap().modified().unwrap();
    let o = bpm(&args);
    assert!(o.status.success());
    assert_eq!(std::fs::metadata(out.join("s3-010.0MPa/summary.json")).unwrap().modified().unwrap(), before);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_triaxial_input_names_the_key() {
    let d = dir("bad");
    let cases: [(&str, String, &str); 5] = [
        ("negative", triaxial_table(-1.0e6, ""), "triaxial.confining_stress"),
        ("cell", triaxial_table(1.0e6, "membrane_cell = 0.2\n"), "triaxial.membrane_cell"),
        ("speed", triaxial_table(1.0e6, "").replace("platen_speed = 0.1", "platen_speed = 0.0"), "triaxial.platen_speed"),
        ("fraction", triaxial_table(1.0e6, "").replace("stop_fraction = 0.7", "stop_fraction = 1.5"), "triaxial.stop_fraction"),
        (
            "two",
            format!("{}\n[ucs]\nlength_unit = \"mm\"\ndiameter = 4.0\nheight = 8.0\nplaten_material = \"steel\"\nplaten_speed = 0.1\n", triaxial_table(1.0e6, "")),
            "not several (found [ucs], [triaxial])",
        ),
    ];
    for (name, table, key) in cases {
        let file = scenario(&d, name, &table);
        let o = run(&file, &d.join(name), &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}: accepted");
        assert!(err.contains(key) && err.contains(&format!("{name}.toml")), "{name}: {err}");
    }
    // The envelope command: one confining stress is not a series; a scenario without [triaxial].
    let file = scenario(&d, "ok", &triaxial_table(1.0e6, ""));
    let o = bpm(&["envelope", file.to_str().unwrap(), "--confining-mpa", "5", "--out", d.join("e").to_str().unwrap()]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("at least two"));
    let o = bpm(&["envelope", repo().join("scenarios/ucs-small.toml").to_str().unwrap(), "--confining-mpa", "0,5", "--out", d.join("e").to_str().unwrap()]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("no [triaxial] table"));
    let _ = std::fs::remove_dir_all(&d);
}
