//! The library of candidate physical effects (DESIGN §4.10, seed 004 §4–5): one file per
//! effect behind the [`Effect`] trait, listed once in [`library`]. An effect is either
//! *physics* (it edits the scenario, and its signature comes from simulations) or
//! *measurement* (it transforms what the machine reports into what the lab measures, applied
//! exactly to every prediction). The generic trend term (the catch-all that makes
//! "unexplained" a real verdict) lives in `name.rs`; decoys that are in no library, for the
//! negative controls of the twins, in [`decoys`].

mod bond_damping;
mod css_offset;
pub mod decoys;
mod head_spin;
mod idle_power;
mod motor_efficiency;
mod psd_bias;
mod rate_strength;
mod restitution;
mod rock_density;
mod rolling_resistance;
mod size_strength;
mod strength_scatter;

use super::observable::Observable;
use std::collections::BTreeMap;

/// One parameter of an effect (SI unless the unit says otherwise).
#[derive(Clone, Copy, Debug)]
pub struct EffectParam {
    pub name: &'static str,
    pub unit: &'static str,
    pub lower: f64,
    pub upper: f64,
    /// The value at which the effect is absent.
    pub null: f64,
    /// A prior-typical magnitude: the secant of the screen, and its detectability scale.
    pub typical: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Changes the simulated physics: needs simulations.
    Physics,
    /// Changes what is measured of the machine's output: applied to predictions exactly.
    Measurement,
}

/// What a measurement effect sees of one datum's point: its condition values and the
/// scenario keys the effect asked for ([`Effect::keys`]), after the condition edits.
#[derive(Clone, Debug, Default)]
pub struct PointInfo {
    pub conditions: BTreeMap<String, f64>,
    pub keys: BTreeMap<String, f64>,
}

/// What the twin knows about its truth when it maps the truth's form onto the library's.
#[derive(Clone, Debug, Default)]
pub struct EquivCtx {
    /// Every point of the data.
    pub points: Vec<PointInfo>,
    /// Median bond strain rate at failure of each truth simulation, 1/s.
    pub failure_rates: Vec<f64>,
    /// Equivalent diameter of every specimen or feed rock of the truth, m.
    pub cluster_diameters: Vec<f64>,
}

pub trait Effect: Sync + Send {
    fn name(&self) -> &'static str;
    /// What it models, in one line.
    fn summary(&self) -> &'static str;
    /// The paper (and equation) behind it.
    fn citation(&self) -> &'static str;
    fn kind(&self) -> Kind;
    fn parameters(&self) -> &'static [EffectParam];
    /// Fixed settings: (name, default, meaning with unit).
    fn settings(&self) -> &'static [(&'static str, f64, &'static str)] {
        &[]
    }
    /// Observables it can change.
    fn touches(&self) -> &'static [Observable];
    /// Scenario keys a measurement effect reads at each point (e.g. the eccentric speed).
    fn keys(&self) -> &'static [&'static str] {
        &[]
    }
    /// Physics: edits a test scenario for parameter values `phi` (`truth`: the twin's form of
    /// the effect, where it has another). Returns whether it applies to this scenario at all.
    fn edit(&self, _doc: &mut toml::Table, _phi: &[f64], _settings: &dyn Fn(&str) -> f64, _truth: bool) -> Result<bool, String> {
        Ok(false)
    }
    /// Measurement: the lab's reading of a simulated `value` (raw units) at a point. `slope`
    /// is d(value)/d ln(x) for curve data (image-PSD bias shifts sizes).
    #[allow(clippy::too_many_arguments)]
    fn measure(&self, _obs: Observable, value: f64, _slope: f64, _point: &PointInfo, _phi: &[f64], _settings: &dyn Fn(&str) -> f64, _truth: bool) -> f64 {
        value
    }
    /// The library parameters that best match a truth value `value` (given in the twin's
    /// form) over the study's conditions. Default: the same numbers.
    fn equivalent(&self, value: &[f64], _ctx: &EquivCtx, _settings: &dyn Fn(&str) -> f64) -> Vec<f64> {
        value.to_vec()
    }
    /// One number per parameter set for scoring recovered against hidden (default: the first
    /// parameter).
    fn headline(&self, phi: &[f64], _ctx: &EquivCtx, _settings: &dyn Fn(&str) -> f64) -> f64 {
        phi[0]
    }
    /// How many values `bpm discrepancy twin --hide` takes for it (its twin form's).
    fn truth_parameters(&self) -> usize {
        self.parameters().len()
    }
    /// The twin's form, in words (where it differs from the library's).
    fn truth_form(&self) -> &'static str {
        "the library's own form"
    }
}

static LIBRARY: &[&dyn Effect] = &[
    &rate_strength::RateStrength,
    &size_strength::SizeStrength,
    &bond_damping::BondDamping,
    &strength_scatter::StrengthScatter,
    &rolling_resistance::RollingResistance,
    &restitution::Restitution,
    &head_spin::HeadSpin,
    &rock_density::RockDensity,
    &css_offset::CssOffset,
    &idle_power::IdlePower,
    &motor_efficiency::MotorEfficiency,
    &psd_bias::PsdBias,
];

/// Every candidate effect, in a fixed order.
pub fn library() -> &'static [&'static dyn Effect] {
    LIBRARY
}

pub fn find(name: &str) -> Option<&'static dyn Effect> {
    LIBRARY.iter().copied().find(|e| e.name() == name)
}

/// A library effect or a twin-only decoy.
pub fn find_any(name: &str) -> Option<&'static dyn Effect> {
    find(name).or_else(|| decoys::find(name))
}

/// The library as text (`bpm discrepancy effects`).
pub fn describe() -> String {
    use std::fmt::Write as _;
    let mut t = String::from("The effect library of bpm discrepancy (candidates; each study may narrow the list and the bounds).\n\n");
    for e in library() {
        let kind = match e.kind() {
            Kind::Physics => "physics: re-simulated",
            Kind::Measurement => "measurement: applied to predictions",
        };
        let _ = writeln!(t, "{} ({kind})\n  {}\n  touches: {}", e.name(), e.summary(), e.touches().iter().map(|o| o.name()).collect::<Vec<_>>().join(", "));
        for p in e.parameters() {
            let _ = writeln!(t, "  parameter {} [{}]: bounds [{}, {}], null {}, typical {}", p.name, p.unit, p.lower, p.upper, p.null, p.typical);
        }
        for (k, v, doc) in e.settings() {
            let _ = writeln!(t, "  setting {k} = {v}: {doc}");
        }
        let _ = writeln!(t, "  twin form: {}\n  source: {}\n", e.truth_form(), e.citation());
    }
    let _ = writeln!(
        t,
        "trend (always fitted alongside)\n  the catch-all: a free level and a slope on every condition variable per observable (transformed scales); a physical effect must beat it to be named, else the verdict is `unexplained`\n"
    );
    let _ = writeln!(t, "Decoys (in no library; only for negative controls of `bpm discrepancy twin`):");
    for e in decoys::all() {
        let _ = writeln!(t, "  {}: {}", e.name(), e.summary());
    }
    t
}

// ---- helpers the effect files share ----

/// The materials that are rock in a scenario: bonded ones, the crusher's feed, replaced ones.
pub(crate) fn rock_materials(doc: &toml::Table) -> Vec<String> {
    let mut m: Vec<String> = Vec::new();
    let mut add = |v: Option<&toml::Value>| {
        if let Some(s) = v.and_then(|v| v.as_str())
            && !m.iter().any(|x| x == s)
        {
            m.push(s.to_string());
        }
    };
    for key in ["bond", "breakage"] {
        if let Some(toml::Value::Array(list)) = doc.get(key) {
            for b in list {
                add(b.get("material"));
            }
        }
    }
    add(doc.get("crusher").and_then(|c| c.get("feed")).and_then(|f| f.get("material")));
    m
}

/// Applies `f` to every `[[bond]]` table; false when there is none.
pub(crate) fn each_bond(doc: &mut toml::Table, mut f: impl FnMut(&mut toml::Table)) -> bool {
    let Some(toml::Value::Array(bonds)) = doc.get_mut("bond") else { return false };
    let mut any = false;
    for b in bonds.iter_mut() {
        if let toml::Value::Table(t) = b {
            f(t);
            any = true;
        }
    }
    any
}

/// Applies `f` to every `[[interaction]]` between two rock materials; false when none.
pub(crate) fn each_rock_interaction(doc: &mut toml::Table, mut f: impl FnMut(&mut toml::Table)) -> bool {
    let rocks = rock_materials(doc);
    let Some(toml::Value::Array(laws)) = doc.get_mut("interaction") else { return false };
    let mut any = false;
    for l in laws.iter_mut() {
        let toml::Value::Table(t) = l else { continue };
        let both = match t.get("materials") {
            Some(toml::Value::Array(m)) if m.len() == 2 => m.iter().all(|x| x.as_str().is_some_and(|s| rocks.iter().any(|r| r == s))),
            _ => false,
        };
        if both {
            f(t);
            any = true;
        }
    }
    any
}

pub(crate) fn float(t: &toml::Table, key: &str) -> Option<f64> {
    match t.get(key)? {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Least squares of y ≈ a + b x: (a, b).
pub(crate) fn line_fit(pts: &[(f64, f64)]) -> (f64, f64) {
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (my - b * mx, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn library_names_are_unique_and_parameters_contain_their_null() {
        let mut names: Vec<&str> = library().iter().map(|e| e.name()).chain(decoys::all().iter().map(|e| e.name())).collect();
        let n = names.len();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n);
        for e in library() {
            assert!(!e.touches().is_empty(), "{}", e.name());
            for p in e.parameters() {
                assert!(p.lower <= p.null && p.null <= p.upper && p.typical != p.null && p.lower <= p.typical && p.typical <= p.upper, "{}.{}", e.name(), p.name);
            }
        }
    }
}
