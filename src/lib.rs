//! bpm — a bonded-particle-model discrete element code for rock breakage research.
//!
//! Architecture (one module per phase of a DEM step, DESIGN.md §2):
//! - [`particles`]: struct-of-arrays sphere store;
//! - [`material`]: materials and the per-pair interaction table;
//! - [`contact`]: contact geometry and the contact laws (one file each, one trait);
//! - [`bond`]: parallel bonds (creation rules, strength scatter and laws, the force pass,
//!   failure events);
//! - [`geometry`]: triangle meshes (STL), closest-point queries;
//! - [`walls`]: rigid walls (planes, meshes), their kinematics and sphere–wall detection;
//! - [`neighbours`]: cell grid and Verlet pair list with per-pair contact history; the k-d
//!   tree of the static queries (bond creation, packing);
//! - [`scene`]: the step loop (force pass, gather, integration) and energy bookkeeping;
//! - [`insertion`]: placing spheres without overlap, inlets; [`packing`]: filling a rock's
//!   triangle mesh with bimodal fraction spheres (`bpm pack`);
//! - [`clusters`]: bonded clusters (connected components of intact bonds); [`psd`]: size
//!   distributions from clusters and from images of them;
//! - [`config`]: TOML scenario schema, validation and scene construction;
//! - [`output`]: CSV, VTK (ParaView), summary.json, checkpoints;
//! - [`crusher`]: the sectioned cone crusher machine (geometry, nutation, feed, discharge,
//!   measurements), hooked into `bpm run`;
//! - [`impact`]: the single- and double-rotor impact crusher (seed 002) and its useful-impact
//!   counts;
//! - [`roc`]: the rotary offset crusher (seed 000) and its shear/impact energy split;
//! - [`lab`]: laboratory tests on bonded specimens (Brazilian, UCS, triaxial) and the strength
//!   envelope;
//! - [`calibrate`]: bond micro-parameters fitted to measured σt, σc, E, ν;
//! - [`breakage`]: particle-replacement breakage models (Ab–t10, Tavares, drop-weight);
//! - [`discrepancy`]: simulation against measurement — which physical effect is missing;
//! - [`compare`]: `bpm compare`, finished crusher runs side by side;
//! - [`study`]: `bpm study`, sweeps over scenario keys with cached, resumable runs;
//! - [`cluster`]: the execution layer of study and calibration batches: local threads, or the
//!   ranks of an MPI job (feature `mpi`);
//! - [`machine`]: the trait machines implement to plug into `bpm run`;
//! - [`runner`], [`bench`]: the `bpm run` and `bpm bench` drivers;
//! - [`math`]: the vector type and small numeric helpers.

// Input checks are written `!(x > 0.0)` on purpose: the negation also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod bond;
pub mod breakage;
pub mod calibrate;
pub mod cluster;
pub mod clusters;
pub mod compare;
pub mod config;
pub mod contact;
pub mod crusher;
pub mod discrepancy;
pub mod geometry;
pub mod impact;
pub mod insertion;
pub mod lab;
pub(crate) mod lanes;
pub mod machine;
pub mod material;
pub mod math;
pub mod neighbours;
pub mod output;
pub mod packing;
pub mod particles;
pub mod psd;
pub mod roc;
pub mod runner;
pub mod scene;
pub mod study;
pub mod walls;

pub use math::Vec3;
