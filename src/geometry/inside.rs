//! Point-in-mesh test by the generalised winding number (sum of the solid angles of the
//! triangles seen from the point, Van Oosterom & Strackee 1983, over 4π): 1 inside a closed,
//! outward-oriented mesh, 0 outside, robust for non-convex shapes.

use super::TriMesh;
use crate::math::Vec3;

pub fn winding_number(mesh: &TriMesh, p: &Vec3) -> f64 {
    let mut total = 0.0;
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t);
        let (a, b, c) = (a - p, b - p, c - p);
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let num = a.dot(&b.cross(&c));
        let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
        total += 2.0 * num.atan2(den);
    }
    total / (4.0 * std::f64::consts::PI)
}

pub fn contains(mesh: &TriMesh, p: &Vec3) -> bool {
    winding_number(mesh, p) > 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inside_and_outside_of_a_non_convex_l_shape() {
        // Two boxes glued as an L: the notch is outside.
        let a = TriMesh::cuboid(Vec3::zeros(), Vec3::new(2.0, 1.0, 1.0));
        let b = TriMesh::cuboid(Vec3::zeros(), Vec3::new(1.0, 2.0, 1.0));
        let inside_l = |p: &Vec3| contains(&a, p) || contains(&b, p);
        assert!(inside_l(&Vec3::new(0.5, 0.5, 0.5)));
        assert!(inside_l(&Vec3::new(1.5, 0.5, 0.5)));
        assert!(!inside_l(&Vec3::new(1.5, 1.5, 0.5)));
        assert!((winding_number(&a, &Vec3::new(1.0, 0.5, 0.5)) - 1.0).abs() < 1e-12);
        assert!(winding_number(&a, &Vec3::new(3.0, 0.5, 0.5)).abs() < 1e-12);
    }
}
