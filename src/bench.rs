//! `bpm bench granular`: times a settled dense bed, the same problem as the LIGGGHTS input in
//! `shared/peers/liggghts-bench.in`: spheres r = 1 mm, ρ = 2650 kg/m³, E = 5e7 Pa, ν = 0.25,
//! e = 0.5, μ = 0.5, Hertz–Mindlin with tangential history, Δt = 1e-5 s, gravity, in a
//! 60 mm × 60 mm box (floor and four side planes).

use crate::contact::ContactModel;
use crate::material::{InteractionTable, Material};
use crate::math::Vec3;
use crate::output::{self, particle_csv};
use crate::particles::{NO_CLUSTER, Particles};
use crate::scene::{PHASES, PhaseTimes, Scene, Settings};
use crate::walls::{Motion, Wall};
use anyhow::{Result, bail};
use rand::{RngExt, SeedableRng};
use std::path::PathBuf;
use std::time::Instant;

pub const BED_RADIUS: f64 = 1e-3;
pub const BED_SIDE: f64 = 0.06;
pub const BED_DT: f64 = 1e-5;

#[derive(Clone, Debug)]
pub struct GranularOptions {
    pub particles: usize,
    pub steps: u64,
    pub threads: usize,
    pub input: Option<PathBuf>,
    pub save_bed: Option<PathBuf>,
    /// Untimed steps before timing (as the LIGGGHTS input's `nrelax`).
    pub relax: u64,
}

pub struct BenchReport {
    pub particles: usize,
    pub steps: u64,
    pub threads: usize,
    pub seconds: f64,
    pub particle_steps_per_s: f64,
    pub contacts_per_particle: f64,
    pub wall_contacts: usize,
    pub neighbour_builds: u64,
    pub peak_memory_bytes: Option<u64>,
    pub scene_heap_bytes: usize,
    pub settle_steps: u64,
    pub phases: PhaseTimes,
}

fn bed_table() -> InteractionTable {
    let m = Material { name: "bed".into(), density: 2650.0, youngs_modulus: 5e7, poisson_ratio: 0.25 };
    let mut t = InteractionTable::new(vec![m.clone()]);
    t.set(0, 0, ContactModel::hertz_mindlin(&m, &m, 0.5, 0.5, 0.0));
    t
}

fn bed_walls() -> Vec<Wall> {
    let l = BED_SIDE;
    vec![
        Wall::plane("floor", Vec3::zeros(), Vec3::z(), 0, Motion::Fixed),
        Wall::plane("x0", Vec3::zeros(), Vec3::x(), 0, Motion::Fixed),
        Wall::plane("x1", Vec3::new(l, 0.0, 0.0), -Vec3::x(), 0, Motion::Fixed),
        Wall::plane("y0", Vec3::zeros(), Vec3::y(), 0, Motion::Fixed),
        Wall::plane("y1", Vec3::new(0.0, l, 0.0), -Vec3::y(), 0, Motion::Fixed),
    ]
}

fn bed_scene(particles: Particles, local_damping: f64) -> Result<Scene> {
    let settings = Settings { dt: BED_DT, gravity: Vec3::new(0.0, 0.0, -9.81), local_damping, skin: 2e-4 };
    Ok(Scene::new(particles, bed_walls(), bed_table(), settings)?)
}

/// Loose lattice of N spheres above the floor, slightly jittered (seeded).
fn lattice(n: usize) -> Particles {
    let spacing = 2.05 * BED_RADIUS;
    let per_row = ((BED_SIDE - 2.0 * BED_RADIUS) / spacing).floor() as usize + 1;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(2026);
    let mut p = Particles::default();
    for k in 0..n {
        let (ix, iy, iz) = (k % per_row, (k / per_row) % per_row, k / (per_row * per_row));
        let jitter = 0.02 * BED_RADIUS;
        let pos = Vec3::new(
            BED_RADIUS * 1.01 + ix as f64 * spacing + rng.random_range(-jitter..jitter),
            BED_RADIUS * 1.01 + iy as f64 * spacing + rng.random_range(-jitter..jitter),
            BED_RADIUS * 1.01 + iz as f64 * spacing,
        );
        p.push(pos, Vec3::zeros(), BED_RADIUS, 2650.0, 0, NO_CLUSTER);
    }
    p
}

/// Settles the lattice under gravity (local damping speeds it up) until the fastest sphere
/// moves slower than 5 mm/s.
fn settle(n: usize) -> Result<(Particles, u64)> {
    let mut scene = bed_scene(lattice(n), 0.3)?;
    let mut steps = 0;
    loop {
        scene.run_steps(500);
        steps += 500;
        let vmax = scene.particles.vel.iter().map(|v| v.norm()).fold(0.0, f64::max);
        if vmax < 5e-3 && steps >= 5000 {
            break;
        }
        if steps >= 200_000 {
            bail!("bed did not settle in {steps} steps (max speed {vmax} m/s)");
        }
    }
    let mut p = scene.particles.clone();
    for k in 0..p.len() {
        p.vel[k] = Vec3::zeros();
        p.omega[k] = Vec3::zeros();
    }
    Ok((p, steps))
}

pub fn granular(opts: &GranularOptions) -> Result<BenchReport> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(opts.threads).build()?;
    pool.install(|| {
        let (particles, settle_steps) = match &opts.input {
            Some(path) => {
                let mut p = Particles::default();
                for s in particle_csv::read(path)? {
                    p.push(s.pos, s.vel, s.radius, 2650.0, 0, NO_CLUSTER);
                }
                (p, 0)
            }
            None => settle(opts.particles)?,
        };
        if let Some(path) = &opts.save_bed {
            particle_csv::write(path, &particles, None)?;
        }
        let n = particles.len();
        let mut scene = bed_scene(particles, 0.0)?;
        scene.run_steps(opts.relax);
        let builds0 = scene.pairs.total_builds;
        scene.profile = Some(PhaseTimes::default());
        let t0 = Instant::now();
        scene.run_steps(opts.steps);
        let seconds = t0.elapsed().as_secs_f64();
        Ok(BenchReport {
            phases: scene.profile.clone().unwrap_or_default(),
            particles: n,
            steps: opts.steps,
            threads: opts.threads,
            seconds,
            particle_steps_per_s: n as f64 * opts.steps as f64 / seconds,
            contacts_per_particle: 2.0 * scene.particle_contacts as f64 / n as f64,
            wall_contacts: scene.wall_contact_count(),
            neighbour_builds: scene.pairs.total_builds - builds0,
            peak_memory_bytes: output::peak_memory_bytes(),
            scene_heap_bytes: scene.heap_bytes(),
            settle_steps,
        })
    })
}

#[derive(Clone, Debug)]
pub struct BondedOptions {
    pub particles: usize,
    pub steps: u64,
    pub threads: usize,
    /// The bond model (`bond::MODEL_NAMES`) at its default parameters (flat joints: 1 × 3
    /// elements), the same stiffnesses and strengths.
    pub model: String,
}

pub struct BondedReport {
    pub particles: usize,
    pub bonds: usize,
    pub broken: usize,
    pub steps: u64,
    pub seconds: f64,
    pub particle_steps_per_s: f64,
    pub peak_memory_bytes: Option<u64>,
    pub contacts_per_particle: f64,
    pub scene_heap_bytes: usize,
    pub phases: PhaseTimes,
}

/// `bpm bench bonded`: a jittered cubic block of bonded spheres (r = 1 mm, seed 003/004 table 1
/// bond parameters, λ̄ = 1) compressed between a fixed floor and a platen moving down at
/// 1 m/s, so that bonds load and break while timing.
pub fn bonded(opts: &BondedOptions) -> Result<BondedReport> {
    use crate::bond::{BondParams, BondRadius, BondRule, StrengthScatter};
    let pool = rayon::ThreadPoolBuilder::new().num_threads(opts.threads).build()?;
    pool.install(|| {
        let r = 1e-3;
        let side = (opts.particles as f64).cbrt().ceil() as usize;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut p = Particles::default();
        'fill: for iz in 0..side {
            for iy in 0..side {
                for ix in 0..side {
                    if p.len() == opts.particles {
                        break 'fill;
                    }
                    let x = Vec3::new(ix as f64, iy as f64, iz as f64) * (2.0 * r)
                        + Vec3::repeat(r)
                        + Vec3::new(rng.random_range(-1e-5..1e-5), rng.random_range(-1e-5..1e-5), rng.random_range(-1e-5..1e-5));
                    p.push(x, Vec3::zeros(), r, 2650.0, 0, 0);
                }
            }
        }
        let n = p.len();
        let params = BondParams { normal_stiffness: 1.67e12, shear_stiffness: 6.70e11, tensile_strength: 36e6, shear_strength: 24e6 };
        let model = crate::bond::ModelLaw::named(&opts.model).ok_or_else(|| anyhow::anyhow!("--model: unknown bond model {:?} (allowed: {})", opts.model, crate::bond::MODEL_NAMES.join(", ")))?;
        let law = crate::bond::BondLaw { model, ..Default::default() };
        let family = crate::bond::BondFamily { rule: BondRule::ContactRadius(1.05), radius: BondRadius::Multiplier(1.0), params, scatter: StrengthScatter::Weibull { modulus: 5.0 }, law, size: None };
        let bonds = crate::bond::create_family(&p, |_| true, &family, &mut rng);
        let nb = bonds.len();
        let m = Material { name: "rock".into(), density: 2650.0, youngs_modulus: 1.39e9, poisson_ratio: 0.25 };
        let mut table = InteractionTable::new(vec![m.clone()]);
        table.set(0, 0, ContactModel::hertz_mindlin(&m, &m, 0.5, 0.5, 0.0));
        let top = (side as f64) * 2.0 * r;
        let walls = vec![
            Wall::plane("floor", Vec3::zeros(), Vec3::z(), 0, Motion::Fixed),
            Wall::plane("platen", Vec3::new(0.0, 0.0, top), -Vec3::z(), 0, Motion::Translate { velocity: Vec3::new(0.0, 0.0, -1.0) }),
        ];
        let dt = 0.2 * bonds.time_scale(&p);
        let settings = Settings { dt, gravity: Vec3::zeros(), local_damping: 0.0, skin: 0.1 * r };
        let mut scene = Scene::new(p, walls, table, settings)?;
        scene.set_bonds(bonds);
        scene.run_steps(100);
        scene.profile = Some(PhaseTimes::default());
        let t0 = Instant::now();
        scene.run_steps(opts.steps);
        let seconds = t0.elapsed().as_secs_f64();
        Ok(BondedReport {
            contacts_per_particle: 2.0 * scene.particle_contacts as f64 / n as f64,
            scene_heap_bytes: scene.heap_bytes(),
            phases: scene.profile.clone().unwrap_or_default(),
            particles: n,
            bonds: nb,
            broken: nb - scene.bonds.intact_count(),
            steps: opts.steps,
            seconds,
            particle_steps_per_s: n as f64 * opts.steps as f64 / seconds,
            peak_memory_bytes: output::peak_memory_bytes(),
        })
    })
}

pub struct CrusherOptions {
    pub scenario: std::path::PathBuf,
    /// Simulated seconds run before timing (to load the chamber).
    pub warmup: f64,
    /// Start from this checkpoint of a run of the scenario (`bpm run`'s checkpoint.json)
    /// instead of t = 0; `warmup` then runs from there.
    pub from: Option<std::path::PathBuf>,
    pub steps: u64,
    pub threads: usize,
}

pub struct CrusherReport {
    /// Simulated time at the start of the timed steps, s.
    pub start_time: f64,
    pub particles: usize,
    pub bonds: usize,
    pub mantle_contacts: usize,
    pub wall_contacts: usize,
    pub seconds: f64,
    pub particle_steps_per_s: f64,
    pub steps_per_s: f64,
    pub time_step: f64,
    pub peak_memory_bytes: Option<u64>,
    pub contacts_per_particle: f64,
    pub scene_heap_bytes: usize,
    pub phases: PhaseTimes,
    pub particle_steps: f64,
    /// Pair-list builds during the timed steps, and the skin they use (m).
    pub neighbour_builds: u64,
    pub skin: f64,
}

/// Times a crusher scenario with its chamber loaded: runs `warmup` simulated seconds with the
/// machine's hooks (gate release, discharge), then times `steps` more.
pub fn crusher(opts: &CrusherOptions) -> Result<CrusherReport> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(opts.threads).build()?;
    pool.install(|| {
        let loaded = crate::config::load(&opts.scenario)?;
        let built = match &opts.from {
            Some(ck) => crate::runner::built_from_checkpoint(&loaded, ck)?,
            None => crate::config::build(&loaded)?,
        };
        let from_checkpoint = opts.from.is_some();
        let mut scene = built.scene;
        let Some(mut machine) = built.machine.and_then(|m| m.into_any().downcast::<crate::crusher::Crusher>().ok()) else {
            anyhow::bail!("{}: no [crusher] table; `bench crusher` needs a crusher scenario", opts.scenario.display());
        };
        if !from_checkpoint {
            scene.prepare();
        }
        let warm = (opts.warmup / scene.settings.dt).round() as u64;
        for _ in 0..warm {
            scene.step();
            machine.step_hook(&mut scene);
        }
        scene.profile = Some(PhaseTimes::default());
        let start_time = scene.time;
        let t0 = Instant::now();
        let mut particle_steps = 0.0;
        let builds0 = scene.pairs.total_builds;
        for _ in 0..opts.steps {
            scene.step();
            machine.step_hook(&mut scene);
            particle_steps += scene.particles.len() as f64;
        }
        let neighbour_builds = scene.pairs.total_builds - builds0;
        let seconds = t0.elapsed().as_secs_f64();
        Ok(CrusherReport {
            start_time,
            contacts_per_particle: 2.0 * scene.particle_contacts as f64 / scene.particles.len().max(1) as f64,
            scene_heap_bytes: scene.heap_bytes(),
            phases: scene.profile.clone().unwrap_or_default(),
            particle_steps,
            particles: scene.particles.len(),
            bonds: scene.bonds.intact_count(),
            mantle_contacts: scene.walls[machine.mantle].load.contacts,
            wall_contacts: scene.wall_contact_count(),
            seconds,
            particle_steps_per_s: particle_steps / seconds,
            steps_per_s: opts.steps as f64 / seconds,
            time_step: scene.settings.dt,
            peak_memory_bytes: crate::output::peak_memory_bytes(),
            neighbour_builds,
            skin: scene.pairs.skin,
        })
    })
}

/// Time per phase as a table: ns per particle-step and share of the timed steps.
pub fn phase_table(phases: &PhaseTimes, particle_steps: f64, seconds: f64) -> String {
    let mut out = String::from("phase                                    ns/particle-step   share\n");
    let mut booked = 0.0;
    for phase in PHASES {
        let t = phases.get(phase);
        booked += t;
        out += &format!("  {:<38} {:>10.1} {:>9.1} %\n", phase.name(), 1e9 * t / particle_steps, 100.0 * t / seconds);
    }
    let rest = (seconds - booked).max(0.0);
    out += &format!("  {:<38} {:>10.1} {:>9.1} %\n", "other (machine hooks, outside the step)", 1e9 * rest / particle_steps, 100.0 * rest / seconds);
    out
}

/// One benchmark result as a JSON row (`--json`), for a history that can be plotted.
#[derive(serde::Serialize)]
pub struct JsonRow {
    pub bench: &'static str,
    pub commit: String,
    pub particles: usize,
    pub steps: u64,
    pub threads: usize,
    pub seconds: f64,
    pub particle_steps_per_s: f64,
    pub contacts_per_particle: f64,
    pub peak_memory_bytes: Option<u64>,
    pub scene_heap_bytes: usize,
    /// ns per particle-step by phase.
    pub phases_ns: std::collections::BTreeMap<&'static str, f64>,
}

impl JsonRow {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        bench: &'static str,
        particles: usize,
        steps: u64,
        threads: usize,
        seconds: f64,
        particle_steps: f64,
        contacts_per_particle: f64,
        peak_memory_bytes: Option<u64>,
        scene_heap_bytes: usize,
        phases: &PhaseTimes,
    ) -> JsonRow {
        JsonRow {
            bench,
            commit: source_commit(),
            particles,
            steps,
            threads,
            seconds,
            particle_steps_per_s: particle_steps / seconds,
            contacts_per_particle,
            peak_memory_bytes,
            scene_heap_bytes,
            phases_ns: PHASES.iter().map(|&p| (p.name(), 1e9 * phases.get(p) / particle_steps)).collect(),
        }
    }
}

/// Commit of the source tree this binary was built from (read with git at run time from the
/// build's source directory; `+dirty` with uncommitted changes, `unknown` without git).
pub fn source_commit() -> String {
    let dir = env!("CARGO_MANIFEST_DIR");
    let git = |args: &[&str]| std::process::Command::new("git").args(args).current_dir(dir).output().ok().filter(|o| o.status.success()).map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(c) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
            if dirty { format!("{c}+dirty") } else { c }
        }
        None => "unknown".into(),
    }
}

/// `bpm bench queries`: the static pair query (bond creation's "which spheres lie within
/// `factor · (r_i + r_j)`") on a sphere set, by the cell grid and by the k-d tree: best of
/// `repeat` runs each, and a check that both give the same pairs.
#[derive(Clone, Debug)]
pub struct QueriesOptions {
    pub input: PathBuf,
    pub factor: f64,
    /// Pairs within rᵢ + rⱼ + skin instead of the factor's reach.
    pub skin: Option<f64>,
    pub threads: usize,
    pub repeat: usize,
}

#[derive(Clone, Debug)]
pub struct QueriesReport {
    pub spheres: usize,
    pub pairs: usize,
    pub grid_seconds: f64,
    pub tree_seconds: f64,
    pub identical: bool,
}

pub fn queries(opts: &QueriesOptions) -> Result<QueriesReport> {
    if !(opts.factor >= 1.0) || opts.repeat == 0 {
        bail!("--factor must be ≥ 1 and --repeat ≥ 1 (got {}, {})", opts.factor, opts.repeat);
    }
    let spheres = particle_csv::read(&opts.input)?;
    let pos: Vec<Vec3> = spheres.iter().map(|s| s.pos).collect();
    let radius: Vec<f64> = spheres.iter().map(|s| s.radius).collect();
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    // The packer's reach for a contact-radius factor: the skin that covers the largest pair.
    let skin = match opts.skin {
        Some(s) if s >= 0.0 => s,
        Some(s) => bail!("--skin must be ≥ 0 (got {s})"),
        None => (opts.factor - 1.0) * 2.0 * rmax,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(opts.threads).build()?;
    pool.install(|| {
        let time = |f: &dyn Fn() -> (Vec<u32>, Vec<u32>)| -> ((Vec<u32>, Vec<u32>), f64) {
            let mut best = f64::INFINITY;
            let mut out = (Vec::new(), Vec::new());
            for _ in 0..opts.repeat {
                let t = Instant::now();
                out = f();
                best = best.min(t.elapsed().as_secs_f64());
            }
            (out, best)
        };
        let (grid, grid_seconds) = time(&|| crate::neighbours::grid::pairs_within(&pos, &radius, skin));
        let (tree, tree_seconds) = time(&|| crate::neighbours::kd::pairs_within(&pos, &radius, skin));
        Ok(QueriesReport { spheres: pos.len(), pairs: grid.0.len(), grid_seconds, tree_seconds, identical: grid == tree })
    })
}
