//! What the Brazilian and the UCS test share: two platens closing at constant speed, the
//! peak force, the end of the test once the specimen has failed, and the quasi-static checks
//! (the two platens carry the same force; the specimen's kinetic energy is a small part of
//! the platens' work).

use crate::machine::Control;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};

/// When a test ends (lengths in m of platen closure).
#[derive(Clone, Copy, Debug)]
pub struct StopRule {
    /// End once the force has fallen below this fraction of its peak …
    pub fraction: f64,
    /// … and stayed there over this much further closure (a local failure after which the
    /// force recovers does not end the test).
    pub window: f64,
    /// End without failure at this closure.
    pub max_closure: f64,
}

impl StopRule {
    /// The rule from a test table's keys: `stop_fraction` in (0, 1), the `max_key` limit in
    /// (0, 0.5) and `recovery_window` in [0, limit), both as fractions of `scale` (the length
    /// the closure is measured against). `bad` names the table's key in the error.
    pub fn checked(bad: impl Fn(&str, String) -> crate::config::ConfigError, fraction: f64, (max_key, max): (&str, f64), window: f64, scale: f64) -> Result<StopRule, crate::config::ConfigError> {
        if !(fraction > 0.0 && fraction < 1.0) {
            return Err(bad("stop_fraction", format!("must be in (0, 1) (got {fraction})")));
        }
        if !(max > 0.0 && max < 0.5) {
            return Err(bad(max_key, format!("must be in (0, 0.5) (got {max})")));
        }
        if !(window >= 0.0 && window < max) {
            return Err(bad("recovery_window", format!("must be in [0, {max_key}) (got {window})")));
        }
        Ok(StopRule { fraction, window: window * scale, max_closure: max * scale })
    }
}

/// Each (key, value) must be positive and finite.
pub fn require_positive(bad: impl Fn(&str, String) -> crate::config::ConfigError, values: &[(&str, f64)]) -> Result<(), crate::config::ConfigError> {
    for (key, v) in values {
        if !(*v > 0.0 && v.is_finite()) {
            return Err(bad(key, format!("must be positive (got {v})")));
        }
    }
    Ok(())
}

/// The test's running record (checkpointed).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct LoadingState {
    pub peak_force: f64,
    pub closure_at_peak: f64,
    pub imbalance_at_peak: f64,
    pub failures_at_peak: u64,
    pub kinetic_over_work_at_peak: f64,
    pub failures: u64,
    pub stop: Option<String>,
    /// Closure at which the force last fell below the stop fraction (None while above).
    pub below_since: Option<f64>,
    /// The force maximum at which the specimen first broke through (see
    /// [`LoadingState::note_split`]). Absent from checkpoints written before it existed.
    #[serde(default)]
    pub split: Option<PeakReading>,
}

/// A force maximum and what the specimen looked like there.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct PeakReading {
    pub force: f64,
    pub closure: f64,
    pub failures: u64,
}

impl LoadingState {
    /// Books the platen forces `fa`, `fb` (compressive, N) at `closure`; says whether to stop.
    pub fn update(&mut self, rule: &StopRule, scene: &Scene, fa: f64, fb: f64, closure: f64) -> Control {
        let f = 0.5 * (fa + fb);
        self.failures = (scene.failure_counts.0 + scene.failure_counts.1) as u64;
        if f > self.peak_force {
            self.peak_force = f;
            self.closure_at_peak = closure;
            self.imbalance_at_peak = if f > 0.0 { (fa - fb).abs() / f } else { 0.0 };
            self.failures_at_peak = self.failures;
            // The platens' work and a membrane's (a triaxial test's confinement).
            let work = scene.wall_work() + scene.energy.applied_load_work;
            let e = scene.energy_report();
            self.kinetic_over_work_at_peak = if work > 0.0 { (e.kinetic_translational + e.kinetic_rotational) / work } else { 0.0 };
        }
        if self.failures > 0 && self.peak_force > 0.0 && f < rule.fraction * self.peak_force {
            self.below_since.get_or_insert(closure);
            if self.fall_held(rule, closure) {
                self.stop = Some(format!("force fell below {} of its peak and stayed there", rule.fraction));
                return Control::Stop;
            }
        } else {
            self.below_since = None;
        }
        if closure >= rule.max_closure {
            self.stop = Some(format!("closure reached {:.4e} m without failure", rule.max_closure));
            return Control::Stop;
        }
        Control::Continue
    }

    /// Whether the force has stayed below the stop fraction over the recovery window at
    /// `closure`: the fall that ends the test.
    pub fn fall_held(&self, rule: &StopRule, closure: f64) -> bool {
        self.below_since.is_some_and(|since| closure - since >= rule.window)
    }

    /// Keeps the peak so far as the split's the first time the caller says the specimen has
    /// broken through (`split_now`): the failure load of a specimen that, held by the platens,
    /// takes load again afterwards (a split disc whose halves the curved jaws still confine).
    /// Call after [`LoadingState::update`] each step; the running maximum is the peak before
    /// the split, so nothing else needs tracking.
    pub fn note_split(&mut self, split_now: bool) {
        if self.split.is_none() && split_now {
            self.split = Some(PeakReading { force: self.peak_force, closure: self.closure_at_peak, failures: self.failures_at_peak });
        }
    }

    pub fn end(&self) -> String {
        self.stop.clone().unwrap_or_else(|| "simulation.duration reached".into())
    }
}

/// Column `k` of a machine's time series as numbers (for the plots and secants at the end).
pub fn read_columns(path: &std::path::Path) -> anyhow::Result<(Vec<String>, Vec<Vec<f64>>)> {
    let mut rd = csv::Reader::from_path(path)?;
    let header: Vec<String> = rd.headers()?.iter().map(str::to_string).collect();
    let mut cols = vec![Vec::new(); header.len()];
    for r in rd.records() {
        let r = r?;
        for (k, c) in cols.iter_mut().enumerate() {
            c.push(r.get(k).and_then(|x| x.parse::<f64>().ok()).unwrap_or(f64::NAN));
        }
    }
    Ok((header, cols))
}

/// Axis-aligned bounds of the spheres (their surfaces, not centres).
pub fn specimen_bounds(p: &crate::particles::Particles) -> (crate::math::Vec3, crate::math::Vec3) {
    use crate::math::Vec3;
    let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    for k in 0..p.len() {
        let r = Vec3::repeat(p.radius[k]);
        lo = lo.inf(&(p.pos[k] - r));
        hi = hi.sup(&(p.pos[k] + r));
    }
    (lo, hi)
}

/// Linear interpolation of `x` where `y` first reaches `level` in `y[..end]` (rising branch).
pub fn first_crossing(x: &[f64], y: &[f64], level: f64, end: usize) -> Option<f64> {
    for k in 1..end.min(y.len()) {
        if y[k] >= level && y[k - 1] < level {
            let s = (level - y[k - 1]) / (y[k] - y[k - 1]);
            return Some(x[k - 1] + s * (x[k] - x[k - 1]));
        }
    }
    None
}
