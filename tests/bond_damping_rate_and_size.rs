//! The optional bond physics of `[[bond]]` (src/bond/laws.rs) against closed forms: a damped
//! bonded pair rings down with the logarithmic decrement of its damping ratio and the ledger
//! books what the dashpots take; the shortened step keeps a heavily damped bond stable; a
//! rate-dependent bond fails at σ̄c·(1 + C ln(ε̇/ε̇₀)) at the strain rate it is pulled with;
//! a size-dependent family scales each cluster's strengths by (D/D_ref)^−α; bad keys are named.

mod common;
use bpm::Vec3;
use bpm::bond::{BondLaw, RateForm, RateStrength, SizeStrength};
use bpm::scene::Scene;
use common::*;

const R: f64 = 1e-3;
const GAP: f64 = 1e-5;

fn pair(density: f64, params: &bpm::bond::BondParams, dt: f64) -> Scene {
    let x = R + 0.5 * GAP;
    bonded_scene(&[(Vec3::new(-x, 0.0, 0.0), Vec3::zeros(), R), (Vec3::new(x, 0.0, 0.0), Vec3::zeros(), R)], density, params, 2.0 * GAP, settings(dt, Vec3::zeros()))
}

/// Normal stiffness k̄nA and reduced mass of the pair.
fn axial_oscillator(s: &Scene) -> (f64, f64) {
    let area = std::f64::consts::PI * R * R;
    let m = s.particles.mass[0];
    (s.bonds.kn[0] * area, 0.5 * m)
}

#[test]
fn damped_pair_rings_down_with_the_decrement_of_its_damping_ratio() {
    let params = seed_bond_params(1e30, 1e30);
    for zeta in [0.02, 0.1] {
        let mut s = pair(2650.0, &params, 2e-9);
        s.bonds.laws[0] = BondLaw { damping_ratio: zeta, rate: None, model: Default::default() };
        let (k, m_red) = axial_oscillator(&s);
        let omega = (k / m_red).sqrt();
        // Opposite velocities along the bond: a pure axial oscillation (1 m/s → ~1 µm, the
        // 10 µm gap never closes, so only the bond acts).
        s.particles.vel[0] = Vec3::new(-0.5, 0.0, 0.0);
        s.particles.vel[1] = Vec3::new(0.5, 0.0, 0.0);
        let period = std::f64::consts::TAU / omega;
        let steps = (6.0 * period / s.settings.dt) as usize;
        let mut peaks = Vec::new();
        let (mut prev, mut prev2) = (0.0f64, 0.0f64);
        for _ in 0..steps {
            s.step();
            let f = s.bonds.models.parallel.force_n[0];
            if prev > prev2 && prev > f && prev > 0.0 {
                peaks.push(prev);
            }
            prev2 = prev;
            prev = f;
        }
        assert!(peaks.len() >= 4, "{peaks:?}");
        // Logarithmic decrement of the spring force between successive tension peaks.
        let n = peaks.len() - 1;
        let delta = (peaks[0] / peaks[n]).ln() / n as f64;
        let expected = std::f64::consts::TAU * zeta / (1.0 - zeta * zeta).sqrt();
        let e = s.energy_report();
        eprintln!(
            "ζ = {zeta}: decrement {delta:.5} vs 2πζ/√(1−ζ²) = {expected:.5} ({:+.3} %); dashpots {:.4e} J, residual {:.3e} J",
            100.0 * (delta / expected - 1.0),
            s.energy.dissipated_bond_damping,
            e.residual
        );
        assert!(rel_err(delta, expected) < 0.01, "decrement {delta} vs {expected}");
        // The ledger: the dashpots took what the pair lost, to 1e-6 of it at this fine step.
        assert!(e.residual.abs() < 1e-6 * s.energy.dissipated_bond_damping, "residual {} vs dissipated {}", e.residual, s.energy.dissipated_bond_damping);
    }
}

#[test]
fn every_mode_of_a_damped_bond_is_damped_and_booked() {
    let params = seed_bond_params(1e30, 1e30);
    let mut s = pair(2650.0, &params, 2e-9);
    s.bonds.laws[0] = BondLaw { damping_ratio: 0.3, rate: None, model: Default::default() };
    // Shear, twist and bending at once, with no net momentum or angular momentum: spins s on
    // both spheres cancel the orbital angular momentum m x ex × (v1 − v0), so the pair must
    // come to rest.
    let (v1, a) = (Vec3::new(0.0, 0.3, -0.1), Vec3::new(200.0, 80.0, -150.0));
    let x = s.particles.pos[1].x;
    let orbital = Vec3::x().cross(&(v1 * 2.0)) * (s.particles.mass[0] * x);
    let spin = -orbital / (2.0 * s.particles.inertia[0]);
    s.particles.vel[0] = -v1;
    s.particles.vel[1] = v1;
    s.particles.omega[0] = a + spin;
    s.particles.omega[1] = -a + spin;
    s.step();
    let e0 = s.energy_report();
    let start = e0.kinetic_translational + e0.kinetic_rotational + e0.elastic;
    s.run_steps(20_000);
    let e = s.energy_report();
    let now = e.kinetic_translational + e.kinetic_rotational + e.elastic;
    eprintln!("all modes, ζ = 0.3: energy {start:.4e} → {now:.4e} J, dashpots {:.4e} J, residual {:.3e}", s.energy.dissipated_bond_damping, e.residual);
    assert!(now < 0.02 * start);
    assert!(e.residual.abs() < 0.01 * s.energy.dissipated_bond_damping);
}

/// A pair at the step bpm chooses for it (safety 0.2 on the damping-shortened critical step).
fn production_step_run(zeta: f64) -> (Scene, f64) {
    let params = seed_bond_params(1e30, 1e30);
    let mut s = pair(2650.0, &params, 1.0);
    let law = BondLaw { damping_ratio: zeta, rate: None, model: Default::default() };
    s.bonds.laws[0] = law;
    // The time step bpm would choose: 0.2 × √(m/k) × (√(1+ζ²) − ζ) of the worse mode of
    // either sphere (here the translation of one sphere on one bond: ζ_node = ζ/√2).
    let dt = 0.2 * s.bonds.time_scale(&s.particles);
    let (k, _) = axial_oscillator(&s);
    let plain = (s.particles.mass[0] / k).sqrt();
    assert!(dt < 0.2 * plain && dt > 0.2 * plain * ((1.0 + zeta * zeta).sqrt() - zeta) * 0.5, "{dt}");
    s.settings.dt = dt;
    s.particles.vel[0] = Vec3::new(-0.5, 0.2, 0.0);
    s.particles.vel[1] = Vec3::new(0.5, -0.2, 0.0);
    s.particles.omega[1] = Vec3::new(0.0, 0.0, 300.0);
    s.run_steps(20_000);
    let e = s.energy_report();
    let share = e.residual.abs() / s.energy.dissipated_bond_damping;
    eprintln!(
        "ζ = {zeta} at Δt = {dt:.3e} s: residual {:.3e} J = {:.2} % of the dashpots' {:.4e} J, bond force {:.3e} N",
        e.residual,
        100.0 * share,
        s.energy.dissipated_bond_damping,
        s.bonds.models.parallel.force_n[0]
    );
    assert!(s.find_non_finite().is_none());
    (s, share)
}

#[test]
fn damped_bond_is_stable_and_booked_at_the_production_step() {
    // At bpm's (coarse) step the dashpots' booking (the trapezoid over the two half kicks a
    // dashpot force acts in, force.rs) closes the ledger to 1 % at light damping; the
    // remainder grows with ζΔt like the integrator's own error (at a fine step: 1e-9, above).
    for (zeta, tolerance) in [(0.1, 0.01), (0.5, 0.02), (1.0, 0.03)] {
        let (s, share) = production_step_run(zeta);
        assert!(share < tolerance, "ζ = {zeta}: residual {share}");
        assert!(s.bonds.models.parallel.force_n[0].abs() < 1e-2);
    }
    // Heavily overdamped: still stable and at rest.
    let (s, share) = production_step_run(4.0);
    assert!(s.bonds.models.parallel.force_n[0].abs() < 1e-3, "overdamped bond still loaded: {}", s.bonds.models.parallel.force_n[0]);
    assert!(share < 0.05);
}

/// Pulls the pair apart at relative speed `v` (heavy spheres keep it) and returns the bond
/// stress σ = k̄n·v·t at the failure step and the filtered strain rate at failure.
fn pull_to_failure(law: BondLaw, v: f64, sigma_c: f64) -> (f64, f64) {
    let params = seed_bond_params(sigma_c, 1e30);
    let dt = 2e-9;
    let mut s = pair(1e20, &params, dt);
    s.bonds.laws[0] = law;
    for step in 1..10_000_000u64 {
        s.particles.vel[0] = Vec3::new(-0.5 * v, 0.0, 0.0);
        s.particles.vel[1] = Vec3::new(0.5 * v, 0.0, 0.0);
        s.step();
        let failures = s.take_failures();
        if let Some(f) = failures.first() {
            return (params.normal_stiffness * v * step as f64 * dt, f.strain_rate);
        }
    }
    panic!("no failure");
}

#[test]
fn rate_dependent_bond_fails_at_its_dynamic_strength() {
    let sigma_c = 2e6;
    let d = 2.0 * R + GAP;
    for form in [RateForm::LogLinear, RateForm::Power] {
        let rate = RateStrength { form, coefficient: 0.1, reference_rate: 10.0, static_rate: None, filter_time: 1e-6 };
        let law = BondLaw { damping_ratio: 0.0, rate: Some(rate), model: Default::default() };
        for v in [0.005, 0.02, 0.2] {
            let (sigma, measured_rate) = pull_to_failure(law, v, sigma_c);
            let eps = v / d;
            let expected = sigma_c * rate.factor(eps);
            eprintln!("{form:?} C = 0.1, ε̇ = {eps:.3} 1/s (filtered {measured_rate:.3}): σ at failure {sigma:.5e} vs σ̄c·factor {expected:.5e} ({:+.3} %)", 100.0 * (sigma / expected - 1.0));
            assert!(rel_err(measured_rate, eps) < 3e-3);
            // One step of loading is ≤ 1e-4 of the strength here.
            assert!(rel_err(sigma, expected) < 0.005);
        }
    }
    // Without a rate law the same pulls fail at σ̄c whatever the speed.
    for v in [0.005, 0.2] {
        let (sigma, r) = pull_to_failure(BondLaw::default(), v, sigma_c);
        assert!(rel_err(sigma, sigma_c) < 0.005 && r == 0.0);
    }
}

#[test]
fn size_dependent_family_scales_each_clusters_strength() {
    use bpm::bond::{BondFamily, BondRadius, BondRule, StrengthScatter, create_family};
    use rand::SeedableRng;
    // Two bonded pairs, radii 1 mm and 2 mm, clusters 0 and 1.
    let mut p = particles(
        &[
            (Vec3::new(0.0, 0.0, 0.0), Vec3::zeros(), 1e-3),
            (Vec3::new(2.0e-3, 0.0, 0.0), Vec3::zeros(), 1e-3),
            (Vec3::new(0.0, 0.1, 0.0), Vec3::zeros(), 2e-3),
            (Vec3::new(4.0e-3, 0.1, 0.0), Vec3::zeros(), 2e-3),
        ],
        2650.0,
    );
    p.cluster = vec![0, 0, 1, 1];
    let d = [bpm::bond::laws::equivalent_diameter(2.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9), bpm::bond::laws::equivalent_diameter(2.0 * 4.0 / 3.0 * std::f64::consts::PI * 8e-9)];
    for size in [SizeStrength::Power { exponent: 0.25, reference_size: 3e-3 }, SizeStrength::Bazant { transition_size: 1e-3, reference_size: 3e-3 }] {
        let fam = BondFamily {
            rule: BondRule::Gap(1e-6),
            radius: BondRadius::Multiplier(1.0),
            params: seed_bond_params(36e6, 24e6),
            scatter: StrengthScatter::None,
            law: BondLaw::default(),
            size: Some(size),
        };
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
        let b = create_family(&p, |_| true, &fam, &mut rng);
        assert_eq!(b.len(), 2);
        for (k, dk) in d.iter().enumerate() {
            let f = size.factor(*dk);
            eprintln!("{size:?}: cluster {k}, D = {:.3} mm: σ̄c {:.4e} = 36e6 × {f:.5}", dk * 1e3, b.sigma_c[k]);
            assert!(rel_err(b.sigma_c[k], 36e6 * f) < 1e-12 && rel_err(b.tau_c[k], 24e6 * f) < 1e-12);
        }
        assert!(b.sigma_c[1] < b.sigma_c[0]);
    }
    // Power law: exactly (D/D_ref)^−α.
    let expected = (d[1] / 3e-3).powf(-0.25);
    assert!(rel_err(SizeStrength::Power { exponent: 0.25, reference_size: 3e-3 }.factor(d[1]), expected) < 1e-14);
}

#[test]
fn bond_physics_keys_parse_and_bad_values_name_the_key() {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/ucs-small.toml")).unwrap();
    let file = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/x.toml"));
    let with = |extra: &str| base.replace("shear_strength = 54.0e6\n", &format!("shear_strength = 54.0e6\n{extra}\n"));
    let ok = with("damping_ratio = 0.2\nrate_strength = { coefficient = 0.05, reference_rate = 10.0 }\nsize_strength = { form = \"bazant\", transition_size = 0.002, reference_size = 0.005 }");
    let loaded = bpm::config::parse(&ok, &file).expect("valid");
    assert_eq!(loaded.scenario.bonds[0].damping_ratio, 0.2);
    for (extra, key) in [
        ("damping_ratio = -1.0", "bond[0].damping_ratio"),
        ("rate_strength = { coefficient = 2.0, reference_rate = 10.0 }", "bond[0].rate_strength.coefficient"),
        ("rate_strength = { coefficient = 0.1, reference_rate = 0.0 }", "bond[0].rate_strength.reference_rate"),
        ("rate_strength = { coefficient = 0.1, reference_rate = 10.0, static_rate = 20.0 }", "bond[0].rate_strength.static_rate"),
        ("size_strength = { form = \"power\", exponent = 0.2, reference_size = -1.0 }", "bond[0].size_strength.reference_size"),
    ] {
        let e = bpm::config::parse(&with(extra), &file).expect_err(extra).to_string();
        eprintln!("{extra} → {e}");
        assert!(e.contains(key), "{e}");
    }
    let e = bpm::config::parse(&with("size_strength = { form = \"cubic\", reference_size = 0.005 }"), &file).expect_err("unknown form").to_string();
    assert!(e.contains("cubic") && e.contains("power") && e.contains("bazant"), "{e}");
}
