//! A finely triangulated flat mesh must act exactly like the analytic plane: the same force
//! history for a sphere hitting a face, an edge and a vertex (no double counting), also when it
//! slides across many triangles (tangential history carried from triangle to triangle).

mod common;
use bpm::Vec3;
use bpm::geometry::TriMesh;
use bpm::walls::{Motion, Wall};
use common::*;

const R: f64 = 1e-3;

fn history(wall: Wall, x0: Vec3, v0: Vec3) -> Vec<Vec3> {
    let mut s = scene(&[(x0, v0, R)], vec![wall], hertz_table(0.6, 0.4, 0.0), settings(2e-7, Vec3::new(0.0, 0.0, -9.81)));
    let mut out = Vec::new();
    for _ in 0..4000 {
        s.step();
        out.push(s.particles.force[0]);
    }
    assert!(out.iter().any(|f| f.z > 1e-3), "the sphere must hit the wall");
    out
}

#[test]
fn triangulated_plane_gives_plane_force_on_face_edge_and_vertex() {
    // 20 mm square, 40 × 40 cells of two triangles: 0.5 mm cells, smaller than the sphere.
    let mesh = TriMesh::grid_rectangle(-0.01, 0.01, -0.01, 0.01, 0.0, 40, 40);
    let cell = 0.02 / 40.0;
    let cases = [
        ("face", Vec3::new(0.3 * cell, 0.1 * cell, 0.0)),
        ("edge", Vec3::new(0.5 * cell, 0.0, 0.0)),
        ("diagonal edge", Vec3::new(0.25 * cell, 0.25 * cell, 0.0)),
        ("vertex", Vec3::new(0.0, 0.0, 0.0)),
    ];
    for (name, at) in cases {
        for v in [Vec3::new(0.0, 0.0, -0.3), Vec3::new(0.2, 0.1, -0.3)] {
            let x0 = at + Vec3::new(0.0, 0.0, R + 1e-5);
            let plane = Wall::plane("plane", Vec3::zeros(), Vec3::z(), 0, Motion::Fixed);
            let a = history(plane, x0, v);
            // The mesh's triangle grid sized for this sphere, and for one 4× smaller (the
            // sphere then gathers several cells, as a large choke ball does in the crusher).
            for reach in [R, 0.25 * R] {
                let tri = Wall::mesh("mesh", mesh.clone(), reach, 0, Motion::Fixed);
                let b = history(tri, x0, v);
                let peak = a.iter().map(|f| f.norm()).fold(0.0, f64::max);
                let worst = a.iter().zip(&b).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max) / peak;
                eprintln!("{name}, v = {v:?}, grid reach {reach:e}: max |ΔF| / peak = {worst:e}");
                assert!(worst < 1e-6, "{name}: mesh force differs from the plane's by {worst:e} of the peak");
            }
        }
    }
}

#[test]
fn closed_box_mesh_contains_a_sphere_like_planes() {
    // A sphere dropped into the corner of a closed cuboid mesh (normals outward, sphere
    // inside: all edges concave from its side) must feel the same as three planes.
    let mesh = TriMesh::cuboid(Vec3::zeros(), Vec3::repeat(0.01));
    let x0 = Vec3::new(R + 2e-5, R + 3e-5, R + 1e-5);
    let v = Vec3::new(-0.2, -0.1, -0.3);
    let planes =
        vec![Wall::plane("z", Vec3::zeros(), Vec3::z(), 0, Motion::Fixed), Wall::plane("x", Vec3::zeros(), Vec3::x(), 0, Motion::Fixed), Wall::plane("y", Vec3::zeros(), Vec3::y(), 0, Motion::Fixed)];
    let mut a = scene(&[(x0, v, R)], planes, hertz_table(0.6, 0.4, 0.0), settings(2e-7, Vec3::new(0.0, 0.0, -9.81)));
    let mut b = scene(&[(x0, v, R)], vec![Wall::mesh("box", mesh, R, 0, Motion::Fixed)], hertz_table(0.6, 0.4, 0.0), settings(2e-7, Vec3::new(0.0, 0.0, -9.81)));
    let mut worst: f64 = 0.0;
    let mut peak: f64 = 0.0;
    for _ in 0..4000 {
        a.step();
        b.step();
        peak = peak.max(a.particles.force[0].norm());
        worst = worst.max((a.particles.force[0] - b.particles.force[0]).norm());
    }
    eprintln!("corner: max |ΔF| / peak = {:e}", worst / peak);
    assert!(worst / peak < 1e-6);
}
