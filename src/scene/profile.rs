//! Optional wall-clock time per phase of the step, for `bpm bench`: where a step's time goes
//! (integration, neighbour check and build, pair pass, bond pass, particle pass with walls,
//! ordered reduction). Off by default; when on, a lap costs one clock read.

use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Kicks and drift (velocity Verlet sweeps).
    Integrate,
    /// Has any particle moved more than half the skin?
    RebuildCheck,
    /// Cell grid and pair list (with history carried over), wall candidates.
    NeighbourBuild,
    /// Particle–particle contacts.
    Pairs,
    /// Parallel bonds.
    Bonds,
    /// Per particle: gather, wall contacts, gravity, local damping.
    Particles,
    /// Ordered sums of the energy and wall loads.
    Reduce,
}

pub const PHASES: [Phase; N_PHASES] = [Phase::Integrate, Phase::RebuildCheck, Phase::NeighbourBuild, Phase::Pairs, Phase::Bonds, Phase::Particles, Phase::Reduce];

const N_PHASES: usize = 7;

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Integrate => "integrate",
            Phase::RebuildCheck => "rebuild check",
            Phase::NeighbourBuild => "neighbour build",
            Phase::Pairs => "pair pass",
            Phase::Bonds => "bond pass",
            Phase::Particles => "particle pass (gather, walls, damping)",
            Phase::Reduce => "reduction",
        }
    }
}

/// Accumulated seconds per phase.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    pub seconds: [f64; N_PHASES],
}

impl PhaseTimes {
    pub fn get(&self, phase: Phase) -> f64 {
        self.seconds[phase as usize]
    }
}

/// Stopwatch of one step: `lap(phase)` books the time since the previous lap to `phase`.
pub(crate) struct Laps {
    last: Option<Instant>,
    seconds: [f64; N_PHASES],
}

impl Laps {
    pub(crate) fn new(on: bool) -> Laps {
        Laps { last: on.then(Instant::now), seconds: [0.0; N_PHASES] }
    }

    /// Whether the timer is on (a pass may then time itself, for [`Self::lap_shared`]).
    pub(crate) fn is_on(&self) -> bool {
        self.last.is_some()
    }

    #[inline]
    pub(crate) fn lap(&mut self, phase: Phase) {
        if let Some(last) = self.last {
            let now = Instant::now();
            self.seconds[phase as usize] += (now - last).as_secs_f64();
            self.last = Some(now);
        }
    }

    /// Books the time since the previous lap to phases that ran at once, in proportion to the
    /// seconds each was busy (so the phases still add up to the step's wall time).
    pub(crate) fn lap_shared(&mut self, busy: &[(Phase, f64)]) {
        if let Some(last) = self.last {
            let now = Instant::now();
            let wall = (now - last).as_secs_f64();
            let total: f64 = busy.iter().map(|b| b.1).sum();
            for &(phase, seconds) in busy {
                self.seconds[phase as usize] += if total > 0.0 { wall * seconds / total } else { wall / busy.len() as f64 };
            }
            self.last = Some(now);
        }
    }

    pub(crate) fn add_to(&self, times: &mut Option<PhaseTimes>) {
        if let Some(t) = times {
            for (a, b) in t.seconds.iter_mut().zip(self.seconds) {
                *a += b;
            }
        }
    }
}
