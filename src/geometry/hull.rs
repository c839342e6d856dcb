//! 3D convex hull by incremental insertion (O(n²); rock shapes have tens to a few hundred
//! corners). Output triangles are oriented outwards.

use super::TriMesh;
use crate::math::Vec3;
use std::collections::HashMap;

/// Convex hull of `points`; None if they are (nearly) coplanar.
pub fn convex_hull(points: &[Vec3]) -> Option<TriMesh> {
    let n = points.len();
    if n < 4 {
        return None;
    }
    let (lo, hi) = points.iter().fold((points[0], points[0]), |(l, h), p| (l.inf(p), h.sup(p)));
    let eps = 1e-12 * (hi - lo).norm().max(1e-300);
    // Initial tetrahedron: two far points, the point farthest from their line, then from
    // their plane.
    let a = 0;
    let b = (1..n).max_by(|&i, &j| (points[i] - points[a]).norm_squared().total_cmp(&(points[j] - points[a]).norm_squared()))?;
    let ab = points[b] - points[a];
    let c = (0..n).max_by(|&i, &j| ab.cross(&(points[i] - points[a])).norm_squared().total_cmp(&ab.cross(&(points[j] - points[a])).norm_squared()))?;
    let nrm = ab.cross(&(points[c] - points[a]));
    if nrm.norm() <= eps * ab.norm() {
        return None;
    }
    let d = (0..n).max_by(|&i, &j| nrm.dot(&(points[i] - points[a])).abs().total_cmp(&nrm.dot(&(points[j] - points[a])).abs()))?;
    if nrm.dot(&(points[d] - points[a])).abs() <= eps * nrm.norm() {
        return None;
    }
    let centre = (points[a] + points[b] + points[c] + points[d]) / 4.0;
    let orient = |f: [usize; 3]| -> [usize; 3] {
        let nn = (points[f[1]] - points[f[0]]).cross(&(points[f[2]] - points[f[0]]));
        if nn.dot(&(points[f[0]] - centre)) < 0.0 { [f[0], f[2], f[1]] } else { f }
    };
    let mut faces: Vec<[usize; 3]> = vec![orient([a, b, c]), orient([a, b, d]), orient([a, c, d]), orient([b, c, d])];
    for p in 0..n {
        if p == a || p == b || p == c || p == d {
            continue;
        }
        let x = points[p];
        let visible: Vec<bool> = faces
            .iter()
            .map(|f| {
                let nn = (points[f[1]] - points[f[0]]).cross(&(points[f[2]] - points[f[0]]));
                nn.dot(&(x - points[f[0]])) > eps * nn.norm()
            })
            .collect();
        if !visible.iter().any(|&v| v) {
            continue;
        }
        // Horizon: directed edges of visible faces whose reverse is not on a visible face.
        let mut edges: HashMap<(usize, usize), ()> = HashMap::new();
        for (f, &v) in faces.iter().zip(&visible) {
            if v {
                for k in 0..3 {
                    edges.insert((f[k], f[(k + 1) % 3]), ());
                }
            }
        }
        let horizon: Vec<(usize, usize)> = edges.keys().filter(|&&(u, v)| !edges.contains_key(&(v, u))).copied().collect();
        let mut kept: Vec<[usize; 3]> = faces.iter().zip(&visible).filter(|(_, v)| !**v).map(|(f, _)| *f).collect();
        for (u, v) in horizon {
            kept.push([u, v, p]);
        }
        faces = kept;
    }
    // Compact the vertex set to the hull's corners.
    let mut remap = vec![u32::MAX; n];
    let mut mesh = TriMesh::default();
    let mut sorted = faces.clone();
    sorted.sort_unstable();
    for f in &sorted {
        let mut t = [0u32; 3];
        for k in 0..3 {
            if remap[f[k]] == u32::MAX {
                remap[f[k]] = mesh.vertices.len() as u32;
                mesh.vertices.push(points[f[k]]);
            }
            t[k] = remap[f[k]];
        }
        mesh.triangles.push(t);
    }
    Some(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn hull_of_cube_corners_and_interior_points() {
        let mut pts = Vec::new();
        for k in 0..8 {
            pts.push(Vec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64));
        }
        pts.push(Vec3::new(0.5, 0.5, 0.5));
        pts.push(Vec3::new(0.2, 0.7, 0.4));
        let m = convex_hull(&pts).unwrap();
        m.validate_closed(Path::new("hull")).unwrap();
        assert!((m.volume() - 1.0).abs() < 1e-12);
        assert_eq!(m.vertices.len(), 8);
    }
}
