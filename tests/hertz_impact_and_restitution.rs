//! Hertz normal impact: contact duration against the closed form
//! `t_H = 2.868 (m*² / (R* E*² v))^{1/5}` (Hertz; e.g. Johnson, *Contact Mechanics*, §11.4),
//! and the measured restitution against the configured e for each law.

mod common;
use bpm::Vec3;
use bpm::contact::{ContactModel, LinearSpringDashpot};
use bpm::material::effective_youngs;
use bpm::walls::{Motion, Wall};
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
    let spheres = [(Vec3::new(-R - 1e-6, 0.0, 0.0), Vec3::new(V, 0.0, 0.0), R), (Vec3::new(R + 1e-6, 0.0, 0.0), Vec3::new(-V, 0.0, 0.0), R)];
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

/// Walton–Braun between two materials of two sizes (seed 001 eq. A1, A3): 1/Knl = 1/(E_a d_a)
/// + 1/(E_b d_b) whichever sphere comes first in the particle order. With e = 1 the law is a
/// linear spring, so the contact lasts π √(m*/Knl).
#[test]
fn walton_braun_between_two_materials_is_the_same_seen_from_either_sphere() {
    use bpm::material::{InteractionTable, Material};
    let soft = Material { name: "soft".into(), density: 2650.0, youngs_modulus: 5e7, poisson_ratio: 0.25 };
    let stiff = Material { name: "stiff".into(), density: 7800.0, youngs_modulus: 2e9, poisson_ratio: 0.3 };
    let mut table = InteractionTable::new(vec![soft.clone(), stiff.clone()]);
    for (a, b) in [(0, 0), (1, 1), (0, 1)] {
        let (ma, mb) = (&table.materials[a].clone(), &table.materials[b].clone());
        table.set(a, b, ContactModel::hysteretic(ma, mb, 1.0, 0.5, 0.0, 0.0));
    }
    let (r_soft, r_stiff) = (R, 2.0 * R);
    let knl = 1.0 / (1.0 / (soft.youngs_modulus * 2.0 * r_soft) + 1.0 / (stiff.youngs_modulus * 2.0 * r_stiff));
    let mass = |m: &Material, r: f64| m.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let (m_soft, m_stiff) = (mass(&soft, r_soft), mass(&stiff, r_stiff));
    let expected = std::f64::consts::PI * (m_soft * m_stiff / (m_soft + m_stiff) / knl).sqrt();
    for soft_first in [true, false] {
        let mut p = bpm::particles::Particles::default();
        let gap = 1e-7;
        let soft_sphere = (Vec3::new(-r_soft - gap, 0.0, 0.0), Vec3::new(V, 0.0, 0.0), r_soft, &soft, 0u16);
        let stiff_sphere = (Vec3::new(r_stiff + gap, 0.0, 0.0), Vec3::new(-V, 0.0, 0.0), r_stiff, &stiff, 1u16);
        let order = if soft_first { [soft_sphere, stiff_sphere] } else { [stiff_sphere, soft_sphere] };
        for (pos, vel, r, m, mat) in order {
            p.push(pos, vel, r, m.density, mat, bpm::particles::NO_CLUSTER);
        }
        let mut s = bpm::scene::Scene::new(p, vec![], table.clone(), settings(2e-8, Vec3::zeros())).expect("valid scene");
        let (tc, _) = impact(&mut s, 0, 10_000_000);
        eprintln!("soft first {soft_first}: t_c = {tc:e} s, π√(m*/Knl) = {expected:e} s");
        assert!(rel_err(tc, expected) < 0.01, "soft sphere first = {soft_first}: contact time {tc} against {expected}");
    }
}
