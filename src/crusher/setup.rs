//! Building a crusher from its `[crusher]` table: chamber, nutation, feed rocks placed in the
//! wedge above the gate, choke spheres, and the walls (mantle, concave, section panels, gate).

use super::{Chamber, Crusher, CrusherCfg, CrusherState, HeadSpin, Nutation, config, liner};
use crate::clusters;
use crate::config::ConfigError;
use crate::geometry::TriMesh;
use crate::insertion::Placer;
use crate::math::Vec3;
use crate::output::particle_csv;
use crate::particles::{NO_CLUSTER, Particles};
use crate::walls::{Eccentric, Motion, Wall};
use std::path::Path;

/// What the scenario builder gets: the walls to add and the crusher (wall indices are offsets
/// into the added list until [`Crusher::place_walls`] fixes them).
pub struct CrusherBuild {
    pub crusher: Crusher,
    pub walls: Vec<Wall>,
}

fn err(file: &Path, key: &str, msg: String) -> ConfigError {
    ConfigError::invalid(file, key, msg)
}

/// A copy of a liner mesh moved up by dz.
fn raised(mesh: &TriMesh, dz: f64) -> TriMesh {
    let mut m = mesh.clone();
    for v in &mut m.vertices {
        v.z += dz;
    }
    m
}

/// Builds the chamber, walls and feed; feed spheres are appended to `particles` with new
/// cluster ids from `next_cluster`. `idx` maps a material name to its index.
#[allow(clippy::too_many_arguments)]
pub fn build<R: rand::Rng>(
    cfg: &CrusherCfg,
    file: &Path,
    base: &Path,
    idx: &dyn Fn(&str) -> Option<u16>,
    densities: &[f64],
    particles: &mut Particles,
    next_cluster: &mut u32,
    rng: &mut R,
) -> Result<CrusherBuild, ConfigError> {
    let u = cfg.unit();
    let mat = |key: &str, name: &str| idx(name).ok_or_else(|| err(file, key, format!("unknown material \"{name}\"")));
    let liners = cfg.profiles(file, base)?;
    let (mkey, ckey) = if liners.mantle_mesh.is_some() { ("crusher.mantle_stl", "crusher.concave_stl") } else { ("crusher.mantle_profile", "crusher.concave_profile") };
    let mantle = liner::Profile::new(liners.mantle.clone()).map_err(|m| err(file, mkey, m))?;
    let concave = liner::Profile::new(liners.concave.clone()).map_err(|m| err(file, ckey, m))?;
    let a = cfg.section_angle_deg;
    if !(a > 0.0 && a <= 360.0) {
        return Err(err(file, "crusher.section_angle_deg", format!("must be in (0°, 360°] (got {a})")));
    }
    if !(cfg.eccentric_speed_hz > 0.0 && cfg.eccentric_speed_hz.is_finite()) {
        return Err(err(file, "crusher.eccentric_speed_hz", format!("must be positive (got {})", cfg.eccentric_speed_hz)));
    }
    let css = match (cfg.css, cfg.oss) {
        (Some(css), None) => css,
        // The open side is the closed side plus the throw, both at css_height.
        (None, Some(oss)) if oss > cfg.throw => oss - cfg.throw,
        (None, Some(oss)) => return Err(err(file, "crusher.oss", format!("must exceed crusher.throw ({}) so that css = oss − throw is positive (got {oss})", cfg.throw))),
        (Some(_), Some(_)) => return Err(err(file, "crusher.oss", "give crusher.css or crusher.oss, not both".into())),
        (None, None) => return Err(err(file, "crusher.css", "missing: give the closed side setting crusher.css (or the open side setting crusher.oss)".into())),
    };
    if let Some(p) = cfg.no_load_power {
        if !(p >= 0.0 && p.is_finite()) {
            return Err(err(file, "crusher.no_load_power", format!("must be a power ≥ 0 in W (got {p})")));
        }
    }
    let chamber = Chamber::with_setting(mantle, concave, cfg.pivot_height * u, css * u, cfg.throw * u, cfg.css_height.map(|z| z * u), cfg.exit_height.map(|z| z * u), cfg.setting)
        .map_err(|e| err(file, e.key, e.message))?;
    let omega = std::f64::consts::TAU * cfg.eccentric_speed_hz;
    // Closed side at azimuth θc at t = 0: θc = α0 + π/2 for R = Rz(α0) Rx(γ) Rz(−α0).
    let phase = cfg.initial_closed_side_deg.to_radians() - std::f64::consts::FRAC_PI_2;
    let spin = match cfg.head_spin {
        config::HeadSpinCfg::None => HeadSpin::None,
        config::HeadSpinCfg::Ratio { ratio } => {
            if !ratio.is_finite() {
                return Err(err(file, "crusher.head_spin.ratio", "must be finite".into()));
            }
            HeadSpin::Ratio(ratio)
        }
        config::HeadSpinCfg::Rolling {} => HeadSpin::Ratio(chamber.rolling_ratio().map_err(|e| err(file, e.key, e.message))?),
        config::HeadSpinCfg::Free { inertia, friction_torque, viscous } => {
            if !(inertia > 0.0 && inertia.is_finite()) {
                return Err(err(file, "crusher.head_spin.inertia", format!("must be positive, kg·m² (got {inertia})")));
            }
            if !(friction_torque >= 0.0 && viscous >= 0.0) {
                return Err(err(file, "crusher.head_spin", "friction_torque and viscous must be ≥ 0".into()));
            }
            HeadSpin::Free { inertia, friction_torque, viscous }
        }
    };
    let nutation = Nutation::new(chamber.pivot, chamber.gamma, omega, phase, spin);

    // Feed: rocks placed at random orientations in the wedge above the gate.
    let feed = &cfg.feed;
    let feed_material = mat("crusher.feed.material", &feed.material)?;
    let gate = feed.gate_height * u;
    let fill = feed.fill_height * u;
    if !(fill > 0.0) {
        return Err(err(file, "crusher.feed.fill_height", format!("must be positive (got {})", feed.fill_height)));
    }
    if !(feed.release_time >= 0.0) {
        return Err(err(file, "crusher.feed.release_time", format!("must be ≥ 0 s (got {})", feed.release_time)));
    }
    let (_, hi_z) = chamber.shared_heights();
    if gate <= chamber.exit_height || gate > hi_z {
        return Err(err(file, "crusher.feed.gate_height", format!("must lie above the exit and where both liners exist ({:.2}..{:.2} mm)", chamber.exit_height * 1e3, hi_z * 1e3)));
    }
    let (_, c_top) = chamber.concave.z_range();
    if gate + fill > c_top {
        return Err(err(
            file,
            "crusher.feed.fill_height",
            format!("the feed region reaches {:.2} mm, above the concave's top ({:.2} mm): extend the concave profile upwards (a hopper) or lower fill_height", (gate + fill) * 1e3, c_top * 1e3),
        ));
    }
    let opening = chamber.open_gap(gate).unwrap_or(0.0);
    let half = 0.5 * a.to_radians();
    // Clearance from the mantle where it is at t = 0 (it moves by at most half the throw).
    let wedge = super::feed::Wedge { chamber: &chamber, poses: vec![crate::walls::RigidMotion::pose(&*nutation, 0.0)], half, full: a >= 360.0, margin: 0.2e-3 };
    let mut rocks: Vec<Vec<particle_csv::CsvSphere>> = Vec::new();
    for (k, fr) in feed.rocks.iter().enumerate() {
        let spheres = particle_csv::read(&base.join(&fr.file)).map_err(|e| err(file, &format!("crusher.feed.rocks[{k}].file"), e.to_string()))?;
        if spheres.is_empty() {
            return Err(err(file, &format!("crusher.feed.rocks[{k}].file"), "has no spheres".into()));
        }
        rocks.push(spheres);
    }
    // Centroid and bounding radius of each rock; placement keeps bounding spheres apart.
    let shapes: Vec<(Vec3, f64)> = rocks
        .iter()
        .map(|spheres| {
            let w: f64 = spheres.iter().map(|s| s.radius.powi(3)).sum();
            let centroid = spheres.iter().map(|s| s.pos * s.radius.powi(3)).sum::<Vec3>() / w;
            (centroid, spheres.iter().map(|s| (s.pos - centroid).norm() + s.radius).fold(0.0, f64::max))
        })
        .collect();
    let choke_r = cfg.choke.as_ref().map_or(0.0, |c| c.radius * u);
    let classes: Vec<(f64, usize)> = shapes.iter().zip(&feed.rocks).map(|(s, fr)| (s.1, fr.count)).chain(cfg.choke.as_ref().map(|c| (choke_r, c.count))).collect();
    let mut placer = Placer::new(crate::insertion::placer_cell(&classes).max(1e-6));
    let mut place_in_wedge = |rng: &mut R, z0: f64, z1: f64, b: f64| wedge.place(rng, &mut placer, z0, z1, b, 20000);
    let mut templates = Vec::new();
    let mut feed_sizes = Vec::new();
    let mut feed_mass = 0.0;
    let resolution = fraction_resolution(&rocks, chamber.css);
    let mut solid_fractions = Vec::new();
    for (k, fr) in feed.rocks.iter().enumerate() {
        let spheres = &rocks[k];
        let (centroid, bound) = shapes[k];
        let phi = solid_fraction(file, base, k, fr, feed.mass_correction)?;
        solid_fractions.push(phi);
        let mass_scale = match feed.mass_correction {
            config::MassCorrection::None => 1.0,
            config::MassCorrection::Density => 1.0 / phi,
        };
        // The rock's sieve size (intermediate extent) must pass the chamber opening.
        let mut one = Particles::default();
        for s in spheres {
            one.push(s.pos, Vec3::zeros(), s.radius, densities[feed_material as usize], feed_material, 0);
        }
        let c = clusters::measure(&one, (0..one.len()).collect());
        let rock_mass = c.mass * mass_scale;
        templates.push(super::feed::RockTemplate {
            spheres: spheres.iter().map(|s| (s.pos - centroid, s.radius)).collect(),
            bound,
            size: c.extents[1],
            mass: rock_mass,
            weight: fr.weight.unwrap_or(fr.count),
            mass_scale,
        });
        if c.extents[1] >= opening {
            return Err(err(
                file,
                &format!("crusher.feed.rocks[{k}].file"),
                format!("feed rock size {:.2} mm (intermediate extent) is not smaller than the chamber opening {:.2} mm at the gate height", c.extents[1] * 1e3, opening * 1e3),
            ));
        }
        for placed in 0..fr.count {
            let at = place_in_wedge(rng, gate, gate + fill, bound);
            let Some(at) = at else {
                return Err(err(
                    file,
                    &format!("crusher.feed.rocks[{k}].count"),
                    format!("only {placed} of {} rocks (bounding radius {:.2} mm) fit above the gate in the section; raise fill_height or lower the count", fr.count, bound * 1e3),
                ));
            };
            let rot = crate::config::random_rotation(rng);
            let first = particles.len();
            for s in spheres {
                let x = at + rot * (s.pos - centroid);
                particles.push(x, Vec3::new(0.0, 0.0, -feed.drop_speed), s.radius, densities[feed_material as usize] * mass_scale, feed_material, *next_cluster);
            }
            feed_mass += particles.mass[first..].iter().sum::<f64>();
            feed_sizes.push((c.extents[1], rock_mass));
            *next_cluster += 1;
        }
    }
    // Optional choke spheres above the feed.
    if let Some(ch) = &cfg.choke {
        let m = mat("crusher.choke.material", &ch.material)?;
        let r = ch.radius * u;
        if !(r > 0.0) {
            return Err(err(file, "crusher.choke.radius", format!("must be positive (got {})", ch.radius)));
        }
        // Unbreakable balls that enter the chamber get jammed between the liners, where the
        // prescribed mantle drives them into enormous overlaps: they must stay on top.
        if 2.0 * r <= opening {
            return Err(err(
                file,
                "crusher.choke.radius",
                format!("choke spheres of {:.2} mm diameter would enter the chamber (opening {:.2} mm at the gate) and jam; use a radius above {:.2} mm", 2e3 * r, opening * 1e3, 0.5e3 * opening),
            ));
        }
        let (z0, z1) = (gate + fill, (gate + 2.0 * fill).min(c_top));
        for placed in 0..ch.count {
            let at = place_in_wedge(rng, z0, z1, r);
            if let Some(p) = at {
                particles.push(p, Vec3::zeros(), r, densities[m as usize], m, NO_CLUSTER);
            }
            if at.is_none() {
                return Err(err(file, "crusher.choke.count", format!("only {placed} of {} choke spheres fit above the feed (up to {:.1} mm)", ch.count, z1 * 1e3)));
            }
        }
    }

    // Walls: the mantle (full turn: it may spin), the concave over the section plus a margin,
    // two radial section panels and the gate.
    let edge = cfg.mesh_edge.map_or(2e-3, |e| e * u);
    if !(edge > 0.0) {
        return Err(err(file, "crusher.mesh_edge", format!("must be positive (got {:?})", cfg.mesh_edge)));
    }
    // Triangle grids sized for the fraction spheres; larger (choke) spheres query more cells.
    let reach = (0..particles.len()).filter(|&k| particles.material[k] == feed_material).map(|k| particles.radius[k]).fold(1e-4, f64::max);
    let mantle_mat = mat("crusher.mantle_material", &cfg.mantle_material)?;
    let concave_mat = mat("crusher.concave_material", &cfg.concave_material)?;
    let section_mat = mat("crusher.section_material", &cfg.section_material)?;
    let mut walls = Vec::new();
    // An STL mantle rises with the shaft, an STL concave with its own adjustment (whichever
    // set the CSS; the other moves by 0).
    let mantle_mesh = match &liners.mantle_mesh {
        Some(m) => raised(m, chamber.mantle_shift),
        None => chamber.mantle.revolve(0.0, std::f64::consts::TAU, edge, true),
    };
    let mut mantle_wall = Wall::mesh("mantle", mantle_mesh, reach, mantle_mat, Motion::Custom(nutation.clone()));
    mantle_wall.eccentric = Some(Eccentric { pivot: chamber.pivot });
    walls.push(mantle_wall);
    let (t0, t1) = if a >= 360.0 { (0.0, std::f64::consts::TAU) } else { (-half - 10f64.to_radians(), half + 10f64.to_radians()) };
    let concave_mesh = match &liners.concave_mesh {
        Some(m) => raised(m, chamber.concave_shift),
        None => chamber.concave.revolve(t0, t1, edge, false),
    };
    walls.push(Wall::mesh("concave", concave_mesh, reach, concave_mat, Motion::Fixed));
    let top = particles.pos.iter().map(|p| p.z).fold(c_top, f64::max) + 0.01;
    if a <= 180.0 {
        // A wedge of at most 180° is the intersection of two half-spaces: exact, cheap planes
        // through the axis, normals pointing into the wedge.
        let (s, c) = half.sin_cos();
        walls.push(Wall::plane("section.minus", Vec3::zeros(), Vec3::new(s, c, 0.0), section_mat, Motion::Fixed));
        walls.push(Wall::plane("section.plus", Vec3::zeros(), Vec3::new(s, -c, 0.0), section_mat, Motion::Fixed));
    } else if a < 360.0 {
        // Wider wedges: radial panels (half-planes) as meshes.
        let r_max = chamber.concave.max_radius() + 0.005;
        for (name, th) in [("section.minus", -half), ("section.plus", half)] {
            let z_lo = chamber.exit_height - 0.02;
            let nx = (r_max / edge).ceil() as usize;
            let ny = ((top - z_lo) / edge).ceil() as usize;
            let mut m = TriMesh::grid_rectangle(0.0, r_max, z_lo, top, 0.0, nx.max(1), ny.max(1));
            let (s, c) = f64::sin_cos(th);
            for v in &mut m.vertices {
                *v = Vec3::new(v.x * c, v.x * s, v.y);
            }
            walls.push(Wall::mesh(name, m, reach, section_mat, Motion::Fixed));
        }
    }
    let gate_index = walls.len();
    walls.push(Wall::plane("gate", Vec3::new(0.0, 0.0, gate), Vec3::z(), concave_mat, Motion::Fixed));
    // Mantle area in the section, for the pressure: lateral area of the frustum pieces.
    let mantle_area = chamber
        .mantle
        .points
        .windows(2)
        .map(|w| {
            let ((r0, z0), (r1, z1)) = (w[0], w[1]);
            std::f64::consts::PI * (r0 + r1) * ((r1 - r0).powi(2) + (z1 - z0).powi(2)).sqrt()
        })
        .sum::<f64>()
        * a
        / 360.0;
    let discharge_depth = cfg.discharge_depth.map_or(3e-3, |d| d * u);
    let discharge_interval = cfg.discharge_interval.unwrap_or(1e-4);
    if !(discharge_interval > 0.0) {
        return Err(err(file, "crusher.discharge_interval", format!("must be positive, s (got {discharge_interval})")));
    }
    let continuous = match &feed.continuous {
        None => None,
        Some(cc) => {
            let level = cc.level_height * u;
            let big = templates.iter().map(|t| t.bound).fold(0.0, f64::max);
            let depth = cc.zone_depth.map_or(4.0 * big, |d| d * u);
            if !(level > chamber.exit_height && level < c_top) {
                return Err(err(
                    file,
                    "crusher.feed.continuous.level_height",
                    format!("must lie above the exit and below the concave's top ({:.2}..{:.2} mm)", chamber.exit_height * 1e3, c_top * 1e3),
                ));
            }
            if !(depth >= 2.0 * big) || level + depth > c_top + 1e-12 {
                return Err(err(
                    file,
                    "crusher.feed.continuous.zone_depth",
                    format!("the zone must hold a rock (≥ {:.2} mm, its bounding diameter) and end below the concave's top ({:.2} mm above level_height)", 2e3 * big, (c_top - level) * 1e3),
                ));
            }
            let check = cc.check_interval.unwrap_or(0.5 / cfg.eccentric_speed_hz);
            if !(check > 0.0) {
                return Err(err(file, "crusher.feed.continuous.check_interval", format!("must be positive, s (got {check})")));
            }
            let max_rocks = cc.max_rocks_per_check.unwrap_or(usize::MAX);
            if max_rocks == 0 {
                return Err(err(file, "crusher.feed.continuous.max_rocks_per_check", "must be at least 1 (leave it out for no limit)".into()));
            }
            if let Some(h) = cc.hold_up {
                if !(h > 0.0 && h.is_finite()) {
                    return Err(err(file, "crusher.feed.continuous.hold_up", format!("must be a positive mass, kg in the section (got {h})")));
                }
            }
            Some(super::feed::ContinuousFeed {
                templates,
                families: Vec::new(),
                material: feed_material,
                density: densities[feed_material as usize],
                level_height: level,
                zone_top: level + depth,
                check_interval: check,
                max_rocks,
                hold_up: cc.hold_up,
                until: cc.until.unwrap_or(f64::INFINITY),
                drop_speed: feed.drop_speed,
                seed: 0,
                section_half: half,
                full_circle: a >= 360.0,
            })
        }
    };
    let bond_power = match &cfg.bond_power {
        None => None,
        Some(b) => {
            let km = b.machine_constant.unwrap_or(1.0);
            if !(b.work_index > 0.0 && b.work_index.is_finite()) {
                return Err(err(file, "crusher.bond_power.work_index", format!("must be a positive work index, kWh/t (got {})", b.work_index)));
            }
            if !(km > 0.0 && km.is_finite()) {
                return Err(err(file, "crusher.bond_power.machine_constant", format!("must be positive (got {km})")));
            }
            Some((b.work_index, km))
        }
    };
    let mut steady_rule = super::steady::SteadyRule::default();
    if let Some(st) = &cfg.steady {
        if let Some(m) = st.min_cycles {
            if m < 3 {
                return Err(err(file, "crusher.steady.min_cycles", format!("must be at least 3 cycles (got {m})")));
            }
            steady_rule.min_cycles = m;
        }
        if let Some(d) = st.max_drift {
            if !(d > 0.0 && d < 1.0) {
                return Err(err(file, "crusher.steady.max_drift", format!("must be a fraction in (0, 1) (got {d})")));
            }
            steady_rule.max_drift = d;
        }
    }
    let height_bin = 2e-3;
    let nbins = ((top - chamber.exit_height + 0.02) / height_bin).ceil() as usize + 1;
    let force_grid = super::force_map::ForceMapGrid::new(&chamber.mantle, chamber.exit_height - 0.005);
    let crusher = Crusher {
        state: CrusherState { failures_by_height: vec![0; nbins], spin: nutation.spin_state(), ..Default::default() },
        chamber,
        nutation,
        mantle: 0,
        gate: gate_index,
        section_angle: a,
        scale: 360.0 / a,
        release_time: feed.release_time,
        discharge_depth,
        discharge_interval,
        feed_material,
        feed_mass,
        feed_sizes,
        replaced: false,
        mantle_area,
        height_bin,
        steady_rule,
        continuous,
        bond_power,
        no_load_power: cfg.no_load_power.unwrap_or(0.0),
        force_grid,
        mass_correction: feed.mass_correction,
        solid_fractions,
        resolution,
    };
    Ok(CrusherBuild { crusher, walls })
}

/// The packing's solid fraction of feed rock `k`: the scenario's `solid_fraction`, else the
/// `summary.json` `bpm pack` wrote beside the packing (needed only for the density correction).
fn solid_fraction(file: &Path, base: &Path, k: usize, fr: &config::FeedRock, mode: config::MassCorrection) -> Result<f64, ConfigError> {
    let key = format!("crusher.feed.rocks[{k}].solid_fraction");
    let phi = match fr.solid_fraction {
        Some(phi) => phi,
        None if mode == config::MassCorrection::None => return Ok(f64::NAN),
        None => {
            let summary = base.join(&fr.file).with_file_name("summary.json");
            let text = std::fs::read_to_string(&summary).map_err(|e| {
                err(
                    file,
                    &key,
                    format!(
                        "mass_correction = \"density\" needs the packing's solid fraction: give solid_fraction, or keep the summary.json of `bpm pack` beside the packing ({}: {e})",
                        summary.display()
                    ),
                )
            })?;
            let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(file, &key, format!("{}: {e}", summary.display())))?;
            v.get("solid_fraction").and_then(|x| x.as_f64()).ok_or_else(|| err(file, &key, format!("{} has no numeric solid_fraction", summary.display())))?
        }
    };
    if !(phi > 0.0 && phi <= 1.0) {
        return Err(err(file, &key, format!("must be a solid fraction in (0, 1] (got {phi})")));
    }
    Ok(phi)
}

/// The feed's fraction spheres against the closed side setting (seed 001 eq. 15's k_ms;
/// checked by [`super::FractionResolution::check`] once it is known that the rocks are bonded).
fn fraction_resolution(rocks: &[Vec<particle_csv::CsvSphere>], css: f64) -> super::FractionResolution {
    let radii = || rocks.iter().flatten().map(|s| s.radius);
    let d_max = 2.0 * radii().fold(0.0, f64::max);
    let d_min = 2.0 * radii().fold(f64::INFINITY, f64::min);
    let spheres: usize = rocks.iter().map(|r| r.len()).sum();
    super::FractionResolution {
        largest_diameter_mm: d_max * 1e3,
        smallest_diameter_mm: d_min * 1e3,
        css_over_largest: css / d_max,
        k_ms: css / d_min,
        spheres_per_rock: spheres as f64 / rocks.len().max(1) as f64,
    }
}

/// The `[crusher]` table as a machine of the scenario builder: its feed and choke spheres come
/// after the scenario's CSV particles and rocks; its walls (mantle, concave, panels, gate) after
/// the scenario's.
impl crate::machine::MachineCfg for CrusherCfg {
    fn section(&self) -> &'static str {
        "crusher"
    }
    fn calibration_use(&self) -> crate::machine::CalibrationUse {
        crate::machine::CalibrationUse::Observables
    }

    fn brings_particles(&self) -> bool {
        true
    }

    fn start<'a>(&'a self, w: &mut crate::machine::Workshop) -> Result<Box<dyn crate::machine::MachineBuild + 'a>, ConfigError> {
        let names = w.names;
        let lookup = |name: &str| names.iter().position(|n| n == name).map(|k| k as u16);
        let built = build(self, w.file, w.base, &lookup, w.densities, w.particles, w.next_cluster, w.rng)?;
        // Materials of the spheres it brings now and feeds later (validated names).
        let mut materials: Vec<u16> = std::iter::once(&self.feed.material).chain(self.choke.iter().map(|c| &c.material)).filter_map(|m| lookup(m)).collect();
        materials.dedup();
        Ok(Box::new(Staged { built, materials }))
    }
}

struct Staged {
    built: CrusherBuild,
    materials: Vec<u16>,
}

impl crate::machine::MachineBuild for Staged {
    fn add_walls(self: Box<Self>, w: &mut crate::machine::Workshop) -> Result<Box<dyn crate::machine::MachineFinish>, ConfigError> {
        let Staged { built: CrusherBuild { mut crusher, walls }, materials } = *self;
        crusher.place_walls(w.walls.len());
        w.walls.extend(walls);
        Ok(Box::new(Walled { crusher, materials }))
    }
}

struct Walled {
    crusher: Crusher,
    materials: Vec<u16>,
}

impl crate::machine::MachineFinish for Walled {
    fn materials(&self) -> Vec<u16> {
        self.materials.clone()
    }

    fn finish(self: Box<Self>, f: &crate::machine::Finish) -> Result<Box<dyn crate::machine::Machine>, ConfigError> {
        let mut c = self.crusher;
        // Rocks fed during the run are bonded by the same [[bond]] tables, in their order.
        if let Some(cf) = c.continuous.as_mut() {
            cf.families.extend(f.families.iter().filter(|(m, _)| *m == cf.material).map(|(_, fam)| fam.clone()));
            cf.seed = f.seed;
        }
        // First cluster id above every rock's (progeny and free spheres excluded).
        c.state.next_cluster = f.particles.cluster.iter().filter(|&&k| k < crate::particles::PROGENY_CLUSTER_BASE).map(|&k| k + 1).max().unwrap_or(0);
        c.replaced = f.breakage.is_some_and(|b| b.models.get(c.feed_material as usize).is_some_and(|m| m.is_some()));
        // Fraction spheres (not a replacement model's whole rocks) must be finer than the CSS.
        if !c.replaced {
            c.resolution.check().map_err(|m| ConfigError::invalid(f.file, "crusher.feed.rocks", m))?;
        }
        Ok(Box::new(c))
    }
}
