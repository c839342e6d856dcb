//! Rock shapes and bimodal packings: generated rocks are closed and sized as asked; a packing
//! of a non-convex shape keeps every centre inside, meets its reported bounds, and is the same
//! for the same seed; bad shapes and size parameters are rejected with clear errors.

mod common;
use bpm::geometry::TriMesh;
use bpm::geometry::inside::{contains, winding_number};
use bpm::geometry::rock::RockSpec;
use bpm::packing::{Mix, PackSpec, pack};
use std::path::Path;

fn l_prism() -> TriMesh {
    // An L of 10 mm × 10 mm with a 5 mm × 5 mm notch, 6 mm thick (non-convex).
    let mm = 1e-3;
    let poly = [(0.0, 0.0), (10.0, 0.0), (10.0, 5.0), (5.0, 5.0), (5.0, 10.0), (0.0, 10.0)].map(|(x, y)| (x * mm, y * mm));
    TriMesh::extrude(&poly, 0.0, 6.0 * mm)
}

fn spec(seed: u64) -> PackSpec {
    PackSpec { radius_large: 0.5e-3, radius_small: 0.35e-3, mix: Mix::NumberFractionLarge(0.5), target_fraction: 0.6, overlap_tolerance: 0.02, seed }
}

#[test]
fn generated_rocks_are_closed_and_sized() {
    for seed in 1..6 {
        let s = RockSpec { size: 7e-3, aspect: [0.8, 0.6], corners: 40, roughness: 0.15, seed };
        let m = s.generate().unwrap();
        m.validate_closed(Path::new("rock")).unwrap();
        let (lo, hi) = m.bounds();
        let e = hi - lo;
        // Corners are perturbed by ±15 %: the largest extent stays within that of the size.
        assert!(e.max() > 0.8 * 7e-3 && e.max() < 1.2 * 7e-3, "extent {e:?}");
        assert!(contains(&m, &((lo + hi) / 2.0)));
        assert_eq!(m, s.generate().unwrap(), "same seed, same rock");
    }
    let bad = RockSpec { size: 7e-3, aspect: [0.5, 0.8], corners: 40, roughness: 0.1, seed: 1 };
    let e = bad.generate().unwrap_err().to_string();
    assert!(e.contains("aspect"), "{e}");
    let bad = RockSpec { size: -1.0, aspect: [0.8, 0.6], corners: 40, roughness: 0.1, seed: 1 };
    assert!(bad.generate().unwrap_err().to_string().contains("size"));
}

#[test]
fn non_convex_packing_keeps_centres_inside_and_meets_its_bounds() {
    let mesh = l_prism();
    mesh.validate_closed(Path::new("L")).unwrap();
    let p = pack(&mesh, &spec(7)).unwrap();
    eprintln!(
        "L prism: {} spheres ({} large), solid fraction {:.3}, coordination {:.2}, max overlap {:.4} r, removed {}",
        p.spheres, p.large, p.solid_fraction, p.coordination_number, p.max_overlap_fraction, p.removed
    );
    for c in &p.centres {
        assert!(winding_number(&mesh, c) > 0.99, "centre {c:?} outside the shape");
        // Not in the notch either.
        assert!(!(c.x > 5e-3 && c.y > 5e-3));
    }
    assert!(p.max_overlap_fraction <= 0.02 + 1e-12);
    let solid: f64 = p.radii.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
    assert!((solid / mesh.volume() - p.solid_fraction).abs() < 1e-12);
    assert!(p.solid_fraction > 0.5 && p.solid_fraction < 0.66, "solid fraction {}", p.solid_fraction);
    assert!(p.coordination_number > 3.0);
    let again = pack(&mesh, &spec(7)).unwrap();
    assert_eq!(p.centres, again.centres, "same seed, same packing");
    assert_ne!(p.centres, pack(&mesh, &spec(8)).unwrap().centres);
}

#[test]
fn bad_packing_parameters_are_rejected() {
    let mesh = l_prism();
    let mut s = spec(1);
    s.radius_small = 0.0;
    assert!(pack(&mesh, &s).unwrap_err().to_string().contains("radii"));
    let mut s = spec(1);
    s.radius_small = 0.05e-3;
    let e = pack(&mesh, &s).unwrap_err().to_string();
    assert!(e.contains("size_ratio") && e.contains("[0.2, 1]"), "{e}");
    let mut s = spec(1);
    s.mix = Mix::VolumeFractionLarge(1.5);
    assert!(pack(&mesh, &s).unwrap_err().to_string().contains("fraction_large"));
    // Open, inconsistently oriented and zero-volume meshes.
    let mut open = l_prism();
    open.triangles.pop();
    assert!(open.validate_closed(Path::new("open.stl")).unwrap_err().to_string().contains("not closed"));
    let mut flipped = l_prism();
    flipped.triangles[0].swap(1, 2);
    assert!(flipped.validate_closed(Path::new("f.stl")).unwrap_err().to_string().contains("orientation"));
    let flat = TriMesh::extrude(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)], 0.0, 0.0);
    let e = flat.validate_closed(Path::new("flat.stl")).unwrap_err().to_string();
    assert!(e.contains("degenerate") || e.contains("volume"), "{e}");
}

#[test]
fn pack_scale_sizes_the_shape_and_is_part_of_the_cache_key() {
    // `bpm pack --scale k` packs the STL scaled by k: the mesh volume is k³ that at scale 1
    // (exact) and the packed rock's extents grow by about k (within a sphere diameter); the
    // scale is part of the cache key, so a scaled packing is not taken for the unscaled one.
    let d = common::fresh_dir("pack-scale");
    let stl = Path::new(env!("CARGO_MANIFEST_DIR")).join("rocks/rock-7mm-b.stl");
    let pack_at = |scale: f64, out: &str| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_bpm"))
            .args(["pack", stl.to_str().unwrap(), "--scale", &scale.to_string(), "--radius-large-mm", "0.5", "--radius-small-mm", "0.35", "--out", d.join(out).to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join(out).join("summary.json")).unwrap()).unwrap();
        (s, String::from_utf8_lossy(&o.stdout).to_string())
    };
    let (one, _) = pack_at(1.0, "one");
    let (big, _) = pack_at(1.5, "big");
    let v = |s: &serde_json::Value| s["mesh_volume_mm3"].as_f64().unwrap();
    assert!((v(&big) / v(&one) - 1.5f64.powi(3)).abs() < 1e-9, "volume ratio {}", v(&big) / v(&one));
    for k in 0..3 {
        let (e1, e2) = (one["extents_mm"][k].as_f64().unwrap(), big["extents_mm"][k].as_f64().unwrap());
        assert!((e2 - 1.5 * e1).abs() < 1.0, "extent {k}: {e2} vs 1.5 × {e1} (within a 1 mm sphere)");
    }
    assert!(big["spheres"].as_u64().unwrap() > 3 * one["spheres"].as_u64().unwrap(), "a 1.5× rock holds ≈ 3.4× the spheres");
    // Repacked into the scale-1 folder at 1.5: not the cached scale-1 packing.
    let (again, msg) = pack_at(1.5, "one");
    assert!(!msg.contains("cached"), "{msg}");
    assert_eq!(again["spheres"], big["spheres"]);
    let e = std::process::Command::new(env!("CARGO_BIN_EXE_bpm")).args(["pack", stl.to_str().unwrap(), "--scale", "0", "--radius-large-mm", "0.5", "--radius-small-mm", "0.35"]).output().unwrap();
    assert!(!e.status.success() && String::from_utf8_lossy(&e.stderr).contains("--scale"));
    let _ = std::fs::remove_dir_all(&d);
}
