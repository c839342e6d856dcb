//! Procedural rock shapes: the convex hull of points on a perturbed ellipsoid (like Rocky's
//! polyhedron generator, DESIGN §4.4), with size, aspect ratios, corner count, roughness and
//! seed. Real scans can be brought as STL instead.

use super::{TriMesh, hull::convex_hull};
use crate::math::Vec3;
use rand::{RngExt, SeedableRng};

#[derive(Clone, Debug, PartialEq)]
pub struct RockSpec {
    /// Largest dimension of the underlying ellipsoid, m.
    pub size: f64,
    /// Intermediate / largest and smallest / largest axis ratios, in (0, 1].
    pub aspect: [f64; 2],
    /// Number of corner points (≥ 4).
    pub corners: usize,
    /// Relative radial perturbation of the corners, in [0, 0.5).
    pub roughness: f64,
    pub seed: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum RockError {
    #[error("rock `{key}`: {message}")]
    Invalid { key: &'static str, message: String },
}

impl RockSpec {
    pub fn validate(&self) -> Result<(), RockError> {
        let bad = |key, message: String| Err(RockError::Invalid { key, message });
        if !(self.size > 0.0 && self.size.is_finite()) {
            return bad("size", format!("must be positive (got {})", self.size));
        }
        for (k, a) in self.aspect.iter().enumerate() {
            if !(*a > 0.0 && *a <= 1.0) {
                return bad("aspect", format!("ratio {k} must be in (0, 1] (got {a})"));
            }
        }
        if self.aspect[1] > self.aspect[0] {
            return bad("aspect", format!("smallest/largest ({}) must not exceed intermediate/largest ({})", self.aspect[1], self.aspect[0]));
        }
        if self.corners < 4 {
            return bad("corners", format!("at least 4 (got {})", self.corners));
        }
        if !(0.0..0.5).contains(&self.roughness) {
            return bad("roughness", format!("must be in [0, 0.5) (got {})", self.roughness));
        }
        Ok(())
    }

    /// Generates the closed, outward-oriented mesh, centred at the origin.
    pub fn generate(&self) -> Result<TriMesh, RockError> {
        self.validate()?;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(self.seed);
        let semi = Vec3::new(0.5 * self.size, 0.5 * self.size * self.aspect[0], 0.5 * self.size * self.aspect[1]);
        let mut pts = Vec::with_capacity(self.corners);
        // Directions from a Fibonacci sphere with random jitter, so corners spread evenly.
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for k in 0..self.corners {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / self.corners as f64 + rng.random_range(-0.3..0.3) / self.corners as f64;
            let z = z.clamp(-1.0, 1.0);
            let phi = golden * k as f64 + rng.random_range(-0.3..0.3);
            let r = (1.0 - z * z).sqrt();
            let dir = Vec3::new(r * phi.cos(), r * phi.sin(), z);
            let scale = 1.0 + self.roughness * rng.random_range(-1.0..1.0);
            pts.push(dir.component_mul(&semi) * scale);
        }
        let mut mesh = convex_hull(&pts).ok_or(RockError::Invalid { key: "corners", message: "points are degenerate".into() })?;
        let (lo, hi) = mesh.bounds();
        let c = (lo + hi) / 2.0;
        for v in &mut mesh.vertices {
            *v -= c;
        }
        Ok(mesh)
    }
}
