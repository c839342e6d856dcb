//! Closest point on a triangle to a point, with the feature (face, edge, vertex) it lies on.
//! Region classification after Ericson, *Real-Time Collision Detection* (2005), §5.1.5.

use crate::math::Vec3;

/// Which part of a triangle the closest point lies on. Edge k joins vertices k and (k+1) mod 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    Face,
    Edge(u8),
    Vertex(u8),
}

/// Barycentric tolerance under which a projection on a triangle's boundary still counts as a
/// face contact; a sphere above a shared edge of a flat mesh then sees two coincident face
/// contacts (merged later) instead of two edge contacts.
const FACE_TOLERANCE: f64 = 1e-9;

/// Closest point of triangle (a, b, c) to p, and the feature it lies on.
pub fn closest_point_on_triangle(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> (Vec3, Feature) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    // Projection inside the face (with tolerance)?
    let n = ab.cross(&ac);
    let n2 = n.norm_squared();
    if n2 > 0.0 {
        let q = p - n * (n.dot(&ap) / n2);
        let u = (b - q).cross(&(c - q)).dot(&n) / n2; // weight of a
        let v = (c - q).cross(&(a - q)).dot(&n) / n2; // weight of b
        let w = 1.0 - u - v;
        if u >= -FACE_TOLERANCE && v >= -FACE_TOLERANCE && w >= -FACE_TOLERANCE {
            return (q, Feature::Face);
        }
    }
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let t = d1 / (d1 - d3);
        return (a + ab * t, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = d2 / (d2 - d6);
        return (a + ac * t, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * t, Feature::Edge(1));
    }
    // Inside by Ericson's test but outside by the tolerant one cannot happen for a
    // non-degenerate triangle; a degenerate one falls back to its nearest vertex.
    let candidates = [(*a, 0u8), (*b, 1), (*c, 2)];
    let (q, k) = candidates.iter().min_by(|x, y| (p - x.0).norm_squared().total_cmp(&(p - y.0).norm_squared())).copied().unwrap();
    (q, Feature::Vertex(k))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_of_a_unit_triangle() {
        let a = Vec3::new(0.0, 0.0, 0.0);
        let b = Vec3::new(1.0, 0.0, 0.0);
        let c = Vec3::new(0.0, 1.0, 0.0);
        let (q, f) = closest_point_on_triangle(&Vec3::new(0.2, 0.2, 1.0), &a, &b, &c);
        assert_eq!(f, Feature::Face);
        assert!((q - Vec3::new(0.2, 0.2, 0.0)).norm() < 1e-15);
        let (q, f) = closest_point_on_triangle(&Vec3::new(0.5, -1.0, 0.3), &a, &b, &c);
        assert_eq!(f, Feature::Edge(0));
        assert!((q - Vec3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
        let (q, f) = closest_point_on_triangle(&Vec3::new(1.0, 1.0, 0.0), &a, &b, &c);
        assert_eq!(f, Feature::Edge(1));
        assert!((q - Vec3::new(0.5, 0.5, 0.0)).norm() < 1e-15);
        let (_, f) = closest_point_on_triangle(&Vec3::new(-1.0, 0.5, 0.0), &a, &b, &c);
        assert_eq!(f, Feature::Edge(2));
        let (q, f) = closest_point_on_triangle(&Vec3::new(2.0, -0.5, 0.0), &a, &b, &c);
        assert_eq!(f, Feature::Vertex(1));
        assert_eq!(q, b);
        let (_, f) = closest_point_on_triangle(&Vec3::new(-1.0, -1.0, 0.0), &a, &b, &c);
        assert_eq!(f, Feature::Vertex(0));
        let (_, f) = closest_point_on_triangle(&Vec3::new(-0.1, 3.0, 0.0), &a, &b, &c);
        assert_eq!(f, Feature::Vertex(2));
        // On the edge itself: a face contact.
        let (_, f) = closest_point_on_triangle(&Vec3::new(0.5, 0.0, 1.0), &a, &b, &c);
        assert_eq!(f, Feature::Face);
    }
}
