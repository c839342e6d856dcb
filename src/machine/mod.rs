//! Machines (a cone crusher, a Brazilian test, …) are what a scenario runs on top of the scene:
//! they add walls and particles at build time, act after every step (move a gate, discharge,
//! stop the run), write one row of their own time series per output time, are checkpointed
//! with the run, and add a section of results to summary.json.

mod build;
pub use build::{CalibrationUse, Finish, MachineBuild, MachineCfg, MachineFinish, Workshop, tables};

use crate::bond::BondFailure;
use crate::scene::Scene;
use std::path::Path;

/// What the run does after a machine's step hook.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    /// The machine's own end condition is met (e.g. the specimen failed): finish now.
    Stop,
}

pub trait Machine: Send {
    /// Name of its summary.json section and of its time series file (`NAME.csv`).
    fn name(&self) -> &'static str;
    fn header(&self) -> Vec<&'static str>;
    /// After every step.
    fn after_step(&mut self, scene: &mut Scene) -> Control;
    /// One time-series row (same length as the header).
    fn row(&mut self, scene: &Scene) -> Vec<f64>;
    /// Bond failures since the last call.
    fn observe_failures(&mut self, _failures: &[BondFailure]) {}
    /// Dynamic state for a checkpoint (none by default: a machine whose state is all in the
    /// scene).
    fn save(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    /// Restores a checkpointed state; called before the scene's own state is restored.
    fn restore(&mut self, _state: serde_json::Value) -> anyhow::Result<()> {
        Ok(())
    }
    /// Re-applies machine state to the scene after it was restored (walls switched off, …).
    fn sync(&self, _scene: &mut Scene) {}
    /// Writes the machine's result files into `out` (its time series is already flushed) and
    /// returns its summary section.
    fn finish(&self, scene: &Scene, out: &Path) -> anyhow::Result<serde_json::Value>;
    /// Impact energies (J) the scene's collision spectrum should count impacts above exactly
    /// (seed 002's threshold energy of a useful impact); none by default.
    fn impact_thresholds(&self) -> Vec<f64> {
        Vec::new()
    }
    /// What `bpm check` says about the machine beyond the scene's counts (e.g. the crusher's
    /// feed against its chamber).
    fn check_report(&self) -> Option<String> {
        None
    }
    /// The machine as its own type, for a tool that needs more than the trait (the crusher
    /// benchmark's step hook, tests of a machine's geometry).
    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any>;
}
