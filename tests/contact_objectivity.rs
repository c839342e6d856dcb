//! Objectivity: two touching spheres that rotate rigidly together must feel no tangential
//! force, and a tangential spring already loaded must turn with the pair, keeping its length.

mod common;
use bpm::Vec3;
use common::*;
use nalgebra::{Rotation3, Unit};

#[test]
fn rigidly_rotating_pair_has_no_spurious_tangential_force() {
    let r = 1e-3;
    let overlap = 1e-5;
    let x0 = [Vec3::new(-(r - overlap / 2.0), 0.0, 0.0), Vec3::new(r - overlap / 2.0, 0.0, 0.0)];
    let axis = Unit::new_normalize(Vec3::new(0.3, 0.2, 1.0));
    let rate = 50.0; // rad/s
    let dt = 1e-6;
    let spheres = [(x0[0], Vec3::zeros(), r), (x0[1], Vec3::zeros(), r)];
    // Very heavy spheres: the contact force must not perturb the prescribed rigid motion
    // within a step (the kinematics are reset every step).
    let heavy = || {
        let mut m = rock();
        m.density = 1e18;
        table_with(m, |a, b| bpm::contact::ContactModel::hertz_mindlin(a, b, 1.0, 10.0, 0.0)) // e = 1: no dashpot on the huge masses
    };
    let mut s = scene(&spheres, vec![], heavy(), settings(dt, Vec3::zeros()));
    let omega = axis.into_inner() * rate;
    let set_rigid = |s: &mut bpm::scene::Scene, t: f64| {
        let rot = Rotation3::from_axis_angle(&axis, rate * t);
        for i in 0..2 {
            // Placed so that the step's drift lands exactly on the rigid configuration at t.
            let x = rot * x0[i];
            s.particles.vel[i] = omega.cross(&x);
            s.particles.pos[i] = x - s.particles.vel[i] * s.settings.dt;
            s.particles.omega[i] = omega;
        }
    };
    // First step creates the contact; then load its spring by hand.
    set_rigid(&mut s, 0.0);
    s.step();
    let n0 = (s.particles.pos[1] - s.particles.pos[0]).normalize();
    let spring = axis.into_inner().cross(&n0).normalize() * 1e-7;
    s.pairs.state[0].tangential = spring;
    let steps = 31_416; // a quarter turn at 50 rad/s
    let mut worst_angle: f64 = 0.0;
    for k in 1..=steps {
        let t = k as f64 * dt;
        set_rigid(&mut s, t);
        s.step();
        let d = s.pairs.state[0].tangential;
        let expected = Rotation3::from_axis_angle(&axis, rate * t) * spring;
        assert!((d.norm() - spring.norm()).abs() < 1e-9 * spring.norm(), "spring length changed: {} vs {}", d.norm(), spring.norm());
        worst_angle = worst_angle.max((d.normalize().dot(&expected.normalize())).clamp(-1.0, 1.0).acos());
    }
    eprintln!("worst angle between carried and rigidly rotated spring: {worst_angle:e} rad");
    assert!(worst_angle < 2e-3, "spring did not turn with the pair: {worst_angle} rad");

    // Without a preloaded spring, no tangential force at all.
    let mut s = scene(&spheres, vec![], heavy(), settings(dt, Vec3::zeros()));
    let mut worst: f64 = 0.0;
    for k in 0..5000 {
        set_rigid(&mut s, k as f64 * dt);
        s.step();
        let n = (s.particles.pos[1] - s.particles.pos[0]).normalize();
        let f = s.particles.force[0];
        let ft = f - n * f.dot(&n);
        worst = worst.max(ft.norm() / f.norm());
    }
    eprintln!("worst |Ft|/|F| under rigid rotation: {worst:e}");
    assert!(worst < 1e-9, "spurious tangential force {worst:e}");
}
