//! Shared builders for the physics tests.
#![allow(dead_code)]

use bpm::Vec3;
use bpm::contact::ContactModel;
use bpm::material::{InteractionTable, Material};
use bpm::particles::{NO_CLUSTER, Particles};
use bpm::scene::{Scene, Settings};
use bpm::walls::Wall;

pub fn rock() -> Material {
    Material { name: "rock".into(), density: 2650.0, youngs_modulus: 5e7, poisson_ratio: 0.25 }
}

/// One-material table with the given law for the self pair.
pub fn table_with(mat: Material, build: impl Fn(&Material, &Material) -> ContactModel) -> InteractionTable {
    let mut t = InteractionTable::new(vec![mat.clone()]);
    t.set(0, 0, build(&mat, &mat));
    t
}

pub fn hertz_table(e: f64, mu: f64, mu_r: f64) -> InteractionTable {
    table_with(rock(), |a, b| ContactModel::hertz_mindlin(a, b, e, mu, mu_r))
}

pub fn settings(dt: f64, gravity: Vec3) -> Settings {
    Settings { dt, gravity, local_damping: 0.0, skin: 2e-4 }
}

pub fn particles(spheres: &[(Vec3, Vec3, f64)], density: f64) -> Particles {
    let mut p = Particles::default();
    for (x, v, r) in spheres {
        p.push(*x, *v, *r, density, 0, NO_CLUSTER);
    }
    p
}

pub fn scene(spheres: &[(Vec3, Vec3, f64)], walls: Vec<Wall>, table: InteractionTable, s: Settings) -> Scene {
    let density = table.materials[0].density;
    Scene::new(particles(spheres, density), walls, table, s).expect("valid scene")
}

/// Runs until the contact has ended (or max steps); returns (contact duration, exit velocity).
pub fn impact(scene: &mut Scene, probe: usize, max_steps: u64) -> (f64, Vec3) {
    let mut t_start = None;
    let mut t_end = None;
    for _ in 0..max_steps {
        scene.step();
        let touching = scene.particle_contacts + scene.wall_contact_count() > 0;
        if touching && t_start.is_none() {
            t_start = Some(scene.time - 0.5 * scene.settings.dt);
        }
        if !touching && t_start.is_some() {
            t_end = Some(scene.time - 0.5 * scene.settings.dt);
            break;
        }
    }
    let duration = t_end.expect("contact ended") - t_start.expect("contact began");
    (duration, scene.particles.vel[probe])
}

pub fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Seed 003/004 table 1 bond micro-parameters, with strengths as given.
pub fn seed_bond_params(sigma_c: f64, tau_c: f64) -> bpm::bond::BondParams {
    bpm::bond::BondParams { normal_stiffness: 1.67e12, shear_stiffness: 6.70e11, tensile_strength: sigma_c, shear_strength: tau_c }
}

/// A scene of spheres (all in cluster 0) bonded by the gap rule, no gravity unless given.
pub fn bonded_scene(spheres: &[(Vec3, Vec3, f64)], density: f64, params: &bpm::bond::BondParams, gap: f64, s: Settings) -> Scene {
    let mut m = rock();
    m.density = density;
    let table = table_with(m, |a, b| ContactModel::hertz_mindlin(a, b, 0.5, 0.5, 0.0));
    let mut p = particles(spheres, density);
    for c in &mut p.cluster {
        *c = 0;
    }
    use rand::SeedableRng;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    let bonds = bpm::bond::create_bonds(&p, bpm::bond::BondRule::Gap(gap), bpm::bond::BondRadius::Multiplier(1.0), params, bpm::bond::StrengthScatter::None, &mut rng);
    let mut scene = Scene::new(p, vec![], table, s).expect("valid scene");
    scene.set_bonds(bonds);
    scene
}

/// Four sphere centres at the corners of a regular tetrahedron of edge d.
pub fn tetrahedron(d: f64) -> [Vec3; 4] {
    [Vec3::new(0.0, 0.0, 0.0), Vec3::new(d, 0.0, 0.0), Vec3::new(0.5 * d, 0.75f64.sqrt() * d, 0.0), Vec3::new(0.5 * d, 0.75f64.sqrt() * d / 3.0, (2.0f64 / 3.0).sqrt() * d)]
}

/// Moves the spheres (starting at `x0`) as one rigid body for `steps` of `dt`: translating at
/// 0.3, −0.2, 0.1 m/s and turning at 20 rad/s about (0.4, −0.3, 1) through their centroid, 2 rad
/// in 1e5 steps of 1 µs. Each step sets the velocities and places the spheres one drift short of
/// the exact pose, so that the step's drift lands them on it.
pub fn move_rigidly(s: &mut Scene, x0: &[Vec3], steps: usize, dt: f64) {
    use nalgebra::{Rotation3, Unit};
    let axis = Unit::new_normalize(Vec3::new(0.4, -0.3, 1.0));
    let rate = 20.0;
    let v = Vec3::new(0.3, -0.2, 0.1);
    let omega = axis.into_inner() * rate;
    let centre = x0.iter().sum::<Vec3>() / x0.len() as f64;
    for k in 1..=steps {
        let t = k as f64 * dt;
        let rot = Rotation3::from_axis_angle(&axis, rate * t);
        for (i, x_start) in x0.iter().enumerate() {
            let x = centre + v * t + rot * (x_start - centre);
            s.particles.vel[i] = v + omega.cross(&(x - centre - v * t));
            s.particles.omega[i] = omega;
            s.particles.pos[i] = x - s.particles.vel[i] * dt;
        }
        s.step();
    }
}

/// Drives a two-sphere scene for `steps` with the velocity and spin of sphere 1 relative to
/// sphere 0 prescribed (applied half to each, opposite).
pub fn drive(s: &mut Scene, steps: usize, v_rel: Vec3, w_rel: Vec3) {
    for _ in 0..steps {
        s.particles.vel[0] = -v_rel * 0.5;
        s.particles.vel[1] = v_rel * 0.5;
        s.particles.omega[0] = -w_rel * 0.5;
        s.particles.omega[1] = w_rel * 0.5;
        s.step();
    }
}

// Running the binary (the end-to-end tests).

/// The repository root (scenarios/, rocks/, calibration/).
pub fn repo() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// An empty folder for one test under Cargo's scratch dir for integration tests (`target/tmp`):
/// emptied when the test starts again, so runs do not pile up in the system's temp dir.
pub fn fresh_dir(name: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bpm-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A shipped scenario (`scenarios/SHIPPED.toml`) edited by `edit`, written as `NAME.toml` into
/// a fresh folder of its own.
pub fn edited_scenario(shipped: &str, name: &str, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let d = fresh_dir(&format!("{shipped}-{name}"));
    let text = std::fs::read_to_string(repo().join(format!("scenarios/{shipped}.toml"))).unwrap();
    let f = d.join(format!("{name}.toml"));
    std::fs::write(&f, edit(text)).unwrap();
    f
}

/// A scenario built as `bpm run` builds it: its scene and the machine it runs on.
pub fn built_machine(file: &std::path::Path) -> (Scene, Box<dyn bpm::machine::Machine>) {
    let b = bpm::config::build(&bpm::config::load(file).unwrap()).unwrap();
    (b.scene, b.machine.expect("the scenario's machine"))
}

/// `bpm ARGS…` as a child process.
pub fn bpm(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_bpm")).args(args).output().expect("bpm runs")
}

/// A JSON file (a summary, a report) as a value.
pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A scenario of ten spheres falling freely for 2 ms at a fixed step (`bpm study` tests).
pub const TINY_STUDY_SCENARIO: &str = r#"
[simulation]
name = "tiny"
seed = 4
duration = 0.002
time_step = 1.0e-5          # fixed: the Rayleigh step would follow the density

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

[[insert]]
material = "rock"
count = 10
region = { min = [0.0, 0.0, 0.05], max = [0.1, 0.1, 0.1] }
radius = 0.002
"#;

/// A study file over [`TINY_STUDY_SCENARIO`] (written beside it in `d`) with this body.
pub fn tiny_study(d: &std::path::Path, body: &str) -> std::path::PathBuf {
    std::fs::write(d.join("tiny.toml"), TINY_STUDY_SCENARIO).unwrap();
    let f = d.join("study.toml");
    std::fs::write(&f, format!("[study]\nname = \"sweep\"\nfigures = [\"particles\", \"energy.gravitational\"]\nparallel = 1\n\n[[scenario]]\nfile = \"tiny.toml\"\n\n{body}")).unwrap();
    f
}

/// A 2 × 2 factorial body for [`tiny_study`]: sphere count × density.
pub const TINY_STUDY_VARY: &str = "[[vary]]\nkey = \"insert.0.count\"\nlevels = [10, 20]\n\n[[vary]]\nkey = \"material.rock.density\"\nlevels = [2000.0, 3000.0]\n";
