//! The steady window of a crusher run (seed 004 §2.3, §4: "if a steady state condition is not
//! achieved it is not possible to extract statistically sound data"). The lab samples for 40 s
//! once the power has settled and checks the discharge's linearity; a simulation can only
//! afford tens of eccentric cycles, so the same test is made on cycle means. A continuous
//! process is steady when nothing accumulates, so the hold-up (the chamber mass, a smooth
//! signal) must be *shown* level: its drift over the window, with two standard errors either
//! side, within `max_drift` of its mean. The rates (mass flow, power), whose cycle means scatter
//! by tens of per cent in a section, must not be shown drifting: drift less two standard errors
//! within `max_drift` (requiring them to be shown level would need hundreds of cycles). The
//! window is the longest such one that ends at the end of the run and spans at least
//! `min_cycles` cycles.

use serde::Serialize;

/// How steady is judged.
#[derive(Clone, Copy, Debug)]
pub struct SteadyRule {
    /// Shortest window, eccentric cycles (issue 14: ≥ 10).
    pub min_cycles: usize,
    /// Largest drift over the window (fitted line, first to last cycle) as a fraction of the
    /// window mean.
    pub max_drift: f64,
}

impl Default for SteadyRule {
    fn default() -> Self {
        SteadyRule { min_cycles: 10, max_drift: 0.1 }
    }
}

/// Cycle means of a step signal: `rows` are (t_i, v_i) with v_i holding over (t_{i−1}, t_i]
/// (a rate averaged since the previous row, as crusher.csv writes them), `t0` the start of
/// the first cycle. Only complete cycles (up to the last row) are returned.
pub fn cycle_means(rows: &[(f64, f64)], t0: f64, cycle: f64) -> Vec<f64> {
    let Some(&(t_end, _)) = rows.last() else { return vec![] };
    let n = ((t_end - t0) / cycle + 1e-9).floor().max(0.0) as usize;
    (0..n).map(|k| window_mean(rows, t0 + k as f64 * cycle, t0 + (k + 1) as f64 * cycle)).collect()
}

/// Time-weighted mean of a step signal (as in [`cycle_means`]) over [a, b].
pub fn window_mean(rows: &[(f64, f64)], a: f64, b: f64) -> f64 {
    let mut acc = 0.0;
    let mut prev = f64::NEG_INFINITY;
    for &(t, v) in rows {
        let lo = prev.max(a);
        let hi = t.min(b);
        if hi > lo {
            acc += v * (hi - lo);
        }
        prev = t;
        if t >= b {
            break;
        }
    }
    if b > a { acc / (b - a) } else { 0.0 }
}

/// Drift of a series over its length: the least-squares line's change from the first to the
/// last point over the mean, and that change's standard error (same units). A series whose
/// mean is not positive has an infinite drift unless it is identically zero.
pub fn drift(v: &[f64]) -> (f64, f64) {
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    if v.iter().all(|x| *x == 0.0) {
        return (0.0, 0.0);
    }
    if !(mean > 0.0) || n < 3 {
        return (f64::INFINITY, 0.0);
    }
    let xm = (n - 1) as f64 / 2.0;
    let sxx: f64 = (0..n).map(|i| (i as f64 - xm).powi(2)).sum();
    let b = (0..n).map(|i| (i as f64 - xm) * (v[i] - mean)).sum::<f64>() / sxx;
    let resid: f64 = (0..n).map(|i| (v[i] - mean - b * (i as f64 - xm)).powi(2)).sum();
    let se_b = (resid / (n - 2) as f64 / sxx).sqrt();
    let span = (n - 1) as f64;
    (b * span / mean, se_b * span / mean)
}

/// The steady window found: cycles `first..first + cycles` of the run's cycle series.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SteadyWindow {
    pub start_s: f64,
    pub end_s: f64,
    pub cycles: usize,
    /// Each signal's drift over the window, % of its mean (fitted line, first to last cycle).
    pub drift_percent: Vec<(String, f64)>,
    /// Two standard errors of each drift, % of the mean: what the window's cycle-to-cycle
    /// scatter leaves undecided. A rate passes unless its drift is shown beyond `max_drift`,
    /// so a noisy one can pass with a large drift; read the drift with it.
    pub drift_two_se_percent: Vec<(String, f64)>,
}

/// Why no window is steady: the signal that fails its test by most over the last
/// `min_cycles` cycles, with its drift (signed: positive where it rises) and twice the
/// drift's standard error.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct NotSteady {
    pub cycles_available: usize,
    pub worst_signal: String,
    pub worst_drift_percent: f64,
    pub worst_drift_two_se_percent: f64,
}

/// What a window must show of a signal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Evidence {
    /// A hold-up: shown level (|drift| + 2 SE ≤ max_drift).
    Level,
    /// A rate: not shown drifting (|drift| − 2 SE ≤ max_drift).
    NoDrift,
}

impl Evidence {
    /// The drift a window is judged by, given the fitted drift and its standard error: the
    /// window passes this signal where it is at most `max_drift`.
    fn judged(self, drift: f64, se: f64) -> f64 {
        match self {
            Evidence::Level => drift.abs() + 2.0 * se,
            Evidence::NoDrift => drift.abs() - 2.0 * se,
        }
    }
}

/// One signal's cycle means and what a steady window must show of it.
pub struct Signal<'a> {
    pub name: &'a str,
    pub values: Vec<f64>,
    pub evidence: Evidence,
}

/// Finds the longest steady window ending at the last complete cycle. `signals` are the cycle
/// means of each signal (equal lengths), `t0` the start of cycle 0.
pub fn find(signals: &[Signal], t0: f64, cycle: f64, rule: SteadyRule) -> Result<SteadyWindow, NotSteady> {
    find_from(signals, t0, cycle, rule, 0)
}

/// The first cycle a crusher's window may start in: the one after the first cycle whose mass
/// flow is not zero (`usize::MAX` when nothing was discharged).
pub fn first_window_cycle(flow: &[f64]) -> usize {
    flow.iter().position(|f| *f > 0.0).map_or(usize::MAX, |k| k + 1)
}

/// As [`find`], with no window starting before cycle `earliest` (a crusher's: the cycle after
/// the one its discharge began in — a chamber still filling, fed to a set hold-up, reads level
/// and its zero flow does not drift, yet nothing has come through it). When that leaves no
/// window of `min_cycles`, the worst signal is `"discharge"`.
pub fn find_from(signals: &[Signal], t0: f64, cycle: f64, rule: SteadyRule, earliest: usize) -> Result<SteadyWindow, NotSteady> {
    let n = signals.iter().map(|s| s.values.len()).min().unwrap_or(0);
    let shortest = rule.min_cycles.max(3);
    if n >= shortest && earliest > n - shortest {
        return Err(NotSteady { cycles_available: n, worst_signal: "discharge".into(), worst_drift_percent: f64::INFINITY, worst_drift_two_se_percent: 0.0 });
    }
    let steady = |first: usize| {
        signals.iter().all(|s| {
            let (d, se) = drift(&s.values[first..n]);
            s.evidence.judged(d, se) <= rule.max_drift
        })
    };
    if n >= shortest {
        if let Some(first) = (earliest..=n - shortest).find(|&k| steady(k)) {
            let drifts: Vec<(f64, f64)> = signals.iter().map(|s| drift(&s.values[first..n])).collect();
            let named = |f: &dyn Fn(&(f64, f64)) -> f64| signals.iter().zip(&drifts).map(|(s, d)| (s.name.to_string(), f(d))).collect();
            return Ok(SteadyWindow {
                start_s: t0 + first as f64 * cycle,
                end_s: t0 + n as f64 * cycle,
                cycles: n - first,
                drift_percent: named(&|d| 100.0 * d.0),
                drift_two_se_percent: named(&|d| 200.0 * d.1),
            });
        }
    }
    // The signal that fails its test by most over the last `min_cycles` cycles.
    let last = n.saturating_sub(shortest);
    let (worst, d, two_se) = signals
        .iter()
        .map(|s| {
            let (d, se) = if n > last + 2 { drift(&s.values[last..n]) } else { (f64::INFINITY, 0.0) };
            (s.name.to_string(), d, 2.0 * se, s.evidence.judged(d, se))
        })
        .max_by(|a, b| a.3.total_cmp(&b.3))
        .map_or(("none".into(), f64::INFINITY, 0.0), |(name, d, two_se, _)| (name, d, two_se));
    Err(NotSteady { cycles_available: n, worst_signal: worst, worst_drift_percent: 100.0 * d, worst_drift_two_se_percent: 100.0 * two_se })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recorded-like series: rows every 1/4 cycle; a ramp over the first 6 cycles, then a
    /// level with an alternating ±10 % ripple.
    fn series(cycles: usize) -> Vec<(f64, f64)> {
        let cycle = 0.1;
        (1..=4 * cycles)
            .map(|i| {
                let t = i as f64 * cycle / 4.0;
                let k = (i - 1) / 4;
                let level = if k < 6 { 2.0 * k as f64 / 6.0 } else { 2.0 };
                let ripple = if i % 2 == 0 { 1.1 } else { 0.9 };
                (t, level * ripple)
            })
            .collect()
    }

    #[test]
    fn no_window_opens_before_the_discharge_began() {
        // A hold-up kept level from the start and a flow that is zero for 3 cycles, then
        // noisy about a level: the noise hides the step from the drift test, so only the
        // discharge's start keeps the window out of the filling cycles.
        let flow: Vec<f64> = (0..16)
            .map(|k| {
                if k < 3 {
                    0.0
                } else if k % 2 == 0 {
                    0.4
                } else {
                    1.6
                }
            })
            .collect();
        let mass = vec![1.0; 16];
        let signals = [Signal { name: "mass_flow", values: flow, evidence: Evidence::NoDrift }, Signal { name: "chamber_mass", values: mass, evidence: Evidence::Level }];
        assert_eq!(find(&signals, 0.0, 0.1, SteadyRule::default()).expect("the drift test alone passes").cycles, 16);
        let w = find_from(&signals, 0.0, 0.1, SteadyRule::default(), 4).expect("steady after the start");
        assert_eq!((w.cycles, w.start_s), (12, 0.4));
        let e = find_from(&signals, 0.0, 0.1, SteadyRule::default(), 7).unwrap_err();
        assert_eq!(e.worst_signal, "discharge");
        // The earliest cycle from the flow: the one after the first that discharged.
        assert_eq!(first_window_cycle(&signals[0].values), 4);
        assert_eq!(first_window_cycle(&[0.0, 0.0]), usize::MAX);
        let none = find_from(&signals, 0.0, 0.1, SteadyRule::default(), first_window_cycle(&[0.0; 16])).unwrap_err();
        assert_eq!(none.worst_signal, "discharge");
    }

    #[test]
    fn window_mean_is_the_time_weighted_mean_of_the_steps() {
        let rows = [(1.0, 2.0), (2.0, 4.0), (4.0, 1.0)];
        // Over [0.5, 3]: 2·0.5 (0.5..1) + 4·1 (1..2) + 1·1 (2..3), by hand: 6 / 2.5.
        assert!((window_mean(&rows, 0.5, 3.0) - 6.0 / 2.5).abs() < 1e-15);
        assert!((window_mean(&rows, 2.0, 4.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn steady_window_starts_after_the_ramp_and_its_means_are_the_hand_computed_ones() {
        let rows = series(30);
        let cm = cycle_means(&rows, 0.0, 0.1);
        assert_eq!(cm.len(), 30);
        // Each cycle holds two 0.9 and two 1.1 quarter steps: the level exactly.
        for (k, m) in cm.iter().enumerate().skip(6) {
            assert!((m - 2.0).abs() < 1e-12, "cycle {k}: {m}");
        }
        let w = find(&[Signal { name: "power", values: cm.clone(), evidence: Evidence::NoDrift }], 0.0, 0.1, SteadyRule::default()).expect("steady");
        // The ramp's last cycles (level 5/3 at cycle 5) drift the fit by more than 10 %; the
        // window must begin within the ramp's end, not at the start.
        assert!(w.start_s >= 0.3 - 1e-12 && w.start_s <= 0.6 + 1e-12, "{w:?}");
        assert!((w.end_s - 3.0).abs() < 1e-12 && w.cycles >= 24);
        // Mean over the window by hand: cycles before 6 are at 2k/6, the rest at 2.
        let first = (w.start_s / 0.1).round() as usize;
        let hand: f64 = (first..30).map(|k| if k < 6 { 2.0 * k as f64 / 6.0 } else { 2.0 }).sum::<f64>() / (30 - first) as f64;
        assert!((window_mean(&rows, w.start_s, w.end_s) - hand).abs() < 1e-12);
    }

    #[test]
    fn a_draining_batch_is_not_steady_and_says_which_signal() {
        // Mass flow steady, chamber mass falling linearly to half over the run.
        let flow = vec![1.0; 20];
        let mass: Vec<f64> = (0..20).map(|k| 1.0 - 0.5 * k as f64 / 19.0).collect();
        let signals = [Signal { name: "mass_flow", values: flow, evidence: Evidence::NoDrift }, Signal { name: "chamber_mass", values: mass, evidence: Evidence::Level }];
        let e = find(&signals, 0.0, 0.1, SteadyRule::default()).unwrap_err();
        assert_eq!(e.worst_signal, "chamber_mass");
        assert!(e.worst_drift_percent < -10.0, "draining: a negative drift, {e:?}");
        // A noisy power drifting more than the chamber mass but within its scatter, and a
        // chamber still filling by 30 % with little scatter: the chamber mass is what fails.
        let power: Vec<f64> = (0..20).map(|k| (1.0 - 0.3 * k as f64 / 19.0) * if k % 2 == 0 { 0.2 } else { 1.8 }).collect();
        let mass: Vec<f64> = (0..20).map(|k| (1.0 + 0.3 * k as f64 / 19.0) * if k % 2 == 0 { 0.99 } else { 1.01 }).collect();
        let signals = [Signal { name: "power", values: power, evidence: Evidence::NoDrift }, Signal { name: "chamber_mass", values: mass, evidence: Evidence::Level }];
        let e = find(&signals, 0.0, 0.1, SteadyRule::default()).unwrap_err();
        let (dp, _) = drift(&signals[0].values[10..]);
        assert!(dp.abs() * 100.0 > e.worst_drift_percent.abs(), "power drifts more ({dp}) than what fails");
        assert_eq!(e.worst_signal, "chamber_mass", "{e:?}");
        assert!(e.worst_drift_two_se_percent > 0.0 && e.worst_drift_percent > 5.0, "{e:?}");
    }

    /// [1, 2, 4] by hand: mean 7/3, slope 1.5, residuals (1/6, −1/3, 1/6), SE of the slope
    /// √((1/6)/(1 · 2)); drift 1.5 · 2 / (7/3) = 9/7 and its SE √(1/12) · 2 / (7/3). A window
    /// reports twice that SE beside the drift.
    #[test]
    fn drift_and_its_standard_error_by_hand() {
        let (d, se) = drift(&[1.0, 2.0, 4.0]);
        assert!((d - 9.0 / 7.0).abs() < 1e-12, "{d}");
        assert!((se - (1.0f64 / 12.0).sqrt() * 6.0 / 7.0).abs() < 1e-12, "{se}");
        let noisy: Vec<f64> = (0..12).map(|k| if k % 2 == 0 { 0.5 } else { 1.5 }).collect();
        let rate = |v: &Vec<f64>| [Signal { name: "mass_flow", values: v.clone(), evidence: Evidence::NoDrift }];
        let w = find(&rate(&noisy), 0.0, 0.1, SteadyRule::default()).expect("no drift beyond its scatter");
        let (d, se) = drift(&noisy[(w.start_s / 0.1).round() as usize..]);
        assert_eq!(w.drift_percent, vec![("mass_flow".to_string(), 100.0 * d)]);
        assert_eq!(w.drift_two_se_percent, vec![("mass_flow".to_string(), 200.0 * se)]);
        assert!(200.0 * se > 10.0, "a ±50 % alternation leaves more than the allowed drift undecided: {se}");
        // As the hold-up, the same series is not shown level; a hold-up still filling by 15 %
        // over the window with little scatter is not steady either, though as a rate it
        // would pass.
        let level = |v: &Vec<f64>| [Signal { name: "chamber_mass", values: v.clone(), evidence: Evidence::Level }];
        assert!(find(&level(&noisy), 0.0, 0.1, SteadyRule::default()).is_err());
        let filling: Vec<f64> = (0..12).map(|k| (1.0 + 0.15 * k as f64 / 11.0) * if k % 2 == 0 { 0.96 } else { 1.04 }).collect();
        let (d, se) = drift(&filling);
        assert!(d.abs() - 2.0 * se <= 0.1 && d.abs() + 2.0 * se > 0.1, "drift {d} ± {}", 2.0 * se);
        assert!(find(&rate(&filling), 0.0, 0.1, SteadyRule::default()).is_ok());
        assert!(find(&level(&filling), 0.0, 0.1, SteadyRule { min_cycles: 12, ..Default::default() }).is_err());
        let level_hold_up: Vec<f64> = (0..12).map(|k| if k % 2 == 0 { 0.99 } else { 1.01 }).collect();
        assert!(find(&level(&level_hold_up), 0.0, 0.1, SteadyRule::default()).is_ok());
    }

    #[test]
    fn drift_of_a_line_is_its_change_over_its_mean() {
        let v: Vec<f64> = (0..11).map(|k| 10.0 + k as f64).collect();
        let (d, se) = drift(&v);
        assert!((d - 10.0 / 15.0).abs() < 1e-12 && se < 1e-12);
    }
}
