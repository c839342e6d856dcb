//! The `bpm` command-line tool.

use anyhow::Result;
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
    /// Run a scenario (TOML). Without SCENARIO, runs the built-in default (a settling box).
    ///
    /// Writes OUT/summary.json (only when the run completes), timeseries.csv, walls.csv,
    /// particles.csv, vtk/*.vtu with particles.pvd and walls.pvd for ParaView, and
    /// checkpoint.json at the scenario's checkpoint interval.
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
    },
    /// Validate a scenario without running it.
    Check { scenario: PathBuf },
    /// Benchmarks; each prints `particle-steps/s: <number>`.
    #[command(subcommand)]
    Bench(BenchCommand),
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
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = dispatch(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run { scenario, out, threads, resume, quiet, halt_at_step } => {
            let loaded = match &scenario {
                Some(p) => config::load(p)?,
                None => config::parse(config::DEFAULT_SCENARIO, std::path::Path::new("scenarios/default.toml (built in)"))?,
            };
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&loaded.scenario.simulation.name));
            let opts = runner::RunOptions { out: out.clone(), threads, resume, progress: !quiet && std::io::stderr().is_terminal(), halt_at_step };
            let s = runner::run(&loaded, &opts)?;
            println!("run complete: {}", out.display());
            println!("  simulated {:.4} s in {} steps of {:.3e} s; {} particles", s.simulated_time, s.steps, s.time_step, s.particles);
            println!("  wall time {:.2} s, particle-steps/s: {:.4e}, threads {}", s.wall_time_s, s.particle_steps_per_s, s.threads);
            println!("  energy balance residual {:.3e} J (relative {:.2e})", s.energy.residual, s.energy.relative_residual);
            println!("  open {}/particles.pvd in ParaView", out.display());
        }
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
        }
        Command::Bench(BenchCommand::Granular { particles, steps, threads, input, save_bed, relax }) => {
            let r = bench::granular(&bench::GranularOptions { particles, steps, threads, input, save_bed, relax })?;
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
        }
    }
    Ok(())
}
