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
//! **A new bond model is one file plus one line of the registry below.** The file holds its
//! `[[bond]]` keys and parameters, its state arrays ([`ModelState`]) with their chunk view,
//! and a kernel implementing [`BondModel`] (reading its keys, installing a new bond, stepping
//! one bond, its stored energy and output resultants). The registry line names its enum
//! variant, its `model = "…"` value (also the name of its state field on
//! [`super::Bonds`] and of its parameters in a checkpoint's law) and its kernel type; the
//! macro generates from the lines the family's [`ModelLaw`], the state arrays of all models
//! ([`ModelStates`]), their chunk views ([`ModelColumns`]) and the per-pass [`Kernel`], with
//! every dispatch `match`. Nothing outside this module names a model, except the parallel
//! bond's batched twin, [`super::lanes`], which performs the same IEEE operations in the same
//! order as its kernel, and the tests and benchmarks that build a model by name.

use super::BondLaw;
use super::force::{FailureMode, FrameTurn};
use crate::math::Vec3;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// What the pass found of one bond's motion over the step.
pub struct Kinematics<'a> {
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
pub struct Props {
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
pub struct Outcome {
    /// Force on sphere i and moment on i beyond the lever arm; None when the bond no longer
    /// acts (it broke this step).
    pub load: Option<(Vec3, Vec3)>,
    /// Strain energy it stores, J.
    pub stored: f64,
    /// Whether any part of it is still bonded (the topology's `intact`).
    pub bonded: bool,
}

/// A part of a bond that failed this step (the whole bond, or one element of an interface).
pub struct Failure {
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
pub struct Dissipated {
    /// By bond dashpots.
    pub damped: f64,
    /// By friction on unbonded parts of an interface.
    pub friction: f64,
}

/// A model's per-bond state arrays on [`super::Bonds`], kept in step with the topology: each
/// bond of the set has an entry (inert for a bond of another model), or none at all while the
/// set has no bond of this model, so that the pass splits every model's state by the same
/// chunks of bond indices.
pub trait ModelState {
    /// Bond `bond` (the last) joined the set, in this model's inert state (the creation rule
    /// installs a bond of this model afterwards).
    fn push(&mut self, bond: usize);
    /// Another set's `theirs` bonds appended after this set's `mine`.
    fn append(&mut self, mine: usize, other: &Self, theirs: usize);
    /// Keeps the bonds flagged in `keep`, in order.
    fn retain(&mut self, keep: &[bool]);
    fn heap_bytes(&self) -> usize;
}

/// A `[[bond]]` key that a model adds to the common ones.
#[derive(Clone, Copy, Debug)]
pub struct ModelKey {
    pub name: &'static str,
    /// What it sets, with its unit (the calibration's parameter list shows it).
    pub about: &'static str,
    /// A real number `bpm calibrate` may free (`bond.<name>`), and whether 0 is a value it
    /// may be pinned at.
    pub free: bool,
    pub may_be_zero: bool,
}

/// Output resultants of one bond: normal force (N, tension > 0), shear force and bending
/// moment magnitudes (N, N·m), and the fraction of the bond still bonded.
pub type Resultants = [f64; 4];

/// A bond model: its keys and parameters, its state, and its kernel (one bond over one step).
pub trait BondModel: Sized {
    /// Its `[[bond]]` keys beyond the common ones (refused on a bond of another model).
    const KEYS: &'static [ModelKey];
    /// Whether it has bond dashpots (`damping_ratio` > 0 is refused otherwise).
    const DASHPOTS: bool;
    /// Whether its bonds break part by part (the VTK output then adds `bonded_elements`).
    const PARTIAL: bool;
    /// A family's parameters beyond the common ones.
    type Params: Copy + std::fmt::Debug + Default + PartialEq + Serialize + DeserializeOwned;
    /// Its per-bond state arrays (checkpointed with the bonds).
    type State: ModelState + Clone + std::fmt::Debug + Default + PartialEq + Serialize + DeserializeOwned;
    /// Its state columns over one chunk of the pass (bond k of the chunk is bond `first + k`).
    type Columns<'a>;

    /// The parameters from a `[[bond]]` table's model keys (only [`Self::KEYS`] reach here),
    /// ranges checked; an error names the key.
    fn read(keys: &toml::Table) -> Result<Self::Params, (String, String)>;
    /// The kernel of a family for one pass.
    fn kernel(law: &BondLaw, params: &Self::Params) -> Self;
    /// Sets up the last bond, number `bond`, of radius `radius` and normal `normal` as one of
    /// this model's (after its strengths are drawn: any draw of its own comes from `rng`).
    fn install<R: rand::Rng + ?Sized>(state: &mut Self::State, bond: usize, params: &Self::Params, radius: f64, normal: Vec3, rng: &mut R);
    /// Before a pass over `n` bonds of these families.
    fn prepare(_state: &mut Self::State, _n: usize, _laws: &[BondLaw]) {}
    /// The state split into the pass's `nchunks` chunks of `chunk` bonds.
    fn split(state: &mut Self::State, n: usize, chunk: usize, nchunks: usize) -> Vec<Self::Columns<'_>>;
    /// Steps chunk bond k (bond b of the set), updating its state in `cols`; failures are
    /// pushed in the order they happen.
    #[allow(clippy::too_many_arguments)]
    fn step(&self, props: &Props, kin: &Kinematics, cols: &mut Self::Columns<'_>, k: usize, b: usize, lost: &mut Dissipated, failures: &mut Vec<Failure>) -> Outcome;
    /// Whether chunk bond k, with no part bonded any more, still acts (a flat joint's faces
    /// while they touch); a bond that does not is skipped by the pass for good.
    fn acts_unbonded(_cols: &Self::Columns<'_>, _k: usize) -> bool {
        false
    }
    /// Whether bond b, no part of it bonded any more, still acts ([`Self::acts_unbonded`] on
    /// the whole set's state).
    fn still_acts(_state: &Self::State, _b: usize) -> bool {
        false
    }
    /// Strain energy bond b stores while it acts (radius R̄, k̄n, k̄s).
    fn stored_energy(state: &Self::State, b: usize, radius: f64, kn: f64, ks: f64) -> f64;
    /// Output resultants of bond b.
    fn resultants(state: &Self::State, b: usize, kn: f64, intact: bool) -> Resultants;
}

/// A model's parameters read from `keys`, each key tried alone first so that a bad value is
/// reported under its own key.
pub fn read_keys<T: DeserializeOwned>(keys: &toml::Table) -> Result<T, (String, String)> {
    for (k, v) in keys {
        let one: toml::Table = std::iter::once((k.clone(), v.clone())).collect();
        if let Err(e) = toml::Value::Table(one).try_into::<T>() {
            return Err((k.clone(), e.to_string().trim_end().to_string()));
        }
    }
    toml::Value::Table(keys.clone()).try_into::<T>().map_err(|e| (String::new(), e.to_string().trim_end().to_string()))
}

/// Generates, from one line per model, the types that hold and dispatch to every model.
macro_rules! registry {
    ($( $(#[$state:meta])* $variant:ident $name:ident : $model:ty ),+ $(,)?) => {
        /// A family's bond model with its parameters (`[[bond]] model = "…"` and its keys).
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(from = "ModelRecord", into = "ModelRecord")]
        pub enum ModelLaw {
            $( $variant(<$model as BondModel>::Params), )+
        }

        /// [`ModelLaw`] as a checkpoint stores it: the chosen model's parameters under its
        /// name (a law written before the registry, with `flat_joint` null or absent, reads as
        /// [`DEFAULT_MODEL`], the parallel bond it was).
        #[derive(Default, Serialize, Deserialize)]
        pub struct ModelRecord {
            $( #[serde(default, skip_serializing_if = "Option::is_none")] $name: Option<<$model as BondModel>::Params>, )+
        }

        impl From<ModelLaw> for ModelRecord {
            fn from(law: ModelLaw) -> ModelRecord {
                let mut r = ModelRecord::default();
                match law { $( ModelLaw::$variant(p) => r.$name = Some(p), )+ }
                r
            }
        }

        impl From<ModelRecord> for ModelLaw {
            fn from(r: ModelRecord) -> ModelLaw {
                $( if let Some(p) = r.$name { return ModelLaw::$variant(p); } )+
                ModelLaw::default()
            }
        }

        impl Default for ModelLaw {
            /// [`DEFAULT_MODEL`] with its default parameters.
            fn default() -> ModelLaw {
                ModelLaw::named(DEFAULT_MODEL).expect("the default model is registered")
            }
        }

        impl ModelLaw {
            /// The `model = "…"` names, in registry order.
            pub const NAMES: &'static [&'static str] = &[$( stringify!($name), )+];

            pub fn name(&self) -> &'static str {
                match self { $( ModelLaw::$variant(_) => stringify!($name), )+ }
            }

            /// Model `name` with its default parameters.
            pub fn named(name: &str) -> Option<ModelLaw> {
                $( if name == stringify!($name) { return Some(ModelLaw::$variant(Default::default())); } )+
                None
            }

            /// The keys model `name` adds to the common ones.
            pub fn keys_of(name: &str) -> Option<&'static [ModelKey]> {
                $( if name == stringify!($name) { return Some(<$model as BondModel>::KEYS); } )+
                None
            }

            /// Every model's keys, with the model's name.
            pub fn all_keys() -> impl Iterator<Item = (&'static str, &'static ModelKey)> {
                [$( (stringify!($name), <$model as BondModel>::KEYS), )+].into_iter().flat_map(|(m, keys)| keys.iter().map(move |k| (m, k)))
            }

            /// Model `name` read from the model keys of a `[[bond]]` table (every key that is
            /// not a common one). An error names the key: `model` for an unknown model, a key
            /// of another model, a key of no model (the message then begins "unknown field"),
            /// or a bad value.
            pub fn read(name: &str, keys: &toml::Table) -> Result<ModelLaw, (String, String)> {
                let Some(own) = ModelLaw::keys_of(name) else {
                    return Err(("model".into(), format!("unknown bond model \"{name}\" (allowed: {})", ModelLaw::NAMES.join(", "))));
                };
                for k in keys.keys() {
                    if own.iter().any(|m| m.name == k) {
                        continue;
                    }
                    return Err((k.clone(), match ModelLaw::all_keys().find(|(_, m)| m.name == k) {
                        Some((owner, _)) => format!("a {owner} key: set `model = \"{owner}\"` or leave it out (this table makes {name} bonds)"),
                        None => format!("unknown field `{k}` (model {name} adds {})", if own.is_empty() { "no keys".to_string() } else { own.iter().map(|m| m.name).collect::<Vec<_>>().join(", ") }),
                    }));
                }
                $( if name == stringify!($name) { return <$model as BondModel>::read(keys).map(ModelLaw::$variant); } )+
                unreachable!("keys_of knows every model")
            }

            /// Whether the model has bond dashpots.
            pub fn has_dashpots(&self) -> bool {
                match self { $( ModelLaw::$variant(_) => <$model as BondModel>::DASHPOTS, )+ }
            }

            /// Whether its bonds break part by part.
            pub fn partial(&self) -> bool {
                match self { $( ModelLaw::$variant(_) => <$model as BondModel>::PARTIAL, )+ }
            }

            /// Sets up the last bond of the set as one of this model's.
            pub(super) fn install<R: rand::Rng + ?Sized>(&self, states: &mut ModelStates, bond: usize, radius: f64, normal: Vec3, rng: &mut R) {
                match self { $( ModelLaw::$variant(p) => <$model as BondModel>::install(&mut states.$name, bond, p, radius, normal, rng), )+ }
            }
        }

        /// Every model's state arrays, one field per model (in a checkpoint as the lines'
        /// serde attributes say).
        #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
        pub struct ModelStates {
            $( $(#[$state])* pub $name: <$model as BondModel>::State, )+
        }

        impl ModelState for ModelStates {
            fn push(&mut self, bond: usize) {
                $( self.$name.push(bond); )+
            }
            fn append(&mut self, mine: usize, other: &ModelStates, theirs: usize) {
                $( self.$name.append(mine, &other.$name, theirs); )+
            }
            fn retain(&mut self, keep: &[bool]) {
                $( self.$name.retain(keep); )+
            }
            fn heap_bytes(&self) -> usize {
                0 $( + self.$name.heap_bytes() )+
            }
        }

        impl ModelStates {
            pub(super) fn prepare(&mut self, n: usize, laws: &[BondLaw]) {
                $( <$model as BondModel>::prepare(&mut self.$name, n, laws); )+
            }

            /// Every model's columns over n bonds, split into the pass's chunks.
            pub(super) fn columns(&mut self, n: usize, chunk: usize, nchunks: usize) -> Vec<ModelColumns<'_>> {
                let ModelStates { $( $name, )+ } = self;
                $( let mut $name = <$model as BondModel>::split($name, n, chunk, nchunks).into_iter(); )+
                (0..nchunks).map(|_| ModelColumns { $( $name: $name.next().expect("one chunk view per chunk"), )+ }).collect()
            }

            /// Strain energy stored in bond b of model `law`.
            pub(super) fn stored_energy(&self, law: &ModelLaw, b: usize, radius: f64, kn: f64, ks: f64) -> f64 {
                match law { $( ModelLaw::$variant(_) => <$model as BondModel>::stored_energy(&self.$name, b, radius, kn, ks), )+ }
            }

            /// Whether bond b of model `law`, no part of it bonded any more, still acts.
            pub(super) fn acts_unbonded(&self, law: &ModelLaw, b: usize) -> bool {
                match law { $( ModelLaw::$variant(_) => <$model as BondModel>::still_acts(&self.$name, b), )+ }
            }

            /// Output resultants of bond b of model `law`.
            pub(super) fn resultants(&self, law: &ModelLaw, b: usize, kn: f64, intact: bool) -> Resultants {
                match law { $( ModelLaw::$variant(_) => <$model as BondModel>::resultants(&self.$name, b, kn, intact), )+ }
            }
        }

        /// Every model's state columns over one chunk of the pass.
        pub struct ModelColumns<'a> {
            $( pub $name: <$model as BondModel>::Columns<'a>, )+
        }

        impl ModelColumns<'_> {
            /// Whether broken chunk bond k still acts under its model ([`BondModel::acts_unbonded`]).
            pub fn acts_unbonded(&self, k: usize) -> bool {
                false $( || <$model as BondModel>::acts_unbonded(&self.$name, k) )+
            }
        }

        /// Every bond model, prepared from its family's law for one pass.
        pub enum Kernel {
            $( $variant($model), )+
        }

        impl Kernel {
            pub fn of(law: &BondLaw) -> Kernel {
                match &law.model { $( ModelLaw::$variant(p) => Kernel::$variant(<$model as BondModel>::kernel(law, p)), )+ }
            }

            /// Steps chunk bond k (bond b of the set) under this family's model.
            #[allow(clippy::too_many_arguments)]
            #[inline]
            pub fn step(&self, props: &Props, kin: &Kinematics, cols: &mut ModelColumns<'_>, k: usize, b: usize, lost: &mut Dissipated, failures: &mut Vec<Failure>) -> Outcome {
                match self { $( Kernel::$variant(m) => m.step(props, kin, &mut cols.$name, k, b, lost, failures), )+ }
            }
        }
    };
}

/// The model of a `[[bond]]` table without `model`, and of a checkpoint's law written before
/// the registry.
pub const DEFAULT_MODEL: &str = "parallel";

// The registry: one line per bond model — its variant, its `model = "…"` name, its kernel
// (in its own file); in front, how its state sits in a checkpoint's bond table.
registry! {
    #[serde(flatten)] Parallel parallel: super::parallel::Kernel,
    #[serde(default, rename = "joints")] FlatJoint flat_joint: super::flat_joint::Kernel,
}

#[cfg(test)]
mod tests {
    use super::super::{BondFamily, BondParams, BondRadius, BondRule, Section, StrengthScatter, create_family};
    use super::*;
    use crate::particles::Particles;
    use rand::SeedableRng;

    const R: f64 = 1e-3;

    /// Two touching spheres of radius R along x, the second moving at `v`, joined by one bond of
    /// model `name`.
    fn bonded_pair(name: &str, params: &BondParams, v: Vec3) -> (Particles, super::super::Bonds) {
        let mut p = Particles::default();
        p.push(Vec3::zeros(), Vec3::zeros(), R, 2650.0, 0, 0);
        p.push(Vec3::new(2.0 * R, 0.0, 0.0), v, R, 2650.0, 0, 0);
        let law = BondLaw { model: ModelLaw::named(name).unwrap(), ..Default::default() };
        let family = BondFamily { rule: BondRule::ContactRadius(1.05), radius: BondRadius::Multiplier(1.0), params: params.clone(), scatter: StrengthScatter::None, law, size: None };
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
        let bonds = create_family(&p, |_| true, &family, &mut rng);
        assert_eq!(bonds.len(), 1, "{name}");
        (p, bonds)
    }

    /// Every registered model through the generic seam: a pair bonded by it, stretched by Δl
    /// with a shear velocity, carries k̄n A Δl (a flat joint's elements open uniformly, so their
    /// sum is the parallel bond's), and the energy the bonds report one by one
    /// (`Bonds::stored_energy`, used when bonds leave with their spheres) is what the pass
    /// stored.
    #[test]
    fn every_model_loads_and_stores_through_the_registry() {
        let (r, dl, dt) = (R, 1e-8, 1e-7);
        let params = BondParams { normal_stiffness: 1e14, shear_stiffness: 4e13, tensile_strength: 1e9, shear_strength: 1e9 };
        for name in ModelLaw::NAMES {
            let (mut p, mut bonds) = bonded_pair(name, &params, Vec3::new(0.0, 1e-3, 0.0));
            p.pos[1].x += dl;
            let mut results = Vec::new();
            let pass = bonds.compute(&p, dt, 0.0, &mut results);
            let area = Section::of(r).area;
            let expected = params.normal_stiffness * area * dl;
            let [normal, shear, _, bonded] = bonds.resultants(0);
            assert!((normal / expected - 1.0).abs() < 1e-9, "{name}: normal force {normal:e} against k̄n A Δl = {expected:e}");
            let shear_expected = params.shear_stiffness * area * 1e-3 * dt;
            assert!((shear / shear_expected - 1.0).abs() < 1e-6, "{name}: shear force {shear:e} against k̄s A v Δt = {shear_expected:e}");
            assert_eq!(bonded, 1.0, "{name}");
            assert!((results[0].force.x / expected - 1.0).abs() < 1e-9, "{name}: force on i {:?}", results[0].force);
            let one_by_one = bonds.stored_energy(0);
            assert!(pass.stored > 0.0 && (one_by_one / pass.stored - 1.0).abs() < 1e-12, "{name}: {one_by_one:e} against the pass's {:e}", pass.stored);
        }
    }

    /// A flat joint broken in tension and pushed back into contact still acts and stores
    /// energy (what leaves with it when its spheres are removed); a broken parallel bond
    /// does not act.
    #[test]
    fn a_broken_flat_joint_in_contact_still_acts_and_stores() {
        let (dl, dt) = (1e-8, 1e-7);
        let params = BondParams { normal_stiffness: 1e14, shear_stiffness: 4e13, tensile_strength: 1.0, shear_strength: 1e9 };
        for name in ModelLaw::NAMES {
            let (mut p, mut bonds) = bonded_pair(name, &params, Vec3::zeros());
            let mut results = Vec::new();
            p.pos[1].x += dl;
            let pass = bonds.compute(&p, dt, 0.0, &mut results);
            assert!(!pass.failures.is_empty() && !bonds.intact[0], "{name}: the bond breaks in tension");
            p.pos[1].x -= 2.0 * dl;
            let pass = bonds.compute(&p, dt, dt, &mut results);
            if ModelLaw::named(name).unwrap().partial() {
                assert!(bonds.acts(0), "{name}: the broken interface in contact acts");
                let e = bonds.stored_energy(0);
                assert!(e > 0.0 && (e / pass.stored - 1.0).abs() < 1e-12, "{name}: {e:e} against the pass's {:e}", pass.stored);
            } else {
                assert!(!bonds.acts(0), "{name}: a broken bond does not act");
            }
        }
    }

    /// A key of another model is refused naming that model; a key of none says "unknown field".
    #[test]
    fn model_keys_are_refused_on_the_wrong_model() {
        let one = |k: &str, v: toml::Value| -> toml::Table { std::iter::once((k.to_string(), v)).collect() };
        let (key, msg) = ModelLaw::read("parallel", &one("slit_fraction", 0.1.into())).unwrap_err();
        assert_eq!(key, "slit_fraction");
        assert!(msg.contains("model = \"flat_joint\""), "{msg}");
        let (key, msg) = ModelLaw::read("flat_joint", &one("slit_fractoin", 0.1.into())).unwrap_err();
        assert_eq!(key, "slit_fractoin");
        assert!(msg.starts_with("unknown field") && msg.contains("slit_fraction"), "{msg}");
        let (key, _) = ModelLaw::read("flat_joint", &one("elements_radial", 1.5.into())).unwrap_err();
        assert_eq!(key, "elements_radial");
        assert!(matches!(ModelLaw::read("flat_joint", &one("friction_angle", 30.into())), Ok(ModelLaw::FlatJoint(f)) if (f.friction_angle.to_degrees() - 30.0).abs() < 1e-12));
    }
}
