//! Scenario → scene: materials and laws, walls, particles, time step, inlets.

use super::schema::*;
use super::{ConfigError, LoadedScenario};
use crate::geometry::TriMesh;
use crate::insertion::{Placer, RadiusRule};
use crate::material::{InteractionTable, Material};
use crate::math::{Vec3, vec3};
use crate::output::particle_csv;
use crate::particles::{NO_CLUSTER, Particles};
use crate::scene::{Scene, Settings};
use crate::walls::{Motion, Wall};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// A scene ready to run, plus what drives it over time.
pub struct Built {
    pub scene: Scene,
    pub inlets: InletRunner,
    /// Critical-step estimate before the safety factor, s.
    pub critical_time_step: f64,
    /// The machine the scenario runs on (`[crusher]`, `[brazilian]`, `[ucs]`, `[triaxial]`, `[impact_crusher]`), if
    /// any: the run drives it through the `Machine` trait only.
    pub machine: Option<Box<dyn crate::machine::Machine>>,
    /// Replacement breakage, for a scenario with `[[breakage]]` tables.
    pub breakage: Option<crate::breakage::replace::Replacement>,
}

/// Inlets create spheres over time; their progress and RNG are part of a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct InletRunner {
    pub inlets: Vec<InletState>,
    pub rng: Xoshiro256PlusPlus,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct InletState {
    pub material: u16,
    pub rate: f64,
    pub count: usize,
    pub start: f64,
    pub lo: Vec3,
    pub hi: Vec3,
    pub radius: RadiusRule,
    pub velocity: Vec3,
    pub created: usize,
}

impl InletRunner {
    /// Creates the spheres due by the scene's current time (those that do not fit yet are
    /// retried at the next call).
    pub fn apply(&mut self, scene: &mut Scene) {
        for inlet in &mut self.inlets {
            if scene.time < inlet.start || inlet.created >= inlet.count {
                continue;
            }
            let due = (((scene.time - inlet.start) * inlet.rate).floor() as usize + 1).min(inlet.count);
            if due <= inlet.created {
                continue;
            }
            let mut placer = Placer::new(2.0 * inlet.radius.max().max(scene.particles.max_radius()));
            let reach = scene.particles.max_radius() + inlet.radius.max();
            for i in 0..scene.particles.len() {
                let p = scene.particles.pos[i];
                if (0..3).all(|k| p[k] > inlet.lo[k] - reach && p[k] < inlet.hi[k] + reach) {
                    placer.add(p, scene.particles.radius[i]);
                }
            }
            while inlet.created < due {
                let r = inlet.radius.sample(&mut self.rng);
                match placer.try_place(&inlet.lo, &inlet.hi, r, &mut self.rng, 50) {
                    Some(p) => {
                        // Materials were checked at build time.
                        let _ = scene.add_particle(p, inlet.velocity, r, inlet.material, NO_CLUSTER);
                        inlet.created += 1;
                    }
                    None => break,
                }
            }
        }
    }

    pub fn pending(&self) -> usize {
        self.inlets.iter().map(|i| i.count - i.created).sum()
    }
}

fn radius_rule(r: Option<f64>, a: Option<f64>, b: Option<f64>) -> RadiusRule {
    match (r, a, b) {
        (Some(r), _, _) => RadiusRule::Fixed(r),
        (None, Some(a), Some(b)) => RadiusRule::Uniform(a, b),
        _ => unreachable!("validated"),
    }
}

fn motion(m: &MotionCfg) -> Motion {
    match m {
        MotionCfg::Fixed => Motion::Fixed,
        MotionCfg::Translate { velocity } => Motion::Translate { velocity: vec3(*velocity) },
        MotionCfg::Rotate { point, axis, rate, rpm } => Motion::Rotate { point: vec3(*point), axis: vec3(*axis), rate: MotionCfg::rotation_rate(*rate, *rpm) },
        MotionCfg::Oscillate { amplitude, frequency_hz } => Motion::Oscillate { amplitude: vec3(*amplitude), frequency: *frequency_hz },
        MotionCfg::Compose { parts } => Motion::Compose(parts.iter().map(motion).collect()),
    }
}

/// Critical time step: the Rayleigh step `π R √(ρ/G) / (0.1631ν + 0.8766)` for materials in
/// Hertz–Mindlin pairs and `√(m/k)` of the stiffest linear/hysteretic spring, both for the
/// smallest sphere of each material (DESIGN §4.3).
pub fn time_step_estimate(table: &InteractionTable, min_radius_of: &[Option<f64>]) -> f64 {
    let n = table.n_materials();
    let mut dt = f64::INFINITY;
    for a in 0..n {
        let Some(r) = min_radius_of[a] else { continue };
        let m = &table.materials[a];
        let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let sphere = crate::contact::Sphere { radius: r, mass, density: m.density, shear_modulus: m.shear_modulus(), poisson_ratio: m.poisson_ratio };
        for b in 0..n {
            // Each law its own estimate.
            if let Some(t) = table.get(a, b).and_then(|model| model.law().critical_time_step(&sphere)) {
                dt = dt.min(t);
            }
        }
    }
    dt
}

/// Uniform random rotation (Shoemake 1992, from three uniform numbers).
pub fn random_rotation(rng: &mut impl rand::Rng) -> nalgebra::UnitQuaternion<f64> {
    use rand::RngExt;
    let (u1, u2, u3): (f64, f64, f64) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
    let tau = 2.0 * std::f64::consts::PI;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(b * (tau * u3).cos(), a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin()))
}

pub fn build(loaded: &LoadedScenario) -> Result<Built, ConfigError> {
    build_with(loaded, None)
}

/// As [`build`], with a machine given by code (`extra`) beside the scenario's tables: how a
/// machine is tried out before it has a table of its own (tests/machine_plugin.rs).
pub fn build_with(loaded: &LoadedScenario, extra: Option<&dyn crate::machine::MachineCfg>) -> Result<Built, ConfigError> {
    let s = &loaded.scenario;
    let file = loaded.file.as_path();
    let base = loaded.base_dir();
    let materials: Vec<Material> = s.materials.iter().map(|m| Material { name: m.name.clone(), density: m.density, youngs_modulus: m.youngs_modulus, poisson_ratio: m.poisson_ratio }).collect();
    let mut table = InteractionTable::new(materials.clone());
    let names: Vec<String> = materials.iter().map(|m| m.name.clone()).collect();
    let idx = |name: &str| names.iter().position(|n| n == name).expect("validated material") as u16;
    for it in &s.interactions {
        let [a, b] = it.materials();
        let (ia, ib) = (idx(a) as usize, idx(b) as usize);
        let (ma, mb) = (&materials[ia], &materials[ib]);
        let model = it.params().law(ma, mb);
        table.set(ia, ib, model);
    }

    // The machine (at most one), built in the stages of `machine::build`.
    let mut tables = crate::machine::tables(s);
    tables.extend(extra);
    if tables.len() > 1 {
        let found: Vec<&str> = tables.iter().map(|t| t.section()).collect();
        return Err(ConfigError::invalid(
            file,
            found[1],
            format!("a scenario runs one machine: [crusher], [brazilian], [ucs], [triaxial], [impact_crusher] or [rotary_offset_crusher], not several (found [{}])", found.join("], [")),
        ));
    }
    let densities: Vec<f64> = materials.iter().map(|m| m.density).collect();

    let mut rng = Xoshiro256PlusPlus::seed_from_u64(s.simulation.seed);
    let nmat = materials.len();
    let mut min_radius: Vec<Option<f64>> = vec![None; nmat];
    let mut note_radius = |m: usize, r: f64| {
        min_radius[m] = Some(min_radius[m].map_or(r, |x: f64| x.min(r)));
    };
    let mut max_radius: f64 = 0.0;

    // Particles from CSV files, then random insertions.
    let mut particles = Particles::default();
    for (k, c) in s.csv.iter().enumerate() {
        let path = base.join(&c.file);
        let spheres = particle_csv::read(&path).map_err(|e| ConfigError::invalid(file, format!("particles_csv[{k}].file"), e.to_string()))?;
        let m = idx(&c.material);
        for sp in spheres {
            let vel = c.velocity.map(vec3).unwrap_or(sp.vel);
            let cluster = c.cluster.unwrap_or(sp.cluster);
            particles.push(sp.pos + vec3(c.offset), vel, sp.radius, materials[m as usize].density, m, cluster);
            note_radius(m as usize, sp.radius);
            max_radius = max_radius.max(sp.radius);
        }
    }
    // Rock instances (meta-particles): each copy rotated at random about its centroid and
    // placed so that bounding spheres neither overlap nor leave the region.
    let mut next_cluster = particles.cluster.iter().filter(|&&c| c != NO_CLUSTER).map(|&c| c + 1).max().unwrap_or(0);
    for (k, rc) in s.rocks.iter().enumerate() {
        let path = base.join(&rc.file);
        let spheres = particle_csv::read(&path).map_err(|e| ConfigError::invalid(file, format!("rock[{k}].file"), e.to_string()))?;
        let m = idx(&rc.material);
        let centroid = spheres.iter().map(|s| s.pos * s.radius.powi(3)).sum::<Vec3>() / spheres.iter().map(|s| s.radius.powi(3)).sum::<f64>();
        let bound = spheres.iter().map(|s| (s.pos - centroid).norm() + s.radius).fold(0.0, f64::max);
        let (lo, hi) = (vec3(rc.region.min), vec3(rc.region.max));
        let mut rocks_placed = Placer::new(2.0 * bound);
        for placed in 0..rc.count {
            let at = rocks_placed.try_place(&lo, &hi, bound, &mut rng, 5000).ok_or_else(|| {
                ConfigError::invalid(
                    file,
                    format!("rock[{k}].count"),
                    format!("only {placed} of {} rocks (bounding radius {bound:.4e} m) fit into the region; enlarge it or lower the count", rc.count),
                )
            })?;
            let rot = if rc.random_orientation { random_rotation(&mut rng) } else { nalgebra::UnitQuaternion::identity() };
            for sp in &spheres {
                let x = at + rot * (sp.pos - centroid);
                particles.push(x, vec3(rc.velocity), sp.radius, materials[m as usize].density, m, next_cluster);
                note_radius(m as usize, sp.radius);
                max_radius = max_radius.max(sp.radius);
            }
            next_cluster += 1;
        }
    }
    // The machine's own spheres (the crusher's feed and choke).
    let mut walls = Vec::new();
    let mut staged = Vec::new();
    for cfg in &tables {
        let first = particles.len();
        let mut w = crate::machine::Workshop { file, base: &base, names: &names, densities: &densities, particles: &mut particles, next_cluster: &mut next_cluster, rng: &mut rng, walls: &mut walls };
        staged.push(cfg.start(&mut w)?);
        for k in first..particles.len() {
            note_radius(particles.material[k] as usize, particles.radius[k]);
            max_radius = max_radius.max(particles.radius[k]);
        }
    }
    let mut placer_cell: f64 = particles.max_radius();
    for ins in &s.inserts {
        placer_cell = placer_cell.max(radius_rule(ins.radius, ins.radius_min, ins.radius_max).max());
    }
    let mut placer = Placer::new((2.0 * placer_cell).max(1e-9));
    for i in 0..particles.len() {
        placer.add(particles.pos[i], particles.radius[i]);
    }
    for (k, ins) in s.inserts.iter().enumerate() {
        let rule = radius_rule(ins.radius, ins.radius_min, ins.radius_max);
        let m = idx(&ins.material);
        let (lo, hi) = (vec3(ins.region.min), vec3(ins.region.max));
        for placed in 0..ins.count {
            let r = rule.sample(&mut rng);
            let p = placer.try_place(&lo, &hi, r, &mut rng, 2000).ok_or_else(|| {
                ConfigError::invalid(file, format!("insert[{k}].count"), format!("only {placed} of {} spheres fit into the region without overlap; enlarge the region or lower the count", ins.count))
            })?;
            particles.push(p, vec3(ins.velocity), r, materials[m as usize].density, m, ins.cluster.unwrap_or(NO_CLUSTER));
        }
        note_radius(m as usize, rule.min());
        max_radius = max_radius.max(rule.max());
    }
    let mut inlets = Vec::new();
    for inl in &s.inlets {
        let rule = radius_rule(inl.radius, inl.radius_min, inl.radius_max);
        let m = idx(&inl.material);
        note_radius(m as usize, rule.min());
        max_radius = max_radius.max(rule.max());
        inlets.push(InletState {
            material: m,
            rate: inl.rate,
            count: inl.count,
            start: inl.start,
            lo: vec3(inl.region.min),
            hi: vec3(inl.region.max),
            radius: rule,
            velocity: vec3(inl.velocity),
            created: 0,
        });
    }

    // Walls: the scenario's, then the machine's.
    for (k, w) in s.walls.iter().enumerate() {
        match w {
            WallCfg::Plane { name, point, normal, material, motion: mo } => {
                let name = name.clone().unwrap_or_else(|| format!("wall{k}"));
                walls.push(Wall::plane(&name, vec3(*point), vec3(*normal), idx(material), motion(mo)));
            }
            WallCfg::Mesh { name, file: f, unit, offset, closed, material, motion: mo } => {
                let path = base.join(f);
                let mut mesh = TriMesh::load_stl(&path, unit.metres()).map_err(|e| ConfigError::invalid(file, format!("wall[{k}].file"), e.to_string()))?;
                if *closed {
                    mesh.validate_closed(&path).map_err(|e| ConfigError::invalid(file, format!("wall[{k}].file"), format!("{e} (set `closed = false` for an open surface)")))?;
                }
                for v in &mut mesh.vertices {
                    *v += vec3(*offset);
                }
                let name = name.clone().unwrap_or_else(|| format!("wall{k}"));
                walls.push(Wall::mesh(&name, mesh, max_radius.max(1e-9), idx(material), motion(mo)));
            }
            WallCfg::Box { name, min, max, open_top, material } => {
                let base_name = name.clone().unwrap_or_else(|| format!("wall{k}"));
                let (lo, hi) = (vec3(*min), vec3(*max));
                let m = idx(material);
                let mut faces = vec![("floor", lo, Vec3::z()), ("x_min", lo, Vec3::x()), ("x_max", hi, -Vec3::x()), ("y_min", lo, Vec3::y()), ("y_max", hi, -Vec3::y())];
                if !open_top {
                    faces.push(("lid", hi, -Vec3::z()));
                }
                for (suffix, p, n) in faces {
                    walls.push(Wall::plane(&format!("{base_name}.{suffix}"), p, n, m, Motion::Fixed));
                }
            }
        }
    }
    let mut walled = Vec::new();
    for stage in staged {
        let mut w = crate::machine::Workshop { file, base: &base, names: &names, densities: &densities, particles: &mut particles, next_cluster: &mut next_cluster, rng: &mut rng, walls: &mut walls };
        walled.push(stage.add_walls(&mut w)?);
    }
    if walls.len() > u16::MAX as usize {
        return Err(ConfigError::invalid(file, "wall", format!("at most {} walls", u16::MAX)));
    }

    // Every pair that can meet needs a law.
    let mut used: Vec<usize> = s.inserts.iter().map(|i| idx(&i.material) as usize).collect();
    used.extend(s.inlets.iter().map(|i| idx(&i.material) as usize));
    used.extend(s.csv.iter().map(|c| idx(&c.material) as usize));
    used.extend(s.rocks.iter().map(|c| idx(&c.material) as usize));
    used.extend(walled.iter().flat_map(|m| m.materials()).map(|m| m as usize));
    used.sort_unstable();
    used.dedup();
    table.check_pairs(&used).map_err(|e| ConfigError::invalid(file, "interaction", e.to_string()))?;
    for w in &walls {
        for &m in &used {
            if table.get(m, w.material as usize).is_none() {
                let e = crate::material::MissingPair { a: materials[m].name.clone(), b: materials[w.material as usize].name.clone() };
                return Err(ConfigError::invalid(file, "interaction", format!("{e} (wall \"{}\")", w.name)));
            }
        }
    }

    // Bonds between spheres of the same cluster, per [[bond]] table (strengths seeded).
    let mut bonds = crate::bond::Bonds::default();
    let mut families = Vec::new();
    for b in &s.bonds {
        use crate::bond::{BondRadius, BondRule, StrengthScatter};
        let m = idx(&b.material);
        let rule = match b.rule {
            BondRuleCfg::ContactRadius => BondRule::ContactRadius(b.contact_radius_factor.expect("validated")),
            BondRuleCfg::Gap => BondRule::Gap(b.gap.expect("validated")),
        };
        let radius = match (b.radius_multiplier, b.bond_radius) {
            (Some(l), _) => BondRadius::Multiplier(l),
            (_, Some(r)) => BondRadius::Fixed(r),
            _ => unreachable!("validated"),
        };
        let scatter = match b.strength_scatter {
            ScatterCfg::None => StrengthScatter::None,
            ScatterCfg::Normal => StrengthScatter::Normal { cov: b.strength_cov.expect("validated") },
            ScatterCfg::Weibull => StrengthScatter::Weibull { modulus: b.weibull_modulus.expect("validated") },
        };
        let params = crate::bond::BondParams { normal_stiffness: b.normal_stiffness, shear_stiffness: b.shear_stiffness, tensile_strength: b.tensile_strength, shear_strength: b.shear_strength };
        let family = crate::bond::BondFamily {
            rule,
            radius,
            params,
            scatter,
            law: crate::bond::BondLaw { damping_ratio: b.damping_ratio, rate: b.rate_strength, model: b.model_law().expect("validated") },
            size: b.size_strength,
        };
        // Only spheres of this material take part.
        let created = crate::bond::create_family(&particles, |k| particles.material[k] == m, &family, &mut rng);
        bonds.append(&created);
        families.push((m, family));
    }

    // Progeny down to a model's min_size must be stable with the run's fixed step.
    let breakage = replacement_models(s, file, &names, &particles)?;
    let mut min_radius = min_radius;
    if let Some(b) = &breakage {
        for (m, model) in b.models.iter().enumerate() {
            if let Some(model) = model {
                let r = 0.5 * model.min_size;
                min_radius[m] = Some(min_radius[m].map_or(r, |x: f64| x.min(r)));
            }
        }
    }
    let mut critical = time_step_estimate(&table, &min_radius);
    if !bonds.is_empty() {
        critical = critical.min(bonds.time_scale(&particles));
    }
    let dt = match s.simulation.time_step {
        Some(dt) if critical.is_finite() && dt > critical && !s.simulation.allow_time_step_above_critical => {
            return Err(ConfigError::invalid(
                file,
                "simulation.time_step",
                format!(
                    "{dt:e} s is above the critical time step {critical:e} s estimated for these materials, sizes and bonds (an explicit step is not scaled by time_step_safety); give at most that, or leave time_step out and set time_step_safety < 1, or set simulation.allow_time_step_above_critical = true to run it anyway"
                ),
            ));
        }
        Some(dt) => dt,
        None => {
            if !critical.is_finite() {
                return Err(ConfigError::invalid(file, "simulation.time_step", "cannot estimate a time step (no sized particles); give one"));
            }
            s.simulation.time_step_safety * critical
        }
    };
    let r_min = min_radius.iter().flatten().cloned().fold(f64::INFINITY, f64::min);
    let skin = s.simulation.skin.unwrap_or(0.2 * r_min);
    let settings = Settings { dt, gravity: vec3(s.simulation.gravity), local_damping: s.simulation.local_damping, skin };
    let mut scene = Scene::new(particles, walls, table, settings).map_err(|e| ConfigError::invalid(file, "simulation", e.to_string()))?;
    if !bonds.is_empty() {
        scene.set_bonds(bonds);
    }
    let finish = crate::machine::Finish { file, seed: s.simulation.seed, particles: &scene.particles, families: &families, breakage: breakage.as_ref() };
    let machine = walled.into_iter().next().map(|m| m.finish(&finish)).transpose()?;
    if let Some(m) = &machine {
        scene.collisions.count_above(&m.impact_thresholds());
    }
    Ok(Built { scene, inlets: InletRunner { inlets, rng }, critical_time_step: critical, machine, breakage })
}

/// The `[[breakage]]` models by material; a bonded material cannot also be replaced, and the
/// smallest progeny must be finer than the material's largest sphere.
fn replacement_models(s: &Scenario, file: &std::path::Path, names: &[String], particles: &crate::particles::Particles) -> Result<Option<crate::breakage::replace::Replacement>, ConfigError> {
    if s.breakage.is_empty() {
        return Ok(None);
    }
    let mut models = vec![None; names.len()];
    for (k, b) in s.breakage.iter().enumerate() {
        let key = format!("breakage[{k}].material");
        let m = names.iter().position(|n| *n == b.material).ok_or_else(|| ConfigError::invalid(file, &key, format!("unknown material \"{}\"; defined materials: {names:?}", b.material)))?;
        if models[m].is_some() {
            return Err(ConfigError::invalid(file, key, format!("material \"{}\" has two breakage models", b.material)));
        }
        if s.bonds.iter().any(|bond| bond.material == b.material) {
            return Err(ConfigError::invalid(file, key, format!("material \"{}\" is bonded ([[bond]]); bonded clusters break by their bonds, so give it no replacement model", b.material)));
        }
        let model = crate::breakage::config::parse(b, k, file)?;
        let mut largest: f64 = 0.0;
        for i in 0..particles.len() {
            if particles.material[i] as usize == m {
                largest = largest.max(2.0 * particles.radius[i]);
            }
        }
        for inlet in &s.inlets {
            if inlet.material == b.material {
                largest = largest.max(2.0 * inlet.radius.or(inlet.radius_max).unwrap_or(0.0));
            }
        }
        if largest > 0.0 && model.min_size >= largest {
            return Err(ConfigError::invalid(
                file,
                format!("breakage[{k}].min_size"),
                format!("{:.4e} m is not below the largest feed sphere of \"{}\" ({largest:.4e} m): no progeny could ever be made", model.min_size, b.material),
            ));
        }
        models[m] = Some(model);
    }
    Ok(Some(crate::breakage::replace::Replacement::new(models, s.simulation.seed)))
}
