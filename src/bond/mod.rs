//! Parallel bonds after Potyondy & Cundall (2004), *A bonded-particle model for rock*,
//! Int. J. Rock Mech. Min. Sci. 41, 1329–1364, §2.2 (DESIGN §4.2).
//!
//! A bond joins two fraction spheres of the same cluster and acts in parallel with their
//! contact law. It is stress-free at creation and carries, incrementally,
//! - normal force  `ΔF̄n = k̄n A Δun`          (positive in tension)        (P&C eq. 10a)
//! - shear force   `ΔF̄s = k̄s A Δus`                                      (eq. 10b)
//! - twist moment  `ΔM̄n = k̄s J Δθn`                                      (eq. 10c)
//! - bending       `ΔM̄s = k̄n I Δθs`                                      (eq. 10d)
//!
//! with `A = πR̄²`, `I = πR̄⁴/4`, `J = πR̄⁴/2`, `R̄ = λ̄ min(RA, RB)` (eq. 7–8). The stored
//! shear force and bending moment turn with the bond frame every step. It fails in tension
//! when `σ̄max = F̄n/A + |M̄s| R̄/I ≥ σ̄c` and in shear when `τ̄max = |F̄s|/A + |M̄n| R̄/J ≥ τ̄c`
//! (eq. 11); pure compression never breaks it.
//!
//! A family of bonds may add bond damping, a rate-dependent and a size-dependent strength
//! ([`laws`]); without them it is exactly the elastic-brittle bond above. A family may instead
//! be flat joints ([`flat_joint`], Potyondy 2012): the same topology, stiffnesses and
//! strengths, an interface of elements that break one by one.
//!
//! [`Bonds`] holds what every model shares — the topology (pairs, intact flags, normals,
//! lengths, gather adjacency), the section and micro-parameters, the families — and each
//! model's own state arrays ([`ModelStates`]: [`parallel::State`], [`flat_joint::Joints`]).
//! Nothing here and in the bond pass (`force.rs`) names a model: they reach the models
//! through the seam in `model.rs`, whose registry lists them (a new model is one file and
//! one line there).

mod create;
pub mod flat_joint;
pub(crate) mod force;
mod lanes;
pub mod laws;
mod model;
pub mod parallel;

pub use create::{BondFamily, BondRule, RadiusRule as BondRadius, StrengthScatter, cluster_diameters, create_bonds, create_bonds_where, create_family};
pub use flat_joint::FlatJoint;
pub use force::{BondFailure, FailureMode};
pub use laws::{BondLaw, RateForm, RateStrength, SizeStrength};
use model::ModelState;
pub use model::{DEFAULT_MODEL, ModelKey, ModelLaw, ModelStates};

use crate::math::{Vec3, Vec3Column};

/// The bond models' `[[bond]] model` names, in the registry's order (`model.rs`).
pub const MODEL_NAMES: &[&str] = ModelLaw::NAMES;
use serde::{Deserialize, Serialize};

/// Micro-parameters of a bond family (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondParams {
    /// Normal stiffness per unit area k̄n, N/m³.
    pub normal_stiffness: f64,
    /// Shear stiffness per unit area k̄s, N/m³.
    pub shear_stiffness: f64,
    /// Mean tensile strength σ̄c, Pa.
    pub tensile_strength: f64,
    /// Mean shear strength τ̄c, Pa.
    pub shear_strength: f64,
}

/// Cross-section of a bond of radius R̄: `A = πR̄²`, `I = πR̄⁴/4`, `J = πR̄⁴/2` (P&C eq. 8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    pub area: f64,
    pub inertia: f64,
    pub polar: f64,
}

impl Section {
    #[inline]
    pub fn of(radius: f64) -> Section {
        let area = std::f64::consts::PI * radius * radius;
        let inertia = area * radius * radius / 4.0;
        Section { area, inertia, polar: 2.0 * inertia }
    }

    /// Strain energy `F̄n²/(2k̄nA) + |F̄s|²/(2k̄sA) + M̄n²/(2k̄sJ) + |M̄s|²/(2k̄nI)` of a bond
    /// carrying these loads.
    #[inline]
    pub fn strain_energy(&self, kn: f64, ks: f64, force_n: f64, force_s: &Vec3, moment_n: f64, moment_s: &Vec3) -> f64 {
        force_n * force_n / (2.0 * kn * self.area)
            + force_s.norm_squared() / (2.0 * ks * self.area)
            + moment_n * moment_n / (2.0 * ks * self.polar)
            + moment_s.norm_squared() / (2.0 * kn * self.inertia)
    }
}

/// All bonds, struct-of-arrays. Broken bonds stay in the arrays (flagged) so that indices,
/// and with them the order of every sum, never change during a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Bonds {
    /// Bonds dropped with their particles (discharge), so that the bonds ever created are
    /// `len() + discharged`.
    #[serde(default)]
    pub discharged: usize,
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    /// Bond radius R̄, m.
    pub radius: Vec<f64>,
    /// k̄n, k̄s (N/m³) and σ̄c, τ̄c (Pa) per bond (strengths may be scattered).
    pub kn: Vec<f64>,
    pub ks: Vec<f64>,
    pub sigma_c: Vec<f64>,
    pub tau_c: Vec<f64>,
    /// Every bond model's state arrays, one entry per bond in each (`model.rs`; in a
    /// checkpoint the parallel bonds' arrays are fields of this table, the flat joints' are
    /// `joints`).
    #[serde(flatten)]
    pub models: ModelStates,
    /// Bond normal (i → j) at the last step, for the frame rotation.
    pub normal: Vec3Column,
    /// Centre distance at the last step, m: the normal increment is the change of this length
    /// (see `force.rs`). Empty in a checkpoint written before it existed (then filled from the
    /// positions at the first pass).
    #[serde(default)]
    pub length: Vec<f64>,
    pub intact: Vec<bool>,
    /// Family of each bond (index into `laws`).
    #[serde(default)]
    pub family: Vec<u16>,
    #[serde(default)]
    pub laws: Vec<BondLaw>,
    /// Filtered strain rate ε̇ of each bond, 1/s (tracked for families with a rate law).
    #[serde(default)]
    pub strain_rate: Vec<f64>,
    /// Gather adjacency (CSR) like the pair list's: `2·bond + role`.
    #[serde(skip)]
    offsets: Vec<u32>,
    #[serde(skip)]
    adj: Vec<u32>,
}

impl Bonds {
    pub fn len(&self) -> usize {
        self.i.len()
    }

    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    pub fn intact_count(&self) -> usize {
        self.intact.iter().filter(|&&b| b).count()
    }

    pub fn section(&self, b: usize) -> Section {
        Section::of(self.radius[b])
    }

    /// Adds a stress-free bond of family 0 between i and j with normal n (i → j).
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, i: u32, j: u32, n: Vec3, length: f64, radius: f64, params: &BondParams, sigma_c: f64, tau_c: f64) {
        if self.laws.is_empty() {
            self.laws.push(BondLaw::default());
        }
        self.family.push(0);
        self.strain_rate.push(0.0);
        self.i.push(i);
        self.j.push(j);
        self.radius.push(radius);
        self.kn.push(params.normal_stiffness);
        self.ks.push(params.shear_stiffness);
        self.sigma_c.push(sigma_c);
        self.tau_c.push(tau_c);
        self.normal.push(n);
        self.length.push(length);
        self.intact.push(true);
        // Every model's state gets the new bond's entry (create.rs sets up its own model's).
        self.models.push(self.i.len() - 1);
    }

    /// Appends another set of bonds (indices refer to the same particles); its families join
    /// this set's, an equal law sharing its family (rocks added during a run bring their
    /// family each time).
    pub fn append(&mut self, other: &Bonds) {
        self.models.append(self.len(), &other.models, other.len());
        if self.length.len() != self.len() || other.length.len() != other.len() {
            self.length.clear(); // refilled from the positions at the next pass
        } else {
            self.length.extend_from_slice(&other.length);
        }
        let map: Vec<u16> = other
            .laws
            .iter()
            .map(|l| match self.laws.iter().position(|m| m == l) {
                Some(k) => k as u16,
                None => {
                    self.laws.push(*l);
                    (self.laws.len() - 1) as u16
                }
            })
            .collect();
        self.family.extend(other.family.iter().map(|&f| map[f as usize]));
        self.strain_rate.extend_from_slice(&other.strain_rate);
        self.i.extend_from_slice(&other.i);
        self.j.extend_from_slice(&other.j);
        self.radius.extend_from_slice(&other.radius);
        self.kn.extend_from_slice(&other.kn);
        self.ks.extend_from_slice(&other.ks);
        self.sigma_c.extend_from_slice(&other.sigma_c);
        self.tau_c.extend_from_slice(&other.tau_c);
        self.normal.extend_from(&other.normal);
        self.intact.extend_from_slice(&other.intact);
    }

    /// Keeps the bonds whose both spheres are kept, renumbering their spheres by `new_index`
    /// (call `build_adjacency` afterwards).
    pub fn retain_between(&mut self, keep_particle: &[bool], new_index: &[u32]) {
        let keep: Vec<bool> = (0..self.len()).map(|b| keep_particle[self.i[b] as usize] && keep_particle[self.j[b] as usize]).collect();
        self.discharged += keep.iter().filter(|k| !**k).count();
        use crate::particles::retain_flagged as filter;
        filter(&mut self.i, &keep);
        filter(&mut self.j, &keep);
        for x in self.i.iter_mut().chain(self.j.iter_mut()) {
            *x = new_index[*x as usize];
        }
        filter(&mut self.radius, &keep);
        filter(&mut self.kn, &keep);
        filter(&mut self.ks, &keep);
        filter(&mut self.sigma_c, &keep);
        filter(&mut self.tau_c, &keep);
        self.models.retain(&keep);
        self.normal.retain_flagged(&keep);
        if self.length.len() == keep.len() {
            filter(&mut self.length, &keep);
        }
        filter(&mut self.intact, &keep);
        filter(&mut self.family, &keep);
        filter(&mut self.strain_rate, &keep);
    }

    /// The family law of bond b.
    #[inline]
    pub fn law(&self, b: usize) -> &BondLaw {
        &self.laws[self.family[b] as usize]
    }

    /// Elastic energy stored in bond b, under its family's model.
    pub fn stored_energy(&self, b: usize) -> f64 {
        self.models.stored_energy(&self.law(b).model, b, self.radius[b], self.kn[b], self.ks[b])
    }

    /// Bond b's resultants for output: normal force (N, tension > 0), shear force and
    /// bending moment magnitudes (N, N·m), and the fraction of it still bonded.
    pub fn resultants(&self, b: usize) -> [f64; 4] {
        self.models.resultants(&self.law(b).model, b, self.kn[b], self.intact[b])
    }

    /// Whether any bond of the set breaks part by part (a flat joint's elements).
    pub fn any_partial(&self) -> bool {
        self.family.iter().any(|&f| self.laws[f as usize].model.partial())
    }

    /// Whether bond b still acts: intact, or broken with its model keeping it acting (a flat
    /// joint whose faces still touch).
    pub fn acts(&self, b: usize) -> bool {
        self.intact[b] || self.models.acts_unbonded(&self.law(b).model, b)
    }

    /// `√(m/k)` of the stiffest bond spring for the lighter of its spheres (time-step rule),
    /// shortened where bond damping needs it ([`Bonds::damping_step_factor`]).
    pub fn time_scale(&self, p: &crate::particles::Particles) -> f64 {
        let plain = (0..self.len())
            .map(|b| {
                let m = p.mass[self.i[b] as usize].min(p.mass[self.j[b] as usize]);
                let k = self.kn[b].max(self.ks[b]) * self.section(b).area;
                (m / k).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        plain * self.damping_step_factor(p)
    }

    /// Factor (≤ 1) on the step that keeps the bond dashpots stable. Velocity Verlet with a
    /// viscous force is stable for ωΔt < 2(√(1+ζ²) − ζ); a sphere held by several damped bonds
    /// has the stiffness and the damping of all of them, so ω and ζ are taken per sphere, for
    /// translation (k̄A, c) and rotation (k̄sA l² + k̄nI, c_s l² + c_b, l the lever arm), and
    /// the worst shortening applies. Exactly 1 without damping.
    pub fn damping_step_factor(&self, p: &crate::particles::Particles) -> f64 {
        if !self.laws.iter().any(|l| l.damping_ratio > 0.0) {
            return 1.0;
        }
        let n = p.len();
        let (mut kt, mut ct, mut kr, mut cr) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for b in 0..self.len() {
            let zeta = self.law(b).damping_ratio;
            let (i, j) = (self.i[b] as usize, self.j[b] as usize);
            let sec = self.section(b);
            let m_red = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
            let i_red = p.inertia[i] * p.inertia[j] / (p.inertia[i] + p.inertia[j]);
            let (kna, ksa) = (self.kn[b] * sec.area, self.ks[b] * sec.area);
            let (cn, cs) = (2.0 * zeta * (m_red * kna).sqrt(), 2.0 * zeta * (m_red * ksa).sqrt());
            let cb = 2.0 * zeta * (i_red * self.kn[b] * sec.inertia).sqrt();
            for k in [i, j] {
                let l = p.radius[k];
                kt[k] += kna.max(ksa);
                ct[k] += cn.max(cs);
                kr[k] += ksa * l * l + self.kn[b] * sec.inertia;
                cr[k] += cs * l * l + cb;
            }
        }
        let f = |z: f64| (1.0 + z * z).sqrt() - z;
        (0..n)
            .filter(|&k| kt[k] > 0.0)
            .map(|k| {
                let zt = ct[k] / (2.0 * (kt[k] * p.mass[k]).sqrt());
                let zr = cr[k] / (2.0 * (kr[k] * p.inertia[k]).sqrt());
                f(zt).min(f(zr))
            })
            .fold(1.0, f64::min)
    }

    /// (Re)builds the gather adjacency for n particles.
    pub fn build_adjacency(&mut self, n: usize) {
        (self.offsets, self.adj) = crate::neighbours::gather_adjacency(n, &self.i, &self.j);
    }

    pub(crate) fn adjacency(&self, k: usize) -> &[u32] {
        if self.offsets.len() <= k + 1 {
            return &[];
        }
        &self.adj[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }

    pub fn heap_bytes(&self) -> usize {
        self.len() * (4 + 4 + 5 * 8 + 24 + 8 + 1 + 2 + 8) + self.models.heap_bytes() + self.adj.capacity() * 4 + self.offsets.capacity() * 4
    }
}
