//! Collision energy spectra (seed 002): each new contact books its impact energy ½ m* vn²
//! once, in the particle–particle or particle–wall histogram, in the right log bin.

mod common;
use bpm::Vec3;
use bpm::walls::{Motion, Wall};
use common::*;

#[test]
fn wall_and_pair_impacts_book_their_kinetic_energy_once() {
    let r = 1e-3;
    // A sphere falling onto a plane at 1.3 m/s (no gravity): one wall collision of ½ m v².
    let v = 1.3;
    let mut s = scene(
        &[(Vec3::new(0.0, 0.0, r + 1e-6), Vec3::new(0.0, 0.0, -v), r)],
        vec![Wall::plane("floor", Vec3::zeros(), Vec3::z(), 0, Motion::Fixed)],
        hertz_table(0.6, 0.3, 0.0),
        settings(1e-8, Vec3::zeros()),
    );
    let m = s.particles.mass[0];
    impact(&mut s, 0, 200_000);
    let (pp, pw) = s.collisions.total();
    assert_eq!((pp, pw), (0, 1));
    let e = 0.5 * m * v * v;
    let k = s.collisions.bin(e).unwrap();
    assert_eq!(s.collisions.wall_count[k], 1);
    // The booked energy is the one at first touch (one step of travel: relative error ~ Δt/t_c).
    let booked = s.collisions.wall_energy[k];
    eprintln!("wall impact: ½mv² = {e:.6e} J, booked {booked:.6e} J");
    assert!(rel_err(booked, e) < 1e-3);
    // Two spheres approaching head-on at ±0.8 m/s: ½ m* (1.6)², m* = m/2.
    let (a, b) = (Vec3::new(-r - 1e-6, 0.0, 0.0), Vec3::new(r + 1e-6, 0.0, 0.0));
    let mut s = scene(&[(a, Vec3::new(0.8, 0.0, 0.0), r), (b, Vec3::new(-0.8, 0.0, 0.0), r)], vec![], hertz_table(0.6, 0.3, 0.0), settings(1e-8, Vec3::zeros()));
    impact(&mut s, 0, 200_000);
    // Run on: the spheres separate and never meet again, so nothing more is booked.
    s.run_steps(10_000);
    let (pp, pw) = s.collisions.total();
    assert_eq!((pp, pw), (1, 0));
    let e = 0.5 * (0.5 * m) * 1.6f64.powi(2);
    let k = s.collisions.bin(e).unwrap();
    assert!(rel_err(s.collisions.particle_energy[k], e) < 1e-3, "{} vs {e}", s.collisions.particle_energy[k]);
}
