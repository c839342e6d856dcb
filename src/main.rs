//! The `bpm` command-line tool.

use anyhow::{Context, Result};
use bpm::{bench, config, runner};
use clap::{Parser, Subcommand};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "bpm", version, about = "Bonded-particle-model DEM for rock breakage research", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (TOML). Without SCENARIO, runs the main job: the reduced B90 cone crusher
    /// (scenarios/b90-quick.toml).
    ///
    /// Writes OUT/summary.json (only when the run completes), timeseries.csv, walls.csv,
    /// particles.csv, vtk/*.vtu with particles.pvd and walls.pvd for ParaView, and
    /// checkpoint.json at the scenario's checkpoint interval (kept at the end, for --resume --until).
    Run {
        scenario: Option<PathBuf>,
        /// Output folder (default: runs/<simulation.name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results are identical for any count.
        #[arg(long)]
        threads: Option<usize>,
        /// Continue from OUT/checkpoint.json.
        #[arg(long)]
        resume: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Stop with an error right after this step, as if killed (for testing resume).
        #[arg(long, hide = true)]
        halt_at_step: Option<u64>,
        /// End time in seconds, in place of the scenario's simulation.duration. With --resume
        /// it extends a run (a finished one too: `bpm run` keeps the end state's checkpoint
        /// where the scenario writes checkpoints) without editing its scenario.
        #[arg(long, value_name = "SECONDS")]
        until: Option<f64>,
    },
    /// Validate a scenario without running it.
    Check { scenario: PathBuf },
    /// Generate an irregular rock shape (convex hull of a perturbed ellipsoid) as STL (mm).
    Rock {
        /// Output STL file.
        out: PathBuf,
        /// Largest dimension, mm.
        #[arg(long)]
        size_mm: f64,
        /// Intermediate/largest and smallest/largest axis ratios.
        #[arg(long, num_args = 2, default_values_t = [0.8, 0.6])]
        aspect: Vec<f64>,
        /// Number of corners.
        #[arg(long, default_value_t = 40)]
        corners: usize,
        /// Relative radial perturbation of the corners, [0, 0.5).
        #[arg(long, default_value_t = 0.15)]
        roughness: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Write a cylindrical specimen (Brazilian disc, UCS cylinder) as STL (mm), axis along z.
    Specimen {
        out: PathBuf,
        #[arg(long)]
        diameter_mm: f64,
        #[arg(long)]
        height_mm: f64,
        #[arg(long, default_value_t = 48)]
        segments: usize,
    },
    /// Pack a closed STL shape with a bimodal sphere mix; writes packing.csv (x,y,z,radius in m,
    /// cluster), packing.vtu and summary.json. Reuses an identical earlier packing in OUT.
    Pack {
        stl: PathBuf,
        /// Length unit of the STL: mm or m.
        #[arg(long, default_value = "mm")]
        unit: String,
        /// Geometric scale of the shape before packing (e.g. to size a rock to a sieve class).
        #[arg(long, default_value_t = 1.0)]
        scale: f64,
        /// Large and small sphere radius, mm.
        #[arg(long)]
        radius_large_mm: f64,
        #[arg(long)]
        radius_small_mm: f64,
        /// Fraction of spheres (by number) that are large; or use --volume-fraction-large.
        #[arg(long, conflicts_with = "volume_fraction_large")]
        number_fraction_large: Option<f64>,
        #[arg(long)]
        volume_fraction_large: Option<f64>,
        /// Solid fraction aimed at when choosing the sphere count.
        #[arg(long, default_value_t = 0.6)]
        target_fraction: f64,
        /// Largest overlap left, as a fraction of the smaller radius.
        #[arg(long, default_value_t = 0.02)]
        overlap_tolerance: f64,
        /// Contact-radius factor used to report bonds per sphere (EDEM: 1.15).
        #[arg(long, default_value_t = 1.15)]
        contact_radius_factor: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output folder (default rocks/packed/<stl name>-<seed>).
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// Size distributions of a clustered sphere set (x,y,z,radius,cluster CSV, metres): exact
    /// from the clusters and image-based as in the lab (seed 004 §2.3), with the bias per class.
    ///
    /// Writes OUT/psd.csv, summary.json, psd.png, regions.csv, image_discharged.png and
    /// image_singulated.png.
    Psd {
        input: PathBuf,
        #[arg(long, value_enum, default_value = "both")]
        method: bpm::psd::cli::Method,
        /// Image rendering: the set as discharged, each cluster singulated, or both.
        #[arg(long, value_enum, default_value = "both")]
        mode: bpm::psd::cli::Mode,
        /// Output folder (default: psd/ next to INPUT).
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long, default_value_t = 20.0)]
        px_per_mm: f64,
        /// View direction x y z (the camera looks along it).
        #[arg(long, num_args = 3, default_values_t = [0.0, 0.0, -1.0], allow_negative_numbers = true)]
        direction: Vec<f64>,
        /// Solid density of the spheres, kg/m³.
        #[arg(long, default_value_t = 2650.0)]
        density: f64,
        /// Factor on the imaged ellipsoid volume (1 = solid).
        #[arg(long, default_value_t = 1.0)]
        packing_density: f64,
        /// Gaussian filter σ in pixels.
        #[arg(long, default_value_t = 1.0)]
        sigma_px: f32,
        /// Grey-level threshold 0–255 (default: Otsu).
        #[arg(long)]
        threshold: Option<u8>,
        /// Smallest resolved size, mm (seed 004: 0.5).
        #[arg(long, default_value_t = 0.5)]
        lower_cut_mm: f64,
        /// Added to each imaged minor axis, mm (seed 004 suggests about one fraction radius per side).
        #[arg(long, default_value_t = 0.0)]
        compensation_mm: f64,
        /// Discharged-mode field of view u_min v_min u_max v_max in the image plane, mm.
        #[arg(long, num_args = 4, allow_negative_numbers = true)]
        view_mm: Option<Vec<f64>>,
        /// Column with the cluster id: `cluster`, or `fragment` for a `bpm run` particles.csv
        /// (clusters of intact bonds at the end of the run).
        #[arg(long, default_value = "cluster")]
        cluster_column: String,
        /// Discharged mode: one image per time window of this many seconds (needs a `time`
        /// column, as a crusher's discharged_particles.csv has).
        #[arg(long)]
        frame_interval: Option<f64>,
        /// Sieve series base · ratio^k, mm (seed 004: √2 series through 1 mm).
        #[arg(long, default_value_t = 1.0)]
        sieve_base_mm: f64,
        #[arg(long, default_value_t = std::f64::consts::SQRT_2)]
        sieve_ratio: f64,
    },
    /// Calibrate bond micro-parameters on simulated Brazilian / UCS / triaxial tests (calibration/NAME.toml).
    ///
    /// Writes OUT/calibrated.toml, history.csv, objective.png, targets.png, curves_*.png,
    /// report.md and summary.json (last). Every simulation is cached in OUT/cache: rerunning an
    /// interrupted calibration redoes nothing that finished.
    Calibrate {
        file: PathBuf,
        /// Output folder (default: calibration/out/<calibration.name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// No progress messages.
        #[arg(long)]
        quiet: bool,
        /// Run the simulations on the ranks of an MPI job (`mpirun -n N bpm calibrate … --mpi`,
        /// a build with `--features mpi`): rank 0 drives, ranks 1…N−1 simulate into the shared
        /// cache; the same calibrated.toml as a local run.
        #[arg(long)]
        mpi: bool,
    },
    /// Strength envelope: run a triaxial scenario (one with a [triaxial] table) at each
    /// confining stress, then fit Mohr–Coulomb (c, φ) and Hoek–Brown (σci, mᵢ) to the peaks.
    /// Writes OUT/s3-…MPa/ (one run each; a finished run of the same scenario text is reused),
    /// envelope.csv, envelope.json and envelope.png.
    Envelope {
        scenario: PathBuf,
        /// Confining stresses σ3 in MPa, comma-separated (at least two; 0 is a UCS test).
        #[arg(long, value_delimiter = ',', required = true)]
        confining_mpa: Vec<f64>,
        /// Replicate specimens: packing CSVs, each replacing the scenario's first
        /// [[particles_csv]] file (comma-separated); the fits are reported per packing too.
        #[arg(long, value_delimiter = ',')]
        packings: Vec<PathBuf>,
        /// A laboratory Hoek–Brown curve to compare with: σci in MPa and mᵢ, e.g. 200,28.
        #[arg(long, value_delimiter = ',')]
        lab_hoek_brown: Option<Vec<f64>>,
        /// Output folder (default: runs/<simulation.name>-envelope).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Runs at once (default: all cores); each runs on --threads.
        #[arg(long)]
        parallel: Option<usize>,
        /// Worker threads per run (default 1). Results are identical for any count.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// No progress bars.
        #[arg(long)]
        quiet: bool,
    },
    /// A sweep over scenario keys (factorial, Latin hypercube or a list): every run cached by
    /// its scenario text in OUT/runs/ (a rerun or a killed study redoes nothing that finished),
    /// OUT/study.csv with the chosen summary figures, one PNG per figure and key.
    Study {
        file: PathBuf,
        /// Output folder (default: next to the study file, out/<study name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Write DIR/study.sbatch (DIR default OUT/slurm), a Slurm job array over the runs not
        /// yet finished (one task each, the same OUT/runs/ cache), instead of running them;
        /// `--collect` afterwards writes the table.
        #[arg(long, value_name = "DIR", num_args = 0..=1)]
        emit_slurm: Option<Option<PathBuf>>,
        /// Write the table of runs run elsewhere (a Slurm array): refused, naming them, while
        /// any run has not finished; simulates nothing.
        #[arg(long, conflicts_with_all = ["emit_slurm", "only_run"])]
        collect: bool,
        /// Run only the study's run K (what each Slurm array task does).
        #[arg(long)]
        only_run: Option<usize>,
        /// Stop with an error once this many runs were simulated, as if killed (tests).
        #[arg(long, hide = true)]
        halt_after_runs: Option<usize>,
        /// Run the study's runs on the ranks of an MPI job (`mpirun -n N bpm study … --mpi`, a
        /// build with `--features mpi`): rank 0 dispatches, ranks 1…N−1 run into OUT/runs/; the
        /// same study.csv as a local run.
        #[arg(long, conflicts_with_all = ["emit_slurm", "only_run", "halt_after_runs", "collect"])]
        mpi: bool,
    },
    /// Compare finished crusher runs side by side (BPM vs replacement models, or settings):
    /// writes OUT/compare.csv, compare.md, psd.png, power.png, spectrum.png, particles.png.
    Compare {
        runs: Vec<PathBuf>,
        /// Output folder (default: compare/).
        #[arg(long, default_value = "compare")]
        out: PathBuf,
        /// Measured data (a discrepancy study's CSV: observable, value, sd and condition
        /// columns) to set beside cone-crusher runs: each run's steady-window P80, mass flow,
        /// powers and specific energy against it (OUT/compare_measured.csv).
        #[arg(long)]
        measured: Option<PathBuf>,
        /// Only the measured rows at this condition, NAME=VALUE (e.g. eccentric_speed_hz=20).
        #[arg(long, requires = "measured")]
        at: Option<String>,
    },
    /// Compare simulation with measured data: locate the misfit, name the missing physical
    /// effect from a library (or say that none does), add it and show on held-out conditions
    /// that the gap shrank (../shared/DESIGN.md §4.10).
    #[command(subcommand)]
    Discrepancy(DiscrepancyCommand),
    /// Benchmarks; each stepping one prints `particle-steps/s: <number>` (`queries` prints spheres/s).
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Subcommand)]
enum DiscrepancyCommand {
    /// The workflow on a study: base fit, detection, screen, naming, refit and held-out check.
    /// Writes OUT/summary.json (last), report.md, effects.toml, residuals.csv, residuals_*.png;
    /// every simulation is cached (OUT/cache), so a rerun or another data file of the same
    /// conditions reuses them.
    Run {
        study: PathBuf,
        /// Measured data to use instead of the study's (same conditions, other values).
        #[arg(long)]
        data: Option<PathBuf>,
        /// Output folder (default: next to the study, out/<study name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Simulations at once (default: the study's `parallel`, else all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Simulation cache folder (default OUT/cache); share it between studies and twins.
        #[arg(long)]
        cache: Option<PathBuf>,
        #[arg(long)]
        quiet: bool,
        /// Run the simulations on the ranks of an MPI job (`mpirun -n N bpm discrepancy … --mpi`,
        /// a build with `--features mpi`): rank 0 runs the workflow, ranks 1…N−1 simulate into
        /// the shared cache.
        #[arg(long)]
        mpi: bool,
    },
    /// Data with hidden effects: writes OUT/measured.csv (the study's rows, new values) and
    /// OUT/truth.json (the hidden effects, their library equivalents, the noise-free truth).
    Twin {
        study: PathBuf,
        /// EFFECT=VALUE[,VALUE…] hidden in the truth, in the effect's twin form (repeatable).
        #[arg(long)]
        hide: Vec<String>,
        /// NAME=FACTOR: multiply the truth's base parameter (a base shift; repeatable).
        #[arg(long)]
        shift: Vec<String>,
        /// Seed of the lab-like noise.
        #[arg(long)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        cache: Option<PathBuf>,
        #[arg(long)]
        threads: Option<usize>,
        #[arg(long)]
        quiet: bool,
        /// Run the simulations on the ranks of an MPI job (`mpirun -n N bpm discrepancy … --mpi`,
        /// a build with `--features mpi`): rank 0 runs the workflow, ranks 1…N−1 simulate into
        /// the shared cache.
        #[arg(long)]
        mpi: bool,
    },
    /// Many twins, each run and scored against its truth: OUT/suite.csv, report.md,
    /// summary.json.
    Suite {
        suite: PathBuf,
        /// Output folder (default: next to the suite file, out/).
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        threads: Option<usize>,
        #[arg(long)]
        quiet: bool,
        /// Run the simulations on the ranks of an MPI job (`mpirun -n N bpm discrepancy … --mpi`,
        /// a build with `--features mpi`): rank 0 runs the workflow, ranks 1…N−1 simulate into
        /// the shared cache.
        #[arg(long)]
        mpi: bool,
    },
    /// The effect library: parameters, units, bounds, what each touches, its paper.
    Effects,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Settled bed of r = 1 mm spheres in a 60 mm × 60 mm box (Hertz–Mindlin, Δt = 1e-5 s);
    /// the same bed as shared/peers/liggghts-bench.in.
    Granular {
        #[arg(long, default_value_t = 20_000)]
        particles: usize,
        #[arg(long, default_value_t = 2_000)]
        steps: u64,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Use this bed (particle CSV, x,y,z,radius in m) instead of settling one.
        #[arg(long)]
        input: Option<PathBuf>,
        /// Save the settled bed as a particle CSV (to feed other codes).
        #[arg(long)]
        save_bed: Option<PathBuf>,
        /// Untimed steps before timing.
        #[arg(long, default_value_t = 300)]
        relax: u64,
        /// Print one JSON row (rate, threads, N, contacts, memory, phases, commit) instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Bonded block (r = 1 mm, table 1 bonds) compressed between platens while bonds break.
    Bonded {
        #[arg(long, default_value_t = 8_000)]
        particles: usize,
        #[arg(long, default_value_t = 2_000)]
        steps: u64,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Bond model (`parallel`, `flat_joint`: 1 × 3 elements), the same k̄n, k̄s, σc and c.
        #[arg(long, default_value = bpm::bond::DEFAULT_MODEL, value_parser = clap::builder::PossibleValuesParser::new(bpm::bond::MODEL_NAMES.iter().copied()))]
        model: String,
        /// Print one JSON row instead of text.
        #[arg(long)]
        json: bool,
    },
    /// The static pair query of bond creation and the packer (spheres within factor·(rᵢ + rⱼ))
    /// on a sphere set, by the cell grid and by the k-d tree (kiddo): best of --repeat each.
    Queries {
        /// Sphere set (particle CSV, x,y,z,radius in m), e.g. a saved granular bed.
        #[arg(long)]
        input: PathBuf,
        /// Contact-radius factor (bond creation's rule).
        #[arg(long, default_value_t = 1.15)]
        factor: f64,
        /// Instead of --factor: pairs within rᵢ + rⱼ + SKIN (m), the dynamic neighbour list's
        /// query (e.g. a bed with a few choke balls in it).
        #[arg(long)]
        skin: Option<f64>,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
    /// A crusher scenario (default: scenarios/b90-batch.toml, the main job's batch form)
    /// timed with a loaded chamber.
    Crusher {
        scenario: Option<PathBuf>,
        /// Simulated seconds before timing, to fill the chamber.
        #[arg(long, default_value_t = 0.08)]
        warmup: f64,
        /// Start from a checkpoint of a run of the same scenario (e.g. runs/b90-20hz/checkpoint.json)
        /// instead of t = 0; --warmup then counts from there (0 to time the checkpoint's chamber).
        #[arg(long)]
        from: Option<PathBuf>,
        #[arg(long, default_value_t = 20_000)]
        steps: u64,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Print one JSON row instead of text.
        #[arg(long)]
        json: bool,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = dispatch(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// For a command given `--mpi`: starts MPI; `Some` on the process that drives (rank 0, or
/// every process without `--mpi`), `None` on a rank that has served its jobs and is done.
fn mpi_session(mpi: bool, what: &str) -> Result<Option<Option<bpm::cluster::Session>>> {
    if !mpi {
        return Ok(Some(None));
    }
    Ok(match bpm::cluster::start(what)? {
        bpm::cluster::Role::Driver(s) => Some(Some(s)),
        bpm::cluster::Role::Served => None,
    })
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run { scenario, out, threads, resume, quiet, halt_at_step, until } => {
            let loaded = match &scenario {
                Some(p) => config::load(p)?,
                None => config::load(&config::main_job_path())?,
            };
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&loaded.scenario.simulation.name));
            let opts = runner::RunOptions { out: out.clone(), threads, resume, progress: !quiet && std::io::stderr().is_terminal(), halt_at_step, until, keep_final_checkpoint: true };
            let s = runner::run(&loaded, &opts)?;
            println!("run complete: {}", out.display());
            println!("  simulated {:.4} s in {} steps of {:.3e} s; {} particles", s.simulated_time, s.steps, s.time_step, s.particles);
            println!("  wall time {:.2} s, particle-steps/s: {:.4e}, threads {}", s.wall_time_s, s.particle_steps_per_s, s.threads);
            println!("  energy balance residual {:.3e} J (relative {:.2e})", s.energy.residual, s.energy.relative_residual);
            let feed = |k: &str| s.machine.get("crusher").and_then(|c| c.get(k)).and_then(|v| v.as_u64()).unwrap_or(0);
            if feed("feed_checks_starved") > 0 {
                println!(
                    "  note: {} of the {} feed checks wanted rocks and found no place for one in the hopper zone (crusher.feed.continuous: the zone is too narrow for the rocks — raise level_height to where the liners' gap passes them, or deepen zone_depth — or still full of falling rocks)",
                    feed("feed_checks_starved"),
                    feed("feed_checks")
                );
            }
            println!("  open {}/particles.pvd in ParaView", out.display());
        }
        Command::Calibrate { file, out, quiet, mpi } => {
            let Some(_session) = mpi_session(mpi, "bpm calibrate")? else { return Ok(()) };
            let cal = bpm::calibrate::load(&file)?;
            let out = out.unwrap_or_else(|| file.parent().unwrap_or(std::path::Path::new(".")).join("out").join(&cal.name));
            let o = bpm::calibrate::run(&cal, &out, !quiet)?;
            println!("calibration {}: χ² = {:.4} at evaluation {} ({})", cal.name, o.best.objective, o.best.index, o.best.stage);
            for t in &cal.targets {
                let s = o.best.props[&t.property];
                println!("  {}: {:.6e} ± {:.2e} (target {:.6e} ± {:.2e}, {} replicate(s))", t.property.name(), s.mean, s.sd, t.value, t.uncertainty, s.n);
            }
            for (p, v) in cal.parameters.iter().zip(&o.best.params) {
                println!("  {} = {:.6e}", p.name, v);
            }
            println!("  {} parameter sets, {} simulations run{}, {} from the cache, {:.1} s", o.evaluations, o.simulations_run, bpm::cluster::on_ranks(), o.simulations_cached, o.wall_time_s);
            println!("  wrote {}/calibrated.toml and report.md", out.display());
        }
        Command::Envelope { scenario, confining_mpa, packings, lab_hoek_brown, out, parallel, threads, quiet } => {
            let name = config::load(&scenario)?.scenario.simulation.name;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{name}-envelope")));
            let lab = match lab_hoek_brown.as_deref() {
                None => None,
                Some(&[sci, mi]) if sci > 0.0 && mi > 0.0 => Some(bpm::lab::envelope::HoekBrown { sigma_ci_pa: sci * 1e6, m_i: mi, r_squared: f64::NAN }),
                Some(v) => anyhow::bail!("--lab-hoek-brown: give σci in MPa and mᵢ, both positive (got {v:?})"),
            };
            let parallel = parallel.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
            let plan = bpm::lab::envelope::Plan { scenario, confining: confining_mpa.iter().map(|s| s * 1e6).collect(), packings, lab, parallel };
            let env = bpm::lab::envelope::run(&plan, &out, Some(threads.max(1)), !quiet)?;
            print!("{}", bpm::lab::envelope::report(&env));
            println!("wrote {}/envelope.csv, envelope.json, envelope.png", out.display());
        }
        Command::Study { file, out, quiet, emit_slurm, collect, only_run, halt_after_runs, mpi } => {
            let Some(_session) = mpi_session(mpi, "bpm study")? else { return Ok(()) };
            let study = bpm::study::load(&file)?;
            let out = out.unwrap_or_else(|| file.parent().unwrap_or(std::path::Path::new(".")).join("out").join(&study.name));
            if let Some(dir) = emit_slurm {
                let n = bpm::study::emit_slurm(&study, &out, dir.as_deref())?;
                if n == 0 {
                    println!("study {}: every run has finished; `bpm study --collect` writes the table", study.name);
                    return Ok(());
                }
                let script = dir.unwrap_or_else(|| out.join("slurm")).join("study.sbatch");
                println!("study {}: {n} of {} runs to do; wrote {} (sbatch it, then `bpm study --collect` for the table)", study.name, study.runs.len(), script.display());
                return Ok(());
            }
            if let Some(k) = only_run {
                return bpm::study::run_one(&study, &out, k).map(|_| ());
            }
            let o = if collect { bpm::study::collect(&study, &out)? } else { bpm::study::run(&study, &out, !quiet && std::io::stderr().is_terminal(), halt_after_runs)? };
            println!(
                "study {}: {} runs ({} simulated now{}, {} from earlier runs); wrote {}/study.csv and one PNG per figure and key",
                study.name,
                study.runs.len(),
                o.ran,
                bpm::cluster::on_ranks(),
                o.reused,
                out.display()
            );
        }
        Command::Compare { runs, out, measured, at } => {
            let condition = match &at {
                Some(a) => {
                    let (k, v) = a.split_once('=').with_context(|| format!("--at {a}: expected NAME=VALUE, e.g. eccentric_speed_hz=20"))?;
                    Some((k.trim().to_string(), v.trim().parse::<f64>().with_context(|| format!("--at {a}: {v:?} is not a number"))?))
                }
                None => None,
            };
            let m = measured.as_deref().map(|file| bpm::compare::Measured { file, condition });
            bpm::compare::run(&runs, &out, m.as_ref())?
        }
        Command::Discrepancy(cmd) => discrepancy(cmd)?,
        Command::Check { scenario } => {
            let loaded = config::load(&scenario)?;
            let built = config::build(&loaded)?;
            println!(
                "{}: valid; {} particles at t = 0, {} walls, time step {:.3e} s (critical {:.3e} s)",
                scenario.display(),
                built.scene.particles.len(),
                built.scene.walls.len(),
                built.scene.settings.dt,
                built.critical_time_step
            );
            if let Some(report) = built.machine.as_ref().and_then(|m| m.check_report()) {
                println!("{report}");
            }
        }
        Command::Rock { out, size_mm, aspect, corners, roughness, seed } => {
            let spec = bpm::geometry::rock::RockSpec { size: size_mm * 1e-3, aspect: [aspect[0], aspect[1]], corners, roughness, seed };
            let mesh = spec.generate()?;
            mesh.validate_closed(&out)?;
            mesh.write_stl(&out, 1e-3)?;
            let (lo, hi) = mesh.bounds();
            let e = (hi - lo) * 1e3;
            println!("{}: {} triangles, extents {:.2} × {:.2} × {:.2} mm, volume {:.2} mm³", out.display(), mesh.triangles.len(), e.x, e.y, e.z, mesh.volume() * 1e9);
        }
        Command::Specimen { out, diameter_mm, height_mm, segments } => {
            if !(diameter_mm > 0.0 && height_mm > 0.0) {
                anyhow::bail!("--diameter-mm and --height-mm must be positive (got {diameter_mm}, {height_mm})");
            }
            let mesh = bpm::geometry::TriMesh::cylinder(0.5 * diameter_mm * 1e-3, height_mm * 1e-3, segments);
            mesh.validate_closed(&out)?;
            mesh.write_stl(&out, 1e-3)?;
            println!("{}: cylinder Ø {diameter_mm} mm × {height_mm} mm, {} triangles", out.display(), mesh.triangles.len());
        }
        Command::Pack {
            stl,
            unit,
            scale,
            radius_large_mm,
            radius_small_mm,
            number_fraction_large,
            volume_fraction_large,
            target_fraction,
            overlap_tolerance,
            contact_radius_factor,
            seed,
            out,
            threads,
        } => {
            let opts = bpm::packing::cli::PackOptions {
                stl,
                unit,
                scale,
                radius_large_mm,
                radius_small_mm,
                number_fraction_large,
                volume_fraction_large,
                target_fraction,
                overlap_tolerance,
                contact_radius_factor,
                seed,
                out,
            };
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
            let report = pool.install(|| bpm::packing::cli::run(&opts))?;
            println!("{report}");
        }
        Command::Bench(BenchCommand::Granular { particles, steps, threads, input, save_bed, relax, json }) => {
            let r = bench::granular(&bench::GranularOptions { particles, steps, threads, input, save_bed, relax })?;
            let particle_steps = r.particles as f64 * r.steps as f64;
            if json {
                let row = bench::JsonRow::new("granular", r.particles, r.steps, r.threads, r.seconds, particle_steps, r.contacts_per_particle, r.peak_memory_bytes, r.scene_heap_bytes, &r.phases);
                println!("{}", serde_json::to_string(&row)?);
                return Ok(());
            }
            println!("bench granular: {} particles, {} steps, {} thread(s)", r.particles, r.steps, r.threads);
            if r.settle_steps > 0 {
                println!("settled bed in {} steps", r.settle_steps);
            }
            println!("time: {:.3} s", r.seconds);
            println!("particle-steps/s: {:.4e}", r.particle_steps_per_s);
            println!("contacts per particle (2·pairs/N): {:.3}", r.contacts_per_particle);
            println!("wall contacts: {}", r.wall_contacts);
            println!("neighbour-list builds: {}", r.neighbour_builds);
            println!("scene heap: {:.1} MB ({:.0} B/particle)", r.scene_heap_bytes as f64 / 1e6, r.scene_heap_bytes as f64 / r.particles as f64);
            if let Some(m) = r.peak_memory_bytes {
                println!("peak memory: {:.1} MB ({:.0} B/particle)", m as f64 / 1e6, m as f64 / r.particles as f64);
            }
            print!("{}", bench::phase_table(&r.phases, particle_steps, r.seconds));
        }
        Command::Bench(BenchCommand::Bonded { particles, steps, threads, json, model }) => {
            let r = bench::bonded(&bench::BondedOptions { particles, steps, threads, model: model.clone() })?;
            let particle_steps = r.particles as f64 * r.steps as f64;
            if json {
                let row = bench::JsonRow::new("bonded", r.particles, r.steps, threads, r.seconds, particle_steps, r.contacts_per_particle, r.peak_memory_bytes, r.scene_heap_bytes, &r.phases);
                println!("{}", serde_json::to_string(&row)?);
                return Ok(());
            }
            println!("bench bonded: {} particles, {} bonds, {} steps, {} thread(s)", r.particles, r.bonds, r.steps, threads);
            println!("time: {:.3} s", r.seconds);
            println!("particle-steps/s: {:.4e}", r.particle_steps_per_s);
            println!(
                "bond-steps/s: {:.4e} ({model}; bond pass {:.1} ns per bond-step)",
                r.bonds as f64 * r.steps as f64 / r.seconds,
                r.phases.get(bpm::scene::profile::Phase::Bonds) * 1e9 / (r.bonds as f64 * r.steps as f64)
            );
            println!("bonds broken while timing: {}", r.broken);
            println!("scene heap: {:.1} MB ({:.0} B/particle)", r.scene_heap_bytes as f64 / 1e6, r.scene_heap_bytes as f64 / r.particles as f64);
            if let Some(m) = r.peak_memory_bytes {
                println!("peak memory: {:.1} MB ({:.0} B/particle)", m as f64 / 1e6, m as f64 / r.particles as f64);
            }
            print!("{}", bench::phase_table(&r.phases, particle_steps, r.seconds));
        }
        Command::Psd {
            input,
            method,
            mode,
            out,
            px_per_mm,
            direction,
            density,
            packing_density,
            sigma_px,
            threshold,
            lower_cut_mm,
            compensation_mm,
            view_mm,
            cluster_column,
            frame_interval,
            sieve_base_mm,
            sieve_ratio,
        } => {
            let out = out.unwrap_or_else(|| input.parent().map(|p| p.join("psd")).unwrap_or_else(|| PathBuf::from("psd")));
            let opts = bpm::psd::cli::PsdOptions {
                input,
                method,
                mode,
                out: out.clone(),
                px_per_mm,
                direction: [direction[0], direction[1], direction[2]],
                density,
                packing_density,
                sigma_px,
                threshold,
                lower_cut_mm,
                compensation_mm,
                view_mm: view_mm.map(|v| [v[0], v[1], v[2], v[3]]),
                cluster_column,
                frame_interval,
                sieve_base_mm,
                sieve_ratio,
            };
            let s = bpm::psd::cli::run(&opts)?;
            println!("{}: {} clusters, {} spheres, {:.4e} kg → {}", s.input, s.clusters, s.spheres, s.exact_mass_kg, out.display());
            for (name, m) in &s.methods {
                let f = |x: Option<f64>| x.map_or("below/above the sieves".to_string(), |v| format!("{v:.3} mm"));
                println!("  {name:<17} {:>6} particles  P50 {}  P80 {}", m.particles, f(m.p50_mm), f(m.p80_mm));
            }
        }
        Command::Bench(BenchCommand::Queries { input, factor, skin, threads, repeat }) => {
            let r = bench::queries(&bench::QueriesOptions { input: input.clone(), factor, skin, threads, repeat })?;
            let rule = skin.map_or(format!("factor {factor}"), |s| format!("skin {s} m"));
            println!("bench queries: {} ({} spheres, {rule}, {threads} thread(s), best of {repeat}): {} pairs", input.display(), r.spheres, r.pairs);
            println!("cell grid:  {:.4} s ({:.4e} spheres/s)", r.grid_seconds, r.spheres as f64 / r.grid_seconds);
            println!("k-d tree:   {:.4} s ({:.4e} spheres/s), {:.2} × the grid's time", r.tree_seconds, r.spheres as f64 / r.tree_seconds, r.tree_seconds / r.grid_seconds);
            println!("same pairs in the same order: {}", r.identical);
            if !r.identical {
                anyhow::bail!("the grid and the tree disagree");
            }
        }
        Command::Bench(BenchCommand::Crusher { scenario, warmup, from, steps, threads, json }) => {
            let scenario = scenario.unwrap_or_else(config::crusher_bench_path);
            let r = bench::crusher(&bench::CrusherOptions { scenario: scenario.clone(), warmup, from, steps, threads })?;
            if json {
                let row = bench::JsonRow::new("crusher", r.particles, steps, threads, r.seconds, r.particle_steps, r.contacts_per_particle, r.peak_memory_bytes, r.scene_heap_bytes, &r.phases);
                println!("{}", serde_json::to_string(&row)?);
                return Ok(());
            }
            println!(
                "bench crusher: {} at t = {:.4} s: {} particles, {} intact bonds, {} mantle contacts, {} wall contacts",
                scenario.display(),
                r.start_time,
                r.particles,
                r.bonds,
                r.mantle_contacts,
                r.wall_contacts
            );
            println!(
                "{steps} steps of {:.3e} s in {:.3} s ({} thread(s)): {:.1} steps/s, {:.1} s wall per simulated s",
                r.time_step,
                r.seconds,
                threads,
                r.steps_per_s,
                1.0 / (r.steps_per_s * r.time_step)
            );
            println!("particle-steps/s: {:.4e}", r.particle_steps_per_s);
            if let Some(m) = r.peak_memory_bytes {
                println!("peak memory: {:.1} MB", m as f64 / 1e6);
            }
            println!("neighbour builds: {} in {steps} steps (skin {:.3e} m)", r.neighbour_builds, r.skin);
            print!("{}", bench::phase_table(&r.phases, r.particle_steps, r.seconds));
        }
    }
    Ok(())
}

fn discrepancy(cmd: DiscrepancyCommand) -> Result<()> {
    use bpm::discrepancy as d;
    let progress = |quiet: bool| !quiet && std::io::stderr().is_terminal();
    match cmd {
        DiscrepancyCommand::Run { study, data, out, threads, cache, quiet, mpi } => {
            let Some(_session) = mpi_session(mpi, "bpm discrepancy run")? else { return Ok(()) };
            let out = match out {
                Some(o) => o,
                None => {
                    let s = d::study::load(&study)?;
                    study.parent().unwrap_or(std::path::Path::new(".")).join("out").join(&s.name)
                }
            };
            let s = d::run(&d::RunArgs { study, data, out: out.clone(), threads, cache, progress: progress(quiet) })?;
            println!("verdict: {} {}", s["verdict"].as_str().unwrap_or(""), s["effects"]);
            println!("  {}", s["sentence"].as_str().unwrap_or(""));
            let h = &s["heldout"];
            println!("  held-out misfit before {} after {} shrink {}", h["misfit_before"], h["misfit_after"], h["shrink"]);
            println!("  simulations: {} run, {} cached; {:.1} s", s["simulations"]["run"], s["simulations"]["cached"], s["wall_time_s"].as_f64().unwrap_or(0.0));
            println!("  wrote {}/summary.json, report.md, effects.toml", out.display());
        }
        DiscrepancyCommand::Twin { study, hide, shift, seed, out, cache, threads, quiet, mpi } => {
            let Some(_session) = mpi_session(mpi, "bpm discrepancy twin")? else { return Ok(()) };
            let t = d::twin::twin(&d::twin::TwinArgs { study, hide, shift, seed, out: out.clone(), cache, threads, progress: progress(quiet) })?;
            println!("twin: {} data, hidden {}", t["data"].as_array().map_or(0, |a| a.len()), t["hidden"]);
            println!("  wrote {}/measured.csv and truth.json", out.display());
        }
        DiscrepancyCommand::Suite { suite, out, threads, quiet, mpi } => {
            let Some(_session) = mpi_session(mpi, "bpm discrepancy suite")? else { return Ok(()) };
            let out = out.unwrap_or_else(|| suite.parent().unwrap_or(std::path::Path::new(".")).join("out"));
            let s = d::suite::run(&suite, &out, threads, !quiet)?;
            println!(
                "suite {}: correct names {}/{}, controls {}/{} (false names {}), shrink ≥ 80 % {}/{}, parameters within 15 % {}/{}, {:.0} s",
                s["suite"].as_str().unwrap_or(""),
                s["correct_names"]["correct"],
                s["correct_names"]["of"],
                s["controls"]["correct"],
                s["controls"]["of"],
                s["controls"]["false_names"],
                s["shrink_at_least_80_percent"]["count"],
                s["shrink_at_least_80_percent"]["of"],
                s["parameters_within_15_percent"]["count"],
                s["parameters_within_15_percent"]["of"],
                s["wall_time_s"].as_f64().unwrap_or(0.0)
            );
            println!("  wrote {}/report.md, suite.csv, summary.json", out.display());
        }
        DiscrepancyCommand::Effects => print!("{}", d::effects::describe()),
    }
    Ok(())
}
