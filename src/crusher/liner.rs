//! Liners as surfaces of revolution about the crusher axis (z through the origin): a profile
//! polyline r(z), its triangulation over an azimuth range, and radius queries (DESIGN §4.7).

use crate::geometry::TriMesh;
use crate::math::Vec3;

/// Radius as a function of height, piecewise linear through (r, z) points with z strictly
/// increasing, r ≥ 0 (SI).
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    pub points: Vec<(f64, f64)>,
}

impl Profile {
    /// Checks the polyline; the message names what is wrong.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Profile, String> {
        if points.len() < 2 {
            return Err(format!("needs at least 2 [r, z] points (got {})", points.len()));
        }
        for (k, &(r, z)) in points.iter().enumerate() {
            if !(r >= 0.0 && r.is_finite() && z.is_finite()) {
                return Err(format!("point {k}: r must be ≥ 0 and both finite (got [{r}, {z}])"));
            }
            if k > 0 && z <= points[k - 1].1 {
                return Err(format!("point {k}: z must increase strictly along the profile ({z} after {})", points[k - 1].1));
            }
        }
        Ok(Profile { points })
    }

    pub fn z_range(&self) -> (f64, f64) {
        (self.points[0].1, self.points[self.points.len() - 1].1)
    }

    pub fn max_radius(&self) -> f64 {
        self.points.iter().map(|p| p.0).fold(0.0, f64::max)
    }

    /// r(z), or None outside the profile's height range.
    pub fn radius_at(&self, z: f64) -> Option<f64> {
        let (lo, hi) = self.z_range();
        if z < lo || z > hi {
            return None;
        }
        let k = self.points.partition_point(|p| p.1 <= z).clamp(1, self.points.len() - 1);
        let ((r0, z0), (r1, z1)) = (self.points[k - 1], self.points[k]);
        Some(r0 + (r1 - r0) * (z - z0) / (z1 - z0))
    }

    /// The profile moved up by `dz`.
    pub fn shifted(&self, dz: f64) -> Profile {
        Profile { points: self.points.iter().map(|&(r, z)| (r, z + dz)).collect() }
    }

    /// Triangulated surface over azimuths [θ0, θ1] (rad; a full turn closes the seam), with
    /// edges no longer than `max_edge` along the profile and around. Normals point away from
    /// the axis when `outward`, towards it otherwise.
    pub fn revolve(&self, theta0: f64, theta1: f64, max_edge: f64, outward: bool) -> TriMesh {
        let full = (theta1 - theta0) >= std::f64::consts::TAU - 1e-9;
        // Heights: each profile segment split evenly.
        let mut rings: Vec<(f64, f64)> = vec![self.points[0]];
        for w in self.points.windows(2) {
            let ((r0, z0), (r1, z1)) = (w[0], w[1]);
            let len = ((r1 - r0).powi(2) + (z1 - z0).powi(2)).sqrt();
            let n = (len / max_edge).ceil().max(1.0) as usize;
            for s in 1..=n {
                let f = s as f64 / n as f64;
                rings.push((r0 + (r1 - r0) * f, z0 + (z1 - z0) * f));
            }
        }
        let r_max = self.max_radius().max(max_edge);
        let n_theta = (((theta1 - theta0) * r_max / max_edge).ceil() as usize).max(if full { 12 } else { 2 });
        let columns = if full { n_theta } else { n_theta + 1 };
        let mut mesh = TriMesh::default();
        for &(r, z) in &rings {
            for c in 0..columns {
                let th = theta0 + (theta1 - theta0) * c as f64 / n_theta as f64;
                mesh.vertices.push(Vec3::new(r * th.cos(), r * th.sin(), z));
            }
        }
        let idx = |ring: usize, c: usize| (ring * columns + c % columns) as u32;
        for ring in 0..rings.len() - 1 {
            for c in 0..n_theta {
                let (a, b, cc, d) = (idx(ring, c), idx(ring, c + 1), idx(ring + 1, c + 1), idx(ring + 1, c));
                // Counter-clockwise seen from outside for increasing θ and z.
                let (t1, t2) = ([a, b, cc], [a, cc, d]);
                if outward {
                    mesh.triangles.push(t1);
                    mesh.triangles.push(t2);
                } else {
                    mesh.triangles.push([t1[0], t1[2], t1[1]]);
                    mesh.triangles.push([t2[0], t2[2], t2[1]]);
                }
            }
        }
        // Drop triangles collapsed at the axis (r = 0 rings).
        mesh.triangles.retain(|t| {
            let [p, q, s] = [0, 1, 2].map(|k| mesh.vertices[t[k] as usize]);
            (q - p).cross(&(s - p)).norm() > 1e-30
        });
        mesh
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_meshes() {
        let p = Profile::new(vec![(0.045, 0.0), (0.025, 0.04), (0.0, 0.05)]).unwrap();
        assert!((p.radius_at(0.02).unwrap() - 0.035).abs() < 1e-15);
        assert!(p.radius_at(0.06).is_none());
        let m = p.revolve(0.0, std::f64::consts::TAU, 0.003, true);
        // Every vertex lies on the surface of revolution.
        for v in &m.vertices {
            let r = (v.x * v.x + v.y * v.y).sqrt();
            assert!((r - p.radius_at(v.z).unwrap()).abs() < 1e-12);
        }
        // Outward normals on the lower cone.
        let t = m.triangles[0];
        let n = m.normal(0);
        let c = (m.vertices[t[0] as usize] + m.vertices[t[1] as usize] + m.vertices[t[2] as usize]) / 3.0;
        assert!(n.dot(&Vec3::new(c.x, c.y, 0.0)) > 0.0);
        assert!(Profile::new(vec![(0.01, 0.0), (0.01, 0.0)]).is_err());
    }
}
