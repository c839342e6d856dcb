//! The seam between the bond pass and the bond models (issue 15).
//!
//! The pass ([`super::force`]) finds, once per bond and step, what every model needs: the
//! bond's normal, the turn of its frame, the stretch and the faces' relative motion
//! ([`Kinematics`]), and its section and micro-parameters ([`Props`]). It hands them, with
//! the columns of the model's own state over the bond's chunk, to the model's kernel
//! ([`BondModel::step`]). A kernel reads no particle and no other bond; it says what the bond
//! pushes sphere i with, what it stores and dissipates, and which of its parts failed
//! ([`Failure`]). The pass turns that into the per-bond result the scene gathers onto the
//! spheres (in bond order, so deterministically at any thread count) and into
//! `BondFailure` events.
//!
//! **The registry** is [`Kernel`]: one variant per model, prepared from a family's
//! [`super::BondLaw`] once per pass. A new model is its own file — its parameters, its state
//! arrays ([`ModelState`]) with their chunk view, and a kernel implementing [`BondModel`] —
//! plus its entries elsewhere, each a line or an arm: here a [`Kernel`] variant, its case in
//! `Kernel::of` and its name in `Kernel::NAMES`, a [`ModelColumns`] field; in `force.rs` its
//! arm of the dispatch in `Chunk::general` and its chunks in `model_columns`; its state field
//! on [`super::Bonds`] with its push, append, retain and heap lines; its parameters on
//! `BondLaw` and its `model = "…"` value in the config (`BondModelCfg`, checked against
//! `NAMES` by a test); its set-up in `create.rs`; and, if its bonds may act once broken (as a
//! flat joint's faces do while they touch), its `acts_unbonded` and a term in
//! `ModelColumns::acts_unbonded`. Output reads
//! `Bonds::stored_energy` and the VTK writer's resultants. The parallel bond's common case also has a batched
//! twin, [`super::lanes`], which performs the same IEEE operations in the same order.

use super::force::{FailureMode, FrameTurn};
use crate::math::Vec3;

/// What the pass found of one bond's motion over the step.
pub(super) struct Kinematics<'a> {
    /// Unit normal i → j now, and at the last step.
    pub normal: Vec3,
    pub old_normal: Vec3,
    /// The turn of the bond's frame over the step (carries stored in-plane vectors).
    pub turn: &'a FrameTurn,
    /// Change of the centre distance over the step, m (0 on a refresh).
    pub stretch: f64,
    /// Relative velocity and spin of j against i at the contact point, and their normal and
    /// shear parts.
    pub vrel: Vec3,
    pub wrel: Vec3,
    pub vn: f64,
    pub vs: Vec3,
    pub wn: f64,
    pub ws: Vec3,
    /// Masses and moments of inertia of spheres i and j (a model that needs the pair's
    /// reduced ones, as dashpots do, forms them itself: most bond-steps never read them).
    pub mass: [f64; 2],
    pub inertia: [f64; 2],
    pub dt: f64,
}

/// One bond's section and micro-parameters at this step.
#[derive(Clone, Copy, Debug)]
pub(super) struct Props {
    /// Bond (interface) radius R̄, m.
    pub radius: f64,
    /// k̄n, k̄s, N/m³.
    pub kn: f64,
    pub ks: f64,
    /// σ̄c and τ̄c (a flat joint's element σc and cohesion c), Pa, before the rate factor.
    pub sigma_c: f64,
    pub tau_c: f64,
    /// Rate-law factor on the strengths (1 without a rate law).
    pub strength: f64,
}

/// What a bond does after the step.
pub(super) struct Outcome {
    /// Force on sphere i and moment on i beyond the lever arm; None when the bond no longer
    /// acts (it broke this step).
    pub load: Option<(Vec3, Vec3)>,
    /// Strain energy it stores, J.
    pub stored: f64,
    /// Whether any part of it is still bonded (the topology's `intact`).
    pub bonded: bool,
}

/// A part of a bond that failed this step (the whole bond, or one element of an interface).
pub(super) struct Failure {
    pub mode: FailureMode,
    /// Strain energy released, J.
    pub released: f64,
    /// σ and τ at failure, Pa.
    pub sigma: f64,
    pub tau: f64,
    /// Where on the interface, beyond its centre: two in-plane offsets added in turn (None:
    /// the centre).
    pub offset: Option<[Vec3; 2]>,
    /// The element that failed (None for a bond that fails whole).
    pub element: Option<u32>,
}

/// Energy a step's kernels dissipate, J (summed per chunk in bond order).
#[derive(Default)]
pub(super) struct Dissipated {
    /// By bond dashpots.
    pub damped: f64,
    /// By friction on unbonded parts of an interface.
    pub friction: f64,
}

/// A model's per-bond state arrays on [`super::Bonds`], kept in step with the topology: each
/// bond of the set has an entry (inert for a bond of another model), or none at all while the
/// set has no bond of this model, so that the pass splits every model's state by the same
/// chunks of bond indices.
pub(super) trait ModelState {
    /// Bond `bond` (the last) joined the set, in this model's inert state (the creation rule
    /// sets up a bond of this model afterwards).
    fn push(&mut self, bond: usize);
    /// Another set's `theirs` bonds appended after this set's `mine`.
    fn append(&mut self, mine: usize, other: &Self, theirs: usize);
    /// Keeps the bonds flagged in `keep`, in order.
    fn retain(&mut self, keep: &[bool]);
    fn heap_bytes(&self) -> usize;
}

/// A bond model's kernel: one bond over one step.
pub(super) trait BondModel {
    /// The `[[bond]] model = "…"` name.
    const NAME: &'static str;
    /// This model's state columns over one chunk of the pass (bond k of the chunk is bond
    /// `first + k` of the set).
    type Columns<'a>;
    /// The model's columns among a chunk's.
    fn columns<'c, 'a>(chunk: &'c mut ModelColumns<'a>) -> &'c mut Self::Columns<'a>;
    /// Steps chunk bond k (bond b of the set), updating its state in `cols`; failures are
    /// pushed in the order they happen.
    #[allow(clippy::too_many_arguments)]
    fn step(&self, props: &Props, kin: &Kinematics, cols: &mut Self::Columns<'_>, k: usize, b: usize, lost: &mut Dissipated, failures: &mut Vec<Failure>) -> Outcome;
    /// Whether chunk bond k, with no part bonded any more, still acts (a flat joint's faces
    /// while they touch); a bond that does not is skipped by the pass for good.
    fn acts_unbonded(_cols: &Self::Columns<'_>, _k: usize) -> bool {
        false
    }
}

/// Every model's state columns over one chunk of the pass.
pub(super) struct ModelColumns<'a> {
    pub parallel: super::parallel::Columns<'a>,
    pub flat_joint: super::flat_joint::Columns<'a>,
}

impl ModelColumns<'_> {
    /// Whether broken chunk bond k still acts under its model ([`BondModel::acts_unbonded`]).
    pub fn acts_unbonded(&self, k: usize) -> bool {
        super::parallel::Kernel::acts_unbonded(&self.parallel, k) || super::flat_joint::Kernel::acts_unbonded(&self.flat_joint, k)
    }
}

/// The registry: every bond model, prepared from its family's law for one pass.
pub(super) enum Kernel {
    Parallel(super::parallel::Kernel),
    FlatJoint(super::flat_joint::Kernel),
}

impl Kernel {
    pub fn of(law: &super::BondLaw) -> Kernel {
        match &law.flat_joint {
            Some(fj) => Kernel::FlatJoint(super::flat_joint::Kernel::new(fj)),
            None => Kernel::Parallel(super::parallel::Kernel { damping_ratio: law.damping_ratio }),
        }
    }

    /// The `[[bond]] model` names, in registry order.
    pub const NAMES: [&'static str; 2] = [super::parallel::Kernel::NAME, super::flat_joint::Kernel::NAME];
}
