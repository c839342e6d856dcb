//! Flat joints (Potyondy 2012; bond/flat_joint.rs) against closed forms on one interface:
//! the four elastic stiffnesses of the discretised interface, element-by-element failure under
//! growing bending, residual friction after breakage, the rolling resistance of a broken
//! interface under compression (which a broken parallel bond does not have), a gapped interface
//! that carries nothing until it closes, objectivity under rigid motion, and the energy balance
//! of a bonded block broken on a plane.

mod common;
use bpm::Vec3;
use bpm::bond::{BondFamily, BondLaw, BondParams, BondRadius, BondRule, FlatJoint, StrengthScatter};
use bpm::contact::ContactModel;
use bpm::scene::Scene;
use common::*;

const R: f64 = 1e-3;
const GAP: f64 = 1e-5;
const HEAVY: f64 = 1e20;
const DT: f64 = 1e-7;

fn joint(radial: u32, angular: u32) -> FlatJoint {
    FlatJoint { radial, angular, ..Default::default() }
}

fn params(sigma_c: f64, cohesion: f64) -> BondParams {
    seed_bond_params(sigma_c, cohesion)
}

/// Spheres in cluster 0 joined by flat joints wherever their gap is at most `gap`.
fn fj_scene(spheres: &[(Vec3, Vec3, f64)], density: f64, p: &BondParams, fj: FlatJoint, gap: f64, dt: f64, walls: Vec<bpm::walls::Wall>) -> Scene {
    let mut m = rock();
    m.density = density;
    fj_scene_of(m, spheres, p, fj, gap, dt, walls)
}

fn fj_scene_of(m: bpm::material::Material, spheres: &[(Vec3, Vec3, f64)], p: &BondParams, fj: FlatJoint, gap: f64, dt: f64, walls: Vec<bpm::walls::Wall>) -> Scene {
    let density = m.density;
    let table = table_with(m, |a, b| ContactModel::hertz_mindlin(a, b, 0.5, 0.5, 0.0));
    let mut parts = particles(spheres, density);
    for c in &mut parts.cluster {
        *c = 0;
    }
    use rand::SeedableRng;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    let family = BondFamily {
        rule: BondRule::Gap(gap),
        radius: BondRadius::Multiplier(1.0),
        params: p.clone(),
        scatter: StrengthScatter::None,
        law: BondLaw { damping_ratio: 0.0, rate: None, model: bpm::bond::ModelLaw::FlatJoint(fj) },
        size: None,
    };
    let bonds = bpm::bond::create_family(&parts, |_| true, &family, &mut rng);
    let mut scene = Scene::new(parts, walls, table, settings(dt, Vec3::zeros())).expect("valid scene");
    scene.set_bonds(bonds);
    scene
}

fn pair(p: &BondParams, fj: FlatJoint) -> Scene {
    let x = R + 0.5 * GAP;
    fj_scene(&[(Vec3::new(-x, 0.0, 0.0), Vec3::zeros(), R), (Vec3::new(x, 0.0, 0.0), Vec3::zeros(), R)], HEAVY, p, fj, 2.0 * GAP, DT, vec![])
}

/// Global centroids (relative to the interface centre) and areas of bond 0's elements.
fn centroids(s: &Scene) -> Vec<(Vec3, f64)> {
    let j = &s.bonds.models.flat_joint;
    let n = s.bonds.normal.get(0);
    let e1 = j.axis[0];
    let e2 = n.cross(&e1);
    j.of(0).iter().map(|e| (e1 * e.x + e2 * e.y, e.area)).collect()
}

fn broken(s: &Scene) -> usize {
    s.bonds.models.flat_joint.of(0).iter().filter(|e| !e.bonded).count()
}

#[test]
fn the_discretised_interface_has_the_closed_form_stiffnesses() {
    let p = params(1e30, 1e30);
    let fj = joint(2, 6);
    let steps = 1000;
    let t = steps as f64 * DT;
    let area = std::f64::consts::PI * R * R;
    // Σ A_e ρ_e² of the elements: bending takes half of it about any in-plane axis (6 equal
    // sectors), twist all of it.
    let second: f64 = fj.layout(R).iter().map(|(x, y, a)| a * (x * x + y * y)).sum();
    // It approaches the disc's polar moment πR⁴/2 from below as the elements get finer.
    assert!(second < std::f64::consts::PI * R.powi(4) / 2.0 && second > 0.6 * std::f64::consts::PI * R.powi(4) / 2.0);

    let mut s = pair(&p, fj);
    drive(&mut s, steps, Vec3::new(1e-2, 0.0, 0.0), Vec3::zeros());
    let expected = p.normal_stiffness * area * 1e-2 * t;
    eprintln!("axial: {:e} vs k̄n A ΔL = {expected:e}", s.particles.force[0].x);
    assert!(rel_err(s.particles.force[0].x, expected) < 1e-6);

    let mut s = pair(&p, fj);
    drive(&mut s, steps, Vec3::new(0.0, 1e-3, 0.0), Vec3::zeros());
    let expected = p.shear_stiffness * area * 1e-3 * t;
    eprintln!("shear: {:e} vs k̄s A Δs = {expected:e}", s.particles.force[0].y);
    assert!(rel_err(s.particles.force[0].y, expected) < 0.01);

    let mut s = pair(&p, fj);
    drive(&mut s, steps, Vec3::zeros(), Vec3::new(0.0, 0.0, 1.0));
    let expected = p.normal_stiffness * 0.5 * second * t;
    eprintln!("bending: {:e} vs k̄n ½ΣA_eρ_e² θ = {expected:e}", s.particles.torque[0].z);
    assert!(rel_err(s.particles.torque[0].z, expected) < 1e-6);
    assert!(s.particles.force[0].norm() < 1e-9 * p.normal_stiffness * area * R * t);

    let mut s = pair(&p, fj);
    drive(&mut s, steps, Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0));
    let expected = p.shear_stiffness * second * t;
    eprintln!("twist: {:e} vs k̄s ΣA_eρ_e² θ = {expected:e}", s.particles.torque[0].x);
    assert!(rel_err(s.particles.torque[0].x, expected) < 1e-6);
}

#[test]
fn elements_break_one_by_one_as_the_bending_grows() {
    // Rotation about z opens the elements on one side in proportion to their distance from
    // the axis: element e breaks at θ_e = σc / (k̄n d_e), d_e its lever on the open side.
    let sc = 20e6;
    let p = params(sc, 1e30);
    let mut s = pair(&p, joint(2, 8));
    let spin = 2.0; // rad/s
    drive(&mut s, 1, Vec3::zeros(), Vec3::new(0.0, 0.0, spin));
    let els = centroids(&s);
    // Opening at r under a rotation θ ẑ of sphere 1 against 0 at the contact: (θ ẑ × r)·x̂ = −θ r_y.
    let thresholds: Vec<f64> = els.iter().filter(|(r, _)| r.y < 0.0).map(|(r, _)| sc / (p.normal_stiffness * -r.y)).collect();
    assert!(thresholds.len() == 8, "half the 16 elements open");
    let mut seen = Vec::new();
    let mut last = 0;
    let mut steps = 1;
    while steps < 2_000_000 && last < 8 {
        drive(&mut s, 200, Vec3::zeros(), Vec3::new(0.0, 0.0, spin));
        steps += 200;
        let theta = spin * steps as f64 * DT;
        let b = broken(&s);
        if b != last {
            seen.push((theta, b));
            last = b;
        }
        // Every element whose threshold lies a step's rotation behind is broken, none ahead.
        let step = spin * 200.0 * DT;
        let due = thresholds.iter().filter(|&&t| t <= theta - step).count();
        let possible = thresholds.iter().filter(|&&t| t <= theta + step).count();
        assert!(b >= due && b <= possible, "θ = {theta:e}: {b} broken, {due}..{possible} expected");
    }
    eprintln!("broken elements as θ grows: {seen:?}");
    assert_eq!(last, 8, "the open half broke");
    assert!(seen.len() >= 2, "elements break at more than one rotation (two rings)");
    // The closed half stays bonded and compressed: the broken interface still holds a moment.
    assert!(s.bonds.intact[0]);
    assert!(s.particles.torque[0].z > 0.0);
}

#[test]
fn a_broken_interface_slides_with_residual_friction_and_books_it() {
    // A slit interface (every element unbonded, no gap) pressed by δ and then sheared: the
    // shear force levels off at μ k̄n A δ, and the friction booked is μ F_n × the slip.
    let mut fj = joint(1, 4);
    fj.slit_fraction = 1.0;
    let p = params(20e6, 20e6);
    let mut s = pair(&p, fj);
    let area = std::f64::consts::PI * R * R;
    let (v_press, n_press) = (-1e-3, 2000);
    drive(&mut s, n_press, Vec3::new(v_press, 0.0, 0.0), Vec3::zeros());
    let delta = -v_press * n_press as f64 * DT;
    let normal = p.normal_stiffness * area * delta;
    assert!(rel_err(-s.particles.force[0].x, normal) < 1e-6, "compression {:e} vs {normal:e}", -s.particles.force[0].x);
    assert!(s.bonds.models.flat_joint.acts(0) && !s.bonds.intact[0]);
    let friction0 = s.energy.dissipated_joint_friction;
    // Slide 2 µm: the centre distance grows by only y²/2d = 1 nm of the 200 nm closure.
    let v_slide = 1e-2;
    let n_slide = 2000;
    drive(&mut s, n_slide, Vec3::new(0.0, v_slide, 0.0), Vec3::zeros());
    let (f, n) = (s.particles.force[0], s.bonds.normal.get(0));
    let normal_now = -f.dot(&n);
    let shear = (f - n * f.dot(&n)).norm();
    eprintln!("residual friction: shear {shear:e} N vs μ F_n = {:e} N (F_n {normal:e} → {normal_now:e} N)", 0.5 * normal_now);
    assert!(rel_err(shear, 0.5 * normal_now) < 1e-6);
    assert!(rel_err(normal_now, normal) < 0.01);
    // Slip = the shear travel less the elastic part μF_n/(k̄s A), at the mean normal force.
    let limit = 0.5 * 0.5 * (normal + normal_now);
    let travel = v_slide * n_slide as f64 * DT;
    let slip = travel - limit / (p.shear_stiffness * area);
    let booked = s.energy.dissipated_joint_friction - friction0;
    eprintln!("friction booked {booked:e} J vs μ F_n × slip = {:e} J", limit * slip);
    assert!(rel_err(booked, limit * slip) < 0.01);
}

#[test]
fn a_broken_interface_under_compression_resists_rolling_and_a_broken_parallel_bond_does_not() {
    let mut fj = joint(1, 6);
    fj.slit_fraction = 1.0;
    let p = params(20e6, 20e6);
    let mut s = pair(&p, fj);
    let (v_press, n_press) = (-1e-3, 2000);
    drive(&mut s, n_press, Vec3::new(v_press, 0.0, 0.0), Vec3::zeros());
    let delta = -v_press * n_press as f64 * DT;
    // Small rotation: every element stays closed, M = k̄n ½ΣA_eρ_e² θ.
    let second: f64 = fj.layout(R).iter().map(|(x, y, a)| a * (x * x + y * y)).sum();
    let (spin, n_roll) = (0.5, 1000);
    drive(&mut s, n_roll, Vec3::zeros(), Vec3::new(0.0, 0.0, spin));
    let theta = spin * n_roll as f64 * DT;
    let rho = fj.layout(R)[0].0.hypot(fj.layout(R)[0].1);
    assert!(theta * rho < delta, "the rotation keeps every element closed");
    let expected = p.normal_stiffness * 0.5 * second * theta;
    let got = s.particles.torque[0].z;
    eprintln!("broken interface under δ = {delta:e} m: rolling moment {got:e} vs {expected:e} N·m");
    assert!(rel_err(got, expected) < 1e-3);

    // The same pair with a parallel bond broken in tension, then pressed and rolled: the
    // spheres (2 GAP apart at rest, δ closes 0.2 µm of it) do not even touch, and nothing
    // resists.
    let mut q = {
        let x = R + 0.5 * GAP;
        bonded_scene(&[(Vec3::new(-x, 0.0, 0.0), Vec3::zeros(), R), (Vec3::new(x, 0.0, 0.0), Vec3::zeros(), R)], HEAVY, &params(1e3, 1e3), 2.0 * GAP, settings(DT, Vec3::zeros()))
    };
    drive(&mut q, 10, Vec3::new(1e-2, 0.0, 0.0), Vec3::zeros());
    assert_eq!(q.bonds.intact_count(), 0);
    drive(&mut q, n_press + 10, Vec3::new(v_press, 0.0, 0.0), Vec3::zeros());
    drive(&mut q, n_roll, Vec3::zeros(), Vec3::new(0.0, 0.0, spin));
    assert_eq!(q.particles.torque[0].norm(), 0.0);
}

#[test]
fn a_gapped_interface_carries_nothing_until_it_closes() {
    let g0 = 2e-7;
    let mut fj = joint(1, 3);
    fj.slit_fraction = 1.0;
    fj.installation_gap = g0;
    let p = params(20e6, 20e6);
    let mut s = pair(&p, fj);
    let area = std::f64::consts::PI * R * R;
    let v = -1e-3;
    let mut closed_at = None;
    for k in 1..=4000 {
        drive(&mut s, 1, Vec3::new(v, 0.0, 0.0), Vec3::zeros());
        let approach = -v * k as f64 * DT;
        let f = -s.particles.force[0].x;
        if approach < g0 * (1.0 - 1e-9) {
            assert_eq!(f, 0.0, "load before the gap closed (approach {approach:e})");
        } else {
            closed_at.get_or_insert(approach);
            assert!(rel_err(f, p.normal_stiffness * area * (approach - g0)) < 1e-6 || approach - g0 < 1e-12);
        }
    }
    assert!(closed_at.is_some());
}

#[test]
fn a_rigidly_moving_joined_cluster_builds_no_interface_load() {
    let x0 = tetrahedron(2.0 * R + GAP);
    let spheres: Vec<_> = x0.iter().map(|x| (*x, Vec3::zeros(), R)).collect();
    let p = params(36e6, 24e6);
    let mut s = fj_scene(&spheres, HEAVY, &p, joint(2, 4), 2.0 * GAP, 1e-6, vec![]);
    assert_eq!(s.bonds.len(), 6);
    move_rigidly(&mut s, &x0, 100_000, 1e-6);
    let failure_load = 24e6 * std::f64::consts::PI * R * R;
    let worst = s.particles.force.iter().chain(s.particles.torque.iter().map(|t| t / R).collect::<Vec<_>>().iter()).map(|f| f.norm()).fold(0.0, f64::max);
    eprintln!("rigid motion through 2 rad: worst load {worst:e} N vs failure load {failure_load:e} N");
    assert!(worst < 1e-9 * failure_load);
    assert_eq!(s.bonds.intact_count(), 6);
    // The frame axis stayed a unit vector in the interface plane.
    for b in 0..6 {
        let (e1, n) = (s.bonds.models.flat_joint.axis[b], s.bonds.normal.get(b));
        assert!((e1.norm() - 1.0).abs() < 1e-12 && e1.dot(&n).abs() < 1e-12);
    }
}

#[test]
fn a_joined_block_broken_on_a_plane_keeps_its_energy_balance() {
    // 4 × 4 × 4 spheres joined by flat joints (some slit, a friction angle) thrown at 10 m/s
    // onto a plane: elements fail, interfaces slide, the block breaks; the ledger closes.
    let r = 0.5e-3;
    let d = 2.0 * r + 1e-6;
    let mut spheres = Vec::new();
    for a in 0..4 {
        for b in 0..4 {
            for c in 0..4 {
                spheres.push((Vec3::new(a as f64 * d, b as f64 * d, 0.6e-3 + c as f64 * d), Vec3::new(0.0, 1.0, -10.0), r));
            }
        }
    }
    let mut fj = joint(1, 4);
    fj.friction_angle = 30f64.to_radians();
    fj.slit_fraction = 0.2;
    let p = BondParams { normal_stiffness: 2e13, shear_stiffness: 8e12, tensile_strength: 1e6, shear_strength: 2e6 };
    let floor = bpm::walls::Wall::plane("floor", Vec3::zeros(), Vec3::z(), 0, bpm::walls::Motion::Fixed);
    // Stiff rock on a stiff plane (E = 50 GPa), so that the impact loads the interfaces.
    let mut m = rock();
    m.youngs_modulus = 5e10;
    let mut s = fj_scene_of(m, &spheres, &p, fj, 2e-6, 2e-9, vec![floor]);
    s.prepare();
    let e0 = s.energy_report();
    let initial = e0.kinetic_translational + e0.kinetic_rotational + e0.elastic;
    let mut failed = 0;
    let mut peak_bond: f64 = 0.0;
    for _ in 0..100_000 {
        s.step();
        failed += s.take_failures().len();
        peak_bond = peak_bond.max(s.energy.elastic_bond);
    }
    let e = s.energy_report();
    eprintln!(
        "block: {failed} element failures, {} of {} interfaces bonded; released {:.3e} J, friction {:.3e} J, contacts {:.3e} J of {initial:.3e} J; residual {:.3e} J ({:.3} %)",
        s.bonds.intact_count(),
        s.bonds.len(),
        e.released_bond_failure,
        e.dissipated_joint_friction,
        e.dissipated_particle_contacts + e.dissipated_wall_contacts,
        e.residual,
        100.0 * e.residual.abs() / initial
    );
    eprintln!("peak interface strain energy {peak_bond:.3e} J");
    assert!(failed > 100, "the impact must break many elements");
    assert!(s.bonds.intact_count() < 100, "and many interfaces");
    assert!(e.dissipated_joint_friction > 0.0);
    assert!(e.residual.abs() < 0.01 * initial, "residual {:e} of {initial:e}", e.residual);
    // Also against what the interfaces themselves turned over.
    let turnover = e.released_bond_failure + e.dissipated_joint_friction;
    assert!(e.residual.abs() < 0.01 * turnover, "residual {:e} of the interfaces' {turnover:e}", e.residual);
}
