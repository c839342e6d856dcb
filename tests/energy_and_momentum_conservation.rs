//! Conservation laws: an elastic, frictionless system (e = 1, μ = 0) keeps its total energy
//! over 1e5 steps; a closed cloud of colliding spheres conserves linear and angular momentum
//! (with friction too: contact forces act at one contact point, equal and opposite).

mod common;
use bpm::Vec3;
use bpm::walls::{Motion, Wall};
use common::*;
use rand::{RngExt, SeedableRng};

fn cloud(n: usize, seed: u64, speed: f64) -> Vec<(Vec3, Vec3, f64)> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut out: Vec<(Vec3, Vec3, f64)> = Vec::new();
    while out.len() < n {
        let r = rng.random_range(0.8e-3..1.2e-3);
        let x = Vec3::new(rng.random_range(0.002..0.018), rng.random_range(0.002..0.018), rng.random_range(0.002..0.018));
        if out.iter().all(|(y, _, ry)| (x - y).norm() > r + ry) {
            // Velocities towards the centre, so that the spheres collide.
            let v = (Vec3::repeat(0.01) - x).normalize() * speed + Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)) * (0.3 * speed);
            out.push((x, v, r));
        }
    }
    out
}

fn momenta(s: &bpm::scene::Scene) -> (Vec3, Vec3) {
    let p = &s.particles;
    let mut lin = Vec3::zeros();
    let mut ang = Vec3::zeros();
    for i in 0..p.len() {
        lin += p.vel[i] * p.mass[i];
        ang += p.pos[i].cross(&(p.vel[i] * p.mass[i])) + p.omega[i] * p.inertia[i];
    }
    (lin, ang)
}

#[test]
fn elastic_frictionless_box_conserves_energy_over_1e5_steps() {
    let spheres = cloud(60, 3, 0.5);
    let lo = Vec3::zeros();
    let walls = vec![
        Wall::plane("floor", lo, Vec3::z(), 0, Motion::Fixed),
        Wall::plane("lid", Vec3::repeat(0.02), -Vec3::z(), 0, Motion::Fixed),
        Wall::plane("x0", lo, Vec3::x(), 0, Motion::Fixed),
        Wall::plane("x1", Vec3::repeat(0.02), -Vec3::x(), 0, Motion::Fixed),
        Wall::plane("y0", lo, Vec3::y(), 0, Motion::Fixed),
        Wall::plane("y1", Vec3::repeat(0.02), -Vec3::y(), 0, Motion::Fixed),
    ];
    let mut s = scene(&spheres, walls, hertz_table(1.0, 0.0, 0.0), settings(2e-7, Vec3::new(0.0, 0.0, -9.81)));
    s.prepare();
    let e0 = s.energy_report();
    let total0 = e0.kinetic_translational + e0.kinetic_rotational + e0.gravitational + e0.elastic;
    let mut collisions = 0;
    let mut worst: f64 = 0.0;
    for k in 0..100_000 {
        s.step();
        if k % 1000 == 0 {
            let e = s.energy_report();
            let total = e.kinetic_translational + e.kinetic_rotational + e.gravitational + e.elastic;
            worst = worst.max((total - total0).abs() / total0);
            collisions += s.particle_contacts;
        }
    }
    eprintln!("worst relative energy drift {worst:e}; sampled contacts {collisions}");
    assert!(collisions > 0, "the spheres must collide for the test to mean anything");
    assert!(worst < 1e-4, "energy drift {worst:e}");
    assert!(s.energy.total_dissipated().abs() < 1e-12 * total0);
}

#[test]
fn closed_cloud_conserves_linear_and_angular_momentum() {
    // The third case has rolling resistance between spheres of unequal radii (0.8–1.2 mm): one
    // couple with the pair's effective rolling radius on both, so no net torque.
    for (e, mu, mu_r) in [(1.0, 0.0, 0.0), (0.5, 0.5, 0.0), (0.5, 0.5, 0.3)] {
        let spheres = cloud(80, 11, 0.5);
        let mut s = scene(&spheres, vec![], hertz_table(e, mu, mu_r), settings(5e-7, Vec3::zeros()));
        let (l0, a0) = momenta(&s);
        let scale_l: f64 = (0..s.particles.len()).map(|i| s.particles.mass[i] * s.particles.vel[i].norm()).sum();
        let scale_a: f64 = (0..s.particles.len()).map(|i| s.particles.mass[i] * s.particles.vel[i].norm() * s.particles.pos[i].norm()).sum();
        let mut touched = 0;
        for _ in 0..20_000 {
            s.step();
            touched = touched.max(s.particle_contacts);
        }
        let (l1, a1) = momenta(&s);
        let dl = (l1 - l0).norm() / scale_l;
        let da = (a1 - a0).norm() / scale_a;
        eprintln!("e {e} μ {mu} μr {mu_r}: contacts {touched}, Δp/Σ|p| {dl:e}, ΔL/Σ|L| {da:e}");
        assert!(touched > 5);
        assert!(dl < 1e-12, "linear momentum drift {dl:e}");
        assert!(da < 1e-12, "angular momentum drift {da:e}");
    }
}
