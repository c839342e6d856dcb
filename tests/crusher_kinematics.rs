//! Cone crusher kinematics and power (DESIGN §4.7): the solved tilt and concave height give the
//! configured CSS and throw over a cycle; the mantle's velocity field is the exact derivative
//! of its motion; head spin is zero without it and follows a prescribed ratio; the radial-
//! torque power equals the F·v power for radial forces and differs by the transverse work
//! otherwise (seed 001 §2).

use bpm::Vec3;
use bpm::crusher::liner::Profile;
use bpm::crusher::{Chamber, HeadSpin, Nutation};
use bpm::walls::{Eccentric, RigidMotion};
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

/// Seed 004 §2.2: without counter-rotation the closed side sweeps round and drags the bed
/// sideways at ≈ e·ω (e = γ × depth below the pivot); the rolling ratio cancels it at the CSS
/// height. Measured from the mantle's poses by central differences of a material point on
/// its surface at the closed side (independent of the twist formula), over the lowest 10 mm
/// of the chamber where the rocks are nipped.
#[test]
fn rolling_counter_rotation_removes_the_closed_side_slip() {
    let ch = b90(2.2e-3, 4.3e-3);
    let hz = 10.0;
    let k = ch.rolling_ratio().unwrap();
    let slip_of = |spin: HeadSpin| {
        let n = nutation(&ch, hz, spin);
        let mut acc = 0.0;
        let mut count = 0;
        for t in [0.0, 0.031, 0.077] {
            let (r, c) = n.pose(t);
            let th = n.closed_side_azimuth(t);
            for j in 0..=10 {
                let z = ch.css_height + 1e-3 * j as f64;
                let rho = bpm::crusher::chamber::mantle_radius_world(&ch.mantle, &r, &c, th, z).unwrap();
                let x = Vec3::new(rho * th.cos(), rho * th.sin(), z);
                let body = r.transpose() * (x - c);
                let pos = |t: f64| {
                    let (r, c) = n.pose(t);
                    r * body + c
                };
                let h = 1e-7;
                let v = (pos(t + h) - pos(t - h)) / (2.0 * h);
                acc += v.dot(&Vec3::new(-th.sin(), th.cos(), 0.0));
                count += 1;
            }
        }
        acc / count as f64
    };
    let wobble = slip_of(HeadSpin::None);
    let rolling = slip_of(HeadSpin::Ratio(k));
    // e·ω at the CSS height: γ × (pivot − z) × ω, the lowest 10 mm average 5 mm higher.
    let e_omega = ch.gamma * (ch.pivot.z - ch.css_height - 5e-3) * TAU * hz;
    eprintln!("rolling ratio {k:.5}; closed-side slip: wobble only {:.1} mm/s (e·ω {:.1}), rolling {:.2} mm/s", wobble * 1e3, e_omega * 1e3, rolling * 1e3);
    assert!(k < 0.0 && k > -0.2, "a counter-rotation of a few per cent: {k}");
    assert!((wobble.abs() - e_omega).abs() < 0.05 * e_omega, "wobble-only slip {wobble} vs e·ω {e_omega}");
    assert!(rolling.abs() < 0.1 * wobble.abs(), "rolling slip {rolling} vs wobble {wobble}");
    // The closed form the summary reports agrees with the measured poses.
    let n = nutation(&ch, hz, HeadSpin::None);
    let s0 = ch.closed_side_slip(&n, 0.0, ch.css_height, 0.0).unwrap();
    assert!((s0.abs() - ch.gamma * ch.pivot.z * TAU * hz).abs() < 0.05 * s0.abs());
}

/// The eccentric's power −ω T_z against Σ F·v for arbitrary forces on the mantle surface:
/// Σ F·v = −ω T_z + (ω − φ̇) T·m̂ exactly (nutation.rs), so they agree when the forces exert
/// no torque about the mantle axis, and for purely radial forces −ω T_z is seed 001's
/// radial-torque power.
#[test]
fn eccentric_power_is_the_drive_torque_times_omega() {
    let ch = b90(2.2e-3, 4.3e-3);
    let ecc = Eccentric { pivot: ch.pivot };
    for spin in [HeadSpin::None, HeadSpin::Ratio(-0.04)] {
        let n = nutation(&ch, 10.0, spin);
        let phidot = if let HeadSpin::Ratio(k) = spin { k * n.omega } else { 0.0 };
        for t in [0.0, 0.017, 0.061] {
            let (r, c) = n.pose(t);
            let (w, _) = n.twist(t);
            let m = n.axis(t);
            let (mut torque, mut p_fv, mut radial_torque) = (Vec3::zeros(), 0.0, 0.0);
            for (k, (theta, z)) in [(0.3, 0.004), (1.9, 0.015), (-2.2, 0.03), (3.0, 0.022)].into_iter().enumerate() {
                let rho = bpm::crusher::chamber::mantle_radius_world(&ch.mantle, &r, &c, theta, z).unwrap();
                let a = Vec3::new(rho * f64::cos(theta), rho * f64::sin(theta), z);
                // Forces of particles on the mantle: inward push, friction and a vertical part.
                let f = Vec3::new(-f64::cos(theta), -f64::sin(theta), 0.0) * (80.0 + 10.0 * k as f64) + Vec3::new(-f64::sin(theta), f64::cos(theta), 0.0) * 25.0 + Vec3::z() * 15.0;
                torque += (a - ch.pivot).cross(&f);
                p_fv -= f.dot(&w.cross(&(a - ch.pivot)));
                radial_torque += ecc.radial_torque(&m, &a, &f);
            }
            let p_ecc = n.eccentric_power(&torque);
            let expect = p_ecc + (n.omega - phidot) * torque.dot(&m);
            eprintln!("{spin:?} t {t}: F·v {p_fv:.4} W, eccentric {p_ecc:.4} W, radial {:.4} W", -n.omega * radial_torque);
            assert!((p_fv - expect).abs() < 1e-9 * p_fv.abs().max(1.0), "{p_fv} vs {expect}");
            // Tangential friction about the mantle axis: the figures differ here.
            assert!((p_fv - p_ecc).abs() > 0.01 * p_ecc.abs());
        }
    }
    // Radial forces only: the eccentric power is the radial-torque power.
    let n = nutation(&ch, 10.0, HeadSpin::None);
    let (r, c) = n.pose(0.02);
    let m = n.axis(0.02);
    let z = 0.01;
    let theta = 0.7;
    let rho = bpm::crusher::chamber::mantle_radius_world(&ch.mantle, &r, &c, theta, z).unwrap();
    let a = Vec3::new(rho * f64::cos(theta), rho * f64::sin(theta), z);
    let o_prime = ch.pivot + m * ((z - ch.pivot.z) / m.z);
    let mut er = a - o_prime;
    er.z = 0.0;
    let f = -er.normalize() * 100.0;
    let tz = (a - ch.pivot).cross(&f);
    assert!((n.eccentric_power(&tz) - (-n.omega * ecc.radial_torque(&m, &a, &f))).abs() < 1e-9 * n.eccentric_power(&tz).abs());
}

/// A sphere beyond the concave by more than its diameter, or outside the section's wedge by as
/// much, has left the machine; one inside, touching the liner, or below the exit has not.
#[test]
fn escaped_spheres_are_those_beyond_the_concave_or_the_section() {
    let ch = b90(2.2e-3, 4.3e-3);
    let r = 0.5e-3;
    let at = |rho: f64, deg: f64, z: f64| Vec3::new(rho * deg.to_radians().cos(), rho * deg.to_radians().sin(), z);
    // The concave at z = 20 mm (43.5 mm before the CSS adjustment moved it).
    let wall = ch.concave.radius_at(0.02).unwrap();
    assert!((wall - 43.5e-3).abs() < 3e-3, "{wall}");
    assert!(!ch.escaped(&at(wall - r, 5.0, 0.02), r, 40.0), "touching the liner from inside");
    assert!(!ch.escaped(&at(wall + 1.9 * r, 5.0, 0.02), r, 40.0), "still within a diameter of it");
    assert!(ch.escaped(&at(wall + 2.1 * r, 5.0, 0.02), r, 40.0), "beyond it by more than a diameter");
    assert!(ch.escaped(&at(0.158, 5.8, 0.006), r, 40.0), "the fragment the 20 Hz run flung out");
    assert!(!ch.escaped(&at(0.158, 5.8, -0.001), r, 40.0), "below the exit: discharge's business");
    // The section's side at 20°: 2r of arc outside at ρ = 40 mm is 1.43°.
    assert!(!ch.escaped(&at(0.04, 21.3, 0.02), r, 40.0));
    assert!(ch.escaped(&at(0.04, -21.5, 0.02), r, 40.0));
    assert!(!ch.escaped(&at(0.04, 100.0, 0.02), r, 360.0), "a full circle has no sides");
}
