//! The ledger's split of contact dissipation into its normal ("impact") and tangential
//! ("shear") parts (seed 000's impact/shear energies, per contact type): a head-on impact books
//! nothing tangential; an oblique impact that slides throughout books in the contact plane
//! the work of Coulomb sliding — with J_t the tangential impulse (measured from the spheres'
//! velocity change) and v_s0 the initial slip speed, D_t = v_s0 J_t − (7/4) J_t² / m*, since
//! the slip slows by (7/2) J/m* per unit tangential impulse for solid spheres (J_t = μ times
//! the impulse of the repulsive normal force; the dashpot's pull at release gets no friction) —
//! and the same normal part as the head-on impact, since the normal motion does not see the
//! tangential one.

mod common;
use bpm::Vec3;
use bpm::contact::{ContactModel, LinearSpringDashpot};
use bpm::walls::{Motion, Wall};

const R: f64 = 0.01;

fn linear() -> bpm::material::InteractionTable {
    let mut m = common::rock();
    m.density = 2650.0;
    common::table_with(m, |_, _| ContactModel::Linear(LinearSpringDashpot::new(1e7, 0.8e7, 0.5, 0.5, 0.0)))
}

/// A sphere hitting the plane z = 0 at normal speed 1 m/s and tangential speed `vt`; returns
/// (normal, tangential) dissipation of the wall contact, the tangential impulse and the mass.
fn on_plane(vt: f64) -> (f64, f64, f64, f64) {
    let wall = Wall::plane("floor", Vec3::zeros(), Vec3::z(), 0, Motion::Fixed);
    let mut s = common::scene(&[(Vec3::new(0.0, 0.0, R + 1e-5), Vec3::new(vt, 0.0, -1.0), R)], vec![wall], linear(), common::settings(1e-7, Vec3::zeros()));
    let m = s.particles.mass[0];
    s.prepare();
    common::impact(&mut s, 0, 1_000_000);
    let (total, tangential) = (s.energy.dissipated_wall[0], s.energy.dissipated_wall_tangential[0]);
    (total - tangential, tangential, m * (vt - s.particles.vel[0].x), m)
}

#[test]
fn a_head_on_impact_books_nothing_tangential() {
    let (normal, tangential, _, m) = on_plane(0.0);
    assert_eq!(tangential, 0.0);
    // Linear spring–dashpot: the rebound is e·v exactly in the continuum; the dissipation is
    // ½ m (1 − e²) v².
    let expect = 0.5 * m * (1.0 - 0.25);
    eprintln!("head-on: normal {normal:.6e} J against ½ m (1 − e²) v² = {expect:.6e} J");
    assert!(common::rel_err(normal, expect) < 2e-3, "{normal} vs {expect}");
    // Two spheres head-on (Hertz–Mindlin, the lane kernel's pairs): none either.
    let table = common::hertz_table(0.5, 0.5, 0.0);
    let mut s = common::scene(
        &[(Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 0.5), R), (Vec3::new(0.0, 0.0, 2.0 * R + 1e-5), Vec3::new(0.0, 0.0, -0.5), R)],
        vec![],
        table,
        common::settings(1e-7, Vec3::zeros()),
    );
    s.prepare();
    common::impact(&mut s, 0, 1_000_000);
    assert!(s.energy.dissipated_particle > 0.0);
    // (Round-off leaves ~1e-35 J in the tangential spring's components.)
    assert!(s.energy.dissipated_particle_tangential.abs() < 1e-12 * s.energy.dissipated_particle, "{}", s.energy.dissipated_particle_tangential);
}

#[test]
fn a_sliding_impact_books_coulomb_work_in_the_contact_plane() {
    let (normal_0, _, _, _) = on_plane(0.0);
    // tan θ = 3 > (7/2) μ (1 + e) = 2.625: sliding from touch to release.
    let (normal, tangential, jt, m) = on_plane(3.0);
    let expect = 3.0 * jt - 1.75 * jt * jt / m;
    eprintln!("oblique on a plane: tangential {tangential:.6e} J against {expect:.6e} J; normal {normal:.6e} J (head-on {normal_0:.6e} J)");
    assert!(common::rel_err(tangential, expect) < 5e-3, "{tangential} vs {expect}");
    assert!(common::rel_err(normal, normal_0) < 1e-9, "normal part {normal} vs head-on {normal_0}");
    // Two equal spheres, Hertz–Mindlin, sliding throughout: m* = m/2. Stiff (E = 50 GPa), so
    // the line of centres turns by only ≈ 0.5° while they slide past each other (with the
    // soft test rock it turns by ≈ 9° and the impulse is no longer along one plane).
    let mut stiff = common::rock();
    stiff.youngs_modulus = 5e10;
    let table = common::table_with(stiff, |a, b| ContactModel::hertz_mindlin(a, b, 0.5, 0.5, 0.0));
    let (vn, vs) = (1.0, 4.0);
    let mut s = common::scene(
        &[(Vec3::new(0.0, 0.0, 0.0), Vec3::new(-0.5 * vs, 0.0, 0.5 * vn), R), (Vec3::new(0.0, 0.0, 2.0 * R + 1e-5), Vec3::new(0.5 * vs, 0.0, -0.5 * vn), R)],
        vec![],
        table,
        common::settings(1e-8, Vec3::zeros()),
    );
    let m_eff = 0.5 * s.particles.mass[0];
    s.prepare();
    common::impact(&mut s, 0, 10_000_000);
    let jt = s.particles.mass[0] * (s.particles.vel[0].x + 0.5 * vs);
    let p = &s.particles;
    let slip = (p.vel[1].x - R * p.omega[1].y) - (p.vel[0].x + R * p.omega[0].y);
    let jn = m_eff * (vn + p.vel[1].z - p.vel[0].z);
    eprintln!("  pair: J_t {jt:.4e}, J_n {jn:.4e}, J_t/J_n {:.4}, slip after {slip:.4} m/s (from {vs}), spins {:?} {:?}", jt / jn, p.omega[0], p.omega[1]);
    let expect = vs * jt - 1.75 * jt * jt / m_eff;
    // Mindlin's tangential stiffness grows with the overlap; the energy that puts into the
    // spring (booked as stiffness work) is dissipated by the sliding too.
    let got = s.energy.dissipated_particle_tangential - s.energy.stiffness_work;
    eprintln!("oblique pair: tangential {got:.6e} J (less {:.3e} J of stiffness work) against {expect:.6e} J (of {:.6e} J in all)", s.energy.stiffness_work, s.energy.dissipated_particle);
    assert!(common::rel_err(got, expect) < 2e-2, "{got} vs {expect}");
}
