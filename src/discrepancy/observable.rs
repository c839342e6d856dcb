//! What a measured datum can be, in what unit, how it is transformed for the likelihood, and
//! where a simulation reports it.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Observable {
    /// Brazilian σt = 2F/(πDt), Pa.
    TensileStrength,
    /// UCS σc, Pa.
    UcsStrength,
    /// E from the UCS test (25–50 % secant), Pa.
    YoungsModulus,
    /// ν from the UCS test.
    PoissonRatio,
    /// Mean t10 of the breakage events, % (replacement models).
    T10,
    /// Mean mantle power, W, full machine (Σ F·v).
    Power,
    /// Mean discharge mass flow, kg/s, full machine.
    MassFlow,
    /// Product P80, mm.
    P80,
    /// Product passing fraction at sieve `x` (mm), 0–1.
    PsdPassing,
    /// Power over mass flow, J/kg: derived, so reported but kept out of the likelihood.
    SpecificEnergy,
}

/// How values enter the likelihood.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Transform {
    /// ln(value): strengths, moduli, powers, flows, sizes (relative errors).
    #[default]
    Log,
    /// The value itself (ratios, fractions).
    Identity,
}

impl Transform {
    pub fn apply(self, v: f64) -> f64 {
        match self {
            Transform::Log => v.ln(),
            Transform::Identity => v,
        }
    }

    pub fn invert(self, y: f64) -> f64 {
        match self {
            Transform::Log => y.exp(),
            Transform::Identity => y,
        }
    }

    /// Standard deviation in transformed units of a value `v` with standard deviation `sd`
    /// (delta method).
    pub fn sd(self, v: f64, sd: f64) -> f64 {
        match self {
            Transform::Log => sd / v.abs(),
            Transform::Identity => sd,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Transform::Log => "log",
            Transform::Identity => "identity",
        }
    }
}

impl Observable {
    pub const ALL: [Observable; 10] = [
        Observable::TensileStrength,
        Observable::UcsStrength,
        Observable::YoungsModulus,
        Observable::PoissonRatio,
        Observable::T10,
        Observable::Power,
        Observable::MassFlow,
        Observable::P80,
        Observable::PsdPassing,
        Observable::SpecificEnergy,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Observable::TensileStrength => "tensile_strength",
            Observable::UcsStrength => "ucs_strength",
            Observable::YoungsModulus => "youngs_modulus",
            Observable::PoissonRatio => "poisson_ratio",
            Observable::T10 => "t10",
            Observable::Power => "power",
            Observable::MassFlow => "mass_flow",
            Observable::P80 => "p80",
            Observable::PsdPassing => "psd_passing",
            Observable::SpecificEnergy => "specific_energy",
        }
    }

    pub fn parse(name: &str) -> Option<Observable> {
        Observable::ALL.into_iter().find(|o| o.name() == name)
    }

    pub fn unit(self) -> &'static str {
        match self {
            Observable::TensileStrength | Observable::UcsStrength | Observable::YoungsModulus => "Pa",
            Observable::PoissonRatio | Observable::PsdPassing => "1",
            Observable::T10 => "%",
            Observable::Power => "W",
            Observable::MassFlow => "kg/s",
            Observable::P80 => "mm",
            Observable::SpecificEnergy => "J/kg",
        }
    }

    pub fn default_transform(self) -> Transform {
        match self {
            Observable::PoissonRatio | Observable::PsdPassing => Transform::Identity,
            _ => Transform::Log,
        }
    }

    /// The machine whose run reports it.
    pub fn machine(self) -> &'static str {
        match self {
            Observable::TensileStrength => "brazilian",
            Observable::UcsStrength | Observable::YoungsModulus | Observable::PoissonRatio => "ucs",
            Observable::T10 => "breakage",
            _ => "crusher",
        }
    }

    /// Derived observables are computed from others and stay out of the likelihood.
    pub fn derived(self) -> bool {
        self == Observable::SpecificEnergy
    }

    /// Needs an abscissa `x`.
    pub fn curve(self) -> bool {
        self == Observable::PsdPassing
    }

    /// Key of the value in a run's summary.json, as a path of object keys.
    pub fn summary_path(self) -> Option<&'static [&'static str]> {
        Some(match self {
            Observable::TensileStrength => &["brazilian", "tensile_strength_pa"],
            Observable::UcsStrength => &["ucs", "ucs_pa"],
            Observable::YoungsModulus => &["ucs", "youngs_modulus_pa"],
            Observable::PoissonRatio => &["ucs", "poisson_ratio"],
            Observable::Power => &["crusher", "power_fv_mean_w", "full_machine"],
            Observable::MassFlow => &["crusher", "mass_flow_mean_kg_s", "full_machine"],
            Observable::P80 => &["crusher", "p80_mm"],
            Observable::SpecificEnergy => &["crusher", "specific_energy_power_over_flow_j_kg"],
            Observable::T10 | Observable::PsdPassing => return None,
        })
    }

    /// Key of the value over a crusher run's steady window (summary `crusher.steady`,
    /// crusher/steady.rs), for the observables a window has: what a lab measures at steady
    /// state. The product curve (`psd_passing`) is the whole run's.
    pub fn steady_path(self) -> Option<&'static [&'static str]> {
        Some(match self {
            Observable::Power => &["crusher", "steady", "power_fv_w", "full_machine"],
            Observable::MassFlow => &["crusher", "steady", "mass_flow_kg_s", "full_machine"],
            Observable::P80 => &["crusher", "steady", "p80_mm"],
            Observable::SpecificEnergy => &["crusher", "steady", "specific_energy_j_kg"],
            _ => return None,
        })
    }
}

/// Passing fraction at sieve `x` (mm) of a cumulative curve of (sieve mm, passing 0–1), linear
/// in ln(sieve) between points, flat beyond the ends.
pub fn passing_at(curve: &[(f64, f64)], x: f64) -> Option<f64> {
    let (first, last) = (curve.first()?, curve.last()?);
    if x <= first.0 {
        return Some(first.1);
    }
    if x >= last.0 {
        return Some(last.1);
    }
    let k = curve.windows(2).position(|w| x >= w[0].0 && x <= w[1].0)?;
    let (a, b) = (curve[k], curve[k + 1]);
    let t = (x.ln() - a.0.ln()) / (b.0.ln() - a.0.ln());
    Some(a.1 + t * (b.1 - a.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_curves_interpolate_in_log_size() {
        for o in Observable::ALL {
            assert_eq!(Observable::parse(o.name()), Some(o));
        }
        let c = [(1.0, 0.2), (4.0, 0.6)];
        assert!((passing_at(&c, 2.0).unwrap() - 0.4).abs() < 1e-12);
        assert_eq!(passing_at(&c, 0.5), Some(0.2));
        assert_eq!(passing_at(&c, 8.0), Some(0.6));
    }
}
