//! `bpm calibrate`: finds bond micro-parameters that reproduce measured macro-properties
//! (σt, σc, E, ν) on simulated Brazilian and UCS tests (DESIGN §4.6; seed 003's design of
//! experiments), with argmin's Nelder–Mead or particle swarm as the optimiser. Objective:
//! χ² = Σ ((replicate mean − target) / uncertainty)².

pub mod config;
pub mod design;
pub mod evaluate;
mod report;

pub use config::{Calibration, Property, load};
use evaluate::{Evaluation, Evaluator};

use anyhow::{Result, anyhow};
use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use rand09::SeedableRng;
use std::collections::BTreeMap;
use std::path::Path;

/// What a calibration ends with (also in OUT/summary.json).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Outcome {
    pub best: Evaluation,
    /// Parameter sets evaluated (all stages) and simulations run now / taken from the cache.
    pub evaluations: usize,
    pub simulations_run: usize,
    pub simulations_cached: usize,
    pub wall_time_s: f64,
    /// Why the optimiser stopped, in argmin's words ("Maximum number of iterations reached",
    /// "Solver converged", …); None without an optimiser.
    pub optimiser_stop: Option<String>,
    /// d ln(property) / d ln(parameter) at the result: [property][parameter].
    pub elasticities: BTreeMap<Property, Vec<f64>>,
}

/// A parameter set outside [0, 1]^n is evaluated at its projection, plus a penalty that
/// leads the optimiser back into the box.
struct Problem<'a, 'b> {
    ev: &'b Evaluator<'a>,
    stage: &'static str,
}

fn penalised(e: &Evaluation, u: &[f64]) -> f64 {
    let out: f64 = u.iter().map(|x| (x - x.clamp(0.0, 1.0)).powi(2)).sum();
    e.objective.min(1e12) + 1e3 * out
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> Result<f64, ArgminError> {
        let c: Vec<f64> = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
        let e = self.ev.evaluate(self.stage, &[c]).map_err(|e| ArgminError::msg(format!("{e:#}")))?;
        Ok(penalised(&e[0], u))
    }

    /// A swarm's particles are evaluated together, their simulations in parallel.
    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, ArgminError>
    where
        P: std::borrow::Borrow<Vec<f64>> + argmin::core::SyncAlias,
    {
        let us: Vec<Vec<f64>> = params.iter().map(|p| p.borrow().iter().map(|x| x.clamp(0.0, 1.0)).collect()).collect();
        let es = self.ev.evaluate(self.stage, &us).map_err(|e| ArgminError::msg(format!("{e:#}")))?;
        Ok(es.iter().zip(params).map(|(e, p)| penalised(e, p.borrow())).collect())
    }
}

pub fn run(cal: &Calibration, out: &Path, progress: bool) -> Result<Outcome> {
    let start = std::time::Instant::now();
    let _ = std::fs::remove_file(out.join("summary.json"));
    let ev = Evaluator::new(cal, out)?;
    let n = cal.parameters.len();
    let say = |m: String| {
        if progress {
            eprintln!("{m}");
        }
    };
    let mut elasticities = BTreeMap::new();
    if let Some(doe) = &cal.doe {
        let pts = design::points(doe, n, cal.seed);
        say(format!("design of experiments: {} parameter sets", pts.len()));
        let evals = ev.evaluate("doe", &pts)?;
        let refs: Vec<&Evaluation> = evals.iter().collect();
        let surf = design::surfaces(cal, &refs);
        let u = design::minimise(cal, &surf, n, cal.seed);
        let v = ev.evaluate("doe-surrogate-optimum", &[u.clone()])?;
        say(format!("response-surface optimum: χ² = {:.4} (surrogate {:.4})", v[0].objective, design::surrogate_objective(cal, &surf, &u)));
        for (p, s) in &surf {
            elasticities.insert(*p, (0..n).map(|i| s.dln_du(&u, i) / cal.parameters[i].dln_du(u[i])).collect());
        }
        report::write_surfaces(out, cal, &surf)?;
    }
    let mut optimiser_stop = None;
    if let Some(opt) = &cal.optimiser {
        let start_u = ev.best().map(|b| b.u).unwrap_or_else(|| vec![0.5; n]);
        let problem = Problem {
            ev: &ev,
            stage: match opt.method {
                config::Method::NelderMead => "nelder-mead",
                config::Method::ParticleSwarm => "particle-swarm",
            },
        };
        let before = ev.history.lock().unwrap().len();
        let stop = match opt.method {
            config::Method::NelderMead => {
                let mut simplex = vec![start_u.clone()];
                for i in 0..n {
                    let mut v = start_u.clone();
                    v[i] = if v[i] + 0.15 <= 1.0 { v[i] + 0.15 } else { v[i] - 0.15 };
                    simplex.push(v);
                }
                let solver = NelderMead::new(simplex).with_sd_tolerance(1e-4).map_err(|e| anyhow!("{e}"))?;
                // Each iteration evaluates one or two sets (a shrink evaluates n).
                let iters = ((opt.max_evaluations.saturating_sub(n + 1)) / 2).max(1) as u64;
                let res = Executor::new(problem, solver).configure(|s| s.max_iters(iters)).run().map_err(|e| anyhow!("{e}"))?;
                res.state().get_termination_status().to_string()
            }
            config::Method::ParticleSwarm => {
                let particles = opt.particles.unwrap_or(2 * n + 2);
                let solver = ParticleSwarm::new((vec![0.0; n], vec![1.0; n]), particles).with_rng_generator(rand09::rngs::StdRng::seed_from_u64(cal.seed));
                let iters = (opt.max_evaluations / particles).saturating_sub(1).max(1) as u64;
                let res = Executor::new(problem, solver).configure(|s| s.max_iters(iters)).run().map_err(|e| anyhow!("{e}"))?;
                res.state().get_termination_status().to_string()
            }
        };
        let used = ev.history.lock().unwrap().len() - before;
        say(format!("{:?}: {used} parameter sets; stopped: {stop}", opt.method));
        optimiser_stop = Some(stop);
    }
    if cal.doe.is_none() && cal.optimiser.is_none() {
        say("no driver: evaluating the parameter set as given".into());
        ev.evaluate("as-given", &[vec![0.5; n]])?;
    }
    let best = ev.best().ok_or_else(|| anyhow!("no parameter set gave all targeted properties (see {}/history.csv)", out.display()))?;
    if elasticities.is_empty() && n > 0 {
        // No design to read sensitivities from: one-sided steps of 0.1 in u about the result.
        let steps: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let mut v = best.u.clone();
                v[i] = if v[i] + 0.1 <= 1.0 { v[i] + 0.1 } else { v[i] - 0.1 };
                v
            })
            .collect();
        let around = ev.evaluate("sensitivity", &steps)?;
        for t in &cal.targets {
            let base = best.props[&t.property].mean;
            let row = (0..n)
                .map(|i| {
                    let du = around[i].u[i] - best.u[i];
                    let v = around[i].props.get(&t.property).map_or(f64::NAN, |s| s.mean);
                    (v / base).ln() / (du * cal.parameters[i].dln_du(best.u[i]))
                })
                .collect();
            elasticities.insert(t.property, row);
        }
    }
    let history = ev.history.lock().unwrap().clone();
    let outcome = Outcome {
        best,
        evaluations: history.len(),
        simulations_run: ev.fresh_runs.load(std::sync::atomic::Ordering::Relaxed),
        simulations_cached: ev.cached_runs.load(std::sync::atomic::Ordering::Relaxed),
        wall_time_s: start.elapsed().as_secs_f64(),
        optimiser_stop,
        elasticities,
    };
    report::write(out, cal, &history, &outcome)?;
    Ok(outcome)
}
