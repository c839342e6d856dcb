//! Cone crusher kinematics and power (DESIGN §4.7): the solved tilt and concave height give the
//! configured CSS and throw over a cycle; the mantle's velocity field is the exact derivative
//! of its motion; head spin is zero without it and follows a prescribed ratio; the radial-
//! torque power equals the F·v power for radial forces and differs by the transverse work
//! otherwise (seed 001 §2).

use bpm::crusher::liner::Profile;
use bpm::crusher::{Chamber, HeadSpin, Nutation};
use bpm::walls::{Eccentric, RigidMotion};
use bpm::Vec3;
use std::f64::consts::{PI, TAU};

fn b90(css: f64, throw: f64) -> Chamber {
    let mm = |pts: &[[f64; 2]]| pts.iter().map(|p| (p[0] * 1e-3, p[1] * 1e-3)).collect::<Vec<_>>();
    let mantle = Profile::new(mm(&[[47.5, -5.0], [45.0, 0.0], [25.0, 40.0], [15.0, 50.0], [0.0, 56.0]])).unwrap();
    let concave = Profile::new(mm(&[[50.1, -2.0], [49.5, 0.0], [37.5, 40.0], [40.0, 46.0], [40.0, 160.0]])).unwrap();
    Chamber::new(mantle, concave, 0.16, css, throw, Some(0.0), Some(0.0)).unwrap()
}

fn nutation(ch: &Chamber, hz: f64, spin: HeadSpin) -> std::sync::Arc<Nutation> {
    Nutation::new(ch.pivot, ch.gamma, TAU * hz, 0.4, spin)
}

#[test]
fn gap_over_a_cycle_spans_css_to_css_plus_throw() {
    for (css, throw) in [(2.2e-3, 4.3e-3), (1.0e-3, 3.0e-3), (3.0e-3, 2.0e-3)] {
        let ch = b90(css, throw);
        let n = nutation(&ch, 10.0, HeadSpin::None);
        // A fixed azimuth sampled over one eccentric cycle (independent of how γ was solved).
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..720 {
            let t = 0.1 * k as f64 / 720.0;
            let g = ch.gap(&n, t, 0.3, ch.css_height).unwrap();
            lo = lo.min(g);
            hi = hi.max(g);
        }
        eprintln!("css {:.2} mm throw {:.2} mm: gap {:.4}..{:.4} mm, γ = {:.4}°", css * 1e3, throw * 1e3, lo * 1e3, hi * 1e3, ch.gamma.to_degrees());
        assert!((lo - css).abs() < 0.01 * css, "min gap {lo} vs css {css}");
        assert!((hi - (css + throw)).abs() < 0.01 * (css + throw), "max gap {hi} vs {}", css + throw);
    }
}

#[test]
fn mantle_velocity_is_the_derivative_of_its_positions() {
    let ch = b90(2.2e-3, 4.3e-3);
    for spin in [HeadSpin::None, HeadSpin::Ratio(-0.03)] {
        let n = nutation(&ch, 20.0, spin);
        let body = Vec3::new(0.03, -0.02, 0.025);
        for t in [0.0, 0.0123, 0.037] {
            let (r, c) = n.pose(t);
            let x = r * body + c;
            let (w, _) = n.twist(t);
            let v = w.cross(&(x - ch.pivot));
            let h = 1e-7;
            let pos = |t: f64| {
                let (r, c) = n.pose(t);
                r * body + c
            };
            let fd = (pos(t + h) - pos(t - h)) / (2.0 * h);
            let rel = (v - fd).norm() / fd.norm();
            eprintln!("{spin:?} t = {t}: |v| = {:.5} m/s, relative difference {rel:.2e}", v.norm());
            assert!(rel < 1e-6);
        }
    }
}

/// Spin angle φ in R = N Rz(φ), from the rotation of the body x axis relative to N.
fn spin_angle(n: &Nutation, t: f64) -> f64 {
    let (r, _) = n.pose(t);
    let rel = n.nutation(t).transpose() * r;
    rel[(1, 0)].atan2(rel[(0, 0)])
}

#[test]
fn head_spin_off_returns_the_mantle_each_cycle_and_a_ratio_spins_it() {
    let ch = b90(2.2e-3, 4.3e-3);
    let hz = 10.0;
    let n = nutation(&ch, hz, HeadSpin::None);
    let marker = Vec3::new(0.04, 0.0, 0.01);
    let (r0, c0) = n.pose(0.0);
    for cycles in [1.0, 2.0, 5.0] {
        let (r, c) = n.pose(cycles / hz);
        let d = ((r * marker + c) - (r0 * marker + c0)).norm();
        assert!(d < 1e-12, "marker moved {d} m after {cycles} cycles");
        assert!(spin_angle(&n, cycles / hz).abs() < 1e-12);
    }
    // Within a cycle the nutation alone only wobbles about the axis by O(γ²).
    let wobble = (0..100).map(|k| spin_angle(&n, 0.1 * k as f64 / 100.0).abs()).fold(0.0, f64::max);
    assert!(wobble < ch.gamma * ch.gamma, "wobble {wobble}");
    for ratio in [-0.02, 0.05] {
        let n = nutation(&ch, hz, HeadSpin::Ratio(ratio));
        for t in [0.05, 0.1, 0.37] {
            let expected = (ratio * TAU * hz * t + PI).rem_euclid(TAU) - PI;
            let got = spin_angle(&n, t);
            assert!((got - expected).abs() < 1e-9, "ratio {ratio}, t {t}: φ = {got} vs {expected}");
        }
    }
}

#[test]
fn radial_torque_power_equals_fv_power_for_radial_forces_only() {
    let ch = b90(2.2e-3, 4.3e-3);
    let n = nutation(&ch, 20.0, HeadSpin::None);
    let ecc = Eccentric { pivot: ch.pivot };
    let omega = n.omega;
    for (t, theta, z) in [(0.0, 0.3, 0.005), (0.011, -0.5, 0.02), (0.031, 2.0, 0.035)] {
        let (r, c) = n.pose(t);
        let (w, _) = n.twist(t);
        let axis = n.axis(t);
        // A point on the mantle surface and the radial direction there (from O′ on the axis).
        let rho = bpm::crusher::chamber::mantle_radius_world(&ch.mantle, &r, &c, theta, z).unwrap();
        let a = Vec3::new(rho * theta.cos(), rho * theta.sin(), z);
        let o_prime = ch.pivot + axis * ((z - ch.pivot.z) / axis.z);
        let mut er = a - o_prime;
        er.z = 0.0;
        let er = er.normalize();
        let v = w.cross(&(a - ch.pivot));
        // Force of a particle on the mantle: inward radial push of 100 N.
        let f_radial = -er * 100.0;
        let p_fv = |f: Vec3| -f.dot(&v); // power the mantle delivers to the particle
        let p_radial = |f: Vec3| -omega * ecc.radial_torque(&axis, &a, &f);
        let (a1, b1) = (p_fv(f_radial), p_radial(f_radial));
        eprintln!("t {t}: radial force: F·v {a1:.5} W, radial torque {b1:.5} W");
        assert!((a1 - b1).abs() < 2e-3 * a1.abs(), "{a1} vs {b1}");
        // Add a transverse (horizontal, tangential) and a vertical component: the radial-torque
        // power ignores both, F·v picks up their work.
        let et = Vec3::z().cross(&er);
        let extra = et * 40.0 + Vec3::z() * 30.0;
        let (a2, b2) = (p_fv(f_radial + extra), p_radial(f_radial + extra));
        assert!((b2 - b1).abs() < 1e-12 * b1.abs());
        let transverse_work = p_fv(extra);
        assert!(transverse_work.abs() > 0.1 * a1.abs(), "the transverse part must do work here");
        assert!((a2 - (b2 + transverse_work)).abs() < 2e-3 * a1.abs());
    }
}

#[test]
fn impossible_settings_are_rejected_with_the_key() {
    let mm = |pts: &[[f64; 2]]| Profile::new(pts.iter().map(|p| (p[0] * 1e-3, p[1] * 1e-3)).collect()).unwrap();
    let m = mm(&[[47.5, -5.0], [45.0, 0.0], [25.0, 40.0]]);
    let c = mm(&[[50.1, -2.0], [49.5, 0.0], [37.5, 40.0]]);
    let key = |r: Result<Chamber, bpm::crusher::chamber::ChamberError>| r.err().map(|e| (e.key, e.message)).unwrap();
    assert_eq!(key(Chamber::new(m.clone(), c.clone(), 0.16, 0.0, 4.3e-3, None, Some(0.0))).0, "crusher.css");
    assert_eq!(key(Chamber::new(m.clone(), c.clone(), 0.16, 2.2e-3, -1.0, None, Some(0.0))).0, "crusher.throw");
    // A throw so large that the mantle reaches the concave elsewhere in the chamber.
    let (k, msg) = key(Chamber::new(m.clone(), mm(&[[50.1, -2.0], [49.5, 0.0], [26.0, 40.0]]), 0.16, 2.2e-3, 4.3e-3, Some(0.0), Some(0.0)));
    assert_eq!(k, "crusher.throw", "{msg}");
    let crossing = mm(&[[50.1, -2.0], [49.5, 0.0], [20.0, 40.0]]);
    assert_eq!(key(Chamber::new(m.clone(), crossing, 0.16, 2.2e-3, 4.3e-3, None, Some(0.0))).0, "crusher.concave_profile");
}

#[test]
fn free_head_spin_follows_the_torque_balance() {
    let ch = b90(2.2e-3, 4.3e-3);
    let (inertia, friction) = (2e-3, 0.05);
    let n = Nutation::new(ch.pivot, ch.gamma, TAU * 10.0, 0.0, HeadSpin::Free { inertia, friction_torque: friction, viscous: 0.0 });
    let dt = 1e-5;
    // Below the bearing's Coulomb torque the mantle stays put.
    for k in 0..1000 {
        n.advance_free_spin(k as f64 * dt, dt, 0.8 * friction);
    }
    assert_eq!(n.spin_state().rate, 0.0);
    // Above it: φ̈ = (T − T_f)/I, so φ̇ and φ grow linearly and quadratically.
    let torque = 0.3;
    let steps = 2000;
    let t0 = 1000.0 * dt;
    for k in 0..steps {
        n.advance_free_spin(t0 + k as f64 * dt, dt, torque);
    }
    let t = steps as f64 * dt;
    let acc = (torque - friction) / inertia;
    let s = n.spin_state();
    assert!((s.rate - acc * t).abs() < 1e-9 * acc * t, "rate {} vs {}", s.rate, acc * t);
    let phi = s.angle_at(t0 + t);
    assert!((phi - 0.5 * acc * t * t).abs() < 1e-3 * 0.5 * acc * t * t, "φ {phi} vs {}", 0.5 * acc * t * t);
    // The twist carries the spin: ω·m̂ = φ̇ − ω(1 − cos γ).
    let (w, _) = n.twist(t0 + t);
    let axial = w.dot(&n.axis(t0 + t));
    assert!((axial - (s.rate - n.omega * (1.0 - ch.gamma.cos()))).abs() < 1e-9);
    // Released, friction brings it to rest without reversing.
    for k in 0..100_000 {
        n.advance_free_spin(t0 + t + k as f64 * dt, dt, 0.0);
    }
    assert_eq!(n.spin_state().rate, 0.0);
}
