//! Hertz normal impact: contact duration against the closed form
//! `t_H = 2.868 (m*² / (R* E*² v))^{1/5}` (Hertz; e.g. Johnson, *Contact Mechanics*, §11.4),
//! and the measured restitution against the configured e for each law.

mod common;
use bpm::contact::{ContactModel, LinearSpringDashpot};
use bpm::material::effective_youngs;
use bpm::walls::{Motion, Wall};
use bpm::Vec3;
use common::*;

const R: f64 = 1e-3;
const V: f64 = 1.0;

fn hertz_time(m_eff: f64, r_eff: f64, e_eff: f64, v: f64) -> f64 {
    2.868 * (m_eff * m_eff / (r_eff * e_eff * e_eff * v)).powf(0.2)
}

fn sphere_on_floor(table: bpm::material::InteractionTable, dt: f64) -> (f64, f64) {
    let floor = Wall::plane("floor", Vec3::zeros(), Vec3::z(), 0, Motion::Fixed);
    let mut s = scene(&[(Vec3::new(0.0, 0.0, R + 1e-6), Vec3::new(0.0, 0.0, -V), R)], vec![floor], table, settings(dt, Vec3::zeros()));
    let (tc, v) = impact(&mut s, 0, 1_000_000);
    (tc, v.z / V)
}

#[test]
fn hertz_contact_time_sphere_on_wall() {
    let m = rock();
    let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let expected = hertz_time(mass, R, effective_youngs(&m, &m), V);
    // E* with both bodies of the same material: E/(2(1−ν²)); 1.2746e-4 s (shared/peers/README).
    assert!(rel_err(expected, 1.2746e-4) < 1e-3, "closed form {expected}");
    let (tc, e) = sphere_on_floor(hertz_table(1.0, 0.0, 0.0), 1e-7);
    eprintln!("sphere–wall: t_c = {tc:e} s, t_H = {expected:e} s, ratio {:.5}, rebound {e:.5}", tc / expected);
    assert!(rel_err(tc, expected) < 0.02, "contact time {tc} vs {expected}");
    assert!(rel_err(e, 1.0) < 0.005, "elastic rebound {e}");
}

#[test]
fn hertz_contact_time_two_spheres() {
    let m = rock();
    let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let expected = hertz_time(mass / 2.0, R / 2.0, effective_youngs(&m, &m), 2.0 * V);
    let spheres = [
        (Vec3::new(-R - 1e-6, 0.0, 0.0), Vec3::new(V, 0.0, 0.0), R),
        (Vec3::new(R + 1e-6, 0.0, 0.0), Vec3::new(-V, 0.0, 0.0), R),
    ];
    let mut s = scene(&spheres, vec![], hertz_table(1.0, 0.0, 0.0), settings(1e-7, Vec3::zeros()));
    let (tc, v) = impact(&mut s, 0, 1_000_000);
    eprintln!("sphere–sphere: t_c = {tc:e} s, t_H = {expected:e} s, ratio {:.5}", tc / expected);
    assert!(rel_err(tc, expected) < 0.02, "contact time {tc} vs {expected}");
    assert!(rel_err(-v.x, V) < 0.005);
}

#[test]
fn hertz_mindlin_restitution_matches_configured() {
    for e in [0.3, 0.6, 0.9] {
        let (_, measured) = sphere_on_floor(hertz_table(e, 0.0, 0.0), 1e-7);
        eprintln!("hertz_mindlin e = {e}: measured {measured:.5}");
        assert!(rel_err(measured, e) < 0.02, "configured {e}, measured {measured}");
    }
}

#[test]
fn linear_spring_dashpot_restitution_and_period() {
    let kn = 1e4;
    for e in [0.3, 0.6, 0.9] {
        let table = table_with(rock(), |_, _| ContactModel::Linear(LinearSpringDashpot::new(kn, kn, e, 0.0, 0.0)));
        let (tc, measured) = sphere_on_floor(table, 1e-7);
        eprintln!("linear e = {e}: measured {measured:.5}, t_c = {tc:e} s");
        assert!(rel_err(measured, e) < 0.02, "configured {e}, measured {measured}");
        // Damped half period π/√(k/m − γ²), γ = −β√(k/m)·... : tc = π / (ω0 √(1−β²)).
        let m = rock().density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
        let beta = bpm::contact::damping_beta(e);
        let expected = std::f64::consts::PI / ((kn / m).sqrt() * (1.0 - beta * beta).sqrt());
        assert!(rel_err(tc, expected) < 0.01, "contact time {tc} vs {expected}");
    }
}

#[test]
fn walton_braun_restitution_is_sqrt_of_stiffness_ratio() {
    for e in [0.3, 0.6, 0.9] {
        let table = table_with(rock(), |a, b| ContactModel::hysteretic(a, b, e, 0.5, 0.0, 0.0));
        let (_, measured) = sphere_on_floor(table, 1e-7);
        eprintln!("hysteretic e = {e}: measured {measured:.5}");
        // λ = 0.001 leaves a small residual force at the end of unloading.
        assert!(rel_err(measured, e) < 0.02, "configured {e}, measured {measured}");
    }
}
