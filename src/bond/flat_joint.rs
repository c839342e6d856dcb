//! Flat-joint bonds after Potyondy (2012), *A flat-jointed bonded-particle material for hard
//! rock*, 46th US Rock Mech./Geomech. Symp., ARMA 12-501, and the PFC flat-joint model
//! documentation (DESIGN §4.11).
//!
//! A flat joint is a disc-shaped interface of radius R̄ = λ̄ min(Ri, Rj) between two notional
//! flat faces, centred where a parallel bond sits and normal to the centre line. It is split
//! into `elements_radial` rings × `elements_angular` sectors; each element carries its own
//! normal and shear force at its centroid and breaks on its own, so an interface can be partly
//! damaged. With the relative motion of the faces (translation u and rotation θ of j against
//! i), the opening and the shear displacement at a centroid r (in the interface plane) grow by
//!
//! - `Δg = Δu·n + (Δθ × r)·n`  (rotation about in-plane axes opens one side, closes the other)
//! - `Δs = Δu_s + Δθ_n (n × r)` (twist slides the elements round the centre)
//!
//! and the element forces are `F_n = k̄n A_e g` (tension > 0) and, incrementally,
//! `ΔF_s = k̄s A_e Δs`. A **bonded** element fails in tension when `F_n/A_e ≥ σc` and in
//! shear when `|F_s|/A_e ≥ c − σ tan φb` (σ = F_n/A_e, tension positive: Mohr–Coulomb with
//! cohesion c and local friction angle φb). An **unbonded** element (broken, or slit at
//! installation with an installation gap g₀) carries only compression, `F_n = k̄n A_e min(g₀ + g, 0)`,
//! and friction `|F_s| ≤ μ |F_n|`. The interface's force and moment are the sums of the
//! element forces and of `r × F_e`; a fully broken interface under compression therefore still
//! resists rolling and twisting — the interlock the parallel bond lacks, which lets σc/σt reach
//! hard rock's ≈ 20.
//!
//! Energy: each element stores `F_n²/(2k̄nA_e) + |F_s|²/(2k̄sA_e)` while it carries load. On a
//! failure or a friction slip the energy released is what the faces did on the element over
//! the step (the mean of its old and new force times the step's displacement) less the change
//! of what it stores — the rule the parallel bond's failure uses (`force.rs`), here with the
//! element's post-failure load (compression, friction) still applied.
//!
//! Choices (written down, not taken from a source): the sphere contact law acts beside the
//! interface, as it does beside a parallel bond (PFC's flat-jointed contact replaces the linear
//! contact instead; here pairs bonded within a gap meet only through the interface until they
//! overlap); a fully broken interface is removed once every element is open by more than
//! [`PARTED`] × R̄ (the faces have parted), after which the spheres meet through the contact
//! law alone; the slit fraction is a
//! fraction of interfaces (all their elements unbonded with the installation gap), as in PFC's
//! flat-jointed material.

use super::BondLaw;
use super::FailureMode;
use super::model::{BondModel, Dissipated, Failure, Kinematics, ModelKey, ModelState, Outcome, Props, Resultants};
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// Parameters of a flat-joint family beyond k̄n, k̄s, σc (`tensile_strength`) and c
/// (`shear_strength`) of `[[bond]]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlatJoint {
    /// Rings of elements across the radius (≥ 1).
    pub radial: u32,
    /// Sectors round the centre (≥ 1; 3 or more for a bending stiffness the same about every
    /// in-plane axis).
    pub angular: u32,
    /// Local friction angle φb of bonded elements, rad.
    pub friction_angle: f64,
    /// Friction coefficient μ of unbonded elements.
    pub residual_friction: f64,
    /// Installation gap g₀ of slit interfaces, m.
    pub installation_gap: f64,
    /// Fraction of interfaces installed slit (all elements unbonded, gap g₀).
    pub slit_fraction: f64,
}

/// PFC's 3-D element counts (1 × 3), no local friction angle, μ = 0.5, no gap, no slits: the
/// values a `[[bond]]` table's missing flat-joint keys take.
impl Default for FlatJoint {
    fn default() -> Self {
        FlatJoint { radial: 1, angular: 3, friction_angle: 0.0, residual_friction: 0.5, installation_gap: 0.0, slit_fraction: 0.0 }
    }
}

impl FlatJoint {
    pub fn elements(&self) -> usize {
        (self.radial * self.angular) as usize
    }

    /// Centroid (x, y) in the interface frame and area of every element of an interface of
    /// radius `rb`: ring a spans [a, a+1]·R̄/N_r, sector b spans [b, b+1]·2π/N_α; the
    /// centroid of an annular sector sits at ρ = ⅔ (r₂³ − r₁³)/(r₂² − r₁²) · sin(Δ/2)/(Δ/2).
    pub fn layout(&self, rb: f64) -> Vec<(f64, f64, f64)> {
        let delta = 2.0 * std::f64::consts::PI / self.angular as f64;
        let chord = if self.angular == 1 { 0.0 } else { (0.5 * delta).sin() / (0.5 * delta) };
        let mut out = Vec::with_capacity(self.elements());
        for a in 0..self.radial {
            let r1 = rb * a as f64 / self.radial as f64;
            let r2 = rb * (a + 1) as f64 / self.radial as f64;
            let area = 0.5 * delta * (r2 * r2 - r1 * r1);
            let rho = 2.0 / 3.0 * (r2.powi(3) - r1.powi(3)) / (r2 * r2 - r1 * r1) * chord;
            for b in 0..self.angular {
                let phi = (b as f64 + 0.5) * delta;
                out.push((rho * phi.cos(), rho * phi.sin(), area));
            }
        }
        out
    }

    /// Checks the ranges; the key names are the `[[bond]]` keys.
    pub fn check(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, m: String| Err((k.to_string(), m));
        if !(1..=64).contains(&self.radial) {
            return bad("elements_radial", format!("must be 1 to 64 (got {})", self.radial));
        }
        if !(1..=64).contains(&self.angular) {
            return bad("elements_angular", format!("must be 1 to 64 (got {})", self.angular));
        }
        let deg = self.friction_angle.to_degrees();
        if !(self.friction_angle.is_finite() && (0.0..90.0).contains(&deg)) {
            return bad("friction_angle", format!("must be in [0°, 90°) (got {deg}°)"));
        }
        if !(self.residual_friction.is_finite() && self.residual_friction >= 0.0) {
            return bad("residual_friction", format!("must be ≥ 0 (got {})", self.residual_friction));
        }
        if !(self.installation_gap.is_finite() && self.installation_gap >= 0.0) {
            return bad("installation_gap", format!("must be a length ≥ 0, m (got {})", self.installation_gap));
        }
        if !(self.slit_fraction.is_finite() && (0.0..=1.0).contains(&self.slit_fraction)) {
            return bad("slit_fraction", format!("must be in [0, 1] (got {})", self.slit_fraction));
        }
        Ok(())
    }
}

/// One element of an interface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Element {
    /// Centroid in the interface frame (e₁, e₂), m, and area A_e, m².
    pub x: f64,
    pub y: f64,
    pub area: f64,
    /// Opening of the faces at the centroid since installation, m (> 0: apart).
    pub opening: f64,
    /// Gap of an unbonded element at zero opening: g₀ for a slit one, 0 for a broken one, m.
    pub gap: f64,
    /// Shear force on sphere i in (e₁, e₂), N.
    pub shear: [f64; 2],
    pub bonded: bool,
}

impl Element {
    /// Normal force, N (tension > 0).
    #[inline]
    pub fn normal_force(&self, kn: f64) -> f64 {
        let k = kn * self.area;
        if self.bonded { k * self.opening } else { k * (self.gap + self.opening).min(0.0) }
    }

    /// Whether the faces touch (or are glued) at this element.
    #[inline]
    fn carries(&self) -> bool {
        self.bonded || self.gap + self.opening < 0.0
    }

    #[inline]
    fn energy(&self, kn: f64, ks: f64, normal: f64, shear: [f64; 2]) -> f64 {
        normal * normal / (2.0 * kn * self.area) + (shear[0] * shear[0] + shear[1] * shear[1]) / (2.0 * ks * self.area)
    }
}

/// The interfaces of a bond set, aligned with its bonds: element ranges (CSR; a parallel bond
/// has none), the in-plane frame axis e₁ of each interface, carried with the bond frame, and
/// whether it still acts. All empty when no family of the set is a flat joint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Joints {
    pub start: Vec<u32>,
    pub elements: Vec<Element>,
    pub axis: Vec<Vec3>,
    pub acting: Vec<bool>,
}

impl Joints {
    pub fn is_empty(&self) -> bool {
        self.start.is_empty()
    }

    /// Elements of bond b (none for a parallel bond).
    pub fn of(&self, b: usize) -> &[Element] {
        if self.start.len() <= b + 1 {
            return &[];
        }
        &self.elements[self.start[b] as usize..self.start[b + 1] as usize]
    }

    /// Whether bond b has an interface that still acts.
    #[inline]
    pub fn acts(&self, b: usize) -> bool {
        self.acting.get(b).copied().unwrap_or(false)
    }

    /// Gives the first `bonds` bonds (all parallel) their empty entries.
    fn pad(&mut self, bonds: usize) {
        if self.start.is_empty() {
            self.start.push(0);
        }
        while self.axis.len() < bonds {
            self.start.push(self.elements.len() as u32);
            self.axis.push(Vec3::zeros());
            self.acting.push(false);
        }
    }

    /// Makes the last bond, number `bond`, an interface of radius `rb` normal to `n`: bonded,
    /// or slit with the family's installation gap.
    pub fn set(&mut self, bond: usize, fj: &FlatJoint, rb: f64, n: Vec3, slit: bool) {
        self.pad(bond);
        if self.axis.len() == bond + 1 {
            debug_assert_eq!(self.start[bond], self.start[bond + 1], "the entry replaced is a parallel bond's");
            self.start.pop();
            self.axis.pop();
            self.acting.pop();
        }
        for (x, y, area) in fj.layout(rb) {
            self.elements.push(Element { x, y, area, bonded: !slit, gap: if slit { fj.installation_gap } else { 0.0 }, ..Default::default() });
        }
        self.axis.push(perpendicular(&n));
        self.acting.push(true);
        self.start.push(self.elements.len() as u32);
    }

    /// Bond b's interface resultants for output: the normal force (N, tension > 0), the
    /// magnitude of the shear force (N) and of the bending moment of the element normal forces
    /// about the centre (N·m), and the fraction of elements still bonded; None for a parallel
    /// bond.
    pub fn resultants(&self, b: usize, kn: f64) -> Option<(f64, f64, f64, f64)> {
        let els = self.of(b);
        if els.is_empty() {
            return None;
        }
        let (mut fn_sum, mut sx, mut sy, mut mx, mut my, mut bonded) = (0.0, 0.0, 0.0, 0.0, 0.0, 0);
        for e in els {
            let f = e.normal_force(kn);
            fn_sum += f;
            sx += e.shear[0];
            sy += e.shear[1];
            mx += e.y * f;
            my -= e.x * f;
            bonded += e.bonded as usize;
        }
        Some((fn_sum, sx.hypot(sy), mx.hypot(my), bonded as f64 / els.len() as f64))
    }
}

impl ModelState for Joints {
    /// (Nothing while the set has no joints.)
    fn push(&mut self, bond: usize) {
        if !self.is_empty() {
            self.pad(bond + 1);
        }
    }

    /// Appends another set's interfaces (`mine` and `theirs` bonds in each set).
    fn append(&mut self, mine: usize, other: &Joints, theirs: usize) {
        if self.is_empty() && other.is_empty() {
            return;
        }
        self.pad(mine);
        let base = self.elements.len() as u32;
        if other.is_empty() {
            self.pad(mine + theirs);
            return;
        }
        self.start.extend(other.start[1..].iter().map(|s| s + base));
        self.elements.extend_from_slice(&other.elements);
        self.axis.extend_from_slice(&other.axis);
        self.acting.extend_from_slice(&other.acting);
    }

    /// Keeps the entries of the kept bonds.
    fn retain(&mut self, keep: &[bool]) {
        if self.is_empty() {
            return;
        }
        let mut out = Joints { start: vec![0], ..Default::default() };
        for (b, &k) in keep.iter().enumerate() {
            if k {
                out.elements.extend_from_slice(self.of(b));
                out.start.push(out.elements.len() as u32);
                out.axis.push(self.axis[b]);
                out.acting.push(self.acting[b]);
            }
        }
        *self = out;
    }

    fn heap_bytes(&self) -> usize {
        self.start.capacity() * 4 + self.elements.capacity() * std::mem::size_of::<Element>() + self.axis.capacity() * 24 + self.acting.capacity()
    }
}

/// A unit vector normal to n (deterministic).
fn perpendicular(n: &Vec3) -> Vec3 {
    let a = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
        Vec3::x()
    } else if n.y.abs() <= n.z.abs() {
        Vec3::y()
    } else {
        Vec3::z()
    };
    n.cross(&a).normalize()
}

/// [`Joints`] over one chunk of the pass: its bonds' frame axes and flags, and the elements
/// of its bonds (contiguous, in bond order).
pub struct Columns<'a> {
    pub axis: &'a mut [Vec3],
    pub acting: &'a mut [bool],
    pub elements: &'a mut [Element],
    /// Index of the chunk's first element, and every bond's first element (the whole set's).
    pub base: u32,
    pub start: &'a [u32],
}

/// A flat-joint family's kernel: its parameters and tan φb (found once per pass).
pub struct Kernel {
    params: FlatJoint,
    tan_friction: f64,
}

/// The flat-joint keys of a `[[bond]]` table as written (angles in degrees); the missing ones
/// take [`FlatJoint::default`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Keys {
    elements_radial: Option<u32>,
    elements_angular: Option<u32>,
    friction_angle: Option<f64>,
    residual_friction: Option<f64>,
    installation_gap: Option<f64>,
    slit_fraction: Option<f64>,
}

impl BondModel for Kernel {
    const KEYS: &'static [ModelKey] = &[
        ModelKey { name: "elements_radial", about: "flat joints: rings of elements across the radius (default 1)", free: false, may_be_zero: false },
        ModelKey { name: "elements_angular", about: "flat joints: sectors of elements round the centre (default 3)", free: false, may_be_zero: false },
        ModelKey { name: "friction_angle", about: "flat joints: local friction angle φb of bonded elements, degrees", free: true, may_be_zero: true },
        ModelKey { name: "residual_friction", about: "flat joints: friction coefficient μ of unbonded elements", free: true, may_be_zero: true },
        ModelKey { name: "slit_fraction", about: "flat joints: fraction of interfaces installed slit", free: true, may_be_zero: true },
        ModelKey { name: "installation_gap", about: "flat joints: installation gap of slit interfaces, m", free: true, may_be_zero: true },
    ];
    const DASHPOTS: bool = false;
    const PARTIAL: bool = true;
    type Params = FlatJoint;
    type State = Joints;
    type Columns<'a> = Columns<'a>;

    fn read(keys: &toml::Table) -> Result<FlatJoint, (String, String)> {
        let k: Keys = super::model::read_keys(keys)?;
        let d = FlatJoint::default();
        let fj = FlatJoint {
            radial: k.elements_radial.unwrap_or(d.radial),
            angular: k.elements_angular.unwrap_or(d.angular),
            friction_angle: k.friction_angle.map_or(d.friction_angle, f64::to_radians),
            residual_friction: k.residual_friction.unwrap_or(d.residual_friction),
            installation_gap: k.installation_gap.unwrap_or(d.installation_gap),
            slit_fraction: k.slit_fraction.unwrap_or(d.slit_fraction),
        };
        fj.check()?;
        Ok(fj)
    }

    fn kernel(_law: &BondLaw, fj: &FlatJoint) -> Kernel {
        Kernel { params: *fj, tan_friction: fj.friction_angle.tan() }
    }

    /// Bonded, or slit (drawn from `rng` at the family's slit fraction) with its installation
    /// gap.
    fn install<R: rand::Rng + ?Sized>(joints: &mut Joints, bond: usize, fj: &FlatJoint, radius: f64, normal: Vec3, rng: &mut R) {
        use rand::RngExt;
        let slit = fj.slit_fraction > 0.0 && rng.random_range(0.0..1.0) < fj.slit_fraction;
        joints.set(bond, fj, radius, normal, slit);
    }

    /// Per chunk its bonds' frame axes and flags, and the elements of its bonds (contiguous,
    /// in bond order); views of nothing while the set has no joints.
    fn split(joints: &mut Joints, n: usize, chunk: usize, nchunks: usize) -> Vec<Columns<'_>> {
        let start = joints.start.as_slice();
        let mut out = Vec::with_capacity(nchunks);
        if start.is_empty() {
            out.extend((0..nchunks).map(|_| Columns { axis: Default::default(), acting: Default::default(), elements: Default::default(), base: 0, start }));
        } else {
            let mut rest = joints.elements.as_mut_slice();
            for ((c, axis), acting) in joints.axis.chunks_mut(chunk).enumerate().zip(joints.acting.chunks_mut(chunk)) {
                let (lo, hi) = (start[c * chunk], start[(c * chunk + axis.len()).min(n)]);
                let (mine, tail) = std::mem::take(&mut rest).split_at_mut((hi - lo) as usize);
                rest = tail;
                out.push(Columns { axis, acting, elements: mine, base: lo, start });
            }
        }
        out
    }

    fn still_acts(joints: &Joints, b: usize) -> bool {
        joints.acts(b)
    }

    /// What its elements store (the kernel's `stored`).
    fn stored_energy(joints: &Joints, b: usize, _radius: f64, kn: f64, ks: f64) -> f64 {
        joints.of(b).iter().map(|e| e.energy(kn, ks, e.normal_force(kn), e.shear)).sum()
    }

    fn resultants(joints: &Joints, b: usize, kn: f64, intact: bool) -> Resultants {
        joints.resultants(b, kn).map_or([0.0, 0.0, 0.0, intact as u8 as f64], |(f, s, m, bonded)| [f, s, m, bonded])
    }

    /// An interface whose last element broke still acts while its faces touch (friction and
    /// rotational resistance under compression; Potyondy 2012).
    fn acts_unbonded(cols: &Columns<'_>, k: usize) -> bool {
        cols.acting.get(k).copied().unwrap_or(false)
    }

    fn step(&self, props: &Props, kin: &Kinematics, cols: &mut Columns<'_>, k: usize, b: usize, lost: &mut Dissipated, failures: &mut Vec<Failure>) -> Outcome {
        let e1 = kin.turn.carry(cols.axis[k]);
        let e1 = e1 * (1.0 / e1.norm());
        cols.axis[k] = e1;
        let dt = kin.dt;
        let motion = FaceMotion { normal: kin.normal, un: kin.stretch, us: kin.vs * dt, tn: kin.wn * dt, ts: kin.ws * dt };
        let strengths =
            Strengths { radius: props.radius, kn: props.kn, ks: props.ks, tensile: props.strength * props.sigma_c, cohesion: props.strength * props.tau_c, tan_friction: self.tan_friction };
        let els = &mut cols.elements[(cols.start[b] - cols.base) as usize..(cols.start[b + 1] - cols.base) as usize];
        let load = step(&self.params, &strengths, els, &e1, &motion, failures);
        lost.friction += load.friction;
        cols.acting[k] = !load.parted;
        Outcome { load: Some((load.force, load.moment)), stored: load.stored, bonded: load.bonded }
    }
}

/// What one interface does over a step.
pub(crate) struct InterfaceLoad {
    /// Force on sphere i and moment on i about the interface centre, N and N·m.
    pub force: Vec3,
    pub moment: Vec3,
    /// Strain energy stored afterwards, J.
    pub stored: f64,
    /// Dissipated by friction on unbonded elements over the step, J.
    pub friction: f64,
    /// Whether any element is still bonded; whether the faces have parted (no element bonded,
    /// every element open by more than `PARTED` × R̄: the interface is then removed).
    pub bonded: bool,
    pub parted: bool,
}

/// Opening, as a fraction of the interface radius, beyond which every element of a fully
/// broken interface must be for the faces to count as parted.
pub const PARTED: f64 = 0.05;

/// Strengths of one interface (a family's, scattered per bond, times any rate factor).
pub(crate) struct Strengths {
    /// Interface radius R̄, m.
    pub radius: f64,
    pub kn: f64,
    pub ks: f64,
    pub tensile: f64,
    pub cohesion: f64,
    /// tan φb (the family's, computed once per pass).
    pub tan_friction: f64,
}

/// Relative motion of the faces over the step: of j against i, translation normal (`vn`) and
/// in-plane (`vs`) at the interface centre, spin about the normal (`wn`) and in-plane (`ws`),
/// all times Δt.
pub(crate) struct FaceMotion {
    pub normal: Vec3,
    pub un: f64,
    pub us: Vec3,
    pub tn: f64,
    pub ts: Vec3,
}

/// Advances every element of one interface (frame axis e₁ already carried to the new plane).
/// A failed element is pushed to `failures`, placed at its centroid.
pub(super) fn step(fj: &FlatJoint, s: &Strengths, els: &mut [Element], e1: &Vec3, m: &FaceMotion, failures: &mut Vec<Failure>) -> InterfaceLoad {
    let n = m.normal;
    let e2 = n.cross(e1);
    let tan_phi = s.tan_friction;
    let mu = fj.residual_friction;
    let mut load = InterfaceLoad { force: Vec3::zeros(), moment: Vec3::zeros(), stored: 0.0, friction: 0.0, bonded: false, parted: true };
    let apart = PARTED * s.radius;
    for (k, el) in els.iter_mut().enumerate() {
        let r = e1 * el.x + e2 * el.y;
        let dg = m.un + m.ts.cross(&r).dot(&n);
        let ds3 = m.us + n.cross(&r) * m.tn;
        let ds = [ds3.dot(e1), ds3.dot(&e2)];
        let ks_a = s.ks * el.area;
        let (f_old, s_old) = (el.normal_force(s.kn), el.shear);
        el.opening += dg;
        // Trial shear: elastic while the faces touch, nothing where they are apart.
        let mut sh = if el.carries() { [s_old[0] + ks_a * ds[0], s_old[1] + ks_a * ds[1]] } else { [0.0, 0.0] };
        let mut f = el.normal_force(s.kn);
        let mut inelastic = !el.carries() && (s_old[0] != 0.0 || s_old[1] != 0.0);
        if el.bonded {
            let sigma = f / el.area;
            let tau = (sh[0] * sh[0] + sh[1] * sh[1]).sqrt() / el.area;
            let mode = if sigma >= s.tensile {
                Some(FailureMode::Tension)
            } else if tau >= s.cohesion - sigma * tan_phi {
                Some(FailureMode::Shear)
            } else {
                None
            };
            if let Some(mode) = mode {
                let e_old = el.energy(s.kn, s.ks, f_old, s_old);
                let e_trial = el.energy(s.kn, s.ks, f, sh);
                el.bonded = false;
                el.gap = 0.0;
                f = el.normal_force(s.kn);
                sh = if el.carries() { cap(sh, mu * f.abs()) } else { [0.0, 0.0] };
                let e_new = el.energy(s.kn, s.ks, f, sh);
                // Work of the faces over the step with the old load in the first half kick and
                // the post-failure load in the second, less the change of the store.
                let released = 0.5 * (e_old + e_trial) - e_new + 0.5 * (f * dg + sh[0] * ds[0] + sh[1] * ds[1]);
                failures.push(Failure { mode, released, sigma, tau, offset: Some([e1 * el.x, e2 * el.y]), element: Some(k as u32) });
                inelastic = false;
            }
        } else if el.carries() {
            let capped = cap(sh, mu * f.abs());
            inelastic |= capped != sh;
            sh = capped;
        }
        if inelastic {
            // Shear part only: ½(S_old + S_new)·Δs − (E_s,new − E_s,old).
            let es = |v: [f64; 2]| (v[0] * v[0] + v[1] * v[1]) / (2.0 * ks_a);
            load.friction += 0.5 * ((s_old[0] + sh[0]) * ds[0] + (s_old[1] + sh[1]) * ds[1]) - (es(sh) - es(s_old));
        }
        el.shear = sh;
        let fe = n * f + e1 * sh[0] + e2 * sh[1];
        load.force += fe;
        load.moment += r.cross(&fe);
        load.stored += el.energy(s.kn, s.ks, f, sh);
        load.bonded |= el.bonded;
        load.parted &= !el.bonded && el.gap + el.opening > apart;
    }
    load
}

/// The shear force limited to `limit` in magnitude.
#[inline]
fn cap(s: [f64; 2], limit: f64) -> [f64; 2] {
    let m2 = s[0] * s[0] + s[1] * s[1];
    if m2 <= limit * limit {
        return s;
    }
    let f = limit / m2.sqrt();
    [s[0] * f, s[1] * f]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fj(radial: u32, angular: u32) -> FlatJoint {
        FlatJoint { radial, angular, ..Default::default() }
    }

    #[test]
    fn element_layout_tiles_the_disc() {
        let rb = 1e-3;
        for (nr, na) in [(1, 1), (1, 3), (2, 4), (3, 8)] {
            let els = fj(nr, na).layout(rb);
            let area: f64 = els.iter().map(|e| e.2).sum();
            assert!((area / (std::f64::consts::PI * rb * rb) - 1.0).abs() < 1e-12);
            // First moment zero (centroids balance round the centre).
            let (mx, my) = els.iter().fold((0.0, 0.0), |a, e| (a.0 + e.0 * e.2, a.1 + e.1 * e.2));
            assert!(mx.abs() < 1e-20 && my.abs() < 1e-20, "{nr}×{na}: {mx} {my}");
        }
        // One ring of 4: ρ = ⅔ R sin(π/4)/(π/4).
        let e = fj(1, 4).layout(rb)[0];
        let rho = 2.0 / 3.0 * rb * (std::f64::consts::FRAC_PI_4).sin() / std::f64::consts::FRAC_PI_4;
        assert!(((e.0 * e.0 + e.1 * e.1).sqrt() / rho - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_ranges_name_their_key() {
        let mut f = fj(0, 3);
        assert_eq!(f.check().unwrap_err().0, "elements_radial");
        f = fj(1, 3);
        f.slit_fraction = 1.5;
        assert_eq!(f.check().unwrap_err().0, "slit_fraction");
        f.slit_fraction = 0.0;
        f.friction_angle = 90f64.to_radians();
        assert_eq!(f.check().unwrap_err().0, "friction_angle");
    }
}
