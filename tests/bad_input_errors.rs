//! Bad input gets a clear error that names the file and the key, a non-zero exit, and leaves no
//! result folder that looks complete.

mod common;
use std::path::{Path, PathBuf};
use std::process::Command;

const GOOD: &str = r#"
[simulation]
name = "bad-input"
seed = 1
duration = 0.001

[[material]]
name = "rock"
density = 2650.0
youngs_modulus = 5.0e7
poisson_ratio = 0.25

[[material]]
name = "steel"
density = 7800.0
youngs_modulus = 2.0e11
poisson_ratio = 0.3

[[interaction]]
model = "hertz_mindlin"
materials = ["rock", "rock"]
restitution = 0.5
friction = 0.5

[[interaction]]
model = "hertz_mindlin"
materials = ["rock", "steel"]
restitution = 0.5
friction = 0.5

[[wall]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "steel"

[[insert]]
material = "rock"
count = 10
region = { min = [0.0, 0.0, 0.0], max = [0.01, 0.01, 0.01] }
radius = 0.001
"#;

fn case(name: &str, text: &str) -> (PathBuf, std::process::Output, PathBuf) {
    let d = common::fresh_dir(&format!("bad-{name}"));
    let file = d.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = d.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_bpm")).args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).output().unwrap();
    (file, o, out)
}

fn expect_error(name: &str, text: &str, needles: &[&str]) -> PathBuf {
    let (file, o, out) = case(name, text);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!o.status.success(), "{name}: must fail");
    assert!(err.contains(file.to_str().unwrap()), "{name}: error must name the file: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: error must mention {n:?}: {err}");
    }
    assert!(!out.join("summary.json").exists(), "{name}: no complete-looking result");
    assert!(!out.exists(), "{name}: no output folder for input rejected before the run");
    eprintln!("{name}: {}", err.trim());
    out
}

#[test]
fn good_scenario_runs() {
    let (_, o, out) = case("good", GOOD);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("summary.json").exists());
}

#[test]
fn malformed_toml() {
    expect_error("malformed", &GOOD.replace("seed = 1", "seed = = 1"), &["line 4"]);
}

#[test]
fn unknown_key() {
    expect_error("unknown", &GOOD.replace("friction = 0.5\n\n[[interaction]]", "friction = 0.5\nfriktion = 0.3\n\n[[interaction]]"), &["unknown field", "friktion"]);
}

#[test]
fn negative_radius() {
    expect_error("radius", &GOOD.replace("radius = 0.001", "radius = -0.001"), &["insert[0].radius", "positive"]);
}

#[test]
fn restitution_out_of_range() {
    expect_error("restitution", &GOOD.replacen("restitution = 0.5", "restitution = 1.5", 1), &["interaction[0].restitution", "(0, 1]"]);
}

#[test]
fn missing_material_pair() {
    let text = GOOD.replace("materials = [\"rock\", \"steel\"]", "materials = [\"steel\", \"steel\"]");
    expect_error("pair", &text, &["no interaction defined for material pair (rock, steel)"]);
}

#[test]
fn unknown_material() {
    expect_error("material", &GOOD.replace("material = \"steel\"", "material = \"granite\""), &["wall[0].material", "granite"]);
}

fn write_ascii_stl(path: &Path, drop_last: bool) {
    let m = bpm::geometry::TriMesh::cuboid(bpm::Vec3::zeros(), bpm::Vec3::new(10.0, 10.0, 10.0));
    let mut s = String::from("solid box\n");
    let n = m.triangles.len() - drop_last as usize;
    for t in 0..n {
        let [a, b, c] = m.corners(t);
        let nn = m.normal(t);
        s += &format!("facet normal {} {} {}\nouter loop\n", nn.x, nn.y, nn.z);
        for v in [a, b, c] {
            s += &format!("vertex {} {} {}\n", v.x, v.y, v.z);
        }
        s += "endloop\nendfacet\n";
    }
    s += "endsolid box\n";
    std::fs::write(path, s).unwrap();
}

#[test]
fn non_closed_stl() {
    let d = common::fresh_dir("stldata");
    write_ascii_stl(&d.join("open.stl"), true);
    write_ascii_stl(&d.join("closed.stl"), false);
    let mesh_wall = |f: &str| format!("{GOOD}\n[[wall]]\nkind = \"mesh\"\nfile = \"{}\"\nunit = \"mm\"\nmaterial = \"steel\"\n", d.join(f).display());
    expect_error("open-stl", &mesh_wall("open.stl"), &["wall[1].file", "not closed", "open.stl"]);
    // The same mesh closed is accepted (ASCII STL read correctly).
    let (_, o, _) = case("closed-stl", &mesh_wall("closed.stl"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn particle_csv_without_radius_column() {
    let d = common::fresh_dir("csvdata");
    std::fs::write(d.join("p.csv"), "x,y,z,r\n0,0,0.002,0.001\n").unwrap();
    let text = format!("{GOOD}\n[[particles_csv]]\nfile = \"{}\"\nmaterial = \"rock\"\n", d.join("p.csv").display());
    expect_error("csv", &text, &["particles_csv[0].file", "missing column `radius`"]);
}

const BOND: &str = r#"
[[bond]]
material = "rock"
rule = "contact_radius"
contact_radius_factor = 1.15
radius_multiplier = 1.0
normal_stiffness = 1.67e12
shear_stiffness = 6.70e11
tensile_strength = 36.0e6
shear_strength = 24.0e6
"#;

#[test]
fn bond_parameters_out_of_range() {
    expect_error("bond-lambda", &format!("{GOOD}{}", BOND.replace("radius_multiplier = 1.0", "radius_multiplier = 3.0")), &["bond[0].radius_multiplier", "(0, 2]"]);
    expect_error("bond-factor", &format!("{GOOD}{}", BOND.replace("contact_radius_factor = 1.15", "contact_radius_factor = 0.9")), &["bond[0].contact_radius_factor", "[1, 2]"]);
    expect_error("bond-strength", &format!("{GOOD}{}", BOND.replace("tensile_strength = 36.0e6", "tensile_strength = -1.0")), &["bond[0].tensile_strength", "positive"]);
    expect_error("bond-scatter", &format!("{GOOD}{}strength_scatter = \"weibull\"\n", BOND), &["bond[0].weibull_modulus", "required"]);
}

#[test]
fn flat_joint_parameters_out_of_range() {
    let fj = |extra: &str| format!("{GOOD}{BOND}model = \"flat_joint\"\n{extra}");
    expect_error("fj-radial", &fj("elements_radial = 0\n"), &["bond[0].elements_radial", "1 to 64"]);
    expect_error("fj-angular", &fj("elements_angular = 0\n"), &["bond[0].elements_angular", "1 to 64"]);
    expect_error("fj-slit", &fj("slit_fraction = 1.2\n"), &["bond[0].slit_fraction", "[0, 1]"]);
    expect_error("fj-gap", &fj("installation_gap = -1e-6\n"), &["bond[0].installation_gap", "≥ 0"]);
    expect_error("fj-angle", &fj("friction_angle = 90.0\n"), &["bond[0].friction_angle", "[0°, 90°)"]);
    expect_error("fj-damped", &fj("damping_ratio = 0.1\n"), &["bond[0].damping_ratio", "not implemented for flat_joint bonds"]);
    // A flat-joint key on a parallel bond.
    expect_error("fj-on-parallel", &format!("{GOOD}{BOND}slit_fraction = 0.1\n"), &["bond[0].slit_fraction", "model = \"flat_joint\""]);
    expect_error("fj-model", &format!("{GOOD}{BOND}model = \"flat\"\n"), &["model", "flat_joint"]);
    // A mistyped optional key of every bond is named (not the key it meant reported missing).
    expect_error("bond-typo-required", &format!("{GOOD}{}", BOND.replace("normal_stiffness", "normal_stifness")), &["missing field `normal_stiffness`", "bond[0].normal_stifness"]);
    expect_error("bond-typo", &format!("{GOOD}{}", BOND.replace("contact_radius_factor", "contact_radius_facter")), &["bond[0].contact_radius_facter", "unknown field", "contact_radius_factor"]);
}

#[test]
fn explicit_time_step_above_the_critical_one() {
    // Rayleigh step of 1 mm rock spheres at E = 50 MPa is ≈ 1e-5 s: 1e-3 s is far above it.
    let text = GOOD.replace("duration = 0.001", "duration = 0.001\ntime_step = 1e-3");
    expect_error("dt", &text, &["simulation.time_step", "above the critical time step", "allow_time_step_above_critical"]);
    // The override runs it (and a step below the estimate needs none).
    let (_, o, _) = case("dt-override", &text.replace("time_step = 1e-3", "time_step = 1e-3\nallow_time_step_above_critical = true"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, o, _) = case("dt-small", &GOOD.replace("duration = 0.001", "duration = 0.001\ntime_step = 1e-7"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
