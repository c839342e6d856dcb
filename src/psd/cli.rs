//! `bpm psd`: exact and image-based size distributions of a clustered sphere set (a crusher's
//! `discharged_particles.csv`, a packing, or clusters exported from another DEM code as
//! `x,y,z,radius,cluster`), with the image method's bias per size class.

use super::regions::{Region, Threshold, regions, single_region};
use super::render::{View, render};
use super::{passing_above, percentile_size};
use crate::math::Vec3;
use crate::output::particle_csv;
use crate::output::plot::{Axes, Series, line_plot};
use crate::particles::{NO_CLUSTER, Particles};
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Image,
    Exact,
    Both,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The whole set in one image, as discharged (clusters may overlap in projection).
    Discharged,
    /// Each cluster imaged alone (a dynamic image analyser).
    Singulated,
    Both,
}

#[derive(Clone, Debug, Serialize)]
pub struct PsdOptions {
    pub input: PathBuf,
    pub method: Method,
    pub mode: Mode,
    pub out: PathBuf,
    pub px_per_mm: f64,
    /// View direction (the camera looks along it).
    pub direction: [f64; 3],
    /// Solid density of the fraction spheres, kg/m³.
    pub density: f64,
    /// Factor on the ellipsoid volume of an imaged particle (1: solid ellipsoid).
    pub packing_density: f64,
    /// Gaussian filter σ, pixels (0: none).
    pub sigma_px: f32,
    /// Threshold grey level 0–255, or None for Otsu's.
    pub threshold: Option<u8>,
    /// Particles below this size are not resolved and leave both distributions, mm.
    pub lower_cut_mm: f64,
    /// Added to every imaged minor axis (seed 004: about one fraction radius per side), mm.
    pub compensation_mm: f64,
    /// Discharged-mode field of view `[u_min, v_min, u_max, v_max]` in mm in the image plane
    /// (default: everything with a margin).
    pub view_mm: Option<[f64; 4]>,
    /// Discharged mode: one image per time window of this length, s (needs a `time` column,
    /// as in a crusher's discharged_particles.csv); None: one image of everything.
    pub frame_interval: Option<f64>,
    /// Sieve series `base · ratio^k` (seed 004: √2 through 1 mm).
    pub sieve_base_mm: f64,
    pub sieve_ratio: f64,
    /// Column holding the cluster id (`cluster`; `fragment` for a `bpm run` particles.csv
    /// after breakage).
    pub cluster_column: String,
}

impl PsdOptions {
    /// Seed 004's procedure (and the command's defaults): both methods and modes, 20 px/mm looking
    /// down −z, σ = 1 px, Otsu, solid ellipsoids, √2 sieves through 1 mm, cut at 0.5 mm.
    pub fn seed004(input: PathBuf, out: PathBuf, density: f64) -> PsdOptions {
        PsdOptions {
            input,
            method: Method::Both,
            mode: Mode::Both,
            out,
            px_per_mm: 20.0,
            direction: [0.0, 0.0, -1.0],
            density,
            packing_density: 1.0,
            sigma_px: 1.0,
            threshold: None,
            lower_cut_mm: 0.5,
            compensation_mm: 0.0,
            view_mm: None,
            cluster_column: "cluster".into(),
            frame_interval: None,
            sieve_base_mm: 1.0,
            sieve_ratio: std::f64::consts::SQRT_2,
        }
    }
}

/// One sized particle of a method.
#[derive(Clone, Debug, Serialize)]
pub struct Sized {
    pub size: f64,
    pub mass: f64,
}

#[derive(Serialize)]
pub struct MethodResult {
    pub particles: usize,
    pub mass_kg: f64,
    pub p50_mm: Option<f64>,
    pub p80_mm: Option<f64>,
    /// Image − exact cumulative passing per sieve, percentage points (image methods only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_points: Option<Vec<f64>>,
    /// Regions dropped because they touch the image border (discharged mode).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub border_regions_dropped: Option<usize>,
}

#[derive(Serialize)]
pub struct PsdSummary {
    pub input: String,
    pub clusters: usize,
    pub spheres: usize,
    pub exact_mass_kg: f64,
    pub sieves_mm: Vec<f64>,
    pub methods: BTreeMap<String, MethodResult>,
    pub options: PsdOptions,
}

/// The spheres (centre, radius) of one cluster.
pub type SphereCluster = Vec<(Vec3, f64)>;

/// Reads a clustered particle CSV: spheres grouped by cluster id (a sphere without one is its
/// own cluster).
pub fn read_clusters(path: &Path, column: &str) -> Result<Vec<Vec<(Vec3, f64)>>> {
    Ok(read_clusters_timed(path, column)?.0)
}

/// Per-row values of an optional numeric column (None when the header lacks it).
fn optional_column(path: &Path, name: &str) -> Result<Option<Vec<f64>>> {
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).from_path(path)?;
    let Some(i) = rdr.headers()?.iter().position(|h| h.eq_ignore_ascii_case(name)) else { return Ok(None) };
    let mut out = Vec::new();
    for (row, rec) in rdr.records().enumerate() {
        let rec = rec?;
        let v = rec.get(i).unwrap_or("");
        out.push(v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| anyhow::anyhow!("{}: line {}, column `{name}`: not a finite number: {v:?}", path.display(), row + 2))?);
    }
    Ok(Some(out))
}

/// Like [`read_clusters`], with each cluster's time (its first sphere's `time`) when the
/// file has that column.
pub fn read_clusters_timed(path: &Path, column: &str) -> Result<(Vec<SphereCluster>, Option<Vec<f64>>)> {
    let text_head = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let header = text_head.lines().next().unwrap_or("");
    if !header.split(',').any(|h| h.trim().eq_ignore_ascii_case(column)) {
        bail!("{}: missing column `{column}`; the header must contain x,y,z,radius (metres) and {column}, found {header:?}", path.display());
    }
    let spheres = particle_csv::read_grouped_by(path, column)?;
    let times = optional_column(path, "time")?;
    let mut by: BTreeMap<u32, (Vec<(Vec3, f64)>, f64)> = BTreeMap::new();
    let mut loose = Vec::new();
    for (k, s) in spheres.into_iter().enumerate() {
        let t = times.as_ref().map_or(0.0, |v| v[k]);
        if s.cluster == NO_CLUSTER {
            loose.push((vec![(s.pos, s.radius)], t));
        } else {
            by.entry(s.cluster).or_insert_with(|| (Vec::new(), t)).0.push((s.pos, s.radius));
        }
    }
    let (clusters, t): (Vec<_>, Vec<_>) = by.into_values().chain(loose).unzip();
    Ok((clusters, times.map(|_| t)))
}

/// Exact reference (DESIGN §4.8): mass of the fraction spheres, sieve size the intermediate
/// principal extent.
pub fn exact(clusters: &[Vec<(Vec3, f64)>], density: f64) -> Vec<Sized> {
    clusters
        .iter()
        .map(|c| {
            let mut p = Particles::default();
            for (x, r) in c {
                p.push(*x, Vec3::zeros(), *r, density, 0, 0);
            }
            let m = crate::clusters::measure(&p, (0..p.len()).collect());
            Sized { size: m.extents[1], mass: m.mass }
        })
        .collect()
}

fn threshold(o: &PsdOptions) -> Threshold {
    o.threshold.map_or(Threshold::Otsu, Threshold::Level)
}

/// An imaged particle: minor axis (plus compensation) as its size, mass of the ellipsoid
/// `π/6 · major · minor²` (seed 004 §2.3).
pub fn sized_from_region(r: &Region, o: &PsdOptions) -> Sized {
    let s = o.px_per_mm * 1e3;
    let (major, minor) = (r.major_px / s + o.compensation_mm * 1e-3, r.minor_px / s + o.compensation_mm * 1e-3);
    Sized { size: minor, mass: std::f64::consts::PI / 6.0 * major * minor * minor * o.density * o.packing_density }
}

/// Discharged mode: one image of everything; regions on the border are dropped.
pub fn image_discharged(clusters: &[Vec<(Vec3, f64)>], o: &PsdOptions) -> (Vec<Sized>, usize, image::GrayImage, Vec<Region>) {
    let all: Vec<(Vec3, f64)> = clusters.iter().flatten().cloned().collect();
    let dir = Vec3::from(o.direction);
    let s = o.px_per_mm * 1e3;
    let view = match o.view_mm {
        Some([u0, v0, u1, v1]) => {
            let (u, v) = View::axes(&dir);
            View { u, v, u0: u0 * 1e-3, v1: v1 * 1e-3, px_per_m: s, width: (((u1 - u0) * 1e-3 * s).ceil() as u32).max(1), height: (((v1 - v0) * 1e-3 * s).ceil() as u32).max(1) }
        }
        None => View::framing(&all, &dir, s, (4.0 * o.sigma_px).ceil() as u32 + 4),
    };
    let img = render(&all, &view);
    let regs = regions(&img, o.sigma_px, threshold(o));
    let dropped = regs.iter().filter(|r| r.touches_border).count();
    let sized = regs.iter().filter(|r| !r.touches_border).map(|r| sized_from_region(r, o)).collect();
    (sized, dropped, img, regs)
}

/// Discharged mode in time frames (one picture per window of `frame_interval`, as a camera
/// over the discharge takes them); without times or interval, one picture of everything.
pub fn image_discharged_frames(clusters: &[Vec<(Vec3, f64)>], times: Option<&[f64]>, o: &PsdOptions) -> (Vec<Sized>, usize, Vec<image::GrayImage>) {
    let (Some(times), Some(dt)) = (times, o.frame_interval) else {
        let (s, d, img, _) = image_discharged(clusters, o);
        return (s, d, vec![img]);
    };
    let mut frames: BTreeMap<i64, Vec<Vec<(Vec3, f64)>>> = BTreeMap::new();
    for (c, t) in clusters.iter().zip(times) {
        frames.entry((t / dt).floor() as i64).or_default().push(c.clone());
    }
    let (mut sized, mut dropped, mut imgs) = (Vec::new(), 0, Vec::new());
    for group in frames.values() {
        let (s, d, img, _) = image_discharged(group, o);
        sized.extend(s);
        dropped += d;
        imgs.push(img);
    }
    (sized, dropped, imgs)
}

/// A camera's frame interval chosen from the discharge rate (issue 14): short enough that the
/// clusters of one frame cover at most `coverage` of the field of view — the projected extent
/// of the whole discharge — so that touching clusters, which one region would merge, are rare
/// (for clusters dropped at random, a cluster meets another with probability ≈ 2 × coverage);
/// never longer than `longest`. Returns (interval, coverage of one `longest` frame).
pub fn frame_interval_for(clusters: &[Vec<(Vec3, f64)>], times: &[f64], direction: &Vec3, longest: f64, coverage: f64) -> (f64, f64) {
    let (u, v) = View::axes(direction);
    let bbox = |sp: &[(Vec3, f64)]| {
        let (a, b, c, d) = View::extent(sp, &u, &v);
        ((b - a).max(0.0), (d - c).max(0.0))
    };
    let all: Vec<(Vec3, f64)> = clusters.iter().flatten().cloned().collect();
    let (fw, fh) = bbox(&all);
    let span = match (times.iter().cloned().reduce(f64::min), times.iter().cloned().reduce(f64::max)) {
        (Some(a), Some(b)) => (b - a).max(longest),
        _ => return (longest, 0.0),
    };
    // Each cluster's projection as the ellipse in its bounding box.
    let area: f64 = clusters
        .iter()
        .map(|c| {
            let (w, h) = bbox(c);
            std::f64::consts::FRAC_PI_4 * w * h
        })
        .sum();
    if !(fw * fh > 0.0) {
        return (longest, 0.0);
    }
    let per_longest = area / (fw * fh) * longest / span;
    ((longest * (coverage / per_longest).min(1.0)).max(longest * 1e-3), per_longest)
}

/// Singulated mode: each cluster alone in its own frame, all its foreground one particle.
pub fn image_singulated(clusters: &[Vec<(Vec3, f64)>], o: &PsdOptions) -> (Vec<Sized>, Vec<image::GrayImage>) {
    let dir = Vec3::from(o.direction);
    let s = o.px_per_mm * 1e3;
    let margin = (4.0 * o.sigma_px).ceil() as u32 + 4;
    let mut sized = Vec::new();
    let mut imgs = Vec::new();
    for c in clusters {
        let view = View::framing(c, &dir, s, margin);
        let img = render(c, &view);
        if let Some(r) = single_region(&img, o.sigma_px, threshold(o)) {
            sized.push(sized_from_region(&r, o));
        }
        imgs.push(img);
    }
    (sized, imgs)
}

/// Tiles images into one sheet (for looking at the singulated particles).
pub fn mosaic(imgs: &[image::GrayImage]) -> image::GrayImage {
    let cols = (imgs.len() as f64).sqrt().ceil().max(1.0) as usize;
    let cell_w = imgs.iter().map(|i| i.width()).max().unwrap_or(1) + 2;
    let cell_h = imgs.iter().map(|i| i.height()).max().unwrap_or(1) + 2;
    let rows = imgs.len().div_ceil(cols).max(1);
    let mut sheet = image::GrayImage::from_pixel(cols as u32 * cell_w, rows as u32 * cell_h, image::Luma([40]));
    for (k, im) in imgs.iter().enumerate() {
        let (x0, y0) = ((k % cols) as u32 * cell_w + 1, (k / cols) as u32 * cell_h + 1);
        for (x, y, p) in im.enumerate_pixels() {
            sheet.put_pixel(x0 + x, y0 + y, *p);
        }
    }
    sheet
}

fn check(o: &PsdOptions) -> Result<()> {
    let pos = |name: &str, v: f64| if v > 0.0 && v.is_finite() { Ok(()) } else { bail!("--{name} must be positive (got {v})") };
    pos("px-per-mm", o.px_per_mm)?;
    pos("density", o.density)?;
    pos("packing-density", o.packing_density)?;
    pos("lower-cut-mm", o.lower_cut_mm)?;
    pos("sieve-base-mm", o.sieve_base_mm)?;
    if !(o.sieve_ratio > 1.0 && o.sieve_ratio.is_finite()) {
        bail!("--sieve-ratio must be above 1 (got {})", o.sieve_ratio);
    }
    if !(o.sigma_px >= 0.0) {
        bail!("--sigma-px must be ≥ 0 (got {})", o.sigma_px);
    }
    if !(o.compensation_mm >= 0.0) {
        bail!("--compensation-mm must be ≥ 0 (got {})", o.compensation_mm);
    }
    if Vec3::from(o.direction).norm() == 0.0 {
        bail!("--direction must be a non-zero vector");
    }
    if let Some([u0, v0, u1, v1]) = o.view_mm
        && !(u1 > u0 && v1 > v0)
    {
        bail!("--view-mm: need u_max > u_min and v_max > v_min (got {u0}, {v0}, {u1}, {v1})");
    }
    Ok(())
}

/// Runs the analysis and writes psd.csv, summary.json, psd.png, regions.csv and the images.
pub fn run(o: &PsdOptions) -> Result<PsdSummary> {
    check(o)?;
    let (clusters, times) = read_clusters_timed(&o.input, &o.cluster_column)?;
    if o.frame_interval.is_some() && times.is_none() {
        bail!("{}: --frame-interval needs a `time` column", o.input.display());
    }
    if let Some(f) = o.frame_interval
        && !(f > 0.0)
    {
        bail!("--frame-interval must be positive (got {f})");
    }
    std::fs::create_dir_all(&o.out).with_context(|| format!("cannot create {}", o.out.display()))?;
    let exact_items = exact(&clusters, o.density);
    let exact_mass: f64 = exact_items.iter().map(|s| s.mass).sum();
    let mut results: Vec<(String, Vec<Sized>, Option<usize>)> = Vec::new();
    if o.method != Method::Image {
        results.push(("exact".into(), exact_items.clone(), None));
    }
    let mut regions_csv = String::from("mode,region,major_mm,minor_mm,mass_kg,touches_border\n");
    if o.method != Method::Exact {
        if o.mode != Mode::Singulated {
            let (sized, dropped, imgs) = image_discharged_frames(&clusters, times.as_deref(), o);
            mosaic(&imgs).save(o.out.join("image_discharged.png"))?;
            for (k, z) in sized.iter().enumerate() {
                regions_csv += &format!("discharged,{k},,{:.4},{:.6e},false\n", z.size * 1e3, z.mass);
            }
            results.push(("image_discharged".into(), sized, Some(dropped)));
        }
        if o.mode != Mode::Discharged {
            let (sized, imgs) = image_singulated(&clusters, o);
            mosaic(&imgs).save(o.out.join("image_singulated.png"))?;
            for (k, z) in sized.iter().enumerate() {
                regions_csv += &format!("singulated,{k},,{:.4},{:.6e},false\n", z.size * 1e3, z.mass);
            }
            results.push(("image_singulated".into(), sized, None));
        }
    }
    std::fs::write(o.out.join("regions.csv"), regions_csv)?;
    let upper = results.iter().flat_map(|r| r.1.iter().map(|s| s.size)).fold(o.lower_cut_mm * 1e-3, f64::max);
    let sieves = super::sieve_series(o.lower_cut_mm * 1e-3, upper, o.sieve_base_mm * 1e-3, o.sieve_ratio);
    let cut = o.lower_cut_mm * 1e-3;
    let curves: Vec<Vec<f64>> = results.iter().map(|r| passing_above(&r.1.iter().map(|s| (s.size, s.mass)).collect::<Vec<_>>(), &sieves, cut)).collect();
    let exact_curve = passing_above(&exact_items.iter().map(|s| (s.size, s.mass)).collect::<Vec<_>>(), &sieves, cut);

    let mut csv = String::from("sieve_mm");
    for r in &results {
        csv += &format!(",{}_passing_percent", r.0);
    }
    csv += "\n";
    for (k, s) in sieves.iter().enumerate() {
        csv += &format!("{:.4}", s * 1e3);
        for c in &curves {
            csv += &format!(",{:.4}", c[k]);
        }
        csv += "\n";
    }
    crate::output::write_atomic(&o.out.join("psd.csv"), csv.as_bytes())?;

    let mut methods = BTreeMap::new();
    for (r, c) in results.iter().zip(&curves) {
        let image = r.0 != "exact";
        methods.insert(
            r.0.clone(),
            MethodResult {
                particles: r.1.len(),
                mass_kg: r.1.iter().map(|s| s.mass).sum(),
                p50_mm: percentile_size(&sieves, c, 50.0).map(|x| x * 1e3),
                p80_mm: percentile_size(&sieves, c, 80.0).map(|x| x * 1e3),
                bias_points: image.then(|| c.iter().zip(&exact_curve).map(|(a, b)| a - b).collect()),
                border_regions_dropped: r.2,
            },
        );
    }
    let mm = |c: &[f64]| -> Vec<(f64, f64)> { sieves.iter().zip(c).map(|(s, p)| (s * 1e3, *p)).collect() };
    let series: Vec<Series> = results.iter().zip(&curves).map(|(r, c)| Series { label: &r.0, points: mm(c) }).collect();
    line_plot(&o.out.join("psd.png"), &Axes { title: "Cluster size distribution: exact vs image-based", x_label: "sieve size [mm]", y_label: "cumulative passing [%]", log_x: true }, &series)?;
    let summary = PsdSummary {
        input: o.input.display().to_string(),
        clusters: clusters.len(),
        spheres: clusters.iter().map(|c| c.len()).sum(),
        exact_mass_kg: exact_mass,
        sieves_mm: sieves.iter().map(|s| s * 1e3).collect(),
        methods,
        options: o.clone(),
    };
    crate::output::write_atomic(&o.out.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(summary)
}
