//! Image-based cluster sizing (seed 004 §2.3) checked against known shapes and the exact
//! distribution: second-moment ellipse axes of rendered discs and ellipses, singulated
//! spheres and ellipsoid clusters in the right sieve classes, border removal, overlap
//! merging in the discharged scene, mass conservation of the exact PSD, bad CSV input.

mod common;
use bpm::Vec3;
use bpm::psd::cli::{PsdOptions, exact, image_discharged, image_singulated, read_clusters};
use bpm::psd::regions::{Threshold, regions};
use bpm::psd::render::{View, render};
use bpm::psd::{passing_above, percentile_size, sqrt2_classes};
use image::{GrayImage, Luma};
use std::path::PathBuf;

/// An ellipse with semi-axes a ≥ b (pixels) at angle θ, rendered with 8 × 8 subsamples.
fn ellipse(w: u32, h: u32, a: f64, b: f64, theta: f64) -> GrayImage {
    let (cx, cy) = (w as f64 / 2.0 + 0.3, h as f64 / 2.0 - 0.2);
    let (s, c) = theta.sin_cos();
    GrayImage::from_fn(w, h, |i, j| {
        let mut n = 0;
        for sj in 0..8 {
            for si in 0..8 {
                let x = i as f64 + (si as f64 + 0.5) / 8.0 - cx;
                let y = j as f64 + (sj as f64 + 0.5) / 8.0 - cy;
                let (u, v) = (c * x + s * y, -s * x + c * y);
                if (u / a).powi(2) + (v / b).powi(2) <= 1.0 {
                    n += 1;
                }
            }
        }
        Luma([(n as f64 * 255.0 / 64.0).round() as u8])
    })
}

fn opts(px_per_mm: f64) -> PsdOptions {
    PsdOptions { px_per_mm, ..PsdOptions::seed004(PathBuf::new(), PathBuf::new(), 2650.0) }
}

#[test]
fn ellipse_and_disc_axes_match_their_second_moments() {
    // Blur and threshold widen small shapes: above ~10 px semi-axis the error is below 2 %.
    for (a, b) in [(40.0, 40.0), (30.0, 12.0), (20.0, 10.0), (60.0, 25.0)] {
        for theta in [0.0, 0.4, 1.1, 2.5] {
            for sigma in [0.0f32, 1.0] {
                let img = ellipse(200, 200, a, b, theta);
                let r = regions(&img, sigma, Threshold::Otsu);
                assert_eq!(r.len(), 1);
                let (maj, min) = (r[0].major_px / 2.0, r[0].minor_px / 2.0);
                let (e1, e2) = ((maj - a).abs() / a, (min - b).abs() / b);
                assert!(e1 < 0.02 && e2 < 0.02, "a {a} b {b} θ {theta} σ {sigma}: semi-axes {maj:.3}, {min:.3}");
                if a > b {
                    let d = (r[0].orientation - theta).rem_euclid(std::f64::consts::PI);
                    // Image y points down: the measured angle is mirrored.
                    let d2 = (r[0].orientation + theta).rem_euclid(std::f64::consts::PI);
                    assert!(d.min(std::f64::consts::PI - d) < 0.02 || d2.min(std::f64::consts::PI - d2) < 0.02);
                }
            }
        }
    }
    // Spheres rendered through the projection at several resolutions: discs of diameter 2r.
    for px_per_mm in [10.0, 20.0, 50.0] {
        for r_mm in [0.5, 1.3, 3.0] {
            let s = [(Vec3::new(0.001, -0.002, 0.0), r_mm * 1e-3)];
            let view = View::framing(&s, &Vec3::new(0.0, 0.0, -1.0), px_per_mm * 1e3, 8);
            let reg = regions(&render(&s, &view), 1.0, Threshold::Otsu);
            let d = reg[0].major_px / px_per_mm;
            let e = (d - 2.0 * r_mm).abs() / (2.0 * r_mm);
            eprintln!("{px_per_mm} px/mm, r {r_mm} mm: diameter {d:.4} mm ({:.2} %)", 100.0 * e);
            assert!(e < 0.02 && (reg[0].minor_px - reg[0].major_px).abs() / reg[0].major_px < 0.02);
        }
    }
}

/// Spheres of radius r on a cubic lattice filling an ellipsoid with semi-axes (a, b, c).
fn ellipsoid_cluster(centre: Vec3, a: f64, b: f64, c: f64, r: f64) -> Vec<(Vec3, f64)> {
    let mut out = Vec::new();
    let n = (a / (2.0 * r)).ceil() as i32 + 1;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let p = Vec3::new(i as f64, j as f64, k as f64) * (2.0 * r);
                let q = Vec3::new(p.x / (a - r), p.y / (b - r), p.z / (c - r));
                if q.norm_squared() <= 1.0 {
                    out.push((centre + p, r));
                }
            }
        }
    }
    out
}

#[test]
fn singulated_spheres_and_ellipsoids_land_in_their_classes() {
    // Single spheres of known diameters, each centred in a √2 class.
    let sieves = sqrt2_classes(0.5e-3, 16e-3);
    let mut clusters = Vec::new();
    let mut expected_class = Vec::new();
    for k in 1..sieves.len() - 1 {
        let d = (sieves[k - 1] * sieves[k]).sqrt();
        clusters.push(vec![(Vec3::new(0.02 * k as f64, 0.0, 0.0), 0.5 * d)]);
        expected_class.push(k);
    }
    // Ellipsoid clusters lying flat (smallest axis along the view): minor axis = intermediate.
    for (k, (a, b, c)) in [(4.0e-3, 2.6e-3, 1.6e-3), (6.0e-3, 3.7e-3, 2.4e-3), (3.0e-3, 1.9e-3, 1.2e-3)].iter().enumerate() {
        clusters.push(ellipsoid_cluster(Vec3::new(0.0, 0.05 * (k + 1) as f64, 0.0), *a, *b, *c, 0.2e-3));
        let size = 2.0 * b;
        expected_class.push(sieves.iter().position(|s| *s > size).unwrap());
    }
    let o = opts(40.0);
    let ex = exact(&clusters, o.density);
    let (img, _) = image_singulated(&clusters, &o);
    assert_eq!(img.len(), clusters.len());
    for (k, (e, m)) in ex.iter().zip(&img).enumerate() {
        let class_e = sieves.iter().position(|s| *s > e.size).unwrap();
        let class_i = sieves.iter().position(|s| *s > m.size).unwrap();
        eprintln!("cluster {k}: exact {:.3} mm, image minor {:.3} mm, classes {class_e} / {class_i} (expected {})", e.size * 1e3, m.size * 1e3, expected_class[k]);
        assert_eq!(class_e, expected_class[k]);
        assert_eq!(class_i, expected_class[k]);
    }
    // P80 of the singulated image method within 5 % of the exact one.
    let pe = passing_above(&ex.iter().map(|s| (s.size, s.mass)).collect::<Vec<_>>(), &sieves, 0.5e-3);
    let pi = passing_above(&img.iter().map(|s| (s.size, s.mass)).collect::<Vec<_>>(), &sieves, 0.5e-3);
    let (p80e, p80i) = (percentile_size(&sieves, &pe, 80.0).unwrap(), percentile_size(&sieves, &pi, 80.0).unwrap());
    eprintln!("P80 exact {:.3} mm, image {:.3} mm", p80e * 1e3, p80i * 1e3);
    assert!((p80i - p80e).abs() < 0.05 * p80e);
    // Mass conservation of the exact PSD.
    let total: f64 = ex.iter().map(|s| s.mass).sum();
    let spheres: f64 = clusters.iter().flatten().map(|(_, r)| 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
    assert!((total - spheres).abs() < 1e-12 * spheres);
}

#[test]
fn border_regions_are_dropped_and_overlaps_merge_in_the_discharged_scene() {
    let a = ellipsoid_cluster(Vec3::new(0.0, 0.0, 0.0), 3e-3, 2e-3, 1.5e-3, 0.25e-3);
    let b = ellipsoid_cluster(Vec3::new(0.02, 0.0, 0.0), 3e-3, 2e-3, 1.5e-3, 0.25e-3);
    let mut o = opts(20.0);
    let (sized, dropped, _, _) = image_discharged(&[a.clone(), b.clone()], &o);
    assert_eq!((sized.len(), dropped), (2, 0));
    // A field of view that cuts the second cluster: its region is dropped.
    o.view_mm = Some([-5.0, -5.0, 19.0, 5.0]);
    let (sized, dropped, _, _) = image_discharged(&[a.clone(), b.clone()], &o);
    assert_eq!((sized.len(), dropped), (1, 1));
    o.view_mm = None;
    // Two clusters overlapping in projection (one above the other, shifted): one region, larger
    // than either, so the discharged-scene estimate is coarser than the exact one.
    let c = ellipsoid_cluster(Vec3::new(0.0045, 0.0, 0.004), 3e-3, 2e-3, 1.5e-3, 0.25e-3);
    let pair = vec![a.clone(), c];
    let (sized, _, _, merged) = image_discharged(&pair, &o);
    assert_eq!(sized.len(), 1, "overlapping clusters are one region");
    assert_eq!(exact(&pair, 2650.0).len(), 2);
    let (_, _, _, alone) = image_discharged(std::slice::from_ref(&a), &o);
    eprintln!("major axis: one cluster {:.2} mm, the overlapping pair {:.2} mm", alone[0].major_px / 20.0, merged[0].major_px / 20.0);
    assert!(merged[0].major_px > 1.4 * alone[0].major_px, "the merged region is one long particle");
    let (single, _) = image_singulated(&pair, &o);
    assert_eq!(single.len(), 2, "singulated imaging separates them");
    assert!(sized[0].mass > single[0].mass.max(single[1].mass), "the merged particle is the heaviest");
}

#[test]
fn bad_csv_input_gets_a_clear_error() {
    let d = common::fresh_dir("psd-bad");
    let no_cluster = d.join("a.csv");
    std::fs::write(&no_cluster, "x,y,z,radius\n0,0,0,0.001\n").unwrap();
    let e = read_clusters(&no_cluster, "cluster").unwrap_err().to_string();
    assert!(e.contains("cluster") && e.contains("a.csv"), "{e}");
    let no_radius = d.join("b.csv");
    std::fs::write(&no_radius, "x,y,z,cluster\n0,0,0,1\n").unwrap();
    let e = read_clusters(&no_radius, "cluster").unwrap_err().to_string();
    assert!(e.contains("radius"), "{e}");
    let bad_number = d.join("c.csv");
    std::fs::write(&bad_number, "x,y,z,radius,cluster\n0,zero,0,0.001,1\n").unwrap();
    let e = read_clusters(&bad_number, "cluster").unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("`y`"), "{e}");
    // Through the command: non-zero exit and the message.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_bpm")).args(["psd", bad_number.to_str().unwrap(), "--out", d.join("out").to_str().unwrap()]).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a finite number"));
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 14: a camera over a dense discharge sees touching clusters as one region and reads
/// the product coarse; a frame rate chosen from the discharge rate (`frame_interval_for`) brings the as-discharged P80 within 10 % of the exact
/// one. 240 flat ellipsoid clusters (2–8 mm long) dropped at random in a 25 × 25 mm field over
/// 1 s, one frame per 0.1 s "cycle" against the chosen rate (≤ 2 % of the field per frame).
#[test]
fn a_frame_rate_from_the_discharge_rate_keeps_overlaps_rare() {
    use bpm::psd::cli::{frame_interval_for, image_discharged_frames};
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(14);
    let (mut clusters, mut times) = (Vec::new(), Vec::new());
    for _ in 0..240 {
        let a = rng.random_range(1.0e-3..4.0e-3);
        let c = Vec3::new(rng.random_range(0.0..0.025), rng.random_range(0.0..0.025), 0.0);
        clusters.push(ellipsoid_cluster(c, a, 0.65 * a, 0.4 * a, 0.25e-3));
        times.push(rng.random_range(0.0..1.0));
    }
    let o = opts(20.0);
    let sieves = sqrt2_classes(0.5e-3, 16e-3);
    let p80 = |s: &[bpm::psd::cli::Sized]| percentile_size(&sieves, &passing_above(&s.iter().map(|s| (s.size, s.mass)).collect::<Vec<_>>(), &sieves, 0.5e-3), 80.0).unwrap();
    let exact_p80 = p80(&exact(&clusters, o.density));
    let (frame, coverage) = frame_interval_for(&clusters, &times, &Vec3::from(o.direction), 0.1, 0.02);
    let per_cycle = PsdOptions { frame_interval: Some(0.1), ..o.clone() };
    let chosen = PsdOptions { frame_interval: Some(frame), ..o.clone() };
    let (slow, _, _) = image_discharged_frames(&clusters, Some(&times), &per_cycle);
    let (fast, _, _) = image_discharged_frames(&clusters, Some(&times), &chosen);
    let (p_slow, p_fast) = (p80(&slow), p80(&fast));
    eprintln!(
        "exact P80 {:.3} mm; one frame per 0.1 s (coverage {:.0} %): {:.3} mm ({} regions); frame {:.4} s: {:.3} mm ({} regions)",
        exact_p80 * 1e3,
        100.0 * coverage,
        p_slow * 1e3,
        slow.len(),
        frame,
        p_fast * 1e3,
        fast.len()
    );
    assert!(coverage > 0.2, "the test field must be crowded at one frame per cycle");
    assert!((frame / 0.1 - 0.02 / coverage).abs() < 1e-9, "interval scaled to 2 % coverage");
    assert!(p_slow > 1.1 * exact_p80, "merged regions read coarse ({p_slow} vs {exact_p80})");
    assert!((p_fast - exact_p80).abs() < 0.1 * exact_p80, "chosen frame rate: {p_fast} vs exact {exact_p80}");
}
