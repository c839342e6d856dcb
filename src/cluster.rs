//! One execution layer for the batches of independent simulations that studies, calibrations
//! and the discrepancy workflow (runs, twins, suites) run (issue 17): the local pool of worker threads ([`crate::runner::on_workers`])
//! or, in a build with the `mpi` feature started as `mpirun -n N bpm … --mpi`, the ranks of an
//! MPI job.
//!
//! Under MPI every rank starts the same command. Rank 0 runs the driver (the study's sweep, the
//! calibration's design and optimiser) exactly as it runs alone; where it would run a batch on
//! its threads it hands each [`Job`] to a free rank instead and waits for all of them (dynamic
//! dispatch: a rank that finishes gets the next job). Ranks 1…N−1 only serve jobs. A job is
//! self-contained: it names the files it reads on the shared filesystem and writes its result
//! into the shared cache the driver reads afterwards — atomically, as the local pool does — so
//! the driver's results, and every table and `calibrated.toml` it writes, are the same bytes
//! as a local run's. A rank that dies takes the MPI job down (mpirun's behaviour) and leaves at
//! most its unfinished run without a summary: the next start reruns exactly the runs that never
//! finished (their folders resume from a checkpoint where they have one), never a half result.
//!
//! Rank 0 only dispatches: N ranks give N − 1 simulations at once.

use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// One unit of work a rank runs from its description alone.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Job {
    /// Run `run` of the study file into OUT/runs/ (`bpm study`; a finished run is left alone).
    StudyRun { study: PathBuf, out: PathBuf, run: usize },
    /// One calibration simulation of this scenario text (read relative to `scenario`) into
    /// OUT/cache/<key>.json (`bpm calibrate`; a cached one is left alone).
    Simulation { scenario: PathBuf, text: String, key: String, out: PathBuf, machine: String },
    /// One discrepancy-workflow DEM simulation of this scenario text into CACHE/<key>.json
    /// (`bpm discrepancy run|twin|suite`).
    Record { scenario: PathBuf, text: String, key: String, cache: PathBuf, scratch: PathBuf, test: String },
}

impl Job {
    /// Runs the job here. Returns whether it simulated anything (false: it found the result).
    pub fn execute(&self) -> Result<bool> {
        match self {
            Job::StudyRun { study, out, run } => {
                let s = crate::study::load(study)?;
                crate::study::run_one(&s, out, *run)
            }
            Job::Simulation { scenario, text, key, out, machine } => crate::calibrate::evaluate::simulate_into_cache(scenario, machine, text, key, out).map(|(_, fresh)| fresh),
            Job::Record { scenario, text, key, cache, scratch, test } => {
                if crate::discrepancy::simulator::cached_record(cache, key).is_some() {
                    return Ok(false);
                }
                crate::discrepancy::simulator::simulate_record(scenario, text, key, cache, scratch, test).map(|_| true)
            }
        }
    }
}

/// A path as every rank can read it: absolute (ranks may start in other folders).
pub fn shared_path(p: &std::path::Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Whether this process drives a cluster of ranks (rank 0 of `--mpi` with at least two
/// ranks): batches then go through [`dispatch`].
pub fn active() -> bool {
    serving_ranks() > 0
}

/// The ranks that run this driver's jobs (0 without an active cluster).
pub fn serving_ranks() -> usize {
    #[cfg(feature = "mpi")]
    {
        mpi_backend::workers()
    }
    #[cfg(not(feature = "mpi"))]
    {
        0
    }
}

/// " on N MPI ranks" for a command's closing line when a cluster ran its jobs, else "".
pub fn on_ranks() -> String {
    match serving_ranks() {
        0 => String::new(),
        n => format!(" on {n} MPI rank{}", if n == 1 { "" } else { "s" }),
    }
}

/// Runs the jobs on the cluster's ranks and returns, per job in order, whether it simulated
/// (or its error); `done` is called as each finishes (progress bars). Without an active
/// cluster the jobs run here, one after the other.
pub fn dispatch(jobs: &[Job], done: &(dyn Fn() + Sync)) -> Vec<Result<bool, String>> {
    #[cfg(feature = "mpi")]
    if mpi_backend::workers() > 0 {
        return mpi_backend::dispatch(jobs, done);
    }
    jobs.iter()
        .map(|j| {
            let r = j.execute().map_err(|e| format!("{e:#}"));
            done();
            r
        })
        .collect()
}

/// What `--mpi` started: on rank 0 the driver goes on (and the workers are released when this
/// is dropped); on the other ranks the job loop has already run and the command is over.
pub enum Role {
    Driver(Session),
    Served,
}

/// The MPI session of this process (finalised when dropped, after the workers are released).
pub struct Session {
    #[cfg(feature = "mpi")]
    _universe: mpi::environment::Universe,
}

impl Drop for Session {
    fn drop(&mut self) {
        #[cfg(feature = "mpi")]
        mpi_backend::release();
    }
}

/// Starts MPI for `--mpi` (`what` names the command in errors): rank 0 gets the driver's
/// role, the others serve jobs until rank 0 releases them. Refused with the fix named in a
/// build without the `mpi` feature.
pub fn start(what: &str) -> Result<Role> {
    #[cfg(feature = "mpi")]
    {
        mpi_backend::start(what)
    }
    #[cfg(not(feature = "mpi"))]
    {
        anyhow::bail!(
            "{what} --mpi: this bpm was built without MPI; build it with `cargo build --release --features mpi` (needs Debian's libopenmpi-dev, openmpi-bin and libclang-dev) and start it under `mpirun -n N`"
        )
    }
}

#[cfg(feature = "mpi")]
mod mpi_backend {
    use super::{Job, Role, Session};
    use anyhow::{Result, bail};
    use mpi::topology::SimpleCommunicator;
    use mpi::traits::*;
    use std::cell::RefCell;

    /// Message tags: a job for a worker, a worker's reply, the release of a worker.
    const JOB: mpi::Tag = 1;
    const DONE: mpi::Tag = 2;
    const RELEASE: mpi::Tag = 3;

    thread_local! {
        /// The world communicator of the driver (rank 0, on the thread that started MPI: MPI
        /// is called from that thread only, `Threading::Funneled`).
        static DRIVER: RefCell<Option<SimpleCommunicator>> = const { RefCell::new(None) };
    }

    pub(super) fn workers() -> usize {
        DRIVER.with(|d| d.borrow().as_ref().map_or(0, |w| w.size() as usize - 1))
    }

    pub(super) fn start(what: &str) -> Result<Role> {
        let Some((universe, _)) = mpi::initialize_with_threading(mpi::Threading::Funneled) else {
            bail!("{what} --mpi: MPI is already initialised in this process");
        };
        let world = universe.world();
        if world.rank() == 0 {
            DRIVER.with(|d| *d.borrow_mut() = Some(world));
            return Ok(Role::Driver(Session { _universe: universe }));
        }
        serve(&world)?;
        drop(universe);
        Ok(Role::Served)
    }

    /// A worker's loop: run each job rank 0 sends, reply with its outcome, until released.
    fn serve(world: &SimpleCommunicator) -> Result<()> {
        let root = world.process_at_rank(0);
        loop {
            let (msg, status) = root.receive_vec::<u8>();
            if status.tag() == RELEASE {
                return Ok(());
            }
            let (index, job): (usize, Job) = serde_json::from_slice(&msg)?;
            let outcome: Result<bool, String> = job.execute().map_err(|e| format!("{e:#}"));
            root.send_with_tag(&serde_json::to_vec(&(index, outcome))?[..], DONE);
        }
    }

    pub(super) fn dispatch(jobs: &[Job], done: &(dyn Fn() + Sync)) -> Vec<Result<bool, String>> {
        DRIVER.with(|d| {
            let d = d.borrow();
            let world = d.as_ref().expect("dispatch without a driver");
            let mut results: Vec<Option<Result<bool, String>>> = vec![None; jobs.len()];
            let mut next = 0;
            let mut busy = 0;
            let send = |rank: i32, k: usize| {
                let msg = serde_json::to_vec(&(k, &jobs[k])).expect("a job serialises");
                world.process_at_rank(rank).send_with_tag(&msg[..], JOB);
            };
            for rank in 1..world.size() {
                if next < jobs.len() {
                    send(rank, next);
                    next += 1;
                    busy += 1;
                }
            }
            while busy > 0 {
                let (msg, status) = world.any_process().receive_vec_with_tag::<u8>(DONE);
                busy -= 1;
                match serde_json::from_slice::<(usize, Result<bool, String>)>(&msg) {
                    Ok((k, r)) if k < jobs.len() => results[k] = Some(r),
                    _ => {}
                }
                done();
                if next < jobs.len() {
                    send(status.source_rank(), next);
                    next += 1;
                    busy += 1;
                }
            }
            results.into_iter().map(|r| r.unwrap_or_else(|| Err("no reply from the rank that ran it".into()))).collect()
        })
    }

    /// Releases the workers (rank 0, at the end of the driver).
    pub(super) fn release() {
        DRIVER.with(|d| {
            if let Some(world) = d.borrow_mut().take() {
                for rank in 1..world.size() {
                    world.process_at_rank(rank).send_with_tag(&[0u8][..], RELEASE);
                }
            }
        });
    }
}
