//! `bpm discrepancy`: where do simulation and measurement disagree, which physical effect is
//! missing, and does adding it fix the misfit where the model was not fitted? (DESIGN
//! §4.10; seed 004 §4–5 lists the discrepancies and suspected causes this was built for.)
//!
//! The stages, each in its own file:
//! 1. [`design`]: simulations around the base point (base parameters and every candidate's
//!    signature), cached; a surrogate per datum with its variance (lab, replicate spread,
//!    leave-one-out surrogate error);
//! 2. [`detect`]: the base fit on the fit conditions, standardised residuals, a family of misfit
//!    tests corrected by max-T over a parametric bootstrap of the base model (or Holm), the drift map;
//! 3. [`screen`] and [`name`]: signatures with what the base can mimic projected out, score
//!    tests, then the survivors (and pairs) fitted and ranked by leave-one-condition-out
//!    predictive density and Laplace evidence, bootstrap inclusion, the decision rules;
//! 4. [`show`]: refit by real simulation, the held-out conditions re-simulated with and
//!    without the named effect, shrink.
//!
//! [`twin`] makes data with hidden effects (other packings, a smaller step, other functional
//! forms, noise, a nuisance bias) and [`suite`] scores many twins against their truths.

pub mod closed_form;
pub mod data;
pub mod design;
pub mod detect;
pub mod effects;
pub mod model;
pub mod name;
pub mod observable;
mod report;
pub mod screen;
pub mod show;
pub mod simulator;
pub mod stats;
pub mod study;
pub mod suite;
pub mod twin;

use anyhow::{Context, Result, bail};
use simulator::Simulator;
use std::path::{Path, PathBuf};

/// What `bpm discrepancy run` was asked to do.
#[derive(Clone, Debug)]
pub struct RunArgs {
    pub study: PathBuf,
    pub data: Option<PathBuf>,
    pub out: PathBuf,
    pub threads: Option<usize>,
    /// Simulation cache (default OUT/cache); studies and twins sharing it never run a
    /// simulation twice.
    pub cache: Option<PathBuf>,
    pub progress: bool,
}

/// The simulator a study asks for.
pub fn simulator<'a>(study: &'a study::Study, cache: &Path, scratch: &Path, threads: Option<usize>) -> Result<Box<dyn Simulator + 'a>> {
    Ok(match study.simulator.kind {
        study::SimulatorKind::Dem => Box::new(simulator::Dem::new(study, cache, scratch, threads.unwrap_or(study.parallel))?),
        study::SimulatorKind::ClosedForm => Box::new(closed_form::ClosedForm::new(study)?),
    })
}

/// Rounds of levels added where a candidate's fit lies beyond its simulated levels.
const ADAPT_ROUNDS: usize = 2;

/// Runs the whole workflow; writes OUT/summary.json last (its presence means it finished).
pub fn run(args: &RunArgs) -> Result<serde_json::Value> {
    let start = std::time::Instant::now();
    let study = study::load(&args.study).map_err(|e| anyhow::anyhow!("{e}"))?;
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let _ = std::fs::remove_file(out.join("summary.json"));
    let cache = args.cache.clone().unwrap_or_else(|| out.join("cache"));
    let sim = simulator(&study, &cache, &out.join("runs"), args.threads)?;
    let say = |m: String| {
        if args.progress {
            eprintln!("{m}");
        }
    };
    let measured = args.data.clone().unwrap_or_else(|| study.measured.clone());
    let defaults = sim.defaults(&study)?;
    let all = data::read(&measured, &study, &defaults)?;
    let (fit, held) = data::split(&study, &all)?;
    // The design, checked against the budget before anything runs.
    let mut plan = design::Plan::new(&study, sim.as_ref(), &fit);
    let jobs = plan.jobs(&study);
    let distinct = distinct_jobs(sim.as_ref(), &jobs)?;
    let held_points = data::points(&held).len();
    let show_sims = show::planned_simulations(&plan, held_points, study.design.refits, study.design.heldout_runs, 2);
    if distinct + show_sims > study.budget {
        bail!(
            "{}: key `study.budget`: this study needs {} simulations ({distinct} for the design: {} fit points × ({} base runs + {} replicates + {} effect runs); up to {show_sims} to refit and re-simulate the held-out conditions), more than the budget of {}",
            study.file.display(),
            distinct + show_sims,
            plan.points.len(),
            plan.base_xi.len(),
            plan.replicates.len() - 1,
            plan.levels.iter().map(|l| l.1.len()).sum::<usize>() * plan.jitter.len(),
            study.budget
        );
    }
    let cached_before = jobs.iter().filter(|j| sim.cached(j)).count();
    say(format!("design: {} simulations ({} cached), {} fit points, {} held-out points", jobs.len(), cached_before, plan.points.len(), held_points));
    let recs = sim.run_progress(&jobs, args.progress, "design")?;
    let mut done: std::collections::HashMap<String, simulator::Record> = std::collections::HashMap::new();
    for (j, r) in jobs.iter().zip(recs) {
        done.insert(sim.job_key(j)?, r);
    }
    // Analyse; where a candidate's fit lies far beyond its simulated levels, simulate it
    // there and analyse again (at most twice), within the budget.
    let mut round = 0;
    let (records, s, scr, det, naming) = loop {
        let records = design::Records::sort(&plan, plan.jobs(&study).iter().map(|j| Ok(done[&sim.job_key(j)?].clone())).collect::<Result<Vec<_>>>()?);
        // The base design must run; an effect level that fails leaves that effect out there.
        if let Some(e) = records.base.iter().chain(&records.reps).flatten().find_map(|r| r.error.clone()) {
            bail!("a base design simulation failed: {e}");
        }
        let models = design::surrogates(&study, &plan, &records, &fit)?;
        let s = model::Surrogate::new(&study, fit.clone(), models);
        let base_fit = s.fit(&model::Spec::base(), &s.used);
        let failed = design::failed_effects(&study, &plan, &records);
        let scr = screen::screen(&s, &base_fit.x, &failed);
        let det = detect::detect(&s, base_fit, &scr, &study.rules, study.seed, &failed);
        say(format!("detection: {} (χ² = {:.2} on {} dof)", if det.fired { "fired" } else { "nothing fired" }, det.chi2, det.dof));
        let survivors: Vec<usize> = scr.iter().enumerate().filter(|(_, x)| x.survivor).map(|(k, _)| k).collect();
        let mut naming = if det.fired {
            name::name(&s, &survivors, study.seed)
        } else {
            name::Naming {
                verdict: "none".into(),
                effects: vec![],
                models: vec![],
                inclusion: vec![],
                next_test: None,
                reasons: vec![format!("no detection test fired ({})", det.correction)],
                chosen: None,
            }
        };
        let extra = if round < ADAPT_ROUNDS { design::levels_to_add(&study, &plan, &naming.models) } else { vec![] };
        if extra.is_empty() {
            break (records, s, scr, det, naming);
        }
        let mut wider = plan.clone();
        wider.add_levels(&extra);
        let new_jobs: Vec<simulator::Job> = wider.jobs(&study).into_iter().filter(|j| sim.job_key(j).is_ok_and(|k| !done.contains_key(&k))).collect();
        let needed = done.len() + distinct_jobs(sim.as_ref(), &new_jobs)? + show_sims;
        let what = design::describe_levels(&study, &extra);
        if needed > study.budget {
            naming.reasons.push(format!("signatures extrapolated beyond their levels ({what}): a level there needs {needed} simulations in all, more than the budget of {}", study.budget));
            break (records, s, scr, det, naming);
        }
        say(format!("levels added where the fits lie beyond the design: {what} ({} simulations)", new_jobs.len()));
        for (j, r) in new_jobs.iter().zip(sim.run_progress(&new_jobs, args.progress, "levels")?) {
            done.insert(sim.job_key(j)?, r);
        }
        plan = wider;
        round += 1;
    };
    design::write_csv(out, &study, &plan, &records)?;
    say(format!("verdict: {} {:?}", naming.verdict, naming.effects));
    let chosen = naming.chosen.as_ref().map(|spec| {
        let m = naming.models.iter().find(|m| &m.spec == spec).expect("chosen model was ranked");
        (spec, m.fit.as_ref().expect("fitted").x.clone())
    });
    let shown = show::show(&s, sim.as_ref(), &plan, &det.fit.x, chosen.as_ref().map(|(sp, x)| (*sp, x.as_slice())), &held)?;
    let (run, cached) = sim.counts();
    let summary = report::write(
        out,
        &report::Inputs {
            study: &study,
            measured: &measured,
            s: &s,
            plan: &plan,
            det: &det,
            screen: &scr,
            naming: &naming,
            shown: &shown,
            simulations: (run, cached),
            crusher_windows: sim.crusher_windows(),
            wall_time_s: start.elapsed().as_secs_f64(),
        },
    )?;
    Ok(summary)
}

/// Distinct simulations among jobs (several jobs may be the same run).
pub fn distinct_jobs(sim: &dyn Simulator, jobs: &[simulator::Job]) -> Result<usize> {
    let mut keys: Vec<String> = jobs.iter().map(|j| sim.job_key(j)).collect::<Result<_>>()?;
    keys.sort();
    keys.dedup();
    Ok(keys.len())
}
