//! The parallel bond as a bond model (`model.rs`): its state (the stored loads, and
//! the dashpots' last velocities) and its kernel, one bond over one step, after Potyondy &
//! Cundall (2004), *Int. J. Rock Mech. Min. Sci.* 41, 1329–1364, eqs. 10–11 (the module note
//! of [`super`]).
//!
//! The bond pass (`force.rs`) finds what every bond model needs — the bond's normal, the
//! turn of its frame, the stretch over the step and the faces' relative motion — and hands it
//! here with the bond's stored loads; the kernel carries the loads into the new frame, adds
//! the step's increments, tests eq. 11 and says whether the bond holds (and what it pushes on
//! sphere i with) or failed (and how). It reads no particle and no other bond. The lanes
//! (`lanes.rs`) evaluate the same operations, in the same order, 32 bonds at a time.

use super::BondLaw;
use super::Section;
use super::force::FailureMode;
use super::model::{BondModel, Dissipated, Failure, Kinematics, ModelKey, ModelState, Outcome, Props, Resultants};
use crate::math::{Vec3, Vec3Column, Vec3ColumnMut};
use serde::{Deserialize, Serialize};

/// The parallel bonds' state, one entry per bond of the set (a flat joint's entries stay
/// zero): the stored loads on sphere i — normal force (tension > 0), shear force, twist and
/// bending moment — and, for damped families, the relative velocity and spin the dashpots saw
/// last step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub force_n: Vec<f64>,
    pub force_s: Vec3Column,
    pub moment_n: Vec<f64>,
    pub moment_s: Vec3Column,
    /// Empty unless a family is damped (see `step`).
    #[serde(default)]
    pub damper: Vec<[Vec3; 2]>,
}

impl ModelState for State {
    fn push(&mut self, _bond: usize) {
        self.force_n.push(0.0);
        self.force_s.push(Vec3::zeros());
        self.moment_n.push(0.0);
        self.moment_s.push(Vec3::zeros());
        if !self.damper.is_empty() {
            self.damper.push([Vec3::zeros(); 2]);
        }
    }

    fn append(&mut self, mine: usize, other: &State, theirs: usize) {
        if !self.damper.is_empty() || !other.damper.is_empty() {
            self.damper.resize(mine, [Vec3::zeros(); 2]);
            self.damper.extend(other.damper.iter().copied().chain(std::iter::repeat([Vec3::zeros(); 2])).take(theirs));
        }
        self.force_n.extend_from_slice(&other.force_n);
        self.force_s.extend_from(&other.force_s);
        self.moment_n.extend_from_slice(&other.moment_n);
        self.moment_s.extend_from(&other.moment_s);
    }

    fn retain(&mut self, keep: &[bool]) {
        use crate::particles::retain_flagged as filter;
        filter(&mut self.force_n, keep);
        self.force_s.retain_flagged(keep);
        filter(&mut self.moment_n, keep);
        self.moment_s.retain_flagged(keep);
        if !self.damper.is_empty() {
            filter(&mut self.damper, keep);
        }
    }

    fn heap_bytes(&self) -> usize {
        (self.force_n.len() + self.moment_n.len()) * 8 + (self.force_s.len() + self.moment_s.len()) * 24 + self.damper.len() * 48
    }
}

impl State {
    /// The stored loads of bond b.
    pub(super) fn loads(&self, b: usize) -> Loads {
        Loads { force_n: self.force_n[b], force_s: self.force_s.get(b), moment_n: self.moment_n[b], moment_s: self.moment_s.get(b) }
    }
}

/// [`State`] over one chunk of the pass.
pub struct Columns<'a> {
    pub force_n: &'a mut [f64],
    pub force_s: Vec3ColumnMut<'a>,
    pub moment_n: &'a mut [f64],
    pub moment_s: Vec3ColumnMut<'a>,
    /// Empty unless a family is damped.
    pub damper: &'a mut [[Vec3; 2]],
}

/// A parallel-bond family's kernel: the bond of P&C eqs. 10–11, with dashpots when ζ̄ > 0
/// (`laws.rs`).
pub struct Kernel {
    pub damping_ratio: f64,
}

/// A parallel-bond family's own parameters: none beyond the common `[[bond]]` keys (its
/// damping, rate and size laws are common keys too).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {}

impl BondModel for Kernel {
    const KEYS: &'static [ModelKey] = &[];
    const DASHPOTS: bool = true;
    const PARTIAL: bool = false;
    type Params = Params;
    type State = State;
    type Columns<'a> = Columns<'a>;

    fn read(_keys: &toml::Table) -> Result<Params, (String, String)> {
        Ok(Params {})
    }

    fn kernel(law: &BondLaw, _params: &Params) -> Kernel {
        Kernel { damping_ratio: law.damping_ratio }
    }

    /// A new bond's entries are already its stress-free state.
    fn install<R: rand::Rng + ?Sized>(_state: &mut State, _bond: usize, _params: &Params, _radius: f64, _normal: Vec3, _rng: &mut R) {}

    /// The dashpots' last velocities are kept only while some family is damped.
    fn prepare(state: &mut State, n: usize, laws: &[BondLaw]) {
        if state.damper.len() != n && laws.iter().any(|l| l.damping_ratio > 0.0) {
            state.damper.resize(n, [Vec3::zeros(); 2]);
        }
    }

    fn split(st: &mut State, _n: usize, chunk: usize, nchunks: usize) -> Vec<Columns<'_>> {
        let mut dampers = if st.damper.is_empty() { Vec::new() } else { st.damper.chunks_mut(chunk).collect::<Vec<_>>() }.into_iter();
        let mut out = Vec::with_capacity(nchunks);
        out.extend(
            st.force_n
                .chunks_mut(chunk)
                .zip(st.force_s.chunks_mut(chunk))
                .zip(st.moment_n.chunks_mut(chunk))
                .zip(st.moment_s.chunks_mut(chunk))
                .map(|(((force_n, force_s), moment_n), moment_s)| Columns { force_n, force_s, moment_n, moment_s, damper: dampers.next().unwrap_or_default() }),
        );
        out
    }

    fn step(&self, props: &Props, kin: &Kinematics, cols: &mut Columns<'_>, k: usize, _b: usize, lost: &mut Dissipated, failures: &mut Vec<Failure>) -> Outcome {
        let damping = (self.damping_ratio > 0.0).then(|| {
            let ([mi, mj], [ii, ij]) = (kin.mass, kin.inertia);
            Damping { ratio: self.damping_ratio, reduced_mass: mi * mj / (mi + mj), reduced_inertia: ii * ij / (ii + ij) }
        });
        let mut loads = Loads { force_n: cols.force_n[k], force_s: cols.force_s.get(k), moment_n: cols.moment_n[k], moment_s: cols.moment_s.get(k) };
        let previous = if cols.damper.is_empty() { None } else { Some(&mut cols.damper[k]) };
        let outcome = step(props, kin, &mut loads, damping, previous, &mut lost.damped, failures);
        cols.force_n[k] = loads.force_n;
        cols.force_s.set(k, loads.force_s);
        cols.moment_n[k] = loads.moment_n;
        cols.moment_s.set(k, loads.moment_s);
        outcome
    }

    /// [`Section::strain_energy`] of the stored loads.
    fn stored_energy(state: &State, b: usize, radius: f64, kn: f64, ks: f64) -> f64 {
        let l = state.loads(b);
        Section::of(radius).strain_energy(kn, ks, l.force_n, &l.force_s, l.moment_n, &l.moment_s)
    }

    fn resultants(state: &State, b: usize, _kn: f64, intact: bool) -> Resultants {
        [state.force_n[b], state.force_s.get(b).norm(), state.moment_s.get(b).norm(), intact as u8 as f64]
    }
}

/// A bond's stored loads on sphere i: normal force (tension > 0), shear force, twist and
/// bending moment. On entry in the last step's frame, on return in this step's.
#[derive(Clone, Copy, Debug)]
pub(super) struct Loads {
    pub force_n: f64,
    pub force_s: Vec3,
    pub moment_n: f64,
    pub moment_s: Vec3,
}

/// A damped family's bond (`laws.rs`): ζ̄ and the pair's reduced mass and moment of inertia.
#[derive(Clone, Copy, Debug)]
pub(super) struct Damping {
    pub ratio: f64,
    pub reduced_mass: f64,
    pub reduced_inertia: f64,
}

/// One step of one parallel bond. `damping` is set for a damped family, and `previous` holds
/// the relative velocity and spin the bond's dashpots saw last step (None when no family is
/// damped); the dashpots' work over the step is added to `damped` in two halves, as velocity
/// Verlet applies their force. A failure is pushed to `failures` (then the bond no longer acts).
fn step(props: &Props, m: &Kinematics, loads: &mut Loads, damping: Option<Damping>, mut previous: Option<&mut [Vec3; 2]>, damped: &mut f64, failures: &mut Vec<Failure>) -> Outcome {
    let Props { radius: rb, kn, ks, sigma_c, tau_c, strength } = *props;
    let Kinematics { normal: nrm, old_normal: old_n, turn, stretch: dl, vrel, wrel, vn, vs, wn, ws, dt, .. } = *m;
    let sec = Section::of(rb);
    let (area, inertia, polar) = (sec.area, sec.inertia, sec.polar);
    // c = 2ζ̄√(m* k) beside each of the four springs (laws.rs).
    let dashpots = damping.map(|d| {
        let (m_red, i_red) = (d.reduced_mass, d.reduced_inertia);
        let z2 = 2.0 * d.ratio;
        [z2 * (m_red * kn * area).sqrt(), z2 * (m_red * ks * area).sqrt(), z2 * (i_red * ks * polar).sqrt(), z2 * (i_red * kn * inertia).sqrt()]
    });
    // The loads the bond held over the step's first half kick (see the failure below).
    let held = (loads.force_n, turn.carry(loads.force_s), loads.moment_n, turn.carry(loads.moment_s));
    loads.force_n += kn * area * dl; // eq. 10a (tension > 0), Δun = Δ|d|
    let fs = held.1 + vs * (ks * area * dt); // eq. 10b, force on i
    loads.moment_n += ks * polar * wn * dt; // eq. 10c, moment on i
    let ms = held.3 + ws * (kn * inertia * dt); // eq. 10d
    loads.force_s = fs;
    loads.moment_s = ms;
    let (fnv, mnv) = (loads.force_n, loads.moment_n);
    if let (Some(_), Some(prev), true) = (dashpots, previous.as_deref_mut(), dt == 0.0) {
        // A refreshed force acts in the next first half kick only: the next step books that
        // half (below) from these velocities.
        *prev = [vrel, wrel];
    } else if let (Some([cn, cs, ct, cb]), Some(prev)) = (dashpots, previous.as_deref_mut()) {
        // Velocity Verlet applies the last step's dashpot force in this step's first half
        // kick too: book that half of its work now, with the last step's relative velocities
        // (frame `old_n`) against this step's (second order; see the test of the ring-down at
        // bpm's step).
        let [pv, pw] = *prev;
        let (pvn, pwn) = (pv.dot(&old_n), pw.dot(&old_n));
        let (pvs, pws) = (pv - old_n * pvn, pw - old_n * pwn);
        *damped += 0.5 * dt * (cn * pvn * vrel.dot(&old_n) + cs * pvs.dot(&vrel) + ct * pwn * wrel.dot(&old_n) + cb * pws.dot(&wrel));
        *prev = [vrel, wrel];
    }
    // eq. 11: σ̄max = F̄n/A + |M̄s| R̄/I ≥ σ̄c, τ̄max = |F̄s|/A + |M̄n| R̄/J ≥ τ̄c, tested on
    // squares (no roots) and evaluated only when a bond fails; 1/A = 1/(π R̄²),
    // R̄/I = 4/(π R̄³), R̄/J = 2/(π R̄³).
    let inv_area = 1.0 / area;
    let r_over_i = 4.0 * inv_area / rb;
    let tension_margin = strength * sigma_c - fnv * inv_area;
    let shear_margin = strength * tau_c - mnv.abs() * (0.5 * r_over_i);
    let mode = if tension_margin <= 0.0 || ms.norm_squared() * (r_over_i * r_over_i) >= tension_margin * tension_margin {
        Some(FailureMode::Tension)
    } else if shear_margin <= 0.0 || fs.norm_squared() * (inv_area * inv_area) >= shear_margin * shear_margin {
        Some(FailureMode::Shear)
    } else {
        None
    };
    let stored = sec.strain_energy(kn, ks, fnv, &fs, mnv, &ms);
    if let Some(mode) = mode {
        // Released: the mean of the energy before and after this step's increment. The failed
        // bond's new load is never applied (no second half kick), so the spheres did only
        // half of the increment's work on it; booking the whole of it made ½ ΔE out of
        // nothing per failure (0.1 mJ for one bond of b90-batch sheared at 10 m/s).
        let before = sec.strain_energy(kn, ks, held.0, &held.1, held.2, &held.3);
        let (sigma, tau) = (fnv * inv_area + ms.norm() * r_over_i, fs.norm() * inv_area + mnv.abs() * (0.5 * r_over_i));
        failures.push(Failure { mode, released: 0.5 * (before + stored), sigma, tau, offset: None, element: None });
        return Outcome { load: None, stored: 0.0, bonded: false };
    }
    // Loads on i: tension pulls i towards j; shear drags i along with j.
    let mut f_i = nrm * fnv + fs;
    let mut m_i = nrm * mnv + ms;
    if let Some([cn, cs, ct, cb]) = dashpots {
        f_i += nrm * (cn * vn) + vs * cs;
        m_i += nrm * (ct * wn) + ws * cb;
        // The first half of this force's work (the second comes next step).
        *damped += 0.5 * dt * (cn * vn * vn + cs * vs.norm_squared() + ct * wn * wn + cb * ws.norm_squared());
    } else if let Some(prev) = previous {
        *prev = [Vec3::zeros(); 2];
    }
    Outcome { load: Some((f_i, m_i)), stored, bonded: true }
}
