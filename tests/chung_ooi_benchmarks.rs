//! The DEM community's impact-level verification suite (Chung & Ooi 2011, Granular Matter 13,
//! 643–656, tests 1–8) run through one harness over every contact law: Hertz–Mindlin, the
//! linear spring–dashpot and Walton–Braun's hysteretic spring (docs/references.md).
//!
//! 1. elastic normal impact of two identical spheres, 2. of a sphere on a rigid plane:
//!    duration, largest overlap and force against each law's closed form (Hertz:
//!    δmax = (15 m* v²/(16 E* √R*))^⅖, Fmax = ⁴⁄₃ E* √R* δmax^{3/2}, tc = 2.9432 δmax/v;
//!    a linear spring k: tc = π√(m*/k), δmax = v√(m*/k));
//! 3. normal impacts at restitutions 0.1–0.9: the rebound against the configured e;
//! 4. oblique impacts on a plane at one speed and incident angles 5–85°, 5. at one normal
//!    speed and tangential speeds 0.1–30 m/s, 6. at one normal speed and initial spins
//!    1–300 rad/s (each series covers both regimes): where the contact slides throughout, the
//!    rigid-body impulse result (Δv_t = −μ J_n/m, Δω = arm · μ J_n / I); where it sticks,
//!    the Mindlin no-slip spring with the Coulomb cap of the same law integrated as a
//!    two-degree-of-freedom model (contact-point slip ξ and overlap δ: m δ̈ = −Fn(δ),
//!    u̇ = (1/m + R²/I) Ft, Ft = −kt(δ) ξ capped at μ Fn);
//! 7. two identical spheres, 8. two spheres of different sizes, at one normal speed and
//!    spins 0.5–500 rad/s: the sliding impulse results and angular momentum about the origin
//!    conserved to round-off.
//!
//! The materials are Chung & Ooi's: alumina (tests 1), glass (2, 3) and aluminium alloy
//! (4–8, μ = 0.4); the plane is 10⁶ times stiffer than the sphere (rigid within 1e-6).
//! Maw, Barber & Fawcett's dimensionless angles are printed for each oblique run:
//! Ψ1 = χ u1/(μ vn1) and Ψ2 = χ u2/(μ vn1), u the contact point's tangential velocity,
//! χ = 2(1 − ν)/(2 − ν) the Mindlin stiffness ratio; sliding throughout gives
//! Ψ2 = Ψ1 − (1 + e)(1 + mR²/I)χ (= Ψ1 − 7χ for e = 1, Maw's Ψ1 − 4κ).

mod common;
use bpm::Vec3;
use bpm::contact::{ContactModel, LinearSpringDashpot, WaltonBraun};
use bpm::material::{InteractionTable, Material, effective_shear, effective_youngs};
use bpm::particles::{NO_CLUSTER, Particles};
use bpm::scene::Scene;
use bpm::walls::{Motion, Wall};
use common::{rel_err, settings};

fn material(name: &str, e: f64, nu: f64, rho: f64) -> Material {
    Material { name: name.into(), density: rho, youngs_modulus: e, poisson_ratio: nu }
}
fn alumina() -> Material {
    material("alumina", 3.8e11, 0.23, 4000.0)
}
fn glass() -> Material {
    material("glass", 4.8e10, 0.20, 2800.0)
}
fn aluminium() -> Material {
    material("al-alloy", 7.0e10, 0.33, 2700.0)
}
/// The rigid plane: 10⁶ × the sphere's modulus.
fn rigid(of: &Material) -> Material {
    material("plane", of.youngs_modulus * 1e6, of.poisson_ratio, of.density)
}

fn mass(m: &Material, r: f64) -> f64 {
    m.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
}

/// Mindlin's tangential-to-normal stiffness ratio 2(1 − ν)/(2 − ν) (= 4G*/E* for one
/// material; also for a sphere on a rigid plane).
fn chi(m: &Material) -> f64 {
    2.0 * (1.0 - m.poisson_ratio) / (2.0 - m.poisson_ratio)
}

/// The laws under test. The linear spring takes the Hertz secant stiffness of the test's
/// impact (`k_ref`) and kt = χ kn; Walton–Braun takes kk = χ.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Law {
    HertzMindlin,
    Linear,
    WaltonBraun,
}
const LAWS: [Law; 3] = [Law::HertzMindlin, Law::Linear, Law::WaltonBraun];

/// Normal stiffness of a law: Hertz (E*, R*) or a linear spring k.
#[derive(Clone, Copy, Debug)]
enum Normal {
    Hertz { e_star: f64, r_eff: f64 },
    Linear(f64),
}

impl Normal {
    /// (contact duration, largest overlap, largest force) of an elastic normal impact at
    /// approach speed v, effective mass m.
    fn elastic(&self, m: f64, v: f64) -> (f64, f64, f64) {
        match *self {
            Normal::Hertz { e_star, r_eff } => {
                let dmax = (15.0 * m * v * v / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
                (2.9432 * dmax / v, dmax, 4.0 / 3.0 * e_star * r_eff.sqrt() * dmax.powf(1.5))
            }
            Normal::Linear(k) => {
                let w = (k / m).sqrt();
                (std::f64::consts::PI / w, v / w, k * v / w)
            }
        }
    }
    fn force(&self, d: f64) -> f64 {
        match *self {
            Normal::Hertz { e_star, r_eff } => 4.0 / 3.0 * e_star * r_eff.sqrt() * d.max(0.0).powf(1.5),
            Normal::Linear(k) => k * d.max(0.0),
        }
    }
    /// Tangential spring stiffness at overlap d (Mindlin 8G*√(R*δ) = χ · 2E*√(R*δ), or χ k).
    fn tangential(&self, d: f64, chi: f64) -> f64 {
        match *self {
            Normal::Hertz { e_star, r_eff } => chi * 2.0 * e_star * (r_eff * d.max(0.0)).sqrt(),
            Normal::Linear(k) => chi * k,
        }
    }
}

/// One law between sphere material `a` and the other body's `b` (radii ri, rj; rj = ∞ for the
/// plane), at restitution e and friction μ: its contact model and normal stiffness.
fn law(which: Law, a: &Material, b: &Material, ri: f64, rj: f64, e: f64, mu: f64, m_eff: f64, v: f64) -> (ContactModel, Normal) {
    let r_eff = if rj.is_finite() { ri * rj / (ri + rj) } else { ri };
    let hertz = Normal::Hertz { e_star: effective_youngs(a, b), r_eff };
    match which {
        Law::HertzMindlin => {
            // Mindlin's ratio needs G* of these materials: 4G*/E* = χ for equal ν.
            assert!(rel_err(4.0 * effective_shear(a, b) / effective_youngs(a, b), chi(a)) < 1e-5);
            (ContactModel::hertz_mindlin(a, b, e, mu, 0.0), hertz)
        }
        Law::Linear => {
            let (_, dmax, fmax) = hertz.elastic(m_eff, v);
            let k = fmax / dmax;
            (ContactModel::Linear(LinearSpringDashpot::new(k, chi(a) * k, e, mu, 0.0)), Normal::Linear(k))
        }
        Law::WaltonBraun => {
            let model = ContactModel::hysteretic(a, b, e, chi(a), mu, 0.0);
            let ContactModel::Hysteretic(ref wb) = model else { unreachable!() };
            let k = WaltonBraun::loading_stiffness(wb, ri, rj);
            (model, Normal::Linear(k))
        }
    }
}

/// A scene of spheres of material 0 (and a plane z = 0 of material 1 when `plane`).
fn build(spheres: &[(Vec3, Vec3, Vec3, f64)], sphere: &Material, other: &Material, model: ContactModel, plane: bool, dt: f64) -> Scene {
    let mut table = InteractionTable::new(vec![sphere.clone(), other.clone()]);
    table.set(0, 0, model.clone());
    table.set(0, 1, model.clone());
    table.set(1, 1, model);
    let mut p = Particles::default();
    for &(x, v, w, r) in spheres {
        let k = p.push(x, v, r, sphere.density, 0, NO_CLUSTER);
        p.omega[k] = w;
    }
    let walls = if plane { vec![Wall::plane("plane", Vec3::zeros(), Vec3::z(), 1, Motion::Fixed)] } else { vec![] };
    let mut s = settings(dt, Vec3::zeros());
    s.skin = 0.05 * spheres[0].3;
    Scene::new(p, walls, table, s).expect("valid scene")
}

/// What one impact did: contact duration, largest overlap and force, the end state.
struct Impact {
    duration: f64,
    max_overlap: f64,
    max_force: f64,
    scene: Scene,
}

/// Steps until the (only) contact has ended. `overlap` reads the overlap from the scene.
fn run(mut scene: Scene, overlap: impl Fn(&Scene) -> f64) -> Impact {
    let (mut start, mut end) = (None, None);
    let (mut dmax, mut fmax): (f64, f64) = (0.0, 0.0);
    for _ in 0..2_000_000 {
        scene.step();
        let touching = scene.particle_contacts + scene.wall_contact_count() > 0;
        if touching {
            start.get_or_insert(scene.time - 0.5 * scene.settings.dt);
            dmax = dmax.max(overlap(&scene));
            fmax = fmax.max(scene.particles.force[0].norm());
        } else if start.is_some() {
            end = Some(scene.time - 0.5 * scene.settings.dt);
            break;
        }
    }
    Impact { duration: end.expect("contact ended") - start.expect("contact began"), max_overlap: dmax, max_force: fmax, scene }
}

fn on_plane(s: &Scene) -> f64 {
    s.particles.radius[0] - s.particles.pos[0].z
}
fn between_two(s: &Scene) -> f64 {
    s.particles.radius[0] + s.particles.radius[1] - (s.particles.pos[1] - s.particles.pos[0]).norm()
}

/// Tests 1 and 2: elastic normal impacts against each law's closed form.
#[test]
fn test_1_and_2_elastic_normal_impacts_match_the_closed_forms() {
    // Test 1: two alumina spheres, R = 10 mm, 10 m/s each; test 2: glass on a plane at 0.2 m/s.
    let (r, v) = (0.01, 10.0);
    let a = alumina();
    for which in LAWS {
        let m_eff = mass(&a, r) / 2.0;
        let (model, normal) = law(which, &a, &a, r, r, 1.0, 0.0, m_eff, 2.0 * v);
        let (tc, dmax, fmax) = normal.elastic(m_eff, 2.0 * v);
        let dt = tc / 2000.0;
        let gap = 1e-3 * dmax;
        let spheres = [(Vec3::new(-r - gap, 0.0, 0.0), Vec3::new(v, 0.0, 0.0), Vec3::zeros(), r), (Vec3::new(r + gap, 0.0, 0.0), Vec3::new(-v, 0.0, 0.0), Vec3::zeros(), r)];
        let hit = run(build(&spheres, &a, &a, model, false, dt), between_two);
        eprintln!("test 1 {which:?}: tc {:.5e} / {tc:.5e}, δmax {:.5e} / {dmax:.5e}, Fmax {:.5e} / {fmax:.5e}", hit.duration, hit.max_overlap, hit.max_force);
        assert!(rel_err(hit.duration, tc) < 2e-3, "test 1 {which:?}: duration {} against {tc}", hit.duration);
        assert!(rel_err(hit.max_overlap, dmax) < 1e-3, "test 1 {which:?}: largest overlap {} against {dmax}", hit.max_overlap);
        assert!(rel_err(hit.max_force, fmax) < 1e-3, "test 1 {which:?}: largest force {} against {fmax}", hit.max_force);
        let rebound = hit.scene.particles.vel[1].x;
        assert!(rel_err(rebound, v) < 1e-3, "test 1 {which:?}: elastic rebound {rebound}");
    }
    let (r, v) = (0.01, 0.2);
    let g = glass();
    for which in LAWS {
        let m = mass(&g, r);
        let (model, normal) = law(which, &g, &rigid(&g), r, f64::INFINITY, 1.0, 0.0, m, v);
        let (tc, dmax, fmax) = normal.elastic(m, v);
        let dt = tc / 2000.0;
        let spheres = [(Vec3::new(0.0, 0.0, r + 1e-3 * dmax), Vec3::new(0.0, 0.0, -v), Vec3::zeros(), r)];
        let hit = run(build(&spheres, &g, &rigid(&g), model, true, dt), on_plane);
        eprintln!("test 2 {which:?}: tc {:.5e} / {tc:.5e}, δmax {:.5e} / {dmax:.5e}, Fmax {:.5e} / {fmax:.5e}", hit.duration, hit.max_overlap, hit.max_force);
        assert!(rel_err(hit.duration, tc) < 2e-3, "test 2 {which:?}: duration {} against {tc}", hit.duration);
        assert!(rel_err(hit.max_overlap, dmax) < 1e-3, "test 2 {which:?}: largest overlap {} against {dmax}", hit.max_overlap);
        assert!(rel_err(hit.max_force, fmax) < 1e-3, "test 2 {which:?}: largest force {} against {fmax}", hit.max_force);
    }
}

/// Test 3: glass on the plane at 3.9 m/s, restitution 0.1–0.9.
#[test]
fn test_3_normal_rebound_follows_the_configured_restitution() {
    let (r, v) = (0.01, 3.9);
    let g = glass();
    let m = mass(&g, r);
    for which in LAWS {
        for e in [0.1, 0.3, 0.5, 0.7, 0.9] {
            let (model, normal) = law(which, &g, &rigid(&g), r, f64::INFINITY, e, 0.0, m, v);
            let (tc, dmax, _) = normal.elastic(m, v);
            let spheres = [(Vec3::new(0.0, 0.0, r + 1e-3 * dmax), Vec3::new(0.0, 0.0, -v), Vec3::zeros(), r)];
            let hit = run(build(&spheres, &g, &rigid(&g), model, true, tc / 2000.0), on_plane);
            let measured = hit.scene.particles.vel[0].z / v;
            eprintln!("test 3 {which:?}: e = {e}: measured {measured:.5}");
            // Tsuji's β(e) is exact for the linear spring and fitted for Hertz; Walton–Braun's
            // e = √(Knl/Knu) holds but for the residual force λ Knl s (λ = 0.001) that keeps
            // pushing while the overlap closes: ≈ +0.005 on the rebound ratio.
            let tol = if which == Law::WaltonBraun { 0.006 } else { 0.002 };
            assert!((measured - e).abs() < tol, "test 3 {which:?}: configured e = {e}, measured {measured}");
        }
    }
}

/// The two-degree-of-freedom reference of one contact (module docs): normal overlap δ (effective
/// mass m) and the contact point's tangential slip ξ and velocity u (u̇ = k_t Ft, k_t = Σ 1/m +
/// R²/I over the bodies); returns the rebound (separation speed, u2).
#[allow(clippy::too_many_arguments)]
fn reference(normal: &Normal, chi: f64, m: f64, k_t: f64, mu: f64, vn: f64, u1: f64, dt: f64) -> (f64, f64) {
    let (mut d, mut dd, mut xi, mut u) = (0.0, vn, 0.0, u1);
    let ft = |d: f64, xi: f64| {
        let fn_ = normal.force(d);
        let f = -normal.tangential(d, chi) * xi;
        if f.abs() > mu * fn_ { mu * fn_ * f.signum() } else { f }
    };
    // Velocity Verlet on (δ, u), the spring following the slip as the law's: ξ += u Δt, then
    // ξ = −Ft/kt where the cap holds.
    let (mut f_n, mut f_t) = (0.0, 0.0);
    loop {
        dd -= 0.5 * dt * f_n / m;
        u += 0.5 * dt * k_t * f_t;
        d += dd * dt;
        xi += u * dt;
        if d <= 0.0 {
            return (-dd, u);
        }
        f_n = normal.force(d);
        f_t = ft(d, xi);
        let kt = normal.tangential(d, chi);
        if f_t.abs() < (kt * xi).abs() {
            xi = -f_t / kt;
        }
        dd -= 0.5 * dt * f_n / m;
        u += 0.5 * dt * k_t * f_t;
    }
}

/// An oblique impact of an aluminium sphere on the plane (tests 4–6): normal speed vn,
/// tangential speed vt along x, spin w about y. Checks the sliding or sticking result and
/// returns whether the contact slid throughout.
fn oblique(which: Law, vn: f64, vt: f64, w: f64, label: &str) -> bool {
    let (r, mu) = (0.1, 0.4);
    let a = aluminium();
    let plane = rigid(&a);
    let m = mass(&a, r);
    let inertia = 0.4 * m * r * r;
    let (model, normal) = law(which, &a, &plane, r, f64::INFINITY, 1.0, mu, m, vn);
    let (tc, dmax, _) = normal.elastic(m, vn);
    let dt = tc / 4000.0;
    let spheres = [(Vec3::new(0.0, 0.0, r + 1e-3 * dmax), Vec3::new(vt, 0.0, -vn), Vec3::new(0.0, w, 0.0), r)];
    let hit = run(build(&spheres, &a, &plane, model, true, dt), on_plane);
    let (v2, w2) = (hit.scene.particles.vel[0], hit.scene.particles.omega[0].y);
    // Contact point velocity (ω × (−R ẑ))ₓ = −R ωy.
    let (u1, u2) = (vt - r * w, v2.x - r * w2);
    let x = chi(&a);
    let (psi1, psi2) = (x * u1 / (mu * vn), x * u2 / (mu * vn));
    // Sliding throughout: the contact point's velocity never reaches zero.
    let jn = m * (vn + v2.z);
    let sliding_change = mu * jn * (1.0 / m + r * r / inertia);
    if u1.abs() > 1.05 * sliding_change {
        let dv = v2.x - vt;
        let expected = -mu * jn / m * u1.signum();
        assert!(rel_err(dv, expected) < 1e-6, "{label} {which:?}: sliding Δv_t {dv} against −μ J_n/m = {expected}");
        // The lever arm is R less half the overlap (≤ 0.3 % of R here).
        let dw = w2 - w;
        let expected_w = mu * jn * r / inertia * u1.signum();
        assert!(rel_err(dw, expected_w) < 5e-3, "{label} {which:?}: sliding Δω {dw} against μ J_n R/I = {expected_w}");
        eprintln!("{label} {which:?}: Ψ1 = {psi1:7.3}, Ψ2 = {psi2:7.3} (sliding throughout: Ψ1 − 7χ sgn Ψ1 = {:7.3})", psi1 - 7.0 * x * psi1.signum());
        true
    } else {
        let (vn2, u_ref) = reference(&normal, x, m, 1.0 / m + r * r / inertia, mu, vn, u1, dt / 10.0);
        let psi_ref = x * u_ref / (mu * vn);
        eprintln!("{label} {which:?}: Ψ1 = {psi1:7.3}, Ψ2 = {psi2:7.3} (sticks; the reference's Ψ2 = {psi_ref:7.3}, v_t2/v_t1 = {:.4})", if vt != 0.0 { v2.x / vt } else { f64::NAN });
        assert!(rel_err(v2.z, vn2) < 2e-3, "{label} {which:?}: normal rebound {} against the reference's {vn2}", v2.z);
        // The reference keeps the lever arm R and ignores the spring's turn with the spin.
        assert!((psi2 - psi_ref).abs() < 0.02 * psi1.abs().max(1.0), "{label} {which:?}: Ψ2 = {psi2} against the reference's {psi_ref} (Ψ1 = {psi1})");
        false
    }
}

/// Runs a series of oblique impacts per law and checks that it covers both regimes.
fn series(label: &str, cases: &[(f64, f64, f64)]) {
    for which in LAWS {
        let slid = cases.iter().filter(|&&(vn, vt, w)| oblique(which, vn, vt, w, &format!("{label} (vn {vn:.3}, vt {vt:.3} m/s, ω {w} rad/s)"))).count();
        assert!(slid >= 1 && slid < cases.len(), "{label} {which:?}: {slid} of {} impacts slid throughout; the series must cover sliding and sticking", cases.len());
    }
}

/// Test 4: constant speed 3.9 m/s at incident angles 5–85° from the normal (it slides
/// throughout beyond tan θ ≈ 2.9, 71°).
#[test]
fn test_4_oblique_impacts_at_one_speed_and_many_angles() {
    let cases: Vec<(f64, f64, f64)> =
        [5.0_f64, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 75.0, 80.0, 85.0].iter().map(|d| (3.9 * d.to_radians().cos(), 3.9 * d.to_radians().sin(), 0.0)).collect();
    series("test 4", &cases);
}

/// Test 5: constant normal speed 5 m/s, tangential speeds 0.1–30 m/s, no spin (sliding
/// throughout beyond ≈ 14 m/s).
#[test]
fn test_5_oblique_impacts_at_one_normal_speed_and_many_tangential_speeds() {
    series("test 5", &[0.1, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 30.0].map(|vt| (5.0, vt, 0.0)));
}

/// Test 6: constant normal speed 5 m/s, no tangential speed, initial spins 1–300 rad/s
/// (sliding throughout beyond ≈ 140 rad/s at R = 0.1 m).
#[test]
fn test_6_oblique_impacts_of_spinning_spheres() {
    series("test 6", &[1.0, 5.0, 10.0, 30.0, 100.0, 200.0, 300.0].map(|w| (5.0, 0.0, w)));
}

/// Tests 7 and 8: two aluminium spheres (equal, then R and 2R) meeting at 0.2 m/s each along
/// x, both spinning about z; angular momentum about the origin is conserved, and where the
/// contact slides throughout the spins and tangential speeds change by the impulse results.
#[test]
fn test_7_and_8_spinning_spheres_meet() {
    let a = aluminium();
    let mu = 0.4;
    for (label, ri, rj) in [("test 7", 0.1, 0.1), ("test 8", 0.1, 0.2)] {
        for which in LAWS {
            for w in [0.5, 5.0, 50.0, 500.0] {
                let (mi, mj) = (mass(&a, ri), mass(&a, rj));
                let (ii, ij) = (0.4 * mi * ri * ri, 0.4 * mj * rj * rj);
                let m_eff = mi * mj / (mi + mj);
                let v = 0.2;
                let (model, normal) = law(which, &a, &a, ri, rj, 1.0, mu, m_eff, 2.0 * v);
                let (tc, dmax, _) = normal.elastic(m_eff, 2.0 * v);
                let gap = 1e-3 * dmax;
                let spin = Vec3::new(0.0, 0.0, w);
                let spheres = [(Vec3::new(-ri - gap, 0.0, 0.0), Vec3::new(v, 0.0, 0.0), spin, ri), (Vec3::new(rj + gap, 0.0, 0.0), Vec3::new(-v, 0.0, 0.0), spin, rj)];
                let momentum = |s: &Scene| {
                    let p = &s.particles;
                    (0..2).map(|k| p.pos[k].cross(&p.vel[k]) * p.mass[k] + p.omega[k] * p.inertia[k]).fold(Vec3::zeros(), |a, b| a + b)
                };
                let scene = build(&spheres, &a, &a, model, false, tc / 4000.0);
                let l0 = momentum(&scene);
                let hit = run(scene, between_two);
                let l1 = momentum(&hit.scene);
                let scale = ii * w.abs() + ij * w.abs() + (mi + mj) * v * (ri + rj);
                assert!((l1 - l0).norm() < 1e-10 * scale, "{label} {which:?} ω = {w}: angular momentum {l0:?} → {l1:?}");
                let p = &hit.scene.particles;
                let jn = mi * (p.vel[0].x - v).abs();
                // Relative tangential velocity of i's contact point against j's (along y).
                let u1 = w * (ri + rj);
                let change = mu * jn * (1.0 / mi + 1.0 / mj + ri * ri / ii + rj * rj / ij);
                let u2 = p.vel[0].y - p.vel[1].y + p.omega[0].z * ri + p.omega[1].z * rj;
                if u1 > 1.05 * change {
                    // The normal turns a little as the centres pass each other (1e-3 here).
                    assert!(rel_err(p.vel[0].y, -mu * jn / mi) < 1e-3, "{label} {which:?} ω = {w}: Δv_i {} against {}", p.vel[0].y, -mu * jn / mi);
                    assert!(rel_err(p.omega[0].z - w, -mu * jn * ri / ii) < 5e-3, "{label} {which:?} ω = {w}: Δω_i {} against {}", p.omega[0].z - w, -mu * jn * ri / ii);
                    assert!(rel_err(p.omega[1].z - w, -mu * jn * rj / ij) < 5e-3, "{label} {which:?} ω = {w}: Δω_j {} against {}", p.omega[1].z - w, -mu * jn * rj / ij);
                    eprintln!("{label} {which:?} ω = {w}: sliding throughout, u {u1:.4} → {u2:.4} m/s (impulse result {:.4})", u1 - change);
                } else {
                    let (_, u_ref) = reference(&normal, chi(&a), m_eff, 1.0 / mi + 1.0 / mj + ri * ri / ii + rj * rj / ij, mu, 2.0 * v, u1, tc / 40000.0);
                    eprintln!("{label} {which:?} ω = {w}: sticks, u {u1:.4} → {u2:.4} m/s (reference {u_ref:.4})");
                    assert!((u2 - u_ref).abs() < 0.02 * u1.abs(), "{label} {which:?} ω = {w}: u2 = {u2} against the reference's {u_ref}");
                }
            }
        }
    }
}
