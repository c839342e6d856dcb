//! `bpm run`: drives a scenario to its end with time series, VTK frames, checkpoints and a
//! summary. A run that does not finish leaves no summary.json (and an `INCOMPLETE` marker), so
//! a half-written result never looks complete; it can resume from its last checkpoint.

use crate::config::{self, Built, InletRunner, LoadedScenario};
use crate::machine::{Control, Machine};
use crate::output::{self, particle_csv, timeseries::SeriesWriter, vtk};
use crate::scene::{EnergyReport, Scene, SceneState};
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out: PathBuf,
    pub threads: Option<usize>,
    pub resume: bool,
    pub progress: bool,
    /// Stop with an error right after this step, as if killed (tests of resume).
    pub halt_at_step: Option<u64>,
    /// End time, s, in place of `simulation.duration` (`bpm run --until`): a resumed run goes on
    /// past the scenario's duration without changing its text (the checkpoint's key).
    pub until: Option<f64>,
    /// Keep a checkpoint of the end state (`bpm run`, where the scenario writes checkpoints), so
    /// that `--resume --until` can extend a finished run. The drivers of many runs
    /// (calibration, studies, the discrepancy workflow) leave it off to spare the disk.
    pub keep_final_checkpoint: bool,
}

impl RunOptions {
    /// A run into `out` with the default options (no resume, no progress bar).
    pub fn new(out: PathBuf) -> RunOptions {
        RunOptions { out, threads: None, resume: false, progress: false, halt_at_step: None, until: None, keep_final_checkpoint: false }
    }

    /// Whether this run of `s` writes and keeps its end state's checkpoint.
    fn keeps_end_checkpoint(&self, s: &config::Scenario) -> bool {
        self.keep_final_checkpoint && s.output.checkpoint_interval.is_some()
    }
}

#[derive(Serialize, Deserialize)]
struct Checkpoint {
    bpm_version: String,
    scenario_hash: u64,
    state: SceneState,
    inlets: InletRunner,
    timeseries_rows: usize,
    walls_rows: usize,
    #[serde(default)]
    failure_rows: usize,
    vtk_frames: Vec<(f64, String)>,
    wall_frames: Vec<(f64, String)>,
    #[serde(default)]
    bond_frames: Vec<(f64, String)>,
    /// The machine's state and its time-series rows.
    #[serde(default)]
    machine: Option<serde_json::Value>,
    #[serde(default)]
    machine_rows: usize,
    /// Replacement breakage state (strengths, damage, events).
    #[serde(default)]
    breakage: Option<serde_json::Value>,
}

#[derive(Serialize)]
pub struct WallSummary {
    pub name: String,
    pub force: [f64; 3],
    pub torque: [f64; 3],
    pub power: f64,
    pub work: f64,
    pub contacts: usize,
}

#[derive(Serialize)]
pub struct Summary {
    pub status: &'static str,
    pub bpm_version: &'static str,
    pub scenario_file: String,
    pub scenario: config::Scenario,
    pub seed: u64,
    pub threads: usize,
    pub time_step: f64,
    pub critical_time_step: f64,
    pub steps: u64,
    pub simulated_time: f64,
    pub particles: usize,
    pub particle_contacts: usize,
    pub wall_contacts: usize,
    pub inlet_pending: usize,
    pub neighbour_list_builds: u64,
    pub wall_time_s: f64,
    pub particle_steps_per_s: f64,
    pub resumed_from_step: Option<u64>,
    pub peak_memory_bytes: Option<u64>,
    pub energy: EnergyReport,
    pub walls: Vec<WallSummary>,
    pub bonds: BondSummary,
    /// The machine's section, under its name (`crusher`, …).
    #[serde(flatten)]
    pub machine: std::collections::BTreeMap<String, serde_json::Value>,
    /// Why the run ended before `simulation.duration` (a machine's stop condition), if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stopped_early: Option<String>,
    /// The end time given by `--until`, s, where it replaced `simulation.duration`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub until: Option<f64>,
}

#[derive(Serialize, Default)]
pub struct BondSummary {
    /// Bonds created over the run (at t = 0 and with fed rocks), discharged ones included.
    pub created: usize,
    /// Intact bonds in the scene at the end (a discharged fragment's are gone with it).
    pub intact: usize,
    pub failed_tension: usize,
    pub failed_shear: usize,
    /// Strain energy released by failures, J.
    pub released_energy: f64,
    /// Clusters of intact bonds among the bonded spheres (a lone sphere counts as one).
    pub clusters: usize,
    /// Energy dissipated by bond dashpots (families with `damping_ratio` > 0), J.
    pub damping_energy: f64,
    /// Median filtered strain rate of the failed bonds, 1/s (only with a `rate_strength` law).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure_strain_rate_median: Option<f64>,
}

/// `strain_rate`: the bond's filtered strain rate at failure, 1/s (families with a rate law;
/// 0 for the others).
/// `element`: the flat-joint element that failed (empty for a parallel bond).
const FAILURE_HEADER: [&str; 13] = ["time", "bond", "particle_i", "particle_j", "x", "y", "z", "mode", "energy", "sigma_max", "tau_max", "strain_rate", "element"];
const TS_HEADER: [&str; 15] = [
    "time",
    "particles",
    "particle_contacts",
    "wall_contacts",
    "kinetic_translational",
    "kinetic_rotational",
    "gravitational",
    "elastic",
    "dissipated",
    "wall_work",
    "inserted",
    "energy_residual",
    "relative_residual",
    "max_speed",
    "intact_bonds",
];
const WALL_HEADER: [&str; 11] = ["time", "wall", "fx", "fy", "fz", "tx", "ty", "tz", "power", "work", "contacts"];

fn steps_for(interval: Option<f64>, dt: f64) -> Option<u64> {
    interval.map(|i| ((i / dt).round() as u64).max(1))
}

/// Runs a loaded scenario with its own rayon pool.
pub fn run(loaded: &LoadedScenario, opts: &RunOptions) -> Result<Summary> {
    let threads = opts.threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    pool.install(|| run_in_pool(loaded, opts, threads))
}

fn run_in_pool(loaded: &LoadedScenario, opts: &RunOptions, threads: usize) -> Result<Summary> {
    // Everything that can fail on bad input fails here, before any output exists.
    let Built { mut scene, mut inlets, critical_time_step, mut machine, mut breakage } = config::build(loaded)?;
    let out = &opts.out;
    let hash = output::fnv1a(&loaded.text);
    let ck_path = out.join("checkpoint.json");
    let mut resumed_from = None;
    let mut ck: Option<Checkpoint> = None;
    if let Some(u) = opts.until
        && !(u.is_finite() && u > 0.0)
    {
        bail!("--until {u}: the end time must be a positive number of seconds");
    }
    if opts.resume {
        let c = read_checkpoint(&ck_path, loaded, "--resume")?;
        let end = opts.until.unwrap_or(loaded.scenario.simulation.duration);
        if end < c.state.time + 0.5 * scene.settings.dt {
            bail!(
                "{}: the checkpoint is at t = {:.6e} s, not before the end time {end:.6e} s ({}): nothing to run; give a later --until to go on",
                ck_path.display(),
                c.state.time,
                if opts.until.is_some() { "--until" } else { "simulation.duration" }
            );
        }
        ck = Some(c);
    }
    std::fs::create_dir_all(out.join("vtk")).with_context(|| format!("cannot create output folder {}", out.display()))?;
    let _ = std::fs::remove_file(out.join("summary.json"));
    let _ = std::fs::remove_file(out.join("FAILED.txt"));
    if !opts.resume {
        // A fresh run into a used folder: an older run's checkpoint (finished runs keep theirs)
        // must not be resumed against this run's files.
        let _ = std::fs::remove_file(&ck_path);
    }
    output::write_atomic(&out.join("INCOMPLETE"), b"This run has not finished: summary.json is written only when it completes.\n")?;
    std::fs::write(out.join("scenario.toml"), &loaded.text)?;

    let ctx = DriveCtx { loaded, opts, threads, critical_time_step, hash };
    let result = drive(&mut scene, &mut inlets, &mut machine, &mut breakage, &ctx, ck, &mut resumed_from);
    match result {
        Ok(summary) => {
            let json = serde_json::to_string_pretty(&summary)?;
            output::write_atomic(&out.join("summary.json"), json.as_bytes())?;
            let _ = std::fs::remove_file(out.join("INCOMPLETE"));
            // The end state's checkpoint stays (for --resume --until); a run that a machine's
            // end condition stopped has none, and its last periodic one would only replay to
            // the same stop.
            let kept = opts.keeps_end_checkpoint(&loaded.scenario) && summary.stopped_early.is_none();
            if !kept {
                let _ = std::fs::remove_file(&ck_path);
            }
            Ok(summary)
        }
        Err(e) => {
            let _ = std::fs::write(out.join("FAILED.txt"), format!("{e:#}\n"));
            Err(e)
        }
    }
}

/// Reads a run's checkpoint and checks that it was written for this scenario text; `what`
/// names the option that asked for it in the errors.
fn read_checkpoint(path: &Path, loaded: &LoadedScenario, what: &str) -> Result<Checkpoint> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{what}: cannot read {}", path.display()))?;
    let c: Checkpoint = serde_json::from_str(&text).with_context(|| format!("{}: not a valid checkpoint", path.display()))?;
    if c.scenario_hash != output::fnv1a(&loaded.text) {
        bail!("{}: written for a different scenario text than {}; refusing to resume", path.display(), loaded.file.display());
    }
    Ok(c)
}

/// What a checkpoint puts back into a freshly built scenario: the scene's state, the inlets,
/// the machine's and the replacement breakage's states.
type Saved = (SceneState, InletRunner, Option<serde_json::Value>, Option<serde_json::Value>);

/// Puts a checkpoint's state back: machine, breakage, scene and inlets, in that order.
fn put_back(saved: Saved, scene: &mut Scene, inlets: &mut InletRunner, machine: &mut Option<Box<dyn Machine>>, breakage: &mut Option<crate::breakage::replace::Replacement>) -> Result<()> {
    let (state, saved_inlets, machine_state, breakage_state) = saved;
    // The head spin must be back before the walls take their pose.
    if let (Some(m), Some(st)) = (machine.as_mut(), machine_state) {
        m.restore(st).context("checkpoint: machine state")?;
    }
    if let (Some(b), Some(st)) = (breakage.as_mut(), breakage_state) {
        b.state = serde_json::from_value(st).context("checkpoint: breakage state")?;
    }
    scene.restore_state(state)?;
    if let Some(m) = machine.as_ref() {
        m.sync(scene);
    }
    *inlets = saved_inlets;
    Ok(())
}

/// A scenario built and put in the state of a run's checkpoint (`bpm bench crusher --from`):
/// what `bpm run --resume` would continue from.
pub fn built_from_checkpoint(loaded: &LoadedScenario, checkpoint: &Path) -> Result<Built> {
    let mut built = config::build(loaded)?;
    let c = read_checkpoint(checkpoint, loaded, "--from")?;
    put_back((c.state, c.inlets, c.machine, c.breakage), &mut built.scene, &mut built.inlets, &mut built.machine, &mut built.breakage)?;
    Ok(built)
}

struct DriveCtx<'a> {
    loaded: &'a LoadedScenario,
    opts: &'a RunOptions,
    threads: usize,
    critical_time_step: f64,
    hash: u64,
}

/// The time-series writers of a run.
struct Writers {
    ts: SeriesWriter,
    wl: SeriesWriter,
    fl: SeriesWriter,
    cr: Option<SeriesWriter>,
}

impl Writers {
    fn flush(&mut self) -> Result<()> {
        self.ts.flush()?;
        self.wl.flush()?;
        self.fl.flush()?;
        if let Some(c) = &mut self.cr {
            c.flush()?;
        }
        Ok(())
    }
}

fn drive(
    scene: &mut Scene,
    inlets: &mut InletRunner,
    machine: &mut Option<Box<dyn Machine>>,
    breakage: &mut Option<crate::breakage::replace::Replacement>,
    ctx: &DriveCtx,
    ck: Option<Checkpoint>,
    resumed_from: &mut Option<u64>,
) -> Result<Summary> {
    let DriveCtx { loaded, opts, threads, critical_time_step, hash } = *ctx;
    let s = &loaded.scenario;
    let out = &opts.out;
    let dt = scene.settings.dt;
    let end_time = opts.until.unwrap_or(s.simulation.duration);
    let total_steps = (end_time / dt).round().max(1.0) as u64;
    // Without an output interval, a hundred rows over the scenario's duration (not over an
    // --until end, so that an extended run keeps a straight run's rows).
    let duration_steps = (s.simulation.duration / dt).round().max(1.0) as u64;
    let ts_every = steps_for(s.output.interval, dt).unwrap_or((duration_steps / 100).max(1));
    let vtk_every = steps_for(s.output.vtk_interval, dt);
    let ck_every = steps_for(s.output.checkpoint_interval, dt);
    let keep_end = opts.keeps_end_checkpoint(s);
    let plane_size = plane_display_size(scene);

    let (mut wr, mut frames);
    if let Some(c) = ck {
        put_back((c.state, c.inlets, c.machine, c.breakage), scene, inlets, machine, breakage)?;
        wr = Writers {
            ts: SeriesWriter::resume(&out.join("timeseries.csv"), c.timeseries_rows)?,
            wl: SeriesWriter::resume(&out.join("walls.csv"), c.walls_rows)?,
            fl: SeriesWriter::resume(&out.join("bond_failures.csv"), c.failure_rows)?,
            cr: match machine.as_ref() {
                Some(m) => Some(SeriesWriter::resume(&out.join(format!("{}.csv", m.name())), c.machine_rows)?),
                None => None,
            },
        };
        frames = Frames { particles: c.vtk_frames, walls: c.wall_frames, bonds: c.bond_frames };
        *resumed_from = Some(scene.steps);
    } else {
        inlets.apply(scene);
        scene.prepare();
        wr = Writers {
            ts: SeriesWriter::create(&out.join("timeseries.csv"), &TS_HEADER)?,
            wl: SeriesWriter::create(&out.join("walls.csv"), &WALL_HEADER)?,
            fl: SeriesWriter::create(&out.join("bond_failures.csv"), &FAILURE_HEADER)?,
            cr: match machine.as_ref() {
                Some(m) => Some(SeriesWriter::create(&out.join(format!("{}.csv", m.name())), &m.header())?),
                None => None,
            },
        };
        frames = Frames::default();
        record(scene, machine, &mut wr)?;
        if vtk_every.is_some() {
            snapshot(scene, out, plane_size, &mut frames)?;
        }
    }

    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(total_steps);
        b.set_style(indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps  ETA {eta}  {msg}").unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()));
        b.set_position(scene.steps);
        b
    } else {
        indicatif::ProgressBar::hidden()
    };

    let mut particle_steps: f64 = 0.0;
    let mut stopped_early = None;
    let t0 = Instant::now();
    while scene.steps < total_steps {
        scene.step();
        // Replacement first: it reads this step's contact results, which a machine's
        // discharge (a particle removal) would make stale.
        if let Some(b) = breakage.as_mut() {
            b.after_step(scene);
        }
        let mut stop = false;
        if let Some(m) = machine.as_mut() {
            stop = m.after_step(scene) == Control::Stop;
        }
        inlets.apply(scene);
        particle_steps += scene.particles.len() as f64;
        let k = scene.steps;
        // The end state's checkpoint holds what a periodic one at this step would: where the
        // end is off the output interval, it is written before the end's extra row (whose
        // rates are taken from the row before, so a run resumed past it would differ).
        // A blown-up end state is not kept: the record below reports it.
        let end_off_grid = keep_end && !stop && k == total_steps && !k.is_multiple_of(ts_every) && scene.find_non_finite().is_none();
        let on_vtk_grid = vtk_every.is_some_and(|v| k.is_multiple_of(v));
        if end_off_grid {
            if on_vtk_grid {
                snapshot(scene, out, plane_size, &mut frames)?;
            }
            write_failures(scene, machine, &mut wr.fl)?;
            wr.flush()?;
            write_checkpoint(out, hash, scene, inlets, machine, breakage, &wr, &frames)?;
        }
        if k.is_multiple_of(ts_every) || k == total_steps || stop {
            if let Some(i) = scene.find_non_finite() {
                bail!(
                    "numerical blow-up at t = {:.6e} s (step {k}): particle id {} has a non-finite position or velocity; reduce {}",
                    scene.time,
                    scene.particles.id[i],
                    if loaded.scenario.simulation.time_step.is_some() { "simulation.time_step (the scenario sets it)" } else { "simulation.time_step_safety" }
                );
            }
            record(scene, machine, &mut wr)?;
            bar.set_message(format!("t = {:.4} s, {} particles", scene.time, scene.particles.len()));
        }
        if on_vtk_grid && !end_off_grid {
            snapshot(scene, out, plane_size, &mut frames)?;
        }
        if stop {
            stopped_early = Some(format!("the {} machine's end condition at t = {:.6e} s (step {k})", machine.as_ref().map_or("", |m| m.name()), scene.time));
            break;
        }
        let periodic = ck_every.is_some_and(|c| k.is_multiple_of(c)) && k < total_steps;
        if periodic || (keep_end && k == total_steps && !end_off_grid) {
            write_failures(scene, machine, &mut wr.fl)?;
            wr.flush()?;
            write_checkpoint(out, hash, scene, inlets, machine, breakage, &wr, &frames)?;
        }
        if opts.halt_at_step == Some(k) {
            write_failures(scene, machine, &mut wr.fl)?;
            wr.flush()?;
            bail!("halted at step {k} on request (--halt-at-step)");
        }
        if k.is_multiple_of(64) {
            bar.set_position(k);
        }
    }
    bar.finish_and_clear();
    let wall_time = t0.elapsed().as_secs_f64();
    write_failures(scene, machine, &mut wr.fl)?;
    wr.flush()?;
    let mut machine_summary = std::collections::BTreeMap::new();
    if let Some(m) = machine.as_ref() {
        machine_summary.insert(m.name().to_string(), m.finish(scene, out)?);
    }
    if let Some(b) = breakage.as_ref() {
        b.write_events(&out.join("breakage.csv"))?;
        b.write_plot(&out.join("breakage.png"))?;
        let names: Vec<String> = scene.interactions.materials.iter().map(|m| m.name.clone()).collect();
        machine_summary.insert("breakage".into(), serde_json::to_value(b.summary(&names))?);
    }
    if vtk_every.is_none_or(|v| !scene.steps.is_multiple_of(v)) {
        snapshot(scene, out, plane_size, &mut frames)?;
    }
    let fragments = (!scene.bonds.is_empty()).then(|| crate::clusters::labels(scene.particles.len(), &scene.bonds));
    particle_csv::write(&out.join("particles.csv"), &scene.particles, fragments.as_deref())?;
    scene.collisions.write_csv(&out.join("collision_spectrum.csv"))?;
    if !scene.bonds.is_empty() {
        write_clusters(scene, &out.join("clusters.csv"))?;
    }

    let walls = scene
        .walls
        .iter()
        .map(|w| WallSummary { name: w.name.clone(), force: w.load.force.into(), torque: w.load.torque.into(), power: w.load.power, work: w.work, contacts: w.load.contacts })
        .collect();
    let bonds = bond_summary(scene, &out.join("bond_failures.csv"))?;
    Ok(Summary {
        status: "complete",
        bpm_version: env!("CARGO_PKG_VERSION"),
        scenario_file: loaded.file.display().to_string(),
        scenario: s.clone(),
        seed: s.simulation.seed,
        threads,
        time_step: dt,
        critical_time_step,
        steps: scene.steps,
        simulated_time: scene.time,
        particles: scene.particles.len(),
        particle_contacts: scene.particle_contacts,
        wall_contacts: scene.wall_contact_count(),
        inlet_pending: inlets.pending(),
        neighbour_list_builds: scene.pairs.total_builds,
        wall_time_s: wall_time,
        particle_steps_per_s: if wall_time > 0.0 { particle_steps / wall_time } else { 0.0 },
        resumed_from_step: *resumed_from,
        peak_memory_bytes: output::peak_memory_bytes(),
        energy: scene.energy_report(),
        walls,
        bonds,
        machine: machine_summary,
        stopped_early,
        until: opts.until,
    })
}

/// Writes `out/checkpoint.json`: everything `--resume` needs to go on bit for bit (the series
/// files are cut back to the rows counted here).
#[allow(clippy::too_many_arguments)]
fn write_checkpoint(
    out: &Path,
    hash: u64,
    scene: &Scene,
    inlets: &InletRunner,
    machine: &Option<Box<dyn Machine>>,
    breakage: &Option<crate::breakage::replace::Replacement>,
    wr: &Writers,
    frames: &Frames,
) -> Result<()> {
    let c = Checkpoint {
        bpm_version: env!("CARGO_PKG_VERSION").into(),
        scenario_hash: hash,
        state: scene.save_state(),
        inlets: inlets.clone(),
        timeseries_rows: wr.ts.rows,
        walls_rows: wr.wl.rows,
        failure_rows: wr.fl.rows,
        machine: machine.as_ref().map(|m| m.save()),
        machine_rows: wr.cr.as_ref().map_or(0, |c| c.rows),
        breakage: breakage.as_ref().map(|b| serde_json::to_value(&b.state).expect("state serialises")),
        vtk_frames: frames.particles.clone(),
        wall_frames: frames.walls.clone(),
        bond_frames: frames.bonds.clone(),
    };
    output::write_atomic(&out.join("checkpoint.json"), serde_json::to_string(&c)?.as_bytes())?;
    Ok(())
}

fn plane_display_size(scene: &Scene) -> f64 {
    let p = &scene.particles;
    if p.is_empty() {
        return 0.1;
    }
    let (mut lo, mut hi) = (p.pos[0], p.pos[0]);
    for x in &p.pos {
        lo = lo.inf(x);
        hi = hi.sup(x);
    }
    ((hi - lo).max() * 1.5).max(10.0 * p.max_radius())
}

fn record(scene: &mut Scene, machine: &mut Option<Box<dyn Machine>>, wr: &mut Writers) -> Result<()> {
    let Writers { ts, wl, fl, cr } = wr;
    write_failures(scene, machine, fl)?;
    if let (Some(m), Some(w)) = (machine.as_mut(), cr.as_mut()) {
        w.row(&m.row(scene))?;
    }
    let e = scene.energy_report();
    let vmax = scene.particles.vel.iter().map(|v| v.norm()).fold(0.0, f64::max);
    ts.row(&[
        scene.time,
        scene.particles.len() as f64,
        scene.particle_contacts as f64,
        scene.wall_contact_count() as f64,
        e.kinetic_translational,
        e.kinetic_rotational,
        e.gravitational,
        e.elastic,
        e.dissipated,
        e.wall_work,
        e.inserted,
        e.residual,
        e.relative_residual,
        vmax,
        scene.bonds.intact_count() as f64,
    ])?;
    for (k, w) in scene.walls.iter().enumerate() {
        let l = &w.load;
        wl.row(&[scene.time, k as f64, l.force.x, l.force.y, l.force.z, l.torque.x, l.torque.y, l.torque.z, l.power, w.work, l.contacts as f64])?;
    }
    Ok(())
}

/// Appends the bond failures recorded since the last call to bond_failures.csv.
fn write_failures(scene: &mut Scene, machine: &mut Option<Box<dyn Machine>>, fl: &mut SeriesWriter) -> Result<()> {
    let failures = scene.take_failures();
    if let Some(m) = machine.as_mut() {
        m.observe_failures(&failures);
    }
    for f in failures {
        let mode = match f.mode {
            crate::bond::FailureMode::Tension => "tension",
            crate::bond::FailureMode::Shear => "shear",
        };
        fl.row_text(&[
            f.time.to_string(),
            f.bond.to_string(),
            f.particle_i.to_string(),
            f.particle_j.to_string(),
            f.position.x.to_string(),
            f.position.y.to_string(),
            f.position.z.to_string(),
            mode.to_string(),
            f.energy.to_string(),
            f.sigma_max.to_string(),
            f.tau_max.to_string(),
            f.strain_rate.to_string(),
            f.element.map_or(String::new(), |e| e.to_string()),
        ])?;
    }
    Ok(())
}

/// Final clusters of intact bonds: `cluster,fractions,mass,cx,cy,cz,extent_1,extent_2,extent_3`
/// (SI; extents along the principal axes, largest first).
fn write_clusters(scene: &Scene, path: &Path) -> Result<()> {
    let mut w = csv::Writer::from_path(path)?;
    w.write_record(["cluster", "fractions", "mass", "cx", "cy", "cz", "extent_1", "extent_2", "extent_3"])?;
    for (k, c) in crate::clusters::clusters(&scene.particles, &scene.bonds).iter().enumerate() {
        let e = c.extents;
        w.write_record(&[
            k.to_string(),
            c.fractions().to_string(),
            c.mass.to_string(),
            c.centroid.x.to_string(),
            c.centroid.y.to_string(),
            c.centroid.z.to_string(),
            e[0].to_string(),
            e[1].to_string(),
            e[2].to_string(),
        ])?;
    }
    w.flush()?;
    Ok(())
}

fn bond_summary(scene: &Scene, failures_csv: &Path) -> Result<BondSummary> {
    let b = &scene.bonds;
    if b.is_empty() && b.discharged == 0 {
        return Ok(BondSummary::default());
    }
    let mut bonded = vec![false; scene.particles.len()];
    for k in 0..b.len() {
        bonded[b.i[k] as usize] = true;
        bonded[b.j[k] as usize] = true;
    }
    let labels = crate::clusters::labels(scene.particles.len(), b);
    let clusters: std::collections::HashSet<usize> = labels.iter().zip(&bonded).filter(|(_, on)| **on).map(|(l, _)| *l).collect();
    Ok(BondSummary {
        created: b.len() + b.discharged,
        intact: b.intact_count(),
        failed_tension: scene.failure_counts.0,
        failed_shear: scene.failure_counts.1,
        released_energy: scene.energy.released_bond_failure,
        clusters: clusters.len(),
        damping_energy: scene.energy.dissipated_bond_damping,
        failure_strain_rate_median: if b.laws.iter().any(|l| l.rate.is_some()) { median_failure_rate(failures_csv)? } else { None },
    })
}

/// Median strain rate of the failures in bond_failures.csv (complete after a resume too).
fn median_failure_rate(path: &Path) -> Result<Option<f64>> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let col = FAILURE_HEADER.iter().position(|h| *h == "strain_rate").expect("strain_rate column");
    let mut rates: Vec<f64> = Vec::new();
    for rec in r.records() {
        if let Some(v) = rec?.get(col).and_then(|x| x.parse::<f64>().ok()) {
            rates.push(v);
        }
    }
    rates.sort_by(f64::total_cmp);
    Ok((!rates.is_empty()).then(|| rates[rates.len() / 2]))
}

#[derive(Default)]
struct Frames {
    particles: Vec<(f64, String)>,
    walls: Vec<(f64, String)>,
    bonds: Vec<(f64, String)>,
}

fn snapshot(scene: &Scene, out: &Path, plane_size: f64, frames: &mut Frames) -> Result<()> {
    let idx = frames.particles.len();
    let pname = format!("vtk/particles_{idx:05}.vtu");
    vtk::write(&out.join(&pname), &vtk::particles_vtu(&scene.particles, &scene.applied_loads))?;
    frames.particles.push((scene.time, pname));
    vtk::write(&out.join("particles.pvd"), &vtk::pvd(&frames.particles))?;
    if !scene.walls.is_empty() {
        let wname = format!("vtk/walls_{idx:05}.vtu");
        vtk::write(&out.join(&wname), &vtk::walls_vtu(&scene.walls, plane_size))?;
        frames.walls.push((scene.time, wname));
        vtk::write(&out.join("walls.pvd"), &vtk::pvd(&frames.walls))?;
    }
    if !scene.bonds.is_empty() {
        let bname = format!("vtk/bonds_{idx:05}.vtu");
        vtk::write(&out.join(&bname), &vtk::bonds_vtu(&scene.particles, &scene.bonds))?;
        frames.bonds.push((scene.time, bname));
        vtk::write(&out.join("bonds.pvd"), &vtk::pvd(&frames.bonds))?;
    }
    Ok(())
}

/// Whether `dir` holds a finished run (summary.json, written last) of exactly this scenario
/// text: what `bpm study` and `bpm envelope` read instead of running again.
pub fn finished(dir: &Path, text: &str) -> bool {
    let summary = std::fs::read_to_string(dir.join("summary.json"));
    // A run ended by `--until` is not the scenario's run.
    let scenario_end = summary.is_ok_and(|j| serde_json::from_str::<serde_json::Value>(&j).is_ok_and(|v| v.get("until").is_none_or(|u| u.is_null())));
    scenario_end && std::fs::read_to_string(dir.join("scenario.toml")).is_ok_and(|t| t == text)
}

/// Runs `f(k)` for every k in 0..n on `parallel` plain threads, each taking the next k when it
/// is free, and returns the results in k order. Plain threads rather than a rayon pool: every
/// simulation builds its own pool, and a rayon worker blocked in another pool's `install` runs
/// further tasks of its own pool meanwhile, so a pool of N would have more than N simulations
/// going at once (`bpm calibrate` did, before).
pub fn on_workers<T: Send>(n: usize, parallel: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done: std::sync::Mutex<Vec<(usize, T)>> = std::sync::Mutex::new(Vec::with_capacity(n));
    std::thread::scope(|scope| {
        for _ in 0..parallel.max(1).min(n) {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    if k >= n {
                        break;
                    }
                    let r = f(k);
                    done.lock().unwrap().push((k, r));
                }
            });
        }
    });
    let mut done = done.into_inner().unwrap();
    done.sort_by_key(|d| d.0);
    done.into_iter().map(|d| d.1).collect()
}

#[cfg(test)]
mod tests {
    /// At most `parallel` jobs at once, even when each job installs work on a rayon pool of its
    /// own (which a rayon pool of workers would not guarantee); results in job order.
    #[test]
    fn on_workers_runs_at_most_parallel_jobs_at_once() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let (now, most) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let out = super::on_workers(8, 2, |k| {
            let running = now.fetch_add(1, Ordering::SeqCst) + 1;
            most.fetch_max(running, Ordering::SeqCst);
            let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
            pool.install(|| std::thread::sleep(std::time::Duration::from_millis(20)));
            now.fetch_sub(1, Ordering::SeqCst);
            k * k
        });
        assert_eq!(out, (0..8).map(|k| k * k).collect::<Vec<_>>());
        assert_eq!(most.load(Ordering::SeqCst), 2);
    }
}
