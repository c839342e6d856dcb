//! Parallel bond (Potyondy & Cundall 2004) against closed forms: each loading mode alone, the
//! failure criteria, objectivity under rigid motion, energy conservation and the energy
//! released at failure.

mod common;
use bpm::Vec3;
use bpm::scene::Scene;
use common::*;

const R: f64 = 1e-3;
const GAP: f64 = 1e-5;
/// Heavy spheres: prescribed velocities stay as set (forces change them by < 1e-12).
const HEAVY: f64 = 1e20;
const DT: f64 = 1e-7;

fn pair(params: &bpm::bond::BondParams) -> Scene {
    let x = R + 0.5 * GAP;
    bonded_scene(&[(Vec3::new(-x, 0.0, 0.0), Vec3::zeros(), R), (Vec3::new(x, 0.0, 0.0), Vec3::zeros(), R)], HEAVY, params, 2.0 * GAP, settings(DT, Vec3::zeros()))
}

fn strong() -> bpm::bond::BondParams {
    seed_bond_params(1e30, 1e30)
}

#[test]
fn each_loading_mode_alone_matches_its_closed_form() {
    let p = strong();
    let rb = R;
    let area = std::f64::consts::PI * rb * rb;
    let inertia = std::f64::consts::PI * rb.powi(4) / 4.0;
    let polar = 2.0 * inertia;
    let steps = 1000;
    let t = steps as f64 * DT;

    // Axial: F = k̄n A ΔL (tension pulls sphere 0 towards +x).
    let mut s = pair(&p);
    drive(&mut s, steps, Vec3::new(1e-2, 0.0, 0.0), Vec3::zeros());
    let expected = p.normal_stiffness * area * 1e-2 * t;
    let got = s.particles.force[0].x;
    eprintln!("axial: F = {got:e}, k̄n A ΔL = {expected:e}");
    assert!(rel_err(got, expected) < 0.01);

    // Shear: F = k̄s A Δs (the frame turns by Δs/d ≈ 5e-4 rad; compare magnitudes).
    let mut s = pair(&p);
    drive(&mut s, steps, Vec3::new(0.0, 1e-3, 0.0), Vec3::zeros());
    let expected = p.shear_stiffness * area * 1e-3 * t;
    let got = s.bonds.models.parallel.force_s.get(0).norm();
    eprintln!("shear: F = {got:e}, k̄s A Δs = {expected:e}");
    assert!(rel_err(got, expected) < 0.01);
    assert!(rel_err(s.particles.force[0].y, expected) < 0.01);

    // Bending: M = k̄n I θ (opposite spins about z: no shear at the contact point).
    let mut s = pair(&p);
    drive(&mut s, steps, Vec3::zeros(), Vec3::new(0.0, 0.0, 1.0));
    let expected = p.normal_stiffness * inertia * 1.0 * t;
    let got = s.particles.torque[0].z;
    eprintln!("bending: M = {got:e}, k̄n I θ = {expected:e}; shear force {:e}", s.bonds.models.parallel.force_s.get(0).norm());
    assert!(rel_err(got, expected) < 0.01);
    assert!(s.bonds.models.parallel.force_s.get(0).norm() < 1e-9 * p.shear_stiffness * area * 1e-6);

    // Twist: M = k̄s J θ.
    let mut s = pair(&p);
    drive(&mut s, steps, Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0));
    let expected = p.shear_stiffness * polar * 1.0 * t;
    let got = s.particles.torque[0].x;
    eprintln!("twist: M = {got:e}, k̄s J θ = {expected:e}");
    assert!(rel_err(got, expected) < 0.01);
}

/// Loads until the bond breaks; returns the failure event.
fn load_to_failure(params: &bpm::bond::BondParams, v_rel: Vec3, w_rel: Vec3, max_steps: usize) -> (Scene, Option<bpm::bond::BondFailure>) {
    let mut s = pair(params);
    for _ in 0..max_steps {
        drive(&mut s, 1, v_rel, w_rel);
        if let Some(f) = s.take_failures().pop() {
            return (s, Some(f));
        }
    }
    (s, None)
}

#[test]
fn bonds_fail_exactly_at_the_criterion() {
    use bpm::bond::FailureMode;
    let (sc, tc) = (36e6, 24e6);
    let p = seed_bond_params(sc, tc);
    let area = std::f64::consts::PI * R * R;
    let inertia = std::f64::consts::PI * R.powi(4) / 4.0;

    // Pure tension: F̄n/A reaches σ̄c.
    let (_, f) = load_to_failure(&p, Vec3::new(1e-2, 0.0, 0.0), Vec3::zeros(), 1_000_000);
    let f = f.expect("tension failure");
    assert_eq!(f.mode, FailureMode::Tension);
    // The failing increment is small: the stress at failure is σ̄c within one increment.
    let increment = p.normal_stiffness * 1e-2 * DT;
    eprintln!("tension: σmax = {:e} at failure, σ̄c = {sc:e} (increment {increment:e} Pa)", f.sigma_max);
    assert!(f.sigma_max >= sc && f.sigma_max - sc <= increment * 1.0001);
    assert!(rel_err(f.sigma_max, sc) < 0.01);

    // Pure shear: |F̄s|/A reaches τ̄c.
    let (_, f) = load_to_failure(&p, Vec3::new(0.0, 0.0, 1e-2), Vec3::zeros(), 1_000_000);
    let f = f.expect("shear failure");
    assert_eq!(f.mode, FailureMode::Shear);
    eprintln!("shear: τmax = {:e}, τ̄c = {tc:e}", f.tau_max);
    assert!(rel_err(f.tau_max, tc) < 0.01);

    // Tension plus bending: σ̄max = F̄n/A + |M̄s| R̄/I reaches σ̄c with both parts present.
    let (s, f) = load_to_failure(&p, Vec3::new(5e-3, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0), 1_000_000);
    let f = f.expect("combined failure");
    assert_eq!(f.mode, FailureMode::Tension);
    let fnorm = s.bonds.models.parallel.force_n[0] / area;
    let bend = s.bonds.models.parallel.moment_s.get(0).norm() * R / inertia;
    eprintln!("tension+bending: σmax = {:e} = {fnorm:e} + {bend:e}, σ̄c = {sc:e}", f.sigma_max);
    assert!(rel_err(fnorm + bend, sc) < 0.01);
    assert!(fnorm > 0.2 * sc && bend > 0.2 * sc, "both parts must matter");

    // Pure compression never breaks the bond, even far beyond σ̄c.
    let (s, f) = load_to_failure(&p, Vec3::new(-0.1, 0.0, 0.0), Vec3::zeros(), 8_000);
    assert!(f.is_none(), "compression broke the bond");
    let stress = -s.bonds.models.parallel.force_n[0] / area;
    eprintln!("compression: {stress:e} Pa and intact");
    assert!(stress > 3.0 * sc);
}

#[test]
fn rigidly_moving_bonded_cluster_builds_no_bond_load() {
    // A tetrahedron of four bonded spheres, moved and rotated rigidly through 2 radians.
    let x0 = tetrahedron(2.0 * R + GAP);
    let spheres: Vec<_> = x0.iter().map(|x| (*x, Vec3::zeros(), R)).collect();
    let p = seed_bond_params(36e6, 24e6);
    let mut s = bonded_scene(&spheres, HEAVY, &p, 2.0 * GAP, settings(1e-6, Vec3::zeros()));
    assert_eq!(s.bonds.len(), 6);
    move_rigidly(&mut s, &x0, 100_000, 1e-6);
    let failure_load = 24e6 * std::f64::consts::PI * R * R;
    let worst = (0..6)
        .map(|b| {
            s.bonds.models.parallel.force_n[b]
                .abs()
                .max(s.bonds.models.parallel.force_s.get(b).norm())
                .max((s.bonds.models.parallel.moment_n[b].abs() + s.bonds.models.parallel.moment_s.get(b).norm()) / R)
        })
        .fold(0.0, f64::max);
    eprintln!("rigid motion: worst bond load {worst:e} N vs failure load {failure_load:e} N");
    assert!(worst < 1e-9 * failure_load);
    assert_eq!(s.bonds.intact_count(), 6);
}

#[test]
fn undamped_bonded_pair_conserves_energy_and_failure_releases_stored_energy() {
    let p = strong();
    let x = R + 0.5 * GAP;
    let m = 2650.0;
    // Relative axial, shear and rotational motion, free (no prescribed kinematics).
    let mut s =
        bonded_scene(&[(Vec3::new(-x, 0.0, 0.0), Vec3::new(-0.01, 0.004, 0.0), R), (Vec3::new(x, 0.0, 0.0), Vec3::new(0.01, -0.004, 0.002), R)], m, &p, 2.0 * GAP, settings(2e-9, Vec3::zeros()));
    s.particles.omega[0] = Vec3::new(3.0, 0.0, 5.0);
    s.prepare();
    let total = |s: &Scene| {
        let e = s.energy_report();
        e.kinetic_translational + e.kinetic_rotational + e.elastic
    };
    let e0 = total(&s);
    let mut worst: f64 = 0.0;
    let mut peak_bond: f64 = 0.0;
    for _ in 0..100_000 {
        s.step();
        worst = worst.max((total(&s) - e0).abs() / e0);
        peak_bond = peak_bond.max(s.energy.elastic_bond);
    }
    eprintln!("bonded pair: worst energy drift {worst:e}, peak bond energy {:.3} of total", peak_bond / e0);
    assert!(peak_bond > 0.3 * e0, "the bond must take up a good share of the energy");
    assert!(worst < 1e-4, "energy drift {worst:e}");

    // Failure: the energy in the event equals the stored energy just before the break.
    let weak = seed_bond_params(36e6, 24e6);
    let mut s = pair(&weak);
    let mut before = 0.0;
    let event = loop {
        drive(&mut s, 1, Vec3::new(1e-2, 0.0, 0.0), Vec3::new(0.0, 0.5, 0.0));
        if let Some(f) = s.take_failures().pop() {
            break f;
        }
        before = s.energy.elastic_bond;
    };
    eprintln!("failure energy {:e} J, stored just before {before:e} J", event.energy);
    assert!(rel_err(event.energy, before) < 1e-3);
    assert!(rel_err(s.energy.released_bond_failure, event.energy) < 1e-12);
    assert_eq!(s.energy.elastic_bond, 0.0);
}

#[test]
fn a_spinning_bonded_pair_keeps_its_energy() {
    // Two bonded spheres turning rigidly at 2000 rad/s about an axis across the bond, free.
    // The bond's normal increment is the change of the centre distance: with v_n Δt instead,
    // every step counted |Δd|²/2d of stretch the positions never had (Δd ⊥ d), the bond pulled
    // the pair in and the kinetic energy grew by 1.2e-4 of the total in 100 000 steps (the
    // drift of a spinning bonded rock in flight).
    let r = R;
    let x = r + 0.5 * GAP;
    let w = 2000.0;
    let mut s = bonded_scene(
        &[(Vec3::new(-x, 0.0, 0.0), Vec3::new(0.0, -w * x, 0.0), r), (Vec3::new(x, 0.0, 0.0), Vec3::new(0.0, w * x, 0.0), r)],
        2650.0,
        &strong(),
        2.0 * GAP,
        settings(2e-8, Vec3::zeros()),
    );
    s.particles.omega[0] = Vec3::new(0.0, 0.0, w);
    s.particles.omega[1] = Vec3::new(0.0, 0.0, w);
    s.prepare();
    let e0 = s.energy_report();
    let total = e0.kinetic_translational + e0.kinetic_rotational + e0.elastic;
    let mut worst: f64 = 0.0;
    for _ in 0..100_000 {
        s.step();
        worst = worst.max(s.energy_report().residual.abs() / total);
    }
    eprintln!("spinning bonded pair: worst residual {worst:e} of the total energy, bond tension {:e} N", s.bonds.models.parallel.force_n[0]);
    assert!(worst < 1e-7, "{worst:e}");
    assert!(s.bonds.models.parallel.force_n[0] > 0.0, "the bond holds the pair together");
}
