//! The `[impact_crusher]` table: chamber, rotors, batch feed and the threshold energy of a
//! useful impact, checked key by key; and how it plugs into the scenario builder (its feed
//! spheres in stage 1, the chamber and rotor walls in stage 2).

use super::{ImpactCrusher, Rotor, rotor_mesh};
use crate::config::ConfigError;
use crate::geometry::TriMesh;
use crate::machine::{MachineBuild, MachineCfg, MachineFinish, Workshop};
use crate::math::Vec3;
use crate::walls::{MeshWall, Motion, Wall};
use rand::RngExt;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ImpactCrusherCfg {
    /// Inner diameter of the cylindrical chamber (axis z, floor at z = 0), m (seed 002 table 2:
    /// 0.216).
    pub chamber_diameter: f64,
    /// Inner height, m (0.20); the lid closes it.
    pub chamber_height: f64,
    /// Material of the chamber and the rotors.
    pub wall_material: String,
    /// Facets of the chamber's side (default 96).
    pub segments: Option<usize>,
    #[serde(rename = "rotor")]
    pub rotors: Vec<RotorCfg>,
    /// A batch of spheres of one screen class; leave it out to crush the scenario's own
    /// particles instead (bonded `[[rock]]`s placed clear of the bars).
    pub feed: Option<ImpactFeedCfg>,
    pub threshold: ThresholdCfg,
}

/// One impeller on the chamber's axis: `blades` vertical square bars at its tips, each joined
/// to a central square shaft by a bar at the top and one at the bottom of the frame (seed 002
/// table 2 gives the frame as 0.184 m × 0.179 m of 0.02 m × 0.02 m bars).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RotorCfg {
    /// Tip-to-tip diameter, m.
    pub diameter: f64,
    /// Height of the frame, m.
    pub height: f64,
    /// Side of the square bars, m.
    pub bar: f64,
    /// Height of the frame's bottom above the floor, m (default: centred in the chamber).
    pub bottom: Option<f64>,
    /// Speed, rpm; positive turns counter-clockwise seen from above (+z), negative the other
    /// way (a counter-rotating second rotor).
    pub rpm: f64,
    /// Number of blades, evenly spaced (default 2: a flat frame).
    #[serde(default = "two")]
    pub blades: usize,
    /// Angle of the first blade from +x at t = 0, degrees (default 0).
    #[serde(default)]
    pub phase_deg: f64,
}

fn two() -> usize {
    2
}

/// A batch of spheres of one screen size class placed at random in the chamber at t = 0.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ImpactFeedCfg {
    pub material: String,
    /// Lower and upper screen size, m (e.g. −19.0 + 16.7 mm: 0.0167 and 0.019); diameters are
    /// uniform between them.
    pub size_min: f64,
    pub size_max: f64,
    pub count: usize,
}

/// The threshold energy E_x0 of a useful impact (seed 002 §2.3): given, or from the drop-weight
/// fit E_x0 = a·m^b (eq. 3, m in grams) at the mass of a sphere of the lower screen size
/// (eq. 4, m = π d_L³ ρ / 6).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdCfg {
    /// J
    pub energy: Option<f64>,
    pub a: Option<f64>,
    pub b: Option<f64>,
}

impl ImpactCrusherCfg {
    /// E_x0 in J, and the lower-screen mass in kg it was computed at (NaN with the scenario's
    /// own feed, which has no screen class).
    pub fn threshold_energy(&self, density: f64) -> (f64, f64) {
        let m = self.feed.as_ref().map_or(f64::NAN, |f| std::f64::consts::PI / 6.0 * f.size_min.powi(3) * density);
        match (self.threshold.energy, self.threshold.a, self.threshold.b) {
            (Some(e), _, _) => (e, m),
            (None, Some(a), Some(b)) => (a * (m * 1e3).powf(b), m),
            _ => (f64::NAN, m),
        }
    }

    fn check(&self, file: &std::path::Path) -> Result<(), ConfigError> {
        let bad = |key: &str, msg: String| ConfigError::invalid(file, format!("impact_crusher.{key}"), msg);
        let positive = |key: &str, v: f64| if v > 0.0 && v.is_finite() { Ok(()) } else { Err(bad(key, format!("must be a positive length in m (got {v})"))) };
        positive("chamber_diameter", self.chamber_diameter)?;
        positive("chamber_height", self.chamber_height)?;
        if self.segments.is_some_and(|n| n < 12) {
            return Err(bad("segments", format!("at least 12 facets (got {})", self.segments.unwrap())));
        }
        if self.rotors.is_empty() {
            return Err(bad("rotor", "give at least one [[impact_crusher.rotor]]".into()));
        }
        let (rc, h) = (0.5 * self.chamber_diameter, self.chamber_height);
        let mut spans: Vec<(f64, f64, usize)> = Vec::new();
        for (k, r) in self.rotors.iter().enumerate() {
            let key = |f: &str| format!("rotor[{k}].{f}");
            positive(&key("diameter"), r.diameter)?;
            positive(&key("height"), r.height)?;
            positive(&key("bar"), r.bar)?;
            if r.diameter >= self.chamber_diameter {
                return Err(bad(&key("diameter"), format!("{} m does not fit the chamber (chamber_diameter {} m)", r.diameter, self.chamber_diameter)));
            }
            if 2.0 * r.bar >= 0.5 * r.diameter {
                return Err(bad(&key("bar"), format!("{} m bars leave no arm between the shaft and a {} m tip", r.bar, r.diameter)));
            }
            if r.height < 2.0 * r.bar {
                return Err(bad(&key("height"), format!("{} m is less than two bars ({} m)", r.height, r.bar)));
            }
            if !(1..=12).contains(&r.blades) {
                return Err(bad(&key("blades"), format!("1 to 12 blades (got {})", r.blades)));
            }
            if !r.rpm.is_finite() || !r.phase_deg.is_finite() {
                return Err(bad(&key(if r.rpm.is_finite() { "phase_deg" } else { "rpm" }), "must be finite".into()));
            }
            let z0 = r.bottom.unwrap_or(0.5 * (h - r.height));
            if !(z0 >= 0.0 && z0 + r.height <= h) {
                return Err(bad(&key("bottom"), format!("the frame spans z = {z0} … {} m; it must lie inside the chamber (0 … {h} m)", z0 + r.height)));
            }
            if let Some(&(_, _, j)) = spans.iter().find(|(a, b, _)| z0 < *b && *a < z0 + r.height) {
                return Err(bad(&key("bottom"), format!("overlaps rotor[{j}] in height: rotors on one shaft must be stacked")));
            }
            spans.push((z0, z0 + r.height, k));
        }
        if let Some(f) = &self.feed {
            positive("feed.size_min", f.size_min)?;
            if !(f.size_max >= f.size_min && f.size_max.is_finite()) {
                return Err(bad("feed.size_max", format!("must be at least size_min ({} m; got {})", f.size_min, f.size_max)));
            }
            if 1.05 * f.size_max >= h || 1.05 * f.size_max >= rc {
                return Err(bad("feed.size_max", "spheres this large do not fit the chamber".into()));
            }
            if f.count == 0 {
                return Err(bad("feed.count", "must be at least 1".into()));
            }
        } else if self.threshold.energy.is_none() {
            return Err(bad("threshold", "without [impact_crusher.feed] there is no screen class to take E_x0 = a·m^b at: give `energy` (J)".into()));
        }
        match (self.threshold.energy, self.threshold.a, self.threshold.b) {
            (Some(e), None, None) if e > 0.0 && e.is_finite() => Ok(()),
            (Some(e), None, None) => Err(bad("threshold.energy", format!("must be a positive energy in J (got {e})"))),
            (None, Some(a), Some(b)) if a > 0.0 && b.is_finite() => Ok(()),
            (None, Some(a), Some(_)) => Err(bad("threshold.a", format!("must be positive (got {a})"))),
            _ => Err(bad("threshold", "give either `energy` (J) or the drop-weight fit `a` and `b` of E_x0 = a·m^b (m in g), not both".into())),
        }
    }

    /// Rotor `k` as built: its frame's bottom and its rate (rad/s).
    fn rotor(&self, k: usize) -> Rotor {
        let r = &self.rotors[k];
        Rotor {
            diameter: r.diameter,
            height: r.height,
            bar: r.bar,
            bottom: r.bottom.unwrap_or(0.5 * (self.chamber_height - r.height)),
            rate: r.rpm * std::f64::consts::TAU / 60.0,
            blades: r.blades,
            phase: r.phase_deg.to_radians(),
            wall: 0,
        }
    }

    /// The chamber's side as facets whose mid-lines lie on the nominal diameter (so the inner
    /// surface is nowhere inside it), closed by floor and lid.
    fn chamber_mesh(&self) -> TriMesh {
        let n = self.segments.unwrap_or(96);
        let r = 0.5 * self.chamber_diameter / (std::f64::consts::PI / n as f64).cos();
        TriMesh::cylinder(r, self.chamber_height, n)
    }
}

/// The `[impact_crusher]` table as a machine: its feed spheres (stage 1), then the chamber and
/// one mesh wall per rotor after the scenario's walls (stage 2).
impl MachineCfg for ImpactCrusherCfg {
    fn section(&self) -> &'static str {
        "impact_crusher"
    }

    fn brings_particles(&self) -> bool {
        self.feed.is_some()
    }

    fn start<'a>(&'a self, w: &mut Workshop) -> Result<Box<dyn MachineBuild + 'a>, ConfigError> {
        self.check(w.file)?;
        w.material("impact_crusher.wall_material", &self.wall_material)?;
        // Rotor frames at t = 0: no sphere may start inside or touching one.
        let rotors: Vec<MeshWall> = (0..self.rotors.len()).map(|k| MeshWall::new(rotor_mesh(&self.rotor(k)), self.reach(w.particles))).collect();
        let mut hits = Vec::new();
        let mut in_rotor = |p: &Vec3, r: f64| {
            rotors.iter().any(|mw| {
                hits.clear();
                mw.contacts(p, r, &mut hits);
                !hits.is_empty() || crate::geometry::inside::contains(&mw.mesh, p)
            })
        };
        let (rc, h) = (0.5 * self.chamber_diameter, self.chamber_height);
        let Some(feed) = &self.feed else {
            // The scenario's own particles are the feed: one material, inside the chamber and
            // clear of the bars.
            let m = w.sole_material("impact_crusher")?;
            for k in 0..w.particles.len() {
                let (p, r) = (w.particles.pos[k], w.particles.radius[k]);
                let inside = (p.x * p.x + p.y * p.y).sqrt() + r < rc && p.z > r && p.z + r < h;
                let caught = in_rotor(&p, r);
                if !inside || caught {
                    let place = if caught { "in an impeller" } else { "outside the chamber" };
                    return Err(ConfigError::invalid(
                        w.file,
                        "rock.region",
                        format!(
                            "a sphere at ({:.4}, {:.4}, {:.4}) m starts {place} at t = 0; place the rocks inside the chamber and clear of the bars (at phase 0 the blades lie along ±x within |y| < bar/2)",
                            p.x, p.y, p.z
                        ),
                    ));
                }
            }
            return Ok(Box::new(Staged { cfg: self, feed_material: m, feed_count: w.particles.len(), density: w.densities[m as usize] }));
        };
        let m = w.material("impact_crusher.feed.material", &feed.material)?;
        let density = w.densities[m as usize];
        let mut placed: Vec<(Vec3, f64)> = Vec::new();
        for _ in 0..2000 * feed.count {
            if placed.len() == feed.count {
                break;
            }
            let r = 0.5 * w.rng.random_range(feed.size_min..=feed.size_max);
            let clear = 1.02 * r;
            let (rho, phi) = ((rc - clear) * w.rng.random::<f64>().sqrt(), w.rng.random_range(0.0..std::f64::consts::TAU));
            let p = Vec3::new(rho * phi.cos(), rho * phi.sin(), w.rng.random_range(clear..h - clear));
            if !placed.iter().any(|(q, rq)| (p - q).norm() < 1.02 * (r + rq)) && !in_rotor(&p, clear) {
                placed.push((p, r));
            }
        }
        if placed.len() < feed.count {
            return Err(ConfigError::invalid(w.file, "impact_crusher.feed.count", format!("only {} of {} spheres fit the chamber beside the rotors at t = 0; feed fewer", placed.len(), feed.count)));
        }
        for (p, r) in placed {
            w.particles.push(p, Vec3::zeros(), r, density, m, *w.next_cluster);
            *w.next_cluster += 1;
        }
        Ok(Box::new(Staged { cfg: self, feed_material: m, feed_count: feed.count, density }))
    }
}

impl ImpactCrusherCfg {
    /// The sphere radius the walls' triangle grids are sized for: the feed's largest.
    fn reach(&self, particles: &crate::particles::Particles) -> f64 {
        self.feed.as_ref().map_or_else(|| particles.max_radius().max(1e-4), |f| 0.5 * f.size_max)
    }
}

struct Staged<'a> {
    cfg: &'a ImpactCrusherCfg,
    feed_material: u16,
    feed_count: usize,
    density: f64,
}

impl MachineBuild for Staged<'_> {
    fn add_walls(self: Box<Self>, w: &mut Workshop) -> Result<Box<dyn MachineFinish>, ConfigError> {
        let c = self.cfg;
        let steel = w.material("impact_crusher.wall_material", &c.wall_material)?;
        let reach = c.reach(w.particles);
        let chamber = w.walls.len();
        w.walls.push(Wall::mesh("impact.chamber", c.chamber_mesh(), reach, steel, Motion::Fixed));
        let mut rotors = Vec::new();
        for k in 0..c.rotors.len() {
            let mut r = c.rotor(k);
            r.wall = w.walls.len();
            w.walls.push(Wall::mesh(&format!("impact.rotor{k}"), rotor_mesh(&r), reach, steel, Motion::Rotate { point: Vec3::zeros(), axis: Vec3::z(), rate: r.rate }));
            rotors.push(r);
        }
        let (threshold, lower_mass) = c.threshold_energy(self.density);
        let lower_size = c.feed.as_ref().map(|f| f.size_min);
        Ok(Box::new(Walled(ImpactCrusher::new(chamber, rotors, threshold, lower_mass, self.feed_material, self.feed_count, lower_size))))
    }
}

struct Walled(ImpactCrusher);

impl MachineFinish for Walled {
    fn materials(&self) -> Vec<u16> {
        vec![self.0.feed_material]
    }

    fn finish(self: Box<Self>, f: &crate::machine::Finish) -> Result<Box<dyn crate::machine::Machine>, ConfigError> {
        let mut c = self.0;
        c.feed_sizes = crate::clusters::sized_by_cluster(f.particles, c.feed_material);
        Ok(Box::new(c))
    }
}
