//! Vertical-shaft impact crusher with one or two impellers (seed 002: Chimwani & Bwalya, PFC3D
//! single- and double-rotor impact crusher). A closed cylindrical chamber, impellers built of
//! square bars turning about its axis (a second one stacked on the same shaft, usually
//! counter-rotating), a batch of spheres of one screen size class dropped among them at t = 0.
//!
//! What it measures is the seed's: the energy spectrum of the collisions (the scene's
//! [`crate::scene::spectrum::CollisionSpectrum`], impact energy ½ m* v_n² at first touch) and
//! the number of impacts above the drop-weight threshold energy E_x0 = a·m^b (seed 002 eq. 3,
//! m in grams of a lower-screen-size sphere, eq. 4), counted exactly, both also normalised to
//! one second as the seed does (table 4); the power each rotor draws (Σ F·v of its wall) and
//! its torque about the shaft.

mod config;
pub use config::{ImpactCrusherCfg, ImpactFeedCfg, RotorCfg, ThresholdCfg};

use crate::geometry::TriMesh;
use crate::machine::{Control, Machine};
use crate::math::Vec3;
use crate::output::plot::{Axes, Series, line_plot};
use crate::scene::Scene;
use crate::scene::energy::DissipationSplit;
use serde::Serialize;
use std::path::Path;

/// One impeller as built.
#[derive(Clone, Debug)]
pub struct Rotor {
    pub diameter: f64,
    pub height: f64,
    pub bar: f64,
    /// z of the frame's bottom, m.
    pub bottom: f64,
    /// Angular speed about +z, rad/s (negative: clockwise seen from above).
    pub rate: f64,
    pub blades: usize,
    /// Angle of the first blade at t = 0, rad.
    pub phase: f64,
    /// Its wall in the scene.
    pub wall: usize,
}

impl Rotor {
    /// Speed of the blades' outer edges, m/s: |ω| D/2.
    pub fn tip_speed(&self) -> f64 {
        self.rate.abs() * 0.5 * self.diameter
    }
}

/// The impeller's bars as one mesh in its t = 0 pose (axis z through the origin): per blade a
/// vertical bar at the tip, and a bar from the shaft to it at the top and at the bottom of the
/// frame; a square shaft through the middle. The bars touch but do not overlap, so every face a
/// sphere can reach is a face of the frame.
pub fn rotor_mesh(r: &Rotor) -> TriMesh {
    let (b, tip) = (r.bar, 0.5 * r.diameter);
    let (z0, z1) = (r.bottom, r.bottom + r.height);
    let mut m = TriMesh::default();
    let mut add = |lo: Vec3, hi: Vec3, angle: f64| {
        let (c, s) = (angle.cos(), angle.sin());
        let bar = TriMesh::cuboid(lo, hi);
        let base = m.vertices.len() as u32;
        m.vertices.extend(bar.vertices.iter().map(|v| Vec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)));
        m.triangles.extend(bar.triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    };
    add(Vec3::new(-0.5 * b, -0.5 * b, z0), Vec3::new(0.5 * b, 0.5 * b, z1), 0.0);
    for k in 0..r.blades {
        let a = r.phase + std::f64::consts::TAU * k as f64 / r.blades as f64;
        add(Vec3::new(tip - b, -0.5 * b, z0), Vec3::new(tip, 0.5 * b, z1), a);
        add(Vec3::new(0.5 * b, -0.5 * b, z0), Vec3::new(tip - b, 0.5 * b, z0 + b), a);
        add(Vec3::new(0.5 * b, -0.5 * b, z1 - b), Vec3::new(tip - b, 0.5 * b, z1), a);
    }
    m
}

pub struct ImpactCrusher {
    pub chamber: usize,
    pub rotors: Vec<Rotor>,
    /// E_x0, J, and the lower-screen-size mass it is taken at, kg.
    pub threshold: f64,
    pub lower_mass: f64,
    pub feed_material: u16,
    pub feed_count: usize,
    /// The feed's screen class lower size, m (none for a scenario's own rocks).
    pub lower_size: Option<f64>,
    /// The feed at t = 0 as (sieve size, mass) per rock or sphere.
    pub feed_sizes: Vec<(f64, f64)>,
}

#[derive(Serialize)]
struct RotorSummary {
    wall: String,
    rpm: f64,
    tip_speed_m_s: f64,
    /// Work done by the rotor on the spheres over the run / simulated time, W.
    mean_power_w: f64,
    work_j: f64,
}

#[derive(Serialize)]
struct ImpactSummary {
    simulated_time_s: f64,
    feed_spheres: usize,
    feed_mass_kg: f64,
    threshold_energy_j: f64,
    /// Mass of the lower-screen-size sphere E_x0 is taken at (null for a scenario's own rocks).
    threshold_mass_g: Option<f64>,
    /// Every first touch with impact energy at or above the spectrum's lower edge.
    impacts: u64,
    impacts_particle_particle: u64,
    impacts_particle_wall: u64,
    /// Impacts with energy above E_x0.
    useful_impacts: u64,
    useful_particle_particle: u64,
    useful_particle_wall: u64,
    /// Both per second of simulated time (seed 002 normalises its spectra to 1 s).
    impacts_per_s: f64,
    useful_impacts_per_s: f64,
    /// Largest impact energy recorded (upper edge of its spectrum bin), J.
    largest_impact_energy_j: f64,
    /// Sizes (exact: intermediate principal extent of each cluster; fines pass every sieve).
    f80_mm: Option<f64>,
    p80_mm: Option<f64>,
    p50_mm: Option<f64>,
    /// Mass % of the product finer than the feed's lower screen size (seed 002 §3.1's
    /// "breakage"); for a scenario's own rocks, than its smallest rock.
    broken_percent: f64,
    rotors: Vec<RotorSummary>,
    mean_power_w: f64,
    /// Contact dissipation split into its normal ("impact") and tangential ("shear") parts per
    /// contact type, J (seed 000's shear/impact energies).
    dissipation: Vec<DissipationSplit>,
}

impl ImpactCrusher {
    #[allow(clippy::too_many_arguments)]
    fn new(chamber: usize, rotors: Vec<Rotor>, threshold: f64, lower_mass: f64, feed_material: u16, feed_count: usize, lower_size: Option<f64>) -> ImpactCrusher {
        ImpactCrusher { chamber, rotors, threshold, lower_mass, feed_material, feed_count, lower_size, feed_sizes: Vec::new() }
    }

    /// The chamber's contents at the end as (sieve size, mass): each bonded cluster (a free
    /// sphere is its own) and a replacement model's accounted fines, which pass every sieve.
    fn product(&self, s: &Scene) -> Vec<(f64, f64)> {
        let mut items: Vec<(f64, f64)> =
            crate::clusters::clusters(&s.particles, &s.bonds).into_iter().filter(|c| s.particles.material[c.members[0]] == self.feed_material).map(|c| (c.extents[1], c.mass)).collect();
        items.push((0.0, s.fines_of(self.feed_material)));
        items
    }
}

impl Machine for ImpactCrusher {
    fn name(&self) -> &'static str {
        "impact_crusher"
    }

    fn header(&self) -> Vec<&'static str> {
        vec!["time", "power", "torque_rotor0", "torque_rotor1", "impacts", "useful_impacts", "kinetic_energy"]
    }

    fn after_step(&mut self, _: &mut Scene) -> Control {
        Control::Continue
    }

    fn row(&mut self, s: &Scene) -> Vec<f64> {
        let power: f64 = self.rotors.iter().map(|r| s.walls[r.wall].load.power).sum();
        let torque = |k: usize| self.rotors.get(k).map_or(0.0, |r| s.walls[r.wall].load.torque.z);
        let (pp, pw) = s.collisions.total();
        let (up, uw) = s.collisions.above(0);
        let e = s.energy_report();
        vec![s.time, power, torque(0), torque(1), (pp + pw) as f64, (up + uw) as f64, e.kinetic_translational + e.kinetic_rotational]
    }

    fn impact_thresholds(&self) -> Vec<f64> {
        vec![self.threshold]
    }

    fn finish(&self, s: &Scene, out: &Path) -> anyhow::Result<serde_json::Value> {
        let c = &s.collisions;
        let (pp, pw) = c.total();
        let (up, uw) = c.above(0);
        let t = s.time.max(f64::MIN_POSITIVE);
        let largest = (0..c.particle_count.len()).rev().find(|&k| c.particle_count[k] + c.wall_count[k] > 0).map_or(0.0, |k| c.edges(k).1);
        let rotors: Vec<RotorSummary> = self
            .rotors
            .iter()
            .map(|r| {
                let w = &s.walls[r.wall];
                RotorSummary { wall: w.name.clone(), rpm: r.rate * 60.0 / std::f64::consts::TAU, tip_speed_m_s: r.tip_speed(), mean_power_w: w.work / t, work_j: w.work }
            })
            .collect();
        // At t = 0 (what is left at the end lacks a replacement model's fines).
        let feed_mass: f64 = self.feed_sizes.iter().map(|i| i.1).sum();
        // Cumulative spectrum: impacts per second with energy above E, against E.
        let cumulative = |count: &[u64]| -> Vec<(f64, f64)> {
            let mut above = 0u64;
            let mut pts = Vec::new();
            for k in (0..count.len()).rev() {
                above += count[k];
                if above > 0 {
                    pts.push((c.edges(k).0, above as f64 / t));
                }
            }
            pts.reverse();
            pts
        };
        let all: Vec<u64> = c.particle_count.iter().zip(&c.wall_count).map(|(a, b)| a + b).collect();
        let line = vec![(self.threshold, 0.0), (self.threshold, all.iter().sum::<u64>() as f64 / t)];
        line_plot(
            &out.join("impact_spectrum.png"),
            &Axes { title: "Impact energy spectrum: impacts per second above E", x_label: "impact energy E [J]", y_label: "impacts per second above E", log_x: true },
            &[
                Series { label: "all", points: cumulative(&all) },
                Series { label: "particle-wall", points: cumulative(&c.wall_count) },
                Series { label: "particle-particle", points: cumulative(&c.particle_count) },
                Series { label: "threshold E_x0", points: line },
            ],
        )?;
        // Feed and product sizes (psd.csv).
        let product = self.product(s);
        let psd = crate::psd::FeedProduct::new(&self.feed_sizes, &product);
        psd.write_csv(&out.join("psd.csv"))?;
        let lower = self.lower_size.unwrap_or_else(|| self.feed_sizes.iter().map(|i| i.0).fold(f64::INFINITY, f64::min));
        let total: f64 = product.iter().map(|i| i.1).sum();
        let broken = if total > 0.0 { 100.0 * product.iter().filter(|i| i.0 < lower * (1.0 - 1e-9)).map(|i| i.1).sum::<f64>() / total } else { 0.0 };
        let mm = |v: Option<f64>| v.map(|x| x * 1e3);
        let mut dissipation = vec![s.energy.dissipation_split("particle-particle".into(), None)];
        for w in std::iter::once(self.chamber).chain(self.rotors.iter().map(|r| r.wall)) {
            dissipation.push(s.energy.dissipation_split(format!("particle-{}", s.walls[w].name), Some(w)));
        }
        let summary = ImpactSummary {
            dissipation,
            f80_mm: mm(psd.sizes(80.0).0),
            p80_mm: mm(psd.sizes(80.0).1),
            p50_mm: mm(psd.sizes(50.0).1),
            broken_percent: broken,
            simulated_time_s: s.time,
            feed_spheres: self.feed_count,
            feed_mass_kg: feed_mass,
            threshold_energy_j: self.threshold,
            threshold_mass_g: self.lower_mass.is_finite().then_some(self.lower_mass * 1e3),
            impacts: pp + pw,
            impacts_particle_particle: pp,
            impacts_particle_wall: pw,
            useful_impacts: up + uw,
            useful_particle_particle: up,
            useful_particle_wall: uw,
            impacts_per_s: (pp + pw) as f64 / t,
            useful_impacts_per_s: (up + uw) as f64 / t,
            largest_impact_energy_j: largest,
            mean_power_w: rotors.iter().map(|r| r.mean_power_w).sum(),
            rotors,
        };
        Ok(serde_json::to_value(summary)?)
    }

    fn check_report(&self) -> Option<String> {
        let tips: Vec<String> = self.rotors.iter().map(|r| format!("{:.0} rpm (tip {:.2} m/s)", r.rate * 60.0 / std::f64::consts::TAU, r.tip_speed())).collect();
        let at = if self.lower_mass.is_finite() { format!(" ({:.2} g lower-screen sphere)", self.lower_mass * 1e3) } else { String::new() };
        Some(format!("impact crusher: {} feed spheres, rotors {}, useful impacts above E_x0 = {:.4} J{at}", self.feed_count, tips.join(", "), self.threshold))
    }

    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any> {
        self
    }
}
