//! Struct-of-arrays store of spheres.

use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// All spheres of a scene, one array per property (cache-friendly force loops).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Particles {
    /// Stable identifier (unchanged by removal of other particles).
    pub id: Vec<u64>,
    pub pos: Vec<Vec3>,
    pub vel: Vec<Vec3>,
    pub omega: Vec<Vec3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// Moment of inertia of a solid sphere, 2/5 m r².
    pub inertia: Vec<f64>,
    pub material: Vec<u16>,
    /// Cluster (bonded rock) id; `u32::MAX` for a free sphere.
    pub cluster: Vec<u32>,
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
    /// A fixed sphere keeps its prescribed velocity and spin (forces do not accelerate it):
    /// clamps, driven boundary particles.
    #[serde(default)]
    pub fixed: Vec<bool>,
    next_id: u64,
}

pub const NO_CLUSTER: u32 = u32::MAX;

/// Cluster ids from here up (below NO_CLUSTER) mark the progeny of one replaced sphere
/// (replacement breakage): one id per breakage event, so a product particle can be traced.
pub const PROGENY_CLUSTER_BASE: u32 = 0xC000_0000;

/// Keeps the elements `k` of `v` with `keep[k]`, in order (particle and bond removal).
pub fn retain_flagged<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = 0;
    v.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Adds a solid sphere of the given density; returns its index.
    pub fn push(&mut self, pos: Vec3, vel: Vec3, radius: f64, density: f64, material: u16, cluster: u32) -> usize {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        self.id.push(self.next_id);
        self.next_id += 1;
        self.pos.push(pos);
        self.vel.push(vel);
        self.omega.push(Vec3::zeros());
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(0.4 * mass * radius * radius);
        self.material.push(material);
        self.cluster.push(cluster);
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
        self.fixed.push(false);
        self.len() - 1
    }

    /// Keeps the particles with `keep[k]`, in order.
    pub fn retain(&mut self, keep: &[bool]) {
        use retain_flagged as filter;
        filter(&mut self.id, keep);
        filter(&mut self.pos, keep);
        filter(&mut self.vel, keep);
        filter(&mut self.omega, keep);
        filter(&mut self.radius, keep);
        filter(&mut self.mass, keep);
        filter(&mut self.inertia, keep);
        filter(&mut self.material, keep);
        filter(&mut self.cluster, keep);
        filter(&mut self.force, keep);
        filter(&mut self.torque, keep);
        filter(&mut self.fixed, keep);
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    pub fn min_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Approximate heap bytes held (for memory reports).
    pub fn heap_bytes(&self) -> usize {
        self.len() * (8 + 5 * std::mem::size_of::<Vec3>() + 3 * 8 + 2 + 4 + 1)
    }
}
