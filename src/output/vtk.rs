//! VTK XML unstructured-grid files (`.vtu`) and `.pvd` time collections, as ParaView and VTK
//! read them. Written directly: the format needed here (points with arrays, triangles) is a
//! few lines of XML, so no dependency is added for it.

use crate::particles::{NO_CLUSTER, Particles};
use crate::walls::Wall;
use std::fmt::Write as _;
use std::path::Path;

fn data_array(out: &mut String, ty: &str, name: &str, comps: usize, values: impl Iterator<Item = String>) {
    let _ = writeln!(out, "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">");
    for (k, v) in values.enumerate() {
        out.push_str(&v);
        out.push(if k % 9 == 8 { '\n' } else { ' ' });
    }
    out.push_str("\n</DataArray>\n");
}

fn header(out: &mut String, points: usize, cells: usize) {
    out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n");
    let _ = writeln!(out, "<Piece NumberOfPoints=\"{points}\" NumberOfCells=\"{cells}\">");
}

const FOOTER: &str = "</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";

/// Particles as vertex cells with radius, velocity, angular velocity, id, material, cluster,
/// and `applied_force` when a machine applies loads (a triaxial test's membrane: `applied` by
/// particle index, empty for none). In ParaView: Glyph filter, sphere glyph, scale by
/// `radius` (factor 2 for diameter).
pub fn particles_vtu(p: &Particles, applied: &[crate::math::Vec3]) -> String {
    let n = p.len();
    let mut s = String::with_capacity(200 * n + 1000);
    header(&mut s, n, n);
    s.push_str("<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    data_array(&mut s, "Float64", "radius", 1, p.radius.iter().map(|r| r.to_string()));
    data_array(&mut s, "Float64", "velocity", 3, p.vel.iter().flat_map(|v| [v.x, v.y, v.z]).map(|x| x.to_string()));
    data_array(&mut s, "Float64", "angular_velocity", 3, p.omega.iter().flat_map(|v| [v.x, v.y, v.z]).map(|x| x.to_string()));
    data_array(&mut s, "Float64", "force", 3, p.force.iter().flat_map(|v| [v.x, v.y, v.z]).map(|x| x.to_string()));
    if !applied.is_empty() {
        let zero = crate::math::Vec3::zeros();
        data_array(&mut s, "Float64", "applied_force", 3, (0..n).map(|k| applied.get(k).unwrap_or(&zero)).flat_map(|v| [v.x, v.y, v.z]).map(|x| x.to_string()));
    }
    data_array(&mut s, "Int64", "id", 1, p.id.iter().map(|x| x.to_string()));
    data_array(&mut s, "Int32", "material", 1, p.material.iter().map(|x| x.to_string()));
    data_array(&mut s, "Int64", "cluster", 1, p.cluster.iter().map(|&c| if c == NO_CLUSTER { "-1".into() } else { c.to_string() }));
    s.push_str("</PointData>\n<Points>\n");
    data_array(&mut s, "Float64", "Points", 3, p.pos.iter().flat_map(|v| [v.x, v.y, v.z]).map(|x| x.to_string()));
    s.push_str("</Points>\n<Cells>\n");
    data_array(&mut s, "Int64", "connectivity", 1, (0..n).map(|i| i.to_string()));
    data_array(&mut s, "Int64", "offsets", 1, (1..=n).map(|i| i.to_string()));
    data_array(&mut s, "UInt8", "types", 1, (0..n).map(|_| "1".to_string()));
    s.push_str("</Cells>\n");
    s.push_str(FOOTER);
    s
}

/// All walls as triangles (planes drawn as squares of side `plane_size`), cell data `wall`.
pub fn walls_vtu(walls: &[Wall], plane_size: f64) -> String {
    let meshes: Vec<_> = walls.iter().map(|w| w.world_mesh(plane_size)).collect();
    let npts: usize = meshes.iter().map(|m| m.vertices.len()).sum();
    let ntri: usize = meshes.iter().map(|m| m.triangles.len()).sum();
    let mut s = String::new();
    header(&mut s, npts, ntri);
    s.push_str("<CellData Scalars=\"wall\">\n");
    data_array(&mut s, "Int32", "wall", 1, meshes.iter().enumerate().flat_map(|(w, m)| std::iter::repeat_n(w.to_string(), m.triangles.len())));
    s.push_str("</CellData>\n<Points>\n");
    data_array(&mut s, "Float64", "Points", 3, meshes.iter().flat_map(|m| m.vertices.iter().flat_map(|v| [v.x, v.y, v.z])).map(|x| x.to_string()));
    s.push_str("</Points>\n<Cells>\n");
    let mut conn = Vec::with_capacity(3 * ntri);
    let mut base = 0u64;
    for m in &meshes {
        for t in &m.triangles {
            conn.extend(t.iter().map(|&v| (base + v as u64).to_string()));
        }
        base += m.vertices.len() as u64;
    }
    data_array(&mut s, "Int64", "connectivity", 1, conn.into_iter());
    data_array(&mut s, "Int64", "offsets", 1, (1..=ntri).map(|i| (3 * i).to_string()));
    data_array(&mut s, "UInt8", "types", 1, (0..ntri).map(|_| "5".to_string()));
    s.push_str("</Cells>\n");
    s.push_str(FOOTER);
    s
}

/// A `.pvd` collection listing (time, file) frames, so ParaView loads the series with times.
pub fn pvd(frames: &[(f64, String)]) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
    for (t, f) in frames {
        let _ = writeln!(s, "<DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{f}\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

pub fn write(path: &Path, text: &str) -> std::io::Result<()> {
    super::write_atomic(path, text.as_bytes())
}

/// Bonds as line cells between particle centres, with cell data `intact` (0/1), normal force
/// (N, tension > 0), shear force magnitude (N) and bending moment magnitude (N·m). Broken bonds
/// are kept (intact = 0) so a crack pattern can be shown by thresholding.
pub fn bonds_vtu(p: &Particles, b: &crate::bond::Bonds) -> String {
    let n = p.len();
    let nb = b.len();
    let mut s = String::new();
    header(&mut s, n, nb);
    s.push_str("<CellData Scalars=\"normal_force\">\n");
    data_array(&mut s, "Int32", "intact", 1, b.intact.iter().map(|&x| (x as i32).to_string()));
    // Each bond's resultants under its model; with flat joints also the fraction of each
    // interface's elements bonded (1 for an intact parallel bond, 0 for a broken one).
    let loads: Vec<[f64; 4]> = (0..nb).map(|k| b.resultants(k)).collect();
    data_array(&mut s, "Float64", "normal_force", 1, loads.iter().map(|l| l[0].to_string()));
    data_array(&mut s, "Float64", "shear_force", 1, loads.iter().map(|l| l[1].to_string()));
    data_array(&mut s, "Float64", "bending_moment", 1, loads.iter().map(|l| l[2].to_string()));
    if b.any_partial() {
        data_array(&mut s, "Float64", "bonded_elements", 1, loads.iter().map(|l| l[3].to_string()));
    }
    s.push_str("</CellData>\n<Points>\n");
    data_array(&mut s, "Float64", "Points", 3, p.pos.iter().flat_map(|v| [v.x, v.y, v.z]).map(|x| x.to_string()));
    s.push_str("</Points>\n<Cells>\n");
    data_array(&mut s, "Int64", "connectivity", 1, (0..nb).flat_map(|k| [b.i[k].to_string(), b.j[k].to_string()]));
    data_array(&mut s, "Int64", "offsets", 1, (1..=nb).map(|k| (2 * k).to_string()));
    data_array(&mut s, "UInt8", "types", 1, (0..nb).map(|_| "3".to_string()));
    s.push_str("</Cells>\n");
    s.push_str(FOOTER);
    s
}
