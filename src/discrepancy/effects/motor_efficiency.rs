//! Motor and drive efficiency: the lab measures electrical active power, the simulation
//! mechanical power (seed 004 §5: "the active power is measured … an electric measure
//! compared to the mechanical power"). Measured = mechanical / η, parameter 1/η − 1.

use super::{Effect, EffectParam, Kind, PointInfo};
use crate::discrepancy::observable::Observable;

pub struct MotorEfficiency;

const PARAMS: &[EffectParam] = &[EffectParam { name: "loss", unit: "1 (1/η − 1)", lower: 0.0, upper: 1.5, null: 0.0, typical: 0.25 }];

impl Effect for MotorEfficiency {
    fn name(&self) -> &'static str {
        "motor_efficiency"
    }
    fn summary(&self) -> &'static str {
        "the lab's electrical power is the mechanical power over the drive efficiency η"
    }
    fn citation(&self) -> &'static str {
        "seed 004 (Johansson et al. 2016, Miner. Eng.) §5: active (electrical) vs mechanical power"
    }
    fn kind(&self) -> Kind {
        Kind::Measurement
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::Power]
    }
    fn measure(&self, obs: Observable, value: f64, _: f64, _: &PointInfo, phi: &[f64], _: &dyn Fn(&str) -> f64, _truth: bool) -> f64 {
        if obs == Observable::Power { value * (1.0 + phi[0]) } else { value }
    }
}
