//! The `[rotary_offset_crusher]` table, checked key by key, and its two build stages (the feed
//! particle, then the two discs after the scenario's walls).

use super::{Disc, RotaryOffsetCrusher};
use crate::config::ConfigError;
use crate::machine::{MachineBuild, MachineCfg, MachineFinish, Workshop};
use crate::math::Vec3;
use crate::walls::{Motion, Wall};
use rand::RngExt;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RocCfg {
    /// Diameter of both discs, m (seed 000: 0.5).
    pub disc_diameter: f64,
    /// Vertical gap between the discs at the top disc's rim, m (4 mm).
    pub exit_gap: f64,
    /// Horizontal offset of the top disc's axis from the bottom disc's (along +x), m (10 mm).
    pub offset: f64,
    /// Gap under the rim of the top disc's central feed opening, m: the underside is a cone from
    /// this gap down to `exit_gap` at the rim.
    pub gape: f64,
    /// Diameter of the feed opening in the top disc, m.
    pub feed_opening: f64,
    /// Bottom disc speed, rpm (about +z).
    pub bottom_rpm: f64,
    /// Top disc speed about its own axis, rpm (0: held still, seed 000 case 1; the bottom
    /// disc's: case 2).
    pub top_rpm: f64,
    pub disc_material: String,
    /// Facets around each disc (default 96) and rings of the top disc's cone (default 24).
    pub segments: Option<usize>,
    pub rings: Option<usize>,
    /// One sphere of a screen class; leave it out to feed the scenario's own particles (a
    /// bonded `[[rock]]` placed in the feed opening).
    pub feed: Option<RocFeedCfg>,
}

/// The particle fed: one sphere of a screen class resting on the bottom disc under the feed
/// opening at t = 0 (seed 000's single-particle tests; repeat them with other seeds).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RocFeedCfg {
    pub material: String,
    /// Screen class, m (−19 + 13.2 mm: 0.0132, 0.019); the diameter is drawn uniform between.
    pub size_min: f64,
    pub size_max: f64,
}

impl RocCfg {
    fn check(&self, file: &std::path::Path) -> Result<(), ConfigError> {
        let bad = |key: &str, msg: String| ConfigError::invalid(file, format!("rotary_offset_crusher.{key}"), msg);
        for (k, v) in [("disc_diameter", self.disc_diameter), ("exit_gap", self.exit_gap), ("gape", self.gape), ("feed_opening", self.feed_opening)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(bad(k, format!("must be a positive length in m (got {v})")));
            }
        }
        if !(self.offset >= 0.0 && self.offset < 0.25 * self.disc_diameter) {
            return Err(bad("offset", format!("must be ≥ 0 and below a quarter of the disc diameter (got {} m)", self.offset)));
        }
        if self.gape <= self.exit_gap {
            return Err(bad("gape", format!("must exceed exit_gap ({} m) for the chamber to narrow outwards (got {})", self.exit_gap, self.gape)));
        }
        if self.feed_opening >= 0.5 * self.disc_diameter {
            return Err(bad("feed_opening", format!("must be below half the disc diameter (got {} m)", self.feed_opening)));
        }
        for (k, v) in [("bottom_rpm", self.bottom_rpm), ("top_rpm", self.top_rpm)] {
            if !v.is_finite() {
                return Err(bad(k, "must be finite (rpm)".into()));
            }
        }
        if self.segments.is_some_and(|n| n < 12) || self.rings.is_some_and(|n| n < 2) {
            return Err(bad(if self.segments.is_some_and(|n| n < 12) { "segments" } else { "rings" }, "at least 12 facets around and 2 rings".into()));
        }
        let Some(f) = &self.feed else { return Ok(()) };
        if !(f.size_min > 0.0 && f.size_max >= f.size_min && f.size_max.is_finite()) {
            return Err(bad("feed.size_max", format!("a screen class 0 < size_min ≤ size_max (got {} … {} m)", f.size_min, f.size_max)));
        }
        if f.size_max >= self.gape {
            return Err(bad("feed.size_max", format!("{} m does not pass under the feed opening's rim (gape {} m)", f.size_max, self.gape)));
        }
        if f.size_max >= 0.5 * self.feed_opening {
            return Err(bad("feed.size_max", format!("{} m: the feed opening ({} m) must be at least twice the largest particle", f.size_max, self.feed_opening)));
        }
        Ok(())
    }

    fn discs(&self) -> (Disc, Disc) {
        let rate = |rpm: f64| rpm * std::f64::consts::TAU / 60.0;
        let r = 0.5 * self.disc_diameter;
        (Disc { centre: Vec3::zeros(), radius: r, rate: rate(self.bottom_rpm), wall: 0 }, Disc { centre: Vec3::new(self.offset, 0.0, 0.0), radius: r, rate: rate(self.top_rpm), wall: 0 })
    }
}

impl MachineCfg for RocCfg {
    fn section(&self) -> &'static str {
        "rotary_offset_crusher"
    }

    fn brings_particles(&self) -> bool {
        self.feed.is_some()
    }

    fn start<'a>(&'a self, w: &mut Workshop) -> Result<Box<dyn MachineBuild + 'a>, ConfigError> {
        self.check(w.file)?;
        w.material("rotary_offset_crusher.disc_material", &self.disc_material)?;
        let Some(feed) = &self.feed else {
            // The scenario's own particles: one material, in the feed opening's shaft, above
            // the bottom disc.
            let m = w.sole_material("rotary_offset_crusher")?;
            let p = &*w.particles;
            for k in 0..p.len() {
                let (x, r) = (p.pos[k], p.radius[k]);
                let rho = ((x.x - self.offset).powi(2) + x.y * x.y).sqrt();
                if rho + r >= 0.5 * self.feed_opening || x.z - r <= 0.0 {
                    return Err(ConfigError::invalid(
                        w.file,
                        "rock.region",
                        format!(
                            "a sphere at ({:.4}, {:.4}, {:.4}) m lies outside the feed opening's shaft (within {:.4} m of x = {:.4} m, y = 0, above z = 0)",
                            x.x,
                            x.y,
                            x.z,
                            0.5 * self.feed_opening,
                            self.offset
                        ),
                    ));
                }
            }
            return Ok(Box::new(Staged { cfg: self, material: m }));
        };
        let m = w.material("rotary_offset_crusher.feed.material", &feed.material)?;
        let density = w.densities[m as usize];
        // On the bottom disc under the feed opening, on the top disc's axis (`offset` from the
        // bottom disc's, so the bottom disc drags it outwards at once).
        let r = 0.5 * w.rng.random_range(feed.size_min..=feed.size_max);
        w.particles.push(Vec3::new(self.offset, 0.0, r * 1.001), Vec3::zeros(), r, density, m, *w.next_cluster);
        *w.next_cluster += 1;
        Ok(Box::new(Staged { cfg: self, material: m }))
    }
}

struct Staged<'a> {
    cfg: &'a RocCfg,
    material: u16,
}

impl MachineBuild for Staged<'_> {
    fn add_walls(self: Box<Self>, w: &mut Workshop) -> Result<Box<dyn MachineFinish>, ConfigError> {
        let c = self.cfg;
        let steel = w.material("rotary_offset_crusher.disc_material", &c.disc_material)?;
        let (mut bottom, mut top) = c.discs();
        let reach = c.feed.as_ref().map_or_else(|| w.particles.max_radius().max(1e-4), |f| 0.5 * f.size_max);
        let n = c.segments.unwrap_or(96);
        bottom.wall = w.walls.len();
        w.walls.push(Wall::mesh(
            "roc.bottom_disc",
            super::bottom_disc_mesh(bottom.radius, n, c.rings.unwrap_or(24)),
            reach,
            steel,
            Motion::Rotate { point: bottom.centre, axis: Vec3::z(), rate: bottom.rate },
        ));
        top.wall = w.walls.len();
        let mesh = super::top_disc_mesh(&top, 0.5 * c.feed_opening, c.gape, c.exit_gap, n, c.rings.unwrap_or(24));
        w.walls.push(Wall::mesh("roc.top_disc", mesh, reach, steel, Motion::Rotate { point: top.centre, axis: Vec3::z(), rate: top.rate }));
        let sizes = crate::clusters::sized_by_cluster(w.particles, self.material);
        let feed_mass: f64 = sizes.iter().map(|i| i.1).sum();
        Ok(Box::new(Walled(RotaryOffsetCrusher::new(bottom, top, c.exit_gap, c.gape, 0.5 * c.feed_opening, self.material, feed_mass, sizes))))
    }
}

struct Walled(RotaryOffsetCrusher);

impl MachineFinish for Walled {
    fn materials(&self) -> Vec<u16> {
        vec![self.0.material]
    }

    fn finish(self: Box<Self>, _: &crate::machine::Finish) -> Result<Box<dyn crate::machine::Machine>, ConfigError> {
        Ok(Box::new(self.0))
    }
}
