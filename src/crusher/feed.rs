//! Feed of a crusher: placing rocks in the wedge (the batch at build time, and the choke-fed
//! hopper during the run). Seed 004 §2.2 wants a choke-fed chamber and found its batch too
//! small to reach one; the lab keeps the feed level with a vibrating feeder. Here a level
//! sensor reads the top of the bed (the height above which only one rock's mass of feed lies)
//! every `check_interval`; while it is below `level_height` the hopper zone just above the
//! level is filled with rocks wherever they fit (or with at most `max_rocks_per_check`, the
//! feeder's capacity); or, with `hold_up`, rocks are added until the feed in the machine
//! weighs that much (a regulated feed for a chamber too small to be choke fed). Each check
//! draws from its own seeded stream, so a resumed run inserts exactly the rocks of an
//! uninterrupted one.

use super::{Chamber, Nutation, chamber};
use crate::bond::{BondFamily, Bonds};
use crate::insertion::Placer;
use crate::math::{Mat3, Vec3};
use crate::particles::Particles;
use rand::{Rng, RngExt, SeedableRng};

/// Random placement in the section wedge between the liners, clear of the section walls.
pub struct Wedge<'a> {
    pub chamber: &'a Chamber,
    /// Mantle poses to keep clear of (one at build time; a cycle's worth during the run).
    pub poses: Vec<(Mat3, Vec3)>,
    /// Half the section angle, rad; `full` for a 360° chamber.
    pub half: f64,
    pub full: bool,
    /// Extra clearance from the mantle, m.
    pub margin: f64,
}

impl Wedge<'_> {
    fn inner(&self, th: f64, z0: f64, z1: f64) -> f64 {
        let mut r: f64 = 0.0;
        for (pr, pc) in &self.poses {
            for k in 0..=8 {
                r = r.max(chamber::mantle_radius_world(&self.chamber.mantle, pr, pc, th, z0 + (z1 - z0) * k as f64 / 8.0).unwrap_or(0.0));
            }
        }
        r + self.margin
    }

    fn outer(&self, z0: f64, z1: f64) -> f64 {
        (0..=8).filter_map(|k| self.chamber.concave.radius_at(z0 + (z1 - z0) * k as f64 / 8.0)).fold(f64::INFINITY, f64::min)
    }

    /// A random centre for a bounding sphere of radius b between heights z0 and z1, clear of
    /// the mantle, the concave, the section walls and everything in `placer`; it is added to
    /// `placer`. None after `attempts` failures.
    pub fn place<R: Rng>(&self, rng: &mut R, placer: &mut Placer, z0: f64, z1: f64, b: f64, attempts: usize) -> Option<Vec3> {
        for _ in 0..attempts {
            let z = rng.random_range(z0 + b..(z1 - b).max(z0 + b + 1e-12));
            let th = if self.full { rng.random_range(-std::f64::consts::PI..std::f64::consts::PI) } else { rng.random_range(-self.half..self.half) };
            let (r0, r1) = (self.inner(th, z - b, z + b) + b, self.outer(z - b, z + b) - b);
            if r1 <= r0 {
                continue;
            }
            let rho = rng.random_range(r0..r1);
            // Distance to the nearer section half-plane: ρ sin φ within 90° of it, ρ beyond.
            let phi = self.half - th.abs();
            let clearance = if phi >= std::f64::consts::FRAC_PI_2 { rho } else { rho * phi.sin() };
            if !self.full && clearance < b {
                continue;
            }
            let p = Vec3::new(rho * th.cos(), rho * th.sin(), z);
            if placer.fits(&p, b) {
                placer.add(p, b);
                return Some(p);
            }
        }
        None
    }
}

/// One feed rock as packed: spheres about its centroid, bounding radius, sieve size, mass.
#[derive(Clone, Debug)]
pub struct RockTemplate {
    pub spheres: Vec<(Vec3, f64)>,
    pub bound: f64,
    /// Intermediate extent (sieve size), m.
    pub size: f64,
    pub mass: f64,
    /// Share of the insertions (the batch's `count`).
    pub weight: usize,
    /// Factor on the spheres' masses (1/φ with the density correction, else 1).
    pub mass_scale: f64,
}

/// The choke-fed hopper: keeps the bed's top at `level_height` by adding rocks.
#[derive(Clone, Debug)]
pub struct ContinuousFeed {
    pub templates: Vec<RockTemplate>,
    /// The feed material's bond families (the scenario's [[bond]] tables for it).
    pub families: Vec<BondFamily>,
    pub material: u16,
    pub density: f64,
    pub level_height: f64,
    /// Rocks are placed between the level height and this height, m.
    pub zone_top: f64,
    pub check_interval: f64,
    /// Most rocks one check adds (the feeder's capacity).
    pub max_rocks: usize,
    /// Feed mass kept in the section (kg) instead of the level, if given.
    pub hold_up: Option<f64>,
    pub until: f64,
    pub drop_speed: f64,
    pub seed: u64,
    pub section_half: f64,
    pub full_circle: bool,
}

/// A rock to add: sphere positions (world), radii, and its size and mass for the feed record.
pub struct NewRock {
    pub spheres: Vec<(Vec3, f64)>,
    pub size: f64,
    pub mass: f64,
    pub mass_scale: f64,
}

impl ContinuousFeed {
    /// The bed's top: the height above which only one mean rock's mass of feed lies (a rock
    /// in flight from the hopper does not read as a full chamber), m; −∞ without feed. Only
    /// spheres up to the zone's top count: anything higher was thrown up, it is not bed.
    pub fn level(&self, p: &Particles) -> f64 {
        let mut zm: Vec<(f64, f64)> = (0..p.len()).filter(|&k| p.material[k] == self.material && p.pos[k].z <= self.zone_top).map(|k| (p.pos[k].z, p.mass[k])).collect();
        zm.sort_by(|a, b| b.0.total_cmp(&a.0));
        let w: usize = self.templates.iter().map(|t| t.weight).sum();
        let rock = self.templates.iter().map(|t| t.mass * t.weight as f64).sum::<f64>() / w.max(1) as f64;
        let mut above = 0.0;
        for (z, m) in zm {
            above += m;
            if above > rock {
                return z;
            }
        }
        f64::NEG_INFINITY
    }

    /// How much feed one check may add, kg: nothing while the bed's top reads at the set
    /// level (or the section holds its hold-up), else no limit (level control) or the hold-up's
    /// deficit (the last rock may pass it).
    pub fn wanted(&self, level: f64, feed_in_machine: f64) -> f64 {
        match self.hold_up {
            Some(h) => (h - feed_in_machine).max(0.0),
            None if level < self.level_height => f64::INFINITY,
            None => 0.0,
        }
    }

    /// The rocks of one check (number `check`): the hopper zone filled where rocks fit among
    /// the current particles, at random orientations, templates drawn by their weights, until
    /// `mass` kg were added or the feeder's capacity is reached.
    pub fn fill(&self, check: u64, chamber: &Chamber, nutation: &Nutation, t: f64, p: &Particles, mass: f64) -> Vec<NewRock> {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(crate::output::mixed_hash(&format!("feed {} {check}", self.seed)));
        let big = self.templates.iter().map(|r| r.bound).fold(p.max_radius(), f64::max);
        let classes: Vec<(f64, usize)> = self.templates.iter().map(|t| (t.bound, t.weight)).collect();
        let mut placer = Placer::new(crate::insertion::placer_cell(&classes).max(1e-6));
        for k in 0..p.len() {
            if p.pos[k].z > self.level_height - 2.0 * big {
                placer.add(p.pos[k], p.radius[k]);
            }
        }
        // The mantle over the next cycle (it turns under the zone while rocks settle).
        let cycle = std::f64::consts::TAU / nutation.omega;
        let poses = (0..8).map(|k| crate::walls::RigidMotion::pose(nutation, t + cycle * k as f64 / 8.0)).collect();
        let wedge = Wedge { chamber, poses, half: self.section_half, full: self.full_circle, margin: 0.2e-3 };
        let total: usize = self.templates.iter().map(|t| t.weight).sum();
        let mut out = Vec::new();
        let mut added = 0.0;
        loop {
            let mut pick = rng.random_range(0..total.max(1));
            let tpl = self
                .templates
                .iter()
                .find(|t| {
                    if pick < t.weight {
                        true
                    } else {
                        pick -= t.weight;
                        false
                    }
                })
                .unwrap_or(&self.templates[0]);
            let Some(at) = wedge.place(&mut rng, &mut placer, self.level_height, self.zone_top, tpl.bound, 400) else { break };
            let rot = crate::config::random_rotation(&mut rng);
            out.push(NewRock { spheres: tpl.spheres.iter().map(|(x, r)| (at + rot * x, *r)).collect(), size: tpl.size, mass: tpl.mass, mass_scale: tpl.mass_scale });
            added += tpl.mass;
            if out.len() >= self.max_rocks.min(10_000) || added >= mass {
                break;
            }
        }
        out
    }

    /// Bonds within one new rock whose spheres start at scene index `first` (the scenario's
    /// families for the feed material, strengths from the check's own stream).
    pub fn bonds_of(&self, rock: &NewRock, first: usize, cluster: u32, check: u64, n: usize) -> Bonds {
        let mut one = Particles::default();
        for (x, r) in &rock.spheres {
            one.push(*x, Vec3::zeros(), *r, self.density, self.material, cluster);
        }
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(crate::output::mixed_hash(&format!("feed bonds {} {check} {n}", self.seed)));
        let mut all = Bonds::default();
        for f in &self.families {
            let mut b = crate::bond::create_family(&one, |_| true, f, &mut rng);
            for x in b.i.iter_mut().chain(b.j.iter_mut()) {
                *x += first as u32;
            }
            all.append(&b);
        }
        all
    }
}
