//! The replacement step: after every time step, each sphere of a material with a
//! `[[breakage]]` model reads the contact energy it holds (`Scene::contact_energy`: half of
//! each particle contact's elastic energy, normal and tangential, all of each wall
//! contact's). A loading episode lasts while that energy rises; it ends when the energy has
//! fallen below half its peak, and its peak specific energy is the "impact" the model judges
//! (an impact's kinetic energy turns into this contact energy at maximum compression; a slow
//! squeeze between liners builds it up too). Tavares also breaks a particle the moment the
//! held energy reaches its current fracture energy. A broken sphere is replaced by its
//! progeny ([`super::progeny`]); fines are booked, not simulated.
//!
//! By default (`loading_energy = "impact"`) the energy a particle absorbed from a contact the
//! moment it began (its share of the impact's ½ m* v_n²) also counts as held: an impact is
//! then judged on its kinetic energy, as the drop-weight and pendulum tests that fit these
//! models measure it, and not on the part that survives the contact's damping on the way in
//! (≈ 55 % at e = 0.5).

use super::Loading;
use super::config::{LoadingEnergy, MaterialBreakage};
use super::progeny::{fragment, place};
use super::tfamily::TFamily;
use crate::math::Vec3;
use crate::particles::{NO_CLUSTER, PROGENY_CLUSTER_BASE};
use crate::scene::Scene;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One particle's loading episode and what its law remembers.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct Tracked {
    /// Peak specific energy of the current loading episode (the judged one), J/kg.
    peak: f64,
    /// Peak of the held contact energy alone in the episode, J/kg: the episode ends when the
    /// held energy falls below half of it (an impact's absorbed energy counts at once, its
    /// held energy builds up after).
    #[serde(default)]
    held_peak: f64,
    /// The law's memory (flattened: the checkpoint's fields stay where they were).
    #[serde(flatten)]
    law: Loading,
}

/// One replacement, as written to breakage.csv.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Event {
    pub time: f64,
    pub particle: u64,
    pub material: u16,
    pub diameter: f64,
    pub mass: f64,
    /// Specific energy of the breaking episode, J/kg.
    pub specific_energy: f64,
    pub t10: f64,
    pub progeny: usize,
    pub progeny_mass: f64,
    pub fines_mass: f64,
    pub smallest_progeny: Option<f64>,
    pub max_overlap: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReplacementState {
    tracked: BTreeMap<u64, Tracked>,
    rng: Xoshiro256PlusPlus,
    pub events: Vec<Event>,
    /// Mass kept as fines per material, kg.
    pub fines_mass: BTreeMap<u16, f64>,
}

pub struct Replacement {
    /// By material index.
    pub models: Vec<Option<MaterialBreakage>>,
    pub state: ReplacementState,
}

#[derive(Serialize)]
pub struct ReplacementSummary {
    pub models: BTreeMap<String, String>,
    pub breakage_events: usize,
    pub progeny_created: usize,
    pub parent_mass_kg: f64,
    pub progeny_mass_kg: f64,
    pub fines_mass_kg: f64,
    pub smallest_progeny_m: Option<f64>,
    pub largest_placement_overlap: f64,
}

impl Replacement {
    pub fn new(models: Vec<Option<MaterialBreakage>>, seed: u64) -> Replacement {
        Replacement { models, state: ReplacementState { tracked: BTreeMap::new(), rng: Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xB4EA_4A6E), events: Vec::new(), fines_mass: BTreeMap::new() } }
    }

    /// `held`: specific contact energy held now; `spec`: the loading's energy now (held, or
    /// the larger absorbed impact energy), J/kg.
    fn decide(model: &MaterialBreakage, t: &mut Tracked, held: f64, spec: f64, mass: f64, d: f64, rng: &mut Xoshiro256PlusPlus) -> Option<(f64, f64)> {
        if spec > t.peak {
            t.peak = spec;
        }
        t.held_peak = t.held_peak.max(held);
        // Tavares breaks the moment the held energy reaches the current fracture energy,
        // Ab–t10 and drop-weight when it reaches the loading's threshold: for one impact that
        // is their probability at the peak energy, and a slow squeeze between liners breaks
        // the particle too instead of jamming it.
        if let Some(t10) = model.law.during(&mut t.law, spec, mass, d, &mut || rng.random::<f64>()) {
            return Some((spec, t10));
        }
        // The episode ends when the held energy has fallen below half its peak (at once for
        // an impact whose contact never held any).
        if t.peak <= 0.0 || (t.held_peak > 0.0 && held >= 0.5 * t.held_peak) {
            return None;
        }
        let peak = std::mem::take(&mut t.peak);
        t.held_peak = 0.0;
        t.law.threshold = None; // the next loading is a new trial
        model.law.at_end(&mut t.law, peak, mass, d).map(|t10| (peak, t10))
    }

    /// Judges every modelled sphere and replaces the broken ones.
    pub fn after_step(&mut self, scene: &mut Scene) {
        let p = &scene.particles;
        let mut broken: Vec<(usize, f64, f64)> = Vec::new();
        // Energy absorbed from the contacts that began this step, by particle.
        let mut absorbed: BTreeMap<u32, f64> = BTreeMap::new();
        for &(k, e) in &scene.impacts {
            *absorbed.entry(k).or_default() += e;
        }
        for k in 0..p.len() {
            let Some(model) = self.models.get(p.material[k] as usize).and_then(|m| m.as_ref()) else { continue };
            let held = scene.contact_energy.get(k).copied().unwrap_or(0.0) / p.mass[k];
            let spec = match model.loading_energy {
                LoadingEnergy::Impact => held.max(absorbed.get(&(k as u32)).copied().unwrap_or(0.0) / p.mass[k]),
                LoadingEnergy::Stored => held,
            };
            let t = self.state.tracked.entry(p.id[k]).or_default();
            if let Some((e, t10)) = Self::decide(model, t, held, spec, p.mass[k], 2.0 * p.radius[k], &mut self.state.rng) {
                broken.push((k, e, t10));
            }
        }
        // Forget particles that have left (discharged or replaced) so the state stays small.
        if self.state.tracked.len() > 2 * p.len() + 64 {
            let alive: std::collections::BTreeSet<u64> = p.id.iter().copied().collect();
            self.state.tracked.retain(|id, _| alive.contains(id));
        }
        if broken.is_empty() {
            return;
        }
        let mut remove = vec![false; p.len()];
        let mut births: Vec<(Vec3, Vec3, f64, u16, u32)> = Vec::new();
        for &(k, e, t10) in &broken {
            let p = &scene.particles;
            let model = self.models[p.material[k] as usize].as_ref().expect("modelled");
            let density = scene.interactions.materials[p.material[k] as usize].density;
            let d = 2.0 * p.radius[k];
            let curve = model.t_family.curve(t10);
            let frag = fragment(d, p.mass[k], density, model.min_size, |x| TFamily::passing(&curve, x));
            let pl = place(p.pos[k], p.radius[k], p.vel[k], p.omega[k], &frag.diameters, model.max_overlap, &mut self.state.rng);
            // A sibling id per event (wrapping within the progeny range).
            let family = PROGENY_CLUSTER_BASE + (self.state.events.len() as u32 % (NO_CLUSTER - PROGENY_CLUSTER_BASE));
            for ((x, v), dd) in pl.positions.iter().zip(&pl.velocities).zip(&frag.diameters) {
                births.push((*x, *v, 0.5 * dd, p.material[k], family));
            }
            *self.state.fines_mass.entry(p.material[k]).or_default() += frag.fines_mass;
            *scene.accounted_fines.entry(p.material[k]).or_default() += frag.fines_mass;
            self.state.tracked.remove(&p.id[k]);
            self.state.events.push(Event {
                time: scene.time,
                particle: p.id[k],
                material: p.material[k],
                diameter: d,
                mass: p.mass[k],
                specific_energy: e,
                t10,
                progeny: frag.diameters.len(),
                progeny_mass: frag.progeny_mass,
                fines_mass: frag.fines_mass,
                smallest_progeny: frag.diameters.last().copied(),
                max_overlap: pl.max_overlap,
            });
            remove[k] = true;
        }
        // The parents' contact strain energy is released (their progeny start unloaded); the
        // fines leave with their kinetic energy: removing the parent books all of it, adding
        // the progeny books theirs back as inserted.
        scene.energy.released_breakage += scene.contact_energy_of(&remove);
        scene.remove_particles(&remove);
        let first = scene.particles.len();
        for (x, v, r, m, family) in births {
            scene.add_particle(x, v, r, m, family).expect("the parent's material has its contact laws");
        }
        scene.newborn = first..scene.particles.len();
    }

    pub fn summary(&self, names: &[String]) -> ReplacementSummary {
        let ev = &self.state.events;
        ReplacementSummary {
            models: self.models.iter().enumerate().filter_map(|(k, m)| m.as_ref().map(|m| (names[k].clone(), m.name().to_string()))).collect(),
            breakage_events: ev.len(),
            progeny_created: ev.iter().map(|e| e.progeny).sum(),
            parent_mass_kg: ev.iter().map(|e| e.mass).sum(),
            progeny_mass_kg: ev.iter().map(|e| e.progeny_mass).sum(),
            fines_mass_kg: self.state.fines_mass.values().sum(),
            smallest_progeny_m: ev.iter().filter_map(|e| e.smallest_progeny).reduce(f64::min),
            largest_placement_overlap: ev.iter().map(|e| e.max_overlap).fold(0.0, f64::max),
        }
    }

    /// t10 against the specific energy of the events of the first parent's size, with the
    /// model's own t10 law at that size (breakage.png): the single-particle test's curve.
    pub fn write_plot(&self, path: &std::path::Path) -> anyhow::Result<()> {
        use crate::output::plot::{Axes, Series, line_plot};
        // Events of the first parent's size only: t10 depends on the size through E50.
        let Some(first) = self.state.events.first() else { return Ok(()) };
        let (d, material) = (first.diameter, first.material);
        let mut events: Vec<&Event> = self.state.events.iter().filter(|e| e.material == material && (e.diameter - d).abs() <= 1e-9 * d).collect();
        events.sort_by(|a, b| a.specific_energy.total_cmp(&b.specific_energy));
        let emax = events.last().map_or(1.0, |e| e.specific_energy).max(1.0);
        let mut series = vec![(format!("events, d = {:.2} mm", d * 1e3), events.iter().map(|e| (e.specific_energy, e.t10)).collect::<Vec<_>>())];
        if let Some(model) = self.models.get(material as usize).and_then(|m| m.as_ref()) {
            let pts = (1..=100).map(|k| emax * k as f64 / 100.0).map(|e| (e, model.law.t10(e, d))).collect();
            series.push((format!("{} law", model.name()), pts));
        }
        let s: Vec<Series> = series.iter().map(|(l, p)| Series { label: l, points: p.clone() }).collect();
        line_plot(path, &Axes { title: "breakage events: t10 vs specific energy", x_label: "specific energy [J/kg]", y_label: "t10 [%]", log_x: false }, &s)
    }

    pub fn write_events(&self, path: &std::path::Path) -> anyhow::Result<()> {
        let mut w = csv::Writer::from_path(path)?;
        for e in &self.state.events {
            w.serialize(e)?;
        }
        w.flush()?;
        Ok(())
    }
}
