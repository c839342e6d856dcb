//! Idle (no-load) power: the lab's gross power includes the machine's own losses, a + b·f
//! with f the eccentric speed (seed 004 §3: "idling power … ranges from around 0.5–2 kW
//! depending on the speed"). The twin's truth uses P₀·(f/f_ref)^1.5 (a bearing loss growing
//! faster than the speed) instead.

use super::{Effect, EffectParam, EquivCtx, Kind, PointInfo, line_fit};
use crate::discrepancy::observable::Observable;

pub struct IdlePower;

const SPEED: &str = "crusher.eccentric_speed_hz";

const PARAMS: &[EffectParam] =
    &[EffectParam { name: "a", unit: "W", lower: -5000.0, upper: 5000.0, null: 0.0, typical: 300.0 }, EffectParam { name: "b", unit: "W/Hz", lower: -300.0, upper: 300.0, null: 0.0, typical: 40.0 }];

impl Effect for IdlePower {
    fn name(&self) -> &'static str {
        "idle_power"
    }
    fn summary(&self) -> &'static str {
        "the lab's gross power includes the no-load power a + b·f"
    }
    fn citation(&self) -> &'static str {
        "seed 004 (Johansson et al. 2016, Miner. Eng.) §3: idling power 0.5–2 kW depending on the speed"
    }
    fn kind(&self) -> Kind {
        Kind::Measurement
    }
    fn parameters(&self) -> &'static [EffectParam] {
        PARAMS
    }
    fn settings(&self) -> &'static [(&'static str, f64, &'static str)] {
        &[("reference_speed", 15.0, "f_ref of the twin's form, Hz")]
    }
    fn touches(&self) -> &'static [Observable] {
        &[Observable::Power]
    }
    fn keys(&self) -> &'static [&'static str] {
        &[SPEED]
    }
    fn measure(&self, obs: Observable, value: f64, _: f64, point: &PointInfo, phi: &[f64], settings: &dyn Fn(&str) -> f64, truth: bool) -> f64 {
        if obs != Observable::Power {
            return value;
        }
        let f = point.keys.get(SPEED).copied().unwrap_or(f64::NAN);
        if truth { value + phi[0] * (f / settings("reference_speed")).powf(1.5) } else { value + phi[0] + phi[1] * f }
    }
    fn truth_parameters(&self) -> usize {
        1
    }
    fn truth_form(&self) -> &'static str {
        "P₀·(f/f_ref)^1.5 with P₀ = the hidden value (one number: the idle power at f_ref)"
    }
    /// The line a + b f through the truth's idle power at the data's speeds.
    fn equivalent(&self, value: &[f64], ctx: &EquivCtx, settings: &dyn Fn(&str) -> f64) -> Vec<f64> {
        let pts: Vec<(f64, f64)> = speeds(ctx).iter().map(|f| (*f, value[0] * (f / settings("reference_speed")).powf(1.5))).collect();
        if pts.is_empty() {
            return vec![value[0], 0.0];
        }
        let (a, b) = line_fit(&pts);
        vec![a, b]
    }
    /// The idle power at the mean speed of the data (a and b trade off; their sum does not).
    fn headline(&self, phi: &[f64], ctx: &EquivCtx, _: &dyn Fn(&str) -> f64) -> f64 {
        let f = speeds(ctx);
        let mean = if f.is_empty() { 0.0 } else { f.iter().sum::<f64>() / f.len() as f64 };
        phi[0] + phi.get(1).copied().unwrap_or(0.0) * mean
    }
}

fn speeds(ctx: &EquivCtx) -> Vec<f64> {
    ctx.points.iter().filter_map(|p| p.keys.get(SPEED).copied()).filter(|f| f.is_finite()).collect()
}
