//! A straight chain of bonded spheres behaves as a beam: cantilever deflection under its own
//! weight against Euler–Bernoulli, axial vibration against the chain's analytical frequency;
//! and breaking known bonds of a bar gives the expected clusters.

mod common;
use bpm::Vec3;
use common::*;

const R: f64 = 1e-3;
const GAP: f64 = 1e-5;

fn chain(n: usize, density: f64, s: bpm::scene::Settings) -> bpm::scene::Scene {
    let d = 2.0 * R + GAP;
    let spheres: Vec<_> = (0..n).map(|k| (Vec3::new(k as f64 * d, 0.0, 0.0), Vec3::zeros(), R)).collect();
    bonded_scene(&spheres, density, &seed_bond_params(1e30, 1e30), 2.0 * GAP, s)
}

/// Sphere 0 is the clamp: a fixed sphere at rest.
fn clamp(s: &mut bpm::scene::Scene) {
    s.particles.fixed[0] = true;
}

#[test]
fn cantilever_chain_deflects_as_euler_bernoulli_beam() {
    let n = 11;
    let d = 2.0 * R + GAP;
    let p = seed_bond_params(1e30, 1e30);
    let area = std::f64::consts::PI * R * R;
    let inertia = area * R * R / 4.0;
    let mass = 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let dt = 0.3 * (mass / (p.normal_stiffness * area)).sqrt();
    let mut st = settings(dt, Vec3::new(0.0, 0.0, -9.81));
    st.local_damping = 0.7; // quasi-static: settle to the static deflection
    let mut s = chain(n, 2650.0, st);
    assert_eq!(s.bonds.len(), n - 1);
    let mut last = 0.0;
    for k in 0..2_000_000 {
        clamp(&mut s);
        s.step();
        if k % 20_000 == 0 {
            let z = s.particles.pos[n - 1].z;
            if k > 200_000 && (z - last).abs() < 1e-5 * z.abs() {
                break;
            }
            last = z;
        }
    }
    let tip = -s.particles.pos[n - 1].z;
    // Euler–Bernoulli, point loads m g at a_k = k d, clamp at the first centre, EI = k̄n I d.
    let ei = p.normal_stiffness * inertia * d;
    let l = (n - 1) as f64 * d;
    let expected: f64 = (1..n)
        .map(|k| {
            let a = k as f64 * d;
            mass * 9.81 * a * a * (3.0 * l - a) / (6.0 * ei)
        })
        .sum();
    eprintln!("cantilever tip deflection {tip:e} m, Euler–Bernoulli {expected:e} m, ratio {:.4}", tip / expected);
    assert!(rel_err(tip, expected) < 0.10);
}

#[test]
fn axial_vibration_of_a_clamped_chain_has_the_analytical_frequency() {
    let n = 11; // sphere 0 clamped, 10 free
    let free = n - 1;
    let p = seed_bond_params(1e30, 1e30);
    let area = std::f64::consts::PI * R * R;
    let mass = 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let k = p.normal_stiffness * area;
    let dt = 0.05 * (mass / k).sqrt();
    let mut s = chain(n, 2650.0, settings(dt, Vec3::zeros()));
    // Mode 1 of a fixed–free chain: u_j = sin(j θ), θ = π/(2N+1), ω = 2√(k/m) sin(θ/2).
    let theta = std::f64::consts::PI / (2 * free + 1) as f64;
    let omega = 2.0 * (k / mass).sqrt() * (0.5 * theta).sin();
    for j in 1..n {
        s.particles.vel[j] = Vec3::new(1e-3 * (j as f64 * theta).sin(), 0.0, 0.0);
    }
    let x_tip0 = s.particles.pos[n - 1].x;
    let mut crossings = Vec::new();
    let mut prev = 0.0;
    while crossings.len() < 7 {
        clamp(&mut s);
        s.step();
        let u = s.particles.pos[n - 1].x - x_tip0;
        if prev > 0.0 && u <= 0.0 || prev < 0.0 && u >= 0.0 {
            // Linear interpolation of the crossing time.
            crossings.push(s.time - dt * u / (u - prev));
        }
        prev = u;
    }
    // Crossings 1 → 7 span three periods.
    let period = (crossings[6] - crossings[0]) / 3.0;
    let measured = 2.0 * std::f64::consts::PI / period;
    let rod = std::f64::consts::PI / 2.0 * (k / mass).sqrt() / free as f64; // continuum limit
    eprintln!("axial ω = {measured:.2} rad/s, chain {omega:.2}, continuum rod {rod:.2}");
    assert!(rel_err(measured, omega) < 0.01);
}

#[test]
fn breaking_known_bonds_of_a_bar_gives_the_expected_pieces() {
    let n = 10;
    let mut s = chain(n, 2650.0, settings(1e-7, Vec3::zeros()));
    assert_eq!(s.bonds.len(), 9);
    // Bond k joins spheres k and k+1: break 3 and 7 → {0..3}, {4..7}, {8, 9}.
    s.bonds.intact[3] = false;
    s.bonds.intact[7] = false;
    let cl = bpm::clusters::clusters(&s.particles, &s.bonds);
    let sizes: Vec<usize> = cl.iter().map(|c| c.fractions()).collect();
    assert_eq!(sizes, vec![4, 4, 2]);
    let m = s.particles.mass[0];
    let total: f64 = cl.iter().map(|c| c.mass).sum();
    assert!(rel_err(total, s.particles.total_mass()) < 1e-14, "mass conserved");
    assert!(rel_err(cl[0].mass, 4.0 * m) < 1e-14);
    assert!(rel_err(cl[2].mass, 2.0 * m) < 1e-14);
    // A bar of 4 spheres: longest extent 3 d + 2 R, the others 2 R.
    let d = 2.0 * R + GAP;
    assert!(rel_err(cl[0].extents[0], 3.0 * d + 2.0 * R) < 1e-9);
    assert!(rel_err(cl[0].extents[1], 2.0 * R) < 1e-9);
    assert!(rel_err(cl[0].centroid.x, 1.5 * d) < 1e-12);
    // All bonds intact: one cluster.
    let mut s2 = chain(n, 2650.0, settings(1e-7, Vec3::zeros()));
    s2.bonds.intact.iter_mut().for_each(|b| *b = true);
    assert_eq!(bpm::clusters::clusters(&s2.particles, &s2.bonds).len(), 1);
}
