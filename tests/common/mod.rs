//! Shared builders for the physics tests.
#![allow(dead_code)]

use bpm::contact::ContactModel;
use bpm::material::{InteractionTable, Material};
use bpm::particles::{Particles, NO_CLUSTER};
use bpm::scene::{Scene, Settings};
use bpm::walls::Wall;
use bpm::Vec3;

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
pub fn bonded_scene(
    spheres: &[(Vec3, Vec3, f64)],
    density: f64,
    params: &bpm::bond::BondParams,
    gap: f64,
    s: Settings,
) -> Scene {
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
