//! Rotary offset crusher (seed 000: Nghipulile, Bwalya, Govender & Simonsen, Rocky DEM,
//! single-particle breakage with Ab–t10): two discs of one diameter, the top one's axis shifted
//! sideways by `offset`, its underside a cone narrowing from the `gape` under its central feed
//! opening to the `exit_gap` at its rim. The bottom disc turns at `bottom_rpm`; the top one is
//! held still (seed 000 case 1) or turns about its own axis (case 2). A particle fed through the
//! opening is dragged outwards by the bottom disc, nipped as the gap closes, and its fragments
//! leave over the rim: whatever falls 20 mm below the bottom disc's face, or passes 50 mm
//! beyond its rim, is discharged (a replacement model's fines when they are booked).
//!
//! Reported as seed 000 does: throughput Q = M_f/τ (τ: the time by which 95 % of the feed mass
//! was discharged), product P80 and reduction ratio, the contact dissipation split into impact
//! (normal) and shear (tangential) parts per contact type (particle–particle, bottom disc, top
//! disc) with their ratio, the specific comminution energy E_cs = (E_impact + E_shear)/(3.6 M_p)
//! (eq. 3, kWh/t with J and g), and the discs' work per feed mass.

mod config;
pub use config::{RocCfg, RocFeedCfg};

use crate::geometry::TriMesh;
use crate::machine::{Control, Machine};
use crate::math::Vec3;
use crate::scene::Scene;
use crate::scene::energy::DissipationSplit;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Below the bottom disc's face, or beyond its rim, by this much: discharged, m.
const FALL: f64 = 0.02;
const BEYOND_RIM: f64 = 0.05;

/// One disc as built: its axis (vertical through `centre`), radius, rate about +z (rad/s).
#[derive(Clone, Debug)]
pub struct Disc {
    pub centre: Vec3,
    pub radius: f64,
    pub rate: f64,
    pub wall: usize,
}

impl Disc {
    /// Speed of its rim, m/s.
    pub fn rim_speed(&self) -> f64 {
        self.rate.abs() * self.radius
    }
}

/// The bottom disc's face: a flat disc of `radius` at z = 0, `rings` bands of `segments`
/// facets round a centre vertex; an open surface, so that nothing can be caught inside a slab
/// (a fragment placed across the face falls through and is discharged).
pub fn bottom_disc_mesh(radius: f64, segments: usize, rings: usize) -> TriMesh {
    let mut m = TriMesh { vertices: vec![Vec3::zeros()], triangles: Vec::new() };
    for i in 1..=rings {
        let rho = radius * i as f64 / rings as f64;
        for k in 0..segments {
            let a = std::f64::consts::TAU * k as f64 / segments as f64;
            m.vertices.push(Vec3::new(rho * a.cos(), rho * a.sin(), 0.0));
        }
    }
    let at = |i: usize, k: usize| if i == 0 { 0 } else { (1 + (i - 1) * segments + k % segments) as u32 };
    for k in 0..segments {
        m.triangles.push([0, at(1, k), at(1, k + 1)]);
    }
    for i in 1..rings {
        for k in 0..segments {
            m.triangles.push([at(i, k), at(i + 1, k), at(i + 1, k + 1)]);
            m.triangles.push([at(i, k), at(i + 1, k + 1), at(i, k + 1)]);
        }
    }
    m
}

/// The top disc's underside: a cone about its own axis from the feed opening's rim (radius
/// `opening`, height `gape`) down to the disc's rim (height `exit_gap`), `rings` bands of
/// `segments` facets; an open surface (particles meet it from below).
pub fn top_disc_mesh(d: &Disc, opening: f64, gape: f64, exit_gap: f64, segments: usize, rings: usize) -> TriMesh {
    let mut m = TriMesh::default();
    for i in 0..=rings {
        let f = i as f64 / rings as f64;
        let (rho, z) = (opening + (d.radius - opening) * f, gape + (exit_gap - gape) * f);
        for k in 0..segments {
            let a = std::f64::consts::TAU * k as f64 / segments as f64;
            m.vertices.push(Vec3::new(d.centre.x + rho * a.cos(), d.centre.y + rho * a.sin(), z));
        }
    }
    let at = |i: usize, k: usize| (i * segments + k % segments) as u32;
    for i in 0..rings {
        for k in 0..segments {
            // Normals downwards, towards the chamber.
            m.triangles.push([at(i, k), at(i + 1, k), at(i + 1, k + 1)]);
            m.triangles.push([at(i, k), at(i + 1, k + 1), at(i, k + 1)]);
        }
    }
    m
}

/// What left the chamber, in order: time, mass, sieve size (0: fines).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct RocState {
    discharged: Vec<(f64, f64, f64)>,
    fines_booked: f64,
}

pub struct RotaryOffsetCrusher {
    pub bottom: Disc,
    pub top: Disc,
    pub exit_gap: f64,
    pub gape: f64,
    pub opening: f64,
    pub material: u16,
    pub feed_mass: f64,
    feed_sizes: Vec<(f64, f64)>,
    state: RocState,
}

#[derive(Serialize)]
struct RocSummary {
    bottom_rpm: f64,
    top_rpm: f64,
    rim_speed_m_s: f64,
    feed_mass_g: f64,
    discharged_mass_g: f64,
    /// Time by which 95 % of the feed mass was discharged (null if it never was), s.
    residence_time_s: Option<f64>,
    /// Q = M_f / τ, kg/h.
    throughput_kg_h: Option<f64>,
    f80_mm: Option<f64>,
    p80_mm: Option<f64>,
    reduction_ratio: Option<f64>,
    /// Impact (normal) and shear (tangential) contact dissipation per contact type, J.
    energy_split: Vec<DissipationSplit>,
    shear_over_impact: f64,
    /// Seed 000 eq. 3: (E_impact + E_shear) / (3.6 M_p), kWh/t (M_p in g).
    specific_comminution_energy_kwh_t: f64,
    /// The discs' work over the run per feed mass, kWh/t.
    specific_input_energy_kwh_t: f64,
    work_bottom_disc_j: f64,
    work_top_disc_j: f64,
}

impl RotaryOffsetCrusher {
    #[allow(clippy::too_many_arguments)]
    fn new(bottom: Disc, top: Disc, exit_gap: f64, gape: f64, opening: f64, material: u16, feed_mass: f64, feed_sizes: Vec<(f64, f64)>) -> Self {
        RotaryOffsetCrusher { bottom, top, exit_gap, gape, opening, material, feed_mass, feed_sizes, state: RocState::default() }
    }

    /// The gap between the discs at horizontal position (x, y), m: the top disc's cone over the
    /// bottom disc's face (z = 0); None over the feed opening or beyond the top disc's rim.
    pub fn gap_at(&self, x: f64, y: f64) -> Option<f64> {
        let rho = ((x - self.top.centre.x).powi(2) + (y - self.top.centre.y).powi(2)).sqrt();
        // (1e-12 m of slack for the rounding of a point built on the cone's edge rings.)
        let tol = 1e-12;
        (rho >= self.opening - tol && rho <= self.top.radius + tol)
            .then(|| self.gape + (self.exit_gap - self.gape) * (rho.clamp(self.opening, self.top.radius) - self.opening) / (self.top.radius - self.opening))
    }

    fn discharged_mass(&self) -> f64 {
        self.state.discharged.iter().map(|d| d.1).sum()
    }

    /// Removes what has left the discs, as whole clusters (a bonded fragment leaves together).
    fn discharge(&mut self, scene: &mut Scene) {
        let p = &scene.particles;
        let gone = |x: &Vec3| {
            let x = x - self.bottom.centre;
            x.z < -FALL || (x.x * x.x + x.y * x.y).sqrt() > self.bottom.radius + BEYOND_RIM
        };
        // Clusters only once some sphere is out.
        if !p.pos.iter().any(gone) {
            return;
        }
        let mut remove = vec![false; p.len()];
        for c in crate::clusters::clusters(p, &scene.bonds) {
            if gone(&c.centroid) {
                for &k in &c.members {
                    remove[k] = true;
                }
                self.state.discharged.push((scene.time, c.mass, c.extents[1]));
            }
        }
        scene.remove_particles(&remove);
    }
}

impl Machine for RotaryOffsetCrusher {
    fn name(&self) -> &'static str {
        "rotary_offset_crusher"
    }

    fn header(&self) -> Vec<&'static str> {
        vec!["time", "discharged_mass", "power_bottom_disc", "power_top_disc", "torque_bottom_disc", "torque_top_disc", "particles"]
    }

    fn after_step(&mut self, scene: &mut Scene) -> Control {
        self.discharge(scene);
        let fines = scene.fines_of(self.material);
        if fines > self.state.fines_booked {
            self.state.discharged.push((scene.time, fines - self.state.fines_booked, 0.0));
            self.state.fines_booked = fines;
        }
        if scene.particles.material.iter().all(|&m| m != self.material) { Control::Stop } else { Control::Continue }
    }

    fn row(&mut self, s: &Scene) -> Vec<f64> {
        let (b, t) = (&s.walls[self.bottom.wall].load, &s.walls[self.top.wall].load);
        vec![s.time, self.discharged_mass(), b.power, t.power, b.torque.z, t.torque.z, s.particles.len() as f64]
    }

    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.state).expect("state serialises")
    }

    fn restore(&mut self, state: serde_json::Value) -> anyhow::Result<()> {
        self.state = serde_json::from_value(state)?;
        Ok(())
    }

    fn finish(&self, s: &Scene, out: &Path) -> anyhow::Result<serde_json::Value> {
        // Residence time: 95 % of the feed mass out.
        let mut cum = 0.0;
        let tau = self.state.discharged.iter().find_map(|d| {
            cum += d.1;
            (cum >= 0.95 * self.feed_mass).then_some(d.0)
        });
        let product: Vec<(f64, f64)> = self.state.discharged.iter().map(|d| (d.2, d.1)).collect();
        let psd = crate::psd::FeedProduct::new(&self.feed_sizes, &product);
        psd.write_csv(&out.join("psd.csv"))?;
        let mut w = csv::Writer::from_path(out.join("discharge.csv"))?;
        w.write_record(["time", "mass", "sieve_size_mm"])?;
        for d in &self.state.discharged {
            w.write_record([d.0.to_string(), d.1.to_string(), (d.2 * 1e3).to_string()])?;
        }
        w.flush()?;
        let e = &s.energy;
        let energy_split = vec![
            e.dissipation_split("particle-particle".into(), None),
            e.dissipation_split("particle-bottom disc".into(), Some(self.bottom.wall)),
            e.dissipation_split("particle-top disc".into(), Some(self.top.wall)),
        ];
        let (impact, shear): (f64, f64) = energy_split.iter().fold((0.0, 0.0), |a, x| (a.0 + x.impact_j, a.1 + x.shear_j));
        let grams = self.feed_mass * 1e3;
        let (wb, wt) = (s.walls[self.bottom.wall].work, s.walls[self.top.wall].work);
        let mm = |v: Option<f64>| v.map(|x| x * 1e3);
        let (f80, p80) = psd.sizes(80.0);
        let rpm = |rate: f64| rate * 60.0 / std::f64::consts::TAU;
        let summary = RocSummary {
            bottom_rpm: rpm(self.bottom.rate),
            top_rpm: rpm(self.top.rate),
            rim_speed_m_s: self.bottom.rim_speed(),
            feed_mass_g: grams,
            discharged_mass_g: self.discharged_mass() * 1e3,
            residence_time_s: tau,
            throughput_kg_h: tau.filter(|t| *t > 0.0).map(|t| self.feed_mass / t * 3600.0),
            f80_mm: mm(f80),
            p80_mm: mm(p80),
            reduction_ratio: f80.zip(p80).map(|(f, p)| f / p),
            energy_split,
            shear_over_impact: shear / impact,
            specific_comminution_energy_kwh_t: (impact + shear) / (3.6 * grams),
            specific_input_energy_kwh_t: (wb + wt) / (3.6 * grams),
            work_bottom_disc_j: wb,
            work_top_disc_j: wt,
        };
        Ok(serde_json::to_value(summary)?)
    }

    fn check_report(&self) -> Option<String> {
        // The gap a particle riding the bottom disc at 0.9 R sees open and close once a turn.
        let r = 0.9 * self.bottom.radius;
        let gap = |x: f64| self.gap_at(x, 0.0).map_or("–".to_string(), |g| format!("{:.1} mm", g * 1e3));
        Some(format!(
            "rotary offset crusher: discs Ø {:.0} mm, bottom rim {:.2} m/s, top disc {:.0} rpm, feed {:.2} g; gap at 0.9 R of the bottom disc {} (+x, towards the offset) … {} (−x)",
            2e3 * self.bottom.radius,
            self.bottom.rim_speed(),
            self.top.rate * 60.0 / std::f64::consts::TAU,
            self.feed_mass * 1e3,
            gap(self.bottom.centre.x + r),
            gap(self.bottom.centre.x - r),
        ))
    }

    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any> {
        self
    }
}
