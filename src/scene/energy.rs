//! Energy bookkeeping (DESIGN §4.1): state energies (kinetic, gravitational, elastic) and the
//! cumulative flows (work of walls, dissipation by dashpots, friction, rolling resistance and
//! local damping, energy brought in by inserted particles). Their balance is a check on the
//! integration and on every law's own accounting.

use crate::math::{REDUCE_CHUNK, Vec3};
use crate::particles::Particles;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Cumulative energy flows since t = 0, J.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyLedger {
    /// Dissipated in particle–particle contacts (dashpots, sliding, rolling).
    pub dissipated_particle: f64,
    /// Dissipated in particle–wall contacts, per wall.
    pub dissipated_wall: Vec<f64>,
    /// Of `dissipated_particle`: in the contact plane (sliding friction and the tangential
    /// dashpot; seed 000's "shear" energy — the rest, normal dashpot or hysteresis and rolling
    /// resistance, is its "impact" part). With Hertz–Mindlin it includes the energy Mindlin's
    /// growing tangential stiffness puts into the spring (`stiffness_work`), which the sliding
    /// dissipates too.
    #[serde(default)]
    pub dissipated_particle_tangential: f64,
    /// Of `dissipated_wall`: in the contact plane, per wall.
    #[serde(default)]
    pub dissipated_wall_tangential: Vec<f64>,
    /// Dissipated by local (non-viscous) damping.
    pub dissipated_local_damping: f64,
    /// Strain energy released by bond failures (it leaves the elastic store at failure).
    #[serde(default)]
    pub released_bond_failure: f64,
    /// Contact strain energy of spheres replaced by a breakage model (it leaves the elastic
    /// store when the parent does; its progeny start unloaded).
    #[serde(default)]
    pub released_breakage: f64,
    /// Dissipated by the dashpots of damped bonds (`[[bond]] damping_ratio`).
    #[serde(default)]
    pub dissipated_bond_damping: f64,
    /// Dissipated by friction on the unbonded elements of flat joints.
    #[serde(default)]
    pub dissipated_joint_friction: f64,
    /// Elastic energy stored in intact bonds at the last force evaluation.
    #[serde(default)]
    pub elastic_bond: f64,
    /// Energy put in by contact laws changing a spring's stiffness (Mindlin's St(δn)).
    pub stiffness_work: f64,
    /// Work of the loads a machine applies to particles (`Scene::applied_loads`).
    #[serde(default)]
    pub applied_load_work: f64,
    /// Kinetic + gravitational energy of particles when inserted.
    pub inserted: f64,
    /// Kinetic + gravitational energy of particles when removed (discharge), plus the strain
    /// energy of the bonds cut by the removal.
    #[serde(default)]
    pub removed: f64,
    /// Total mechanical energy at t = 0.
    pub initial: f64,
    /// Work of the path-dependent forces over the closing half-kicks, J: Σ over steps and
    /// particles of (F_pd·F/2m + T·T/2I) Δt², F and T the total load, F_pd the part of F not
    /// booked from positions or time-centred (all but gravity, the contact springs' normal
    /// elastic force and the bonds: contact dashpots, tangential springs, friction, local
    /// damping; T_pd likewise without the bonds' moments). Those forces are
    /// booked step by step with the half-step velocity v − FΔt/2m (the only one known when
    /// they are computed); the kinetic energy changes with the time-centred one, so without
    /// this term the balance carries a first-order error in Δt (≈ 10 % of the work on a
    /// sliding bed at safety 0.2). With it the ledger is second order.
    #[serde(default)]
    pub half_step_correction: f64,
    /// Elastic energy stored in contacts at the last force evaluation.
    pub elastic_particle: f64,
    pub elastic_wall: f64,
}

/// Energies of the current state and the balance against the ledger.
#[derive(Clone, Debug, Default, Serialize)]
pub struct EnergyReport {
    pub kinetic_translational: f64,
    pub kinetic_rotational: f64,
    pub gravitational: f64,
    pub elastic: f64,
    /// Of `elastic`: stored in bonds.
    pub elastic_bond: f64,
    pub dissipated: f64,
    /// Of `dissipated`: released by bond failures.
    pub released_bond_failure: f64,
    /// Of `dissipated`: by bond dashpots.
    pub dissipated_bond_damping: f64,
    /// Of `dissipated`: by friction on unbonded flat-joint elements.
    pub dissipated_joint_friction: f64,
    /// Of `dissipated`: contact strain energy of replaced spheres.
    pub released_breakage: f64,
    /// Of `dissipated`: by particle–particle contacts, by wall contacts (dashpots, friction,
    /// rolling resistance) and by local damping.
    pub dissipated_particle_contacts: f64,
    pub dissipated_wall_contacts: f64,
    /// The same by wall, in the order of the summary's `walls`.
    pub dissipated_wall_contacts_by_wall: Vec<f64>,
    /// Of the contact dissipation: in the contact plane (sliding friction, tangential dashpot),
    /// particle–particle and per wall; the normal ("impact") part is the rest.
    pub dissipated_particle_contacts_tangential: f64,
    pub dissipated_wall_contacts_tangential_by_wall: Vec<f64>,
    pub dissipated_local_damping: f64,
    /// Of `elastic`: in particle–particle and in wall contacts.
    pub elastic_particle_contacts: f64,
    pub elastic_wall_contacts: f64,
    pub wall_work: f64,
    /// Work of the loads applied to particles (a triaxial test's confinement), J.
    pub applied_load_work: f64,
    pub inserted: f64,
    pub removed: f64,
    pub initial: f64,
    pub stiffness_work: f64,
    /// EnergyLedger::half_step_correction, J.
    pub half_step_correction: f64,
    /// (current total) − (initial + inserted + wall work + applied-load work + stiffness work
    /// + half-step correction − dissipated), J.
    pub residual: f64,
    /// |residual| divided by the sum of the magnitudes of all terms.
    pub relative_residual: f64,
}

/// One contact type's dissipation split into its normal ("impact") and tangential ("shear")
/// parts (seed 000), J.
#[derive(Clone, Debug, Serialize)]
pub struct DissipationSplit {
    pub contacts: String,
    pub impact_j: f64,
    pub shear_j: f64,
    pub shear_over_impact: f64,
}

impl EnergyLedger {
    /// The split of particle–particle contacts (`wall` None) or of one wall's contacts.
    pub fn dissipation_split(&self, contacts: String, wall: Option<usize>) -> DissipationSplit {
        let (total, shear) = match wall {
            None => (self.dissipated_particle, self.dissipated_particle_tangential),
            Some(w) => (self.dissipated_wall[w], self.dissipated_wall_tangential[w]),
        };
        DissipationSplit { contacts, impact_j: total - shear, shear_j: shear, shear_over_impact: shear / (total - shear) }
    }

    pub fn total_dissipated(&self) -> f64 {
        self.dissipated_particle
            + self.dissipated_wall.iter().sum::<f64>()
            + self.dissipated_local_damping
            + self.dissipated_bond_damping
            + self.dissipated_joint_friction
            + self.released_bond_failure
            + self.released_breakage
    }
}

/// (translational, rotational, gravitational) energies; the gravitational datum is x = 0.
pub fn state_energies(p: &Particles, gravity: &Vec3) -> (f64, f64, f64) {
    let sums: Vec<(f64, f64, f64)> = (0..p.len().div_ceil(REDUCE_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut s = (0.0, 0.0, 0.0);
            for i in c * REDUCE_CHUNK..((c + 1) * REDUCE_CHUNK).min(p.len()) {
                s.0 += 0.5 * p.mass[i] * p.vel[i].norm_squared();
                s.1 += 0.5 * p.inertia[i] * p.omega[i].norm_squared();
                s.2 -= p.mass[i] * gravity.dot(&p.pos[i]);
            }
            s
        })
        .collect();
    sums.iter().fold((0.0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2))
}

pub fn report(p: &Particles, gravity: &Vec3, ledger: &EnergyLedger, wall_work: f64) -> EnergyReport {
    let (kt, kr, g) = state_energies(p, gravity);
    let elastic = ledger.elastic_particle + ledger.elastic_wall + ledger.elastic_bond;
    let dissipated = ledger.total_dissipated();
    let current = kt + kr + g + elastic;
    let expected = ledger.initial + ledger.inserted - ledger.removed + wall_work + ledger.applied_load_work + ledger.stiffness_work + ledger.half_step_correction - dissipated;
    let residual = current - expected;
    let scale = kt
        + kr
        + g.abs()
        + elastic
        + dissipated
        + wall_work.abs()
        + ledger.applied_load_work.abs()
        + ledger.initial.abs()
        + ledger.inserted.abs()
        + ledger.removed.abs()
        + ledger.stiffness_work.abs()
        + ledger.half_step_correction.abs();
    EnergyReport {
        kinetic_translational: kt,
        kinetic_rotational: kr,
        gravitational: g,
        elastic,
        elastic_bond: ledger.elastic_bond,
        dissipated,
        released_bond_failure: ledger.released_bond_failure,
        dissipated_bond_damping: ledger.dissipated_bond_damping,
        dissipated_joint_friction: ledger.dissipated_joint_friction,
        released_breakage: ledger.released_breakage,
        dissipated_particle_contacts: ledger.dissipated_particle,
        dissipated_wall_contacts: ledger.dissipated_wall.iter().sum(),
        dissipated_wall_contacts_by_wall: ledger.dissipated_wall.clone(),
        dissipated_particle_contacts_tangential: ledger.dissipated_particle_tangential,
        dissipated_wall_contacts_tangential_by_wall: ledger.dissipated_wall_tangential.clone(),
        dissipated_local_damping: ledger.dissipated_local_damping,
        elastic_particle_contacts: ledger.elastic_particle,
        elastic_wall_contacts: ledger.elastic_wall,
        wall_work,
        applied_load_work: ledger.applied_load_work,
        inserted: ledger.inserted,
        removed: ledger.removed,
        initial: ledger.initial,
        stiffness_work: ledger.stiffness_work,
        half_step_correction: ledger.half_step_correction,
        residual,
        relative_residual: if scale > 0.0 { residual.abs() / scale } else { 0.0 },
    }
}
