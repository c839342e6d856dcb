//! Decoys: effects that are in no library, for the negative controls of `bpm discrepancy
//! twin` (DESIGN §4.10: a decoy must come out "unexplained", never as a wrong name). They are
//! measurement-side distortions no library effect can produce.

use super::{Effect, EffectParam, Kind, PointInfo};
use crate::discrepancy::observable::Observable;

/// Young's modulus read lower the faster the test, E·(v/v_ref)^−s: no library effect lowers
/// the modulus with the loading rate (bond damping raises it).
pub struct ModulusRateSoftening;

/// Mass flow read with a curvature in the eccentric speed, m·exp(s((ln f/f_ref)² − c)), c
/// the mean of (ln f/f_ref)² over the speeds studied so that it shifts no level: a shape that
/// neither a physical effect nor a linear trend gives.
pub struct FlowCurvature;

const S: &[EffectParam] = &[EffectParam { name: "strength", unit: "1", lower: -1.0, upper: 1.0, null: 0.0, typical: 0.1 }];

impl Effect for ModulusRateSoftening {
    fn name(&self) -> &'static str {
        "decoy_modulus_rate_softening"
    }
    fn summary(&self) -> &'static str {
        "decoy: the modulus read × (platen_speed/reference)^−s"
    }
    fn citation(&self) -> &'static str {
        "none (a negative control)"
    }
    fn kind(&self) -> Kind {
        Kind::Measurement
    }
    fn parameters(&self) -> &'static [EffectParam] {
        S
    }
    fn settings(&self) -> &'static [(&'static str, f64, &'static str)] {
        &[("reference", 0.1, "reference platen speed, m/s")]
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::YoungsModulus]
    }
    fn measure(&self, obs: Observable, value: f64, _: f64, point: &PointInfo, phi: &[f64], settings: &dyn Fn(&str) -> f64, _: bool) -> f64 {
        match (obs, point.conditions.get("platen_speed")) {
            (Observable::YoungsModulus, Some(v)) => value * (v / settings("reference")).powf(-phi[0]),
            _ => value,
        }
    }
}

impl Effect for FlowCurvature {
    fn name(&self) -> &'static str {
        "decoy_flow_curvature"
    }
    fn summary(&self) -> &'static str {
        "decoy: mass flow read × exp(s ((ln f/f_ref)² − c))"
    }
    fn citation(&self) -> &'static str {
        "none (a negative control)"
    }
    fn kind(&self) -> Kind {
        Kind::Measurement
    }
    fn parameters(&self) -> &'static [EffectParam] {
        S
    }
    fn settings(&self) -> &'static [(&'static str, f64, &'static str)] {
        &[("reference_speed", 15.0, "f_ref, Hz"), ("centre", 0.1, "c: mean of (ln f/f_ref)² over the speeds (0.1 for 10–24 Hz)")]
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::MassFlow]
    }
    fn keys(&self) -> &'static [&'static str] {
        &["crusher.eccentric_speed_hz"]
    }
    fn measure(&self, obs: Observable, value: f64, _: f64, point: &PointInfo, phi: &[f64], settings: &dyn Fn(&str) -> f64, _: bool) -> f64 {
        match (obs, point.keys.get("crusher.eccentric_speed_hz")) {
            (Observable::MassFlow, Some(f)) => value * (phi[0] * ((f / settings("reference_speed")).ln().powi(2) - settings("centre"))).exp(),
            _ => value,
        }
    }
}

static DECOYS: &[&dyn Effect] = &[&ModulusRateSoftening, &FlowCurvature];

pub fn all() -> &'static [&'static dyn Effect] {
    DECOYS
}

pub fn find(name: &str) -> Option<&'static dyn Effect> {
    DECOYS.iter().copied().find(|e| e.name() == name)
}
