//! How a machine plugs into the scenario builder (`config::build`): its table is a
//! [`MachineCfg`], found through [`tables`] (the registry: one line per machine), and is built
//! in three stages that follow the builder's own order —
//! 1. [`MachineCfg::start`], after the scenario's CSV particles and rocks and before its
//!    inserts: the spheres the machine brings (the crusher's feed and choke);
//! 2. [`MachineBuild::add_walls`], after the scenario's walls: its walls, whose indices it
//!    keeps (no fix-ups afterwards);
//! 3. [`MachineFinish::finish`], once the bonds, the replacement models and the scene exist:
//!    the machine the run drives.
//!
//! Each stage sees the scenario being built through a [`Workshop`] (or, last, a [`Finish`]),
//! so a machine names its own keys in its errors and needs nothing of the builder's locals.

use super::Machine;
use crate::bond::BondFamily;
use crate::breakage::replace::Replacement;
use crate::config::{ConfigError, Scenario};
use crate::particles::Particles;
use crate::walls::Wall;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::Path;

/// The scenario being built, as a machine's first two stages see it.
pub struct Workshop<'a> {
    /// The scenario file (for errors) and the directory its paths are relative to.
    pub file: &'a Path,
    pub base: &'a Path,
    /// Material names and densities, by index.
    pub names: &'a [String],
    pub densities: &'a [f64],
    pub particles: &'a mut Particles,
    /// The next free cluster id.
    pub next_cluster: &'a mut u32,
    /// The scenario's generator (its draws are part of the run's reproducibility).
    pub rng: &'a mut Xoshiro256PlusPlus,
    pub walls: &'a mut Vec<Wall>,
}

impl Workshop<'_> {
    /// A material by name; an unknown one is refused with `key`.
    pub fn material(&self, key: &str, name: &str) -> Result<u16, ConfigError> {
        self.names.iter().position(|n| n == name).map(|m| m as u16).ok_or_else(|| ConfigError::invalid(self.file, key, format!("unknown material \"{name}\"; defined materials: {:?}", self.names)))
    }

    /// The one material of the scenario's own particles, for a machine that crushes them
    /// instead of a feed of its own (`section.feed` left out); none, or several, are refused.
    pub fn sole_material(&self, section: &str) -> Result<u16, ConfigError> {
        let key = format!("{section}.feed");
        let Some(&m) = self.particles.material.first() else {
            return Err(ConfigError::invalid(self.file, key, format!("no particles to crush: give [{section}.feed] or the scenario's [[rock]]s")));
        };
        if self.particles.material.iter().any(|&x| x != m) {
            return Err(ConfigError::invalid(self.file, key, "the scenario's particles are of several materials; a machine's feed is one"));
        }
        Ok(m)
    }
}

/// What the last stage sees: the bond families of the `[[bond]]` tables (with the material each
/// bonds, in table order), the replacement models, the built scene's particles.
pub struct Finish<'a> {
    pub file: &'a Path,
    pub seed: u64,
    pub particles: &'a Particles,
    pub families: &'a [(u16, BondFamily)],
    pub breakage: Option<&'a Replacement>,
}

/// A machine's scenario table.
pub trait MachineCfg {
    /// Its table's name (`crusher`, …): the key its errors start with.
    fn section(&self) -> &'static str;
    /// Whether the machine brings spheres of its own (a scenario needs no other then).
    fn brings_particles(&self) -> bool {
        false
    }
    /// Stage 1: the spheres it brings.
    fn start<'a>(&'a self, w: &mut Workshop) -> Result<Box<dyn MachineBuild + 'a>, ConfigError>;
    /// What `bpm calibrate` and a discrepancy study's base model may run on it.
    fn calibration_use(&self) -> CalibrationUse {
        CalibrationUse::None
    }
}

/// How a machine serves calibrations ([`MachineCfg::calibration_use`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CalibrationUse {
    /// Not at all.
    None,
    /// A laboratory test of a bonded specimen: its summary section reports the properties a
    /// calibration targets (σt, σc, E, ν, the envelope's peaks).
    LabTest,
    /// A machine whose summary reports a discrepancy study's observables (power, mass flow,
    /// P80): a base model's test, not a calibration's.
    Observables,
}

/// A machine between its first two stages.
pub trait MachineBuild {
    /// Stage 2: its walls, after the scenario's.
    fn add_walls(self: Box<Self>, w: &mut Workshop) -> Result<Box<dyn MachineFinish>, ConfigError>;
}

/// A machine with its walls, waiting for the scene.
pub trait MachineFinish {
    /// Materials of the spheres it brings or will bring: each needs a contact law with every
    /// other sphere material and every wall.
    fn materials(&self) -> Vec<u16> {
        Vec::new()
    }
    /// Stage 3: the machine the run drives.
    fn finish(self: Box<Self>, f: &Finish) -> Result<Box<dyn Machine>, ConfigError>;
}

/// A machine that needs nothing more once its walls are in is its own last stage.
impl<M: Machine + 'static> MachineFinish for M {
    fn finish(self: Box<Self>, _: &Finish) -> Result<Box<dyn Machine>, ConfigError> {
        Ok(self)
    }
}

/// The registry: every machine table the scenario has. A new machine is its folder plus one
/// line here (and its field in the schema); a machine built by code rather than from a table
/// goes through `config::build_with`.
pub fn tables(s: &Scenario) -> Vec<&dyn MachineCfg> {
    let all: [Option<&dyn MachineCfg>; 6] = [
        s.crusher.as_ref().map(|c| c as &dyn MachineCfg),
        s.brazilian.as_ref().map(|c| c as &dyn MachineCfg),
        s.ucs.as_ref().map(|c| c as &dyn MachineCfg),
        s.triaxial.as_ref().map(|c| c as &dyn MachineCfg),
        s.impact_crusher.as_ref().map(|c| c as &dyn MachineCfg),
        s.rotary_offset_crusher.as_ref().map(|c| c as &dyn MachineCfg),
    ];
    all.into_iter().flatten().collect()
}
