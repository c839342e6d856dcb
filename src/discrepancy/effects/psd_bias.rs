//! Image-PSD measurement bias: image sizing sees clusters smaller (or larger) than the sieve
//! does — seed 004 §2.3: the projections are "smaller than if the clusters are represented by
//! the fraction particles", a size-class compensation of about one radius per side not
//! applied. Measured sizes × (1 + β): P80 × (1 + β), passing(x) = P(x/(1 + β)).

use super::{Effect, EffectParam, Kind, PointInfo};
use crate::discrepancy::observable::Observable;

pub struct PsdBias;

const PARAMS: &[EffectParam] = &[EffectParam { name: "size_bias", unit: "1 (β)", lower: -0.3, upper: 0.3, null: 0.0, typical: 0.1 }];

impl Effect for PsdBias {
    fn name(&self) -> &'static str {
        "psd_bias"
    }
    fn summary(&self) -> &'static str {
        "the lab's sizing reads every size × (1 + β) (image-based PSD without compensation)"
    }
    fn citation(&self) -> &'static str {
        "seed 004 (Johansson et al. 2016, Miner. Eng.) §2.3; Quist & Evertsson (2016), Miner. Eng. 85"
    }
    fn kind(&self) -> Kind {
        Kind::Measurement
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::P80, Observable::PsdPassing]
    }
    fn measure(&self, obs: Observable, value: f64, slope: f64, _: &PointInfo, phi: &[f64], _: &dyn Fn(&str) -> f64, _truth: bool) -> f64 {
        match obs {
            Observable::P80 => value * (1.0 + phi[0]),
            // P(x/(1+β)) to first order in the curve's slope d P/d ln x.
            Observable::PsdPassing => (value - slope * (1.0 + phi[0]).ln()).clamp(0.0, 1.0),
            _ => value,
        }
    }
}
