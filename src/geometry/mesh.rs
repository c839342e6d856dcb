//! Triangle meshes: STL input/output (ASCII and binary) and validation.

use crate::math::Vec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{path}: cannot read STL: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: STL has no triangles")]
    Empty { path: PathBuf },
    #[error("{path}: mesh is not closed: {count} edge(s) belong to only one triangle (first at {at:?})")]
    NotClosed { path: PathBuf, count: usize, at: [f64; 3] },
    #[error("{path}: mesh is not manifold: an edge at {at:?} is shared by {faces} triangles")]
    NonManifold { path: PathBuf, faces: usize, at: [f64; 3] },
    #[error("{path}: inconsistent orientation: neighbouring triangles traverse the edge at {at:?} in the same direction")]
    Orientation { path: PathBuf, at: [f64; 3] },
    #[error("{path}: enclosed volume is {volume:e} m³; a closed mesh must enclose a positive volume with outward normals")]
    Volume { path: PathBuf, volume: f64 },
    #[error("{path}: {count} degenerate (zero-area) triangle(s)")]
    Degenerate { path: PathBuf, count: usize },
}

impl TriMesh {
    /// Loads an ASCII or binary STL; coordinates are multiplied by `scale` (e.g. 1e-3 for mm).
    pub fn load_stl(path: &Path, scale: f64) -> Result<TriMesh, MeshError> {
        let io = |source| MeshError::Read { path: path.to_path_buf(), source };
        let mut file = std::io::BufReader::new(std::fs::File::open(path).map_err(io)?);
        let indexed = stl_io::read_stl(&mut file).map_err(io)?;
        if indexed.faces.is_empty() {
            return Err(MeshError::Empty { path: path.to_path_buf() });
        }
        let vertices = indexed.vertices.iter().map(|v| Vec3::new(v.0[0] as f64, v.0[1] as f64, v.0[2] as f64) * scale).collect();
        let triangles = indexed.faces.iter().map(|f| [f.vertices[0] as u32, f.vertices[1] as u32, f.vertices[2] as u32]).collect();
        Ok(TriMesh { vertices, triangles })
    }

    /// Writes a binary STL (coordinates divided by `scale`).
    pub fn write_stl(&self, path: &Path, scale: f64) -> std::io::Result<()> {
        let tris: Vec<stl_io::Triangle> = (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                let n = (b - a).cross(&(c - a)).normalize();
                let v = |p: Vec3| stl_io::Vector::new([(p.x / scale) as f32, (p.y / scale) as f32, (p.z / scale) as f32]);
                stl_io::Triangle { normal: v(n * scale), vertices: [v(a), v(b), v(c)] }
            })
            .collect();
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        stl_io::write_stl(&mut f, tris.iter())
    }

    pub fn corners(&self, t: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]]
    }

    /// Unit normal (right-hand rule over the vertex order).
    pub fn normal(&self, t: usize) -> Vec3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(&(c - a)).normalize()
    }

    /// Signed enclosed volume (divergence theorem); positive for outward normals.
    pub fn volume(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        (lo, hi)
    }

    /// Checks that the mesh is closed, manifold, consistently oriented, free of degenerate
    /// triangles and encloses a positive volume. `path` only labels the error.
    pub fn validate_closed(&self, path: &Path) -> Result<(), MeshError> {
        let p = || path.to_path_buf();
        let degenerate = (0..self.triangles.len())
            .filter(|&t| {
                let [a, b, c] = self.corners(t);
                (b - a).cross(&(c - a)).norm() == 0.0
            })
            .count();
        if degenerate > 0 {
            return Err(MeshError::Degenerate { path: p(), count: degenerate });
        }
        // Directed edge counts: a closed, consistently oriented 2-manifold uses each directed
        // edge exactly once and its reverse exactly once.
        let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
        for tri in &self.triangles {
            for k in 0..3 {
                *directed.entry((tri[k], tri[(k + 1) % 3])).or_default() += 1;
            }
        }
        let at = |a: u32| {
            let v = self.vertices[a as usize];
            [v.x, v.y, v.z]
        };
        let mut open = 0;
        let mut first_open = None;
        for (&(a, b), &n) in &directed {
            let back = directed.get(&(b, a)).copied().unwrap_or(0);
            if n > 1 {
                if back + n > 2 {
                    return Err(MeshError::NonManifold { path: p(), faces: n + back, at: at(a) });
                }
                return Err(MeshError::Orientation { path: p(), at: at(a) });
            }
            if back == 0 {
                open += 1;
                first_open.get_or_insert(at(a));
            }
        }
        if open > 0 {
            return Err(MeshError::NotClosed { path: p(), count: open, at: first_open.unwrap() });
        }
        let volume = self.volume();
        if volume <= 0.0 {
            return Err(MeshError::Volume { path: p(), volume });
        }
        Ok(())
    }

    /// A flat rectangle [x0,x1]×[y0,y1] at height z, split into nx×ny squares of two triangles
    /// each, normals +z. Used for walls and tests.
    pub fn grid_rectangle(x0: f64, x1: f64, y0: f64, y1: f64, z: f64, nx: usize, ny: usize) -> TriMesh {
        let mut m = TriMesh::default();
        for j in 0..=ny {
            for i in 0..=nx {
                let x = x0 + (x1 - x0) * i as f64 / nx as f64;
                let y = y0 + (y1 - y0) * j as f64 / ny as f64;
                m.vertices.push(Vec3::new(x, y, z));
            }
        }
        let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
        for j in 0..ny {
            for i in 0..nx {
                m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        m
    }

    /// Closed prism: a counter-clockwise polygon in the xy plane extruded from z0 to z1, caps
    /// fanned from the first vertex (the polygon must be star-shaped from it, e.g. an L).
    pub fn extrude(polygon: &[(f64, f64)], z0: f64, z1: f64) -> TriMesh {
        let n = polygon.len() as u32;
        let mut m = TriMesh::default();
        for &z in &[z0, z1] {
            for &(x, y) in polygon {
                m.vertices.push(Vec3::new(x, y, z));
            }
        }
        for k in 1..n - 1 {
            m.triangles.push([0, k + 1, k]); // bottom, normal −z
            m.triangles.push([n, n + k, n + k + 1]); // top, normal +z
        }
        for k in 0..n {
            let j = (k + 1) % n;
            m.triangles.push([k, j, n + j]);
            m.triangles.push([k, n + j, n + k]);
        }
        m
    }

    /// Closed cylinder of radius r from z = 0 to z = h, its side split into `segments` facets
    /// (lab specimens: Brazilian discs, UCS cylinders).
    pub fn cylinder(r: f64, h: f64, segments: usize) -> TriMesh {
        let poly: Vec<(f64, f64)> = (0..segments.max(3))
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / segments.max(3) as f64;
                (r * a.cos(), r * a.sin())
            })
            .collect();
        TriMesh::extrude(&poly, 0.0, h)
    }

    /// Closed axis-aligned box with outward normals (12 triangles).
    pub fn cuboid(lo: Vec3, hi: Vec3) -> TriMesh {
        let v = |x: usize, y: usize, z: usize| Vec3::new(if x == 0 { lo.x } else { hi.x }, if y == 0 { lo.y } else { hi.y }, if z == 0 { lo.z } else { hi.z });
        let mut m = TriMesh::default();
        for z in 0..2 {
            for y in 0..2 {
                for x in 0..2 {
                    m.vertices.push(v(x, y, z));
                }
            }
        }
        let i = |x: u32, y: u32, z: u32| x + 2 * y + 4 * z;
        let quads = [
            [i(0, 0, 0), i(0, 1, 0), i(1, 1, 0), i(1, 0, 0)], // z = lo, normal −z
            [i(0, 0, 1), i(1, 0, 1), i(1, 1, 1), i(0, 1, 1)], // z = hi
            [i(0, 0, 0), i(1, 0, 0), i(1, 0, 1), i(0, 0, 1)], // y = lo
            [i(0, 1, 0), i(0, 1, 1), i(1, 1, 1), i(1, 1, 0)], // y = hi
            [i(0, 0, 0), i(0, 0, 1), i(0, 1, 1), i(0, 1, 0)], // x = lo
            [i(1, 0, 0), i(1, 1, 0), i(1, 1, 1), i(1, 0, 1)], // x = hi
        ];
        for q in quads {
            m.triangles.push([q[0], q[1], q[2]]);
            m.triangles.push([q[0], q[2], q[3]]);
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuboid_is_closed_with_its_volume() {
        let m = TriMesh::cuboid(Vec3::zeros(), Vec3::new(1.0, 2.0, 3.0));
        m.validate_closed(Path::new("cube")).unwrap();
        assert!((m.volume() - 6.0).abs() < 1e-12);
    }

    #[test]
    fn open_and_flipped_meshes_are_rejected() {
        let mut m = TriMesh::cuboid(Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0));
        m.triangles.pop();
        assert!(matches!(m.validate_closed(Path::new("x")), Err(MeshError::NotClosed { .. })));
        let mut m = TriMesh::cuboid(Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0));
        m.triangles[0].swap(1, 2);
        assert!(matches!(m.validate_closed(Path::new("x")), Err(MeshError::Orientation { .. })));
        let mut m = TriMesh::cuboid(Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0));
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
        assert!(matches!(m.validate_closed(Path::new("x")), Err(MeshError::Volume { .. })));
    }
}
