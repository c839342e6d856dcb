//! Sliding friction against rigid-body mechanics: a sphere launched without spin along a plane
//! slides until it rolls at 5/7 of its initial speed (dissipating 2/7 of its energy), and a
//! sphere on an incline with enough friction rolls with acceleration (5/7) g sin θ; local
//! damping leaves a sphere at rest undamped (sign(0) = 0, as PFC).

mod common;
use bpm::Vec3;
use bpm::walls::{Motion, Wall};
use common::*;

const R: f64 = 1e-3;

#[test]
fn launched_sphere_ends_rolling_at_five_sevenths() {
    let v0 = 0.5;
    let g = Vec3::new(0.0, 0.0, -9.81);
    let floor = Wall::plane("floor", Vec3::zeros(), Vec3::z(), 0, Motion::Fixed);
    let m = rock();
    let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    // Rest at the static Hertz overlap so that no bounce disturbs the slide.
    let e_star = bpm::material::effective_youngs(&m, &m);
    let overlap = (mass * 9.81 * 3.0 / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    let mut s = scene(&[(Vec3::new(0.0, 0.0, R - overlap), Vec3::new(v0, 0.0, 0.0), R)], vec![floor], hertz_table(0.5, 0.3, 0.0), settings(2e-6, g));
    // Sliding lasts 2 v0 / (7 μ g) ≈ 0.034 s; run well past it.
    for _ in 0..50_000 {
        s.step();
    }
    let v = s.particles.vel[0];
    let w = s.particles.omega[0];
    let expected = 5.0 / 7.0 * v0;
    eprintln!("final speed {} (expected {expected}), ω·R {}", v.x, -w.y * R);
    assert!(rel_err(v.x, expected) < 0.02, "speed {} vs {expected}", v.x);
    // Rolling without slip: v = ω × R.
    assert!(rel_err(w.y * R, expected) < 0.02, "ω R = {}", w.y * R);
    let e = s.energy_report();
    eprintln!("{e:?}");
    assert!(e.relative_residual < 0.01, "energy residual {}", e.relative_residual);
}

#[test]
fn sphere_rolls_down_incline_at_five_sevenths_g_sin_theta() {
    let theta: f64 = 20f64.to_radians();
    // Incline through the origin; gravity tilted instead of the plane: same physics.
    let g = Vec3::new(9.81 * theta.sin(), 0.0, -9.81 * theta.cos());
    let floor = Wall::plane("incline", Vec3::zeros(), Vec3::z(), 0, Motion::Fixed);
    let m = rock();
    let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let e_star = bpm::material::effective_youngs(&m, &m);
    let overlap = (mass * g.z.abs() * 3.0 / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    // tan θ = 0.36 < (7/2) μ: rolls without slip for μ = 0.5.
    let mut s = scene(&[(Vec3::new(0.0, 0.0, R - overlap), Vec3::zeros(), R)], vec![floor], hertz_table(0.5, 0.5, 0.0), settings(2e-6, g));
    let t_end = 0.05;
    while s.time < t_end {
        s.step();
    }
    let x = s.particles.pos[0].x;
    let a = 2.0 * x / (s.time * s.time);
    let expected = 5.0 / 7.0 * 9.81 * theta.sin();
    eprintln!("acceleration {a} (expected {expected})");
    assert!(rel_err(a, expected) < 0.02, "acceleration {a} vs {expected}");
    let e = s.energy_report();
    assert!(e.relative_residual < 0.01, "energy residual {}", e.relative_residual);
}

#[test]
fn local_damping_leaves_a_sphere_at_rest_undamped() {
    // Local damping F_d = −α |F| sign(v) (Potyondy & Cundall 2004 eq. 5) with sign(0) = 0 as
    // in PFC: a sphere released from rest feels its load undamped until it moves. Rust's
    // f64::signum(0.0) is +1, which added −α|F| to every component at rest — the sphere's first
    // half kick took (1 + α) g, and its first drift was 1.7 × the free fall's.
    let dt = 1e-5;
    let g = 9.81;
    let mut st = settings(dt, Vec3::new(0.0, 0.0, -g));
    st.local_damping = 0.7;
    let mut s = scene(&[(Vec3::zeros(), Vec3::zeros(), 1e-3)], vec![], hertz_table(0.5, 0.5, 0.0), st);
    s.step();
    let dz = s.particles.pos[0].z;
    assert!(rel_err(dz, -0.5 * g * dt * dt) < 1e-9, "first drift {dz:e} against −g Δt²/2 = {:e}", -0.5 * g * dt * dt);
    // Moving along the load, it is damped: the next half kick takes (1 − α) g.
    assert!(rel_err(s.particles.vel[0].z, -0.5 * g * dt * (1.0 + 0.3)) < 1e-9, "{:e}", s.particles.vel[0].z);
    assert_eq!((s.particles.vel[0].x, s.particles.vel[0].y), (0.0, 0.0));
}

#[test]
fn a_turning_wall_pays_for_the_spin_its_rolling_resistance_gives() {
    // A sphere resting on the axis of a plane that turns about its normal: the contact point
    // does not move, so the contact force does no work, but the rolling couple (relative spin
    // −Ω) spins the sphere up to Ω. The wall does that work through the couple, t·Ω; without it
    // in the wall's power the ledger was short by I Ω² (½ I Ω² of spin, as much dissipated).
    let dt = 2e-7;
    let omega = 10.0;
    let plane = Wall::plane("turntable", Vec3::zeros(), Vec3::new(0.0, 0.0, 1.0), 0, Motion::Rotate { point: Vec3::zeros(), axis: Vec3::new(0.0, 0.0, 1.0), rate: omega });
    let mut s = scene(&[(Vec3::new(0.0, 0.0, R - 1e-7), Vec3::zeros(), R)], vec![plane], hertz_table(0.5, 0.5, 0.3), settings(dt, Vec3::new(0.0, 0.0, -9.81)));
    for _ in 0..20_000 {
        s.step();
    }
    let spin = s.particles.omega[0].z;
    let i_omega2 = s.particles.inertia[0] * omega * omega;
    assert!(rel_err(spin, omega) < 1e-3, "spun up to {spin} rad/s against the table's {omega}");
    let e = s.energy_report();
    assert!(e.residual.abs() < 0.01 * i_omega2, "residual {:e} J against I Ω² = {i_omega2:e} J (wall work {:e})", e.residual, e.wall_work);
}
