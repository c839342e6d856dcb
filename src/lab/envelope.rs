//! Strength envelope from a series of triaxial tests (`bpm envelope`): peak σ1 against σ3,
//! fitted by Mohr–Coulomb and by the Hoek–Brown criterion for intact rock.
//!
//! - Mohr–Coulomb in principal stresses (Jaeger, Cook & Zimmerman 2007, eq. 4.14):
//!   σ1 = σc + k σ3 with k = (1 + sin φ)/(1 − sin φ) and σc = 2c cos φ/(1 − sin φ); a least-
//!   squares line of σ1 on σ3 gives k and σc, so φ = asin((k − 1)/(k + 1)) and c = σc/(2√k).
//! - Hoek–Brown for intact rock (Hoek & Brown 1980; Hoek, Carranza-Torres & Corkum 2002,
//!   eq. 3 with s = 1, a = ½): σ1 = σ3 + σci √(mᵢ σ3/σci + 1). Squared, (σ1 − σ3)² = mᵢ σci σ3
//!   + σci² is linear in σ3, the regression Hoek & Brown use for laboratory data: the
//!   intercept is σci², the slope mᵢ σci.

use crate::config::{self, edit};
use crate::output::plot::{Axes, Series, line_plot};
use crate::runner::{self, RunOptions};
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A least-squares line y = a + b x with its coefficient of determination.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Line {
    pub intercept: f64,
    pub slope: f64,
    pub r_squared: f64,
}

/// None for fewer than two distinct abscissae.
pub fn fit_line(points: &[(f64, f64)]) -> Option<Line> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let slope = sxy / sxx;
    let r_squared = if syy > 0.0 { sxy * sxy / (sxx * syy) } else { 1.0 };
    Some(Line { intercept: my - slope * mx, slope, r_squared })
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct MohrCoulomb {
    pub cohesion_pa: f64,
    pub friction_angle_deg: f64,
    /// k = dσ1/dσ3.
    pub slope: f64,
    /// σ1 at σ3 = 0 on the line, Pa.
    pub intercept_pa: f64,
    pub r_squared: f64,
}

/// Mohr–Coulomb through (σ3, σ1) points, Pa. None for fewer than two confinements or a
/// slope k ≤ 1 (no friction angle).
pub fn fit_mohr_coulomb(points: &[(f64, f64)]) -> Option<MohrCoulomb> {
    let l = fit_line(points)?;
    let k = l.slope;
    if !(k > 1.0) {
        return None;
    }
    let phi = ((k - 1.0) / (k + 1.0)).asin();
    Some(MohrCoulomb { cohesion_pa: l.intercept / (2.0 * k.sqrt()), friction_angle_deg: phi.to_degrees(), slope: k, intercept_pa: l.intercept, r_squared: l.r_squared })
}

impl MohrCoulomb {
    pub fn sigma1(&self, s3: f64) -> f64 {
        self.intercept_pa + self.slope * s3
    }
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct HoekBrown {
    pub sigma_ci_pa: f64,
    pub m_i: f64,
    /// Of the linearised regression (σ1 − σ3)² on σ3.
    pub r_squared: f64,
}

/// Hoek–Brown (intact rock) through (σ3, σ1) points, Pa. None for fewer than two
/// confinements, a non-positive intercept or mᵢ ≤ 0 (a deviator that does not grow with σ3).
pub fn fit_hoek_brown(points: &[(f64, f64)]) -> Option<HoekBrown> {
    let squared: Vec<(f64, f64)> = points.iter().map(|&(s3, s1)| (s3, (s1 - s3).powi(2))).collect();
    let l = fit_line(&squared)?;
    if !(l.intercept > 0.0 && l.slope > 0.0) {
        return None;
    }
    let sci = l.intercept.sqrt();
    Some(HoekBrown { sigma_ci_pa: sci, m_i: l.slope / sci, r_squared: l.r_squared })
}

impl HoekBrown {
    pub fn sigma1(&self, s3: f64) -> f64 {
        s3 + self.sigma_ci_pa * (self.m_i * s3 / self.sigma_ci_pa + 1.0).max(0.0).sqrt()
    }
}

/// One test of the series.
#[derive(Clone, Debug, Serialize)]
pub struct EnvelopePoint {
    /// Index into `Envelope::packings` (0 for the scenario's own specimen).
    pub replicate: usize,
    pub confining_stress_pa: f64,
    pub peak_axial_stress_pa: f64,
    pub peak_deviator_pa: f64,
    pub axial_strain_at_peak: f64,
    pub youngs_modulus_pa: Option<f64>,
    pub poisson_ratio: Option<f64>,
    pub bond_failures: u64,
    pub end: String,
    pub run: PathBuf,
    pub wall_time_s: f64,
}

/// Both criteria fitted to one set of peaks.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Fits {
    pub mohr_coulomb: Option<MohrCoulomb>,
    pub hoek_brown: Option<HoekBrown>,
}

impl Fits {
    pub fn of(points: &[(f64, f64)]) -> Fits {
        Fits { mohr_coulomb: fit_mohr_coulomb(points), hoek_brown: fit_hoek_brown(points) }
    }
}

/// A laboratory Hoek–Brown curve to compare with, and the Mohr–Coulomb line fitted to it at
/// the series' own confining stresses (so both friction angles cover the same σ3 range).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct LabReference {
    pub hoek_brown: HoekBrown,
    pub mohr_coulomb: Option<MohrCoulomb>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Envelope {
    pub scenario: PathBuf,
    /// Replicate specimens (none: the scenario's own).
    pub packings: Vec<PathBuf>,
    pub points: Vec<EnvelopePoint>,
    /// Fitted to every peak of every replicate.
    pub pooled: Fits,
    /// One fit per replicate (with two or more), for the spread.
    pub replicates: Vec<Fits>,
    pub lab: Option<LabReference>,
}

/// What to run: the scenario, its confining stresses (Pa) and replicate packings.
pub struct Plan {
    pub scenario: PathBuf,
    pub confining: Vec<f64>,
    /// Each replaces the scenario's first `[[particles_csv]]` file (empty: keep it).
    pub packings: Vec<PathBuf>,
    pub lab: Option<HoekBrown>,
    /// Runs at once (each on the `threads` of `run`).
    pub parallel: usize,
}

/// Folder name of the run at σ3 (Pa): `s3-010.0MPa`.
fn run_name(s3: f64) -> String {
    format!("s3-{:05.1}MPa", s3 * 1e-6)
}

/// Runs the triaxial scenario at each confining stress and for each replicate packing into
/// OUT/[pK/]s3-…MPa/ (a folder that already holds a finished run of the same scenario text
/// is read, not rerun), then fits and writes OUT/envelope.csv, envelope.json and envelope.png.
pub fn run(plan: &Plan, out: &Path, threads: Option<usize>, progress: bool) -> Result<Envelope> {
    let scenario = &plan.scenario;
    let base = config::load(scenario)?;
    if base.scenario.triaxial.is_none() {
        bail!("{}: no [triaxial] table: `bpm envelope` runs a triaxial test at each confining stress", scenario.display());
    }
    let confining = &plan.confining;
    if confining.len() < 2 {
        bail!("--confining-mpa: give at least two confining stresses (got {})", confining.len());
    }
    for (k, s) in confining.iter().enumerate() {
        if !(*s >= 0.0 && s.is_finite()) {
            bail!("--confining-mpa: value {} is {} MPa; each must be ≥ 0", k + 1, s * 1e-6);
        }
        if confining[..k].contains(s) {
            bail!("--confining-mpa: {} MPa is given twice", s * 1e-6);
        }
    }
    if !plan.packings.is_empty() && base.scenario.csv.is_empty() {
        bail!("--packings: {} has no [[particles_csv]] to replace", scenario.display());
    }
    let mut packings = Vec::new();
    for p in &plan.packings {
        if !p.is_file() {
            bail!("--packings: {} does not exist", p.display());
        }
        packings.push(std::path::absolute(p)?);
    }
    let doc: toml::Table = base.text.parse().with_context(|| format!("{}: not TOML", scenario.display()))?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let replicates: Vec<Option<&PathBuf>> = if packings.is_empty() { vec![None] } else { packings.iter().map(Some).collect() };
    // Every run's scenario text and folder, in (replicate, σ3) order.
    let mut jobs: Vec<(usize, f64, config::LoadedScenario, PathBuf)> = Vec::new();
    for (r, packing) in replicates.iter().enumerate() {
        for &s3 in confining {
            let mut d = doc.clone();
            let edit = |d: &mut toml::Table, key: &str, v: toml::Value| edit::set_value(d, key, v).map_err(|e| anyhow::anyhow!("{}: {e}", scenario.display()));
            edit(&mut d, "triaxial.confining_stress", toml::Value::Float(s3))?;
            if let Some(p) = packing {
                edit(&mut d, "particles_csv.0.file", toml::Value::String(p.display().to_string()))?;
            }
            let loaded = config::parse(&toml::to_string(&d)?, scenario)?;
            let dir = if packings.is_empty() { out.join(run_name(s3)) } else { out.join(format!("p{}", r + 1)).join(run_name(s3)) };
            jobs.push((r, s3, loaded, dir));
        }
    }
    let todo: Vec<usize> = (0..jobs.len()).filter(|&k| !runner::finished(&jobs[k].3, &jobs[k].2.text)).collect();
    // Small specimens scale poorly over threads: by default the runs go side by side, one
    // thread each (runner::on_workers: plain threads, each run its own pool).
    let ran = runner::on_workers(todo.len(), plan.parallel, |t| -> Result<()> {
        let (_, s3, loaded, dir) = &jobs[todo[t]];
        if progress {
            eprintln!("triaxial test at σ3 = {:.1} MPa → {}", s3 * 1e-6, dir.display());
        }
        runner::run(loaded, &RunOptions { threads, progress: progress && plan.parallel == 1, ..RunOptions::new(dir.clone()) })?;
        Ok(())
    });
    for r in ran {
        r?;
    }
    let mut points = Vec::new();
    for (r, _, _, dir) in jobs {
        let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
        let t = &summary["triaxial"];
        let num = |k: &str| t[k].as_f64().with_context(|| format!("{}: triaxial.{k} missing", dir.display()));
        points.push(EnvelopePoint {
            replicate: r,
            confining_stress_pa: num("confining_stress_pa")?,
            peak_axial_stress_pa: num("peak_axial_stress_pa")?,
            peak_deviator_pa: num("peak_deviator_pa")?,
            axial_strain_at_peak: num("axial_strain_at_peak")?,
            youngs_modulus_pa: t["youngs_modulus_pa"].as_f64(),
            poisson_ratio: t["poisson_ratio"].as_f64(),
            bond_failures: t["bond_failures"].as_u64().unwrap_or(0),
            end: t["end"].as_str().unwrap_or("").to_string(),
            run: dir,
            wall_time_s: summary["wall_time_s"].as_f64().unwrap_or(f64::NAN),
        });
    }
    let peaks = |r: Option<usize>| -> Vec<(f64, f64)> { points.iter().filter(|p| r.is_none_or(|r| p.replicate == r)).map(|p| (p.confining_stress_pa, p.peak_axial_stress_pa)).collect() };
    let per_replicate = if replicates.len() > 1 { (0..replicates.len()).map(|r| Fits::of(&peaks(Some(r)))).collect() } else { Vec::new() };
    let lab = plan.lab.map(|hb| LabReference { hoek_brown: hb, mohr_coulomb: fit_mohr_coulomb(&confining.iter().map(|&s| (s, hb.sigma1(s))).collect::<Vec<_>>()) });
    let env = Envelope { scenario: scenario.to_path_buf(), packings, pooled: Fits::of(&peaks(None)), replicates: per_replicate, lab, points };
    write(&env, out)?;
    Ok(env)
}

/// The table and fits as text (what `bpm envelope` prints).
pub fn report(env: &Envelope) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let mpa = |v: f64| v * 1e-6;
    let _ = writeln!(t, "{:>4} {:>9} {:>10} {:>10} {:>9} {:>9}  end", "rep", "σ3 [MPa]", "σ1 peak", "q peak", "ε_a peak", "failures");
    for p in &env.points {
        let _ = writeln!(
            t,
            "{:>4} {:>9.2} {:>10.2} {:>10.2} {:>9.5} {:>9}  {}",
            p.replicate + 1,
            mpa(p.confining_stress_pa),
            mpa(p.peak_axial_stress_pa),
            mpa(p.peak_deviator_pa),
            p.axial_strain_at_peak,
            p.bond_failures,
            p.end
        );
    }
    let line = |label: &str, f: &Fits| -> String {
        let mc = f.mohr_coulomb.map_or("Mohr–Coulomb: no fit (σ1 does not rise faster than σ3)".to_string(), |m| {
            format!("Mohr–Coulomb c = {:.2} MPa, φ = {:.1}° (σ1 = {:.1} MPa + {:.2} σ3, r² = {:.3})", mpa(m.cohesion_pa), m.friction_angle_deg, mpa(m.intercept_pa), m.slope, m.r_squared)
        });
        let hb = f.hoek_brown.map_or("Hoek–Brown: no fit (mᵢ ≤ 0)".to_string(), |h| format!("Hoek–Brown σci = {:.1} MPa, mᵢ = {:.2} (r² = {:.3})", mpa(h.sigma_ci_pa), h.m_i, h.r_squared));
        format!("{label}: {mc}; {hb}\n")
    };
    t += &line("all peaks", &env.pooled);
    for (r, f) in env.replicates.iter().enumerate() {
        t += &line(&format!("packing {}", r + 1), f);
    }
    if env.replicates.len() > 1 {
        let collect = |g: &dyn Fn(&Fits) -> Option<f64>| -> Vec<f64> { env.replicates.iter().filter_map(g).collect() };
        let spread = |v: Vec<f64>, unit: &str| {
            if v.is_empty() {
                "no fit".to_string()
            } else {
                let crate::calibrate::evaluate::Stat { mean: m, sd, .. } = crate::calibrate::evaluate::stat(&v);
                format!("{m:.1} ± {sd:.1}{unit} ({} of {})", v.len(), env.replicates.len())
            }
        };
        let _ = writeln!(
            t,
            "over the packings (mean ± sd): φ = {}, c = {}, mᵢ = {}, σci = {}",
            spread(collect(&|f| f.mohr_coulomb.map(|m| m.friction_angle_deg)), "°"),
            spread(collect(&|f| f.mohr_coulomb.map(|m| mpa(m.cohesion_pa))), " MPa"),
            spread(collect(&|f| f.hoek_brown.map(|h| h.m_i)), ""),
            spread(collect(&|f| f.hoek_brown.map(|h| mpa(h.sigma_ci_pa))), " MPa"),
        );
    }
    if let Some(lab) = &env.lab {
        let h = lab.hoek_brown;
        let mc = lab.mohr_coulomb.map_or(String::new(), |m| format!("; Mohr–Coulomb through it at the same σ3: c = {:.2} MPa, φ = {:.1}°", mpa(m.cohesion_pa), m.friction_angle_deg));
        let _ = writeln!(t, "lab: Hoek–Brown σci = {:.1} MPa, mᵢ = {:.2}{mc}", mpa(h.sigma_ci_pa), h.m_i);
    }
    t
}

fn write(env: &Envelope, out: &Path) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["replicate", "sigma3_pa", "sigma1_peak_pa", "deviator_peak_pa", "axial_strain_at_peak", "youngs_modulus_pa", "poisson_ratio", "bond_failures", "end", "run"])?;
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:e}"));
    for p in &env.points {
        w.write_record([
            (p.replicate + 1).to_string(),
            format!("{:e}", p.confining_stress_pa),
            format!("{:e}", p.peak_axial_stress_pa),
            format!("{:e}", p.peak_deviator_pa),
            format!("{:e}", p.axial_strain_at_peak),
            opt(p.youngs_modulus_pa),
            opt(p.poisson_ratio),
            p.bond_failures.to_string(),
            p.end.clone(),
            p.run.display().to_string(),
        ])?;
    }
    crate::output::write_atomic(&out.join("envelope.csv"), &w.into_inner()?)?;
    crate::output::write_atomic(&out.join("envelope.json"), serde_json::to_string_pretty(env)?.as_bytes())?;
    plot(env, &out.join("envelope.png"))
}

/// Peaks (one series per replicate) with the pooled fits and the lab curve, σ in MPa.
fn plot(env: &Envelope, path: &Path) -> Result<()> {
    let mpa = |v: f64| v * 1e-6;
    let s3_max = env.points.iter().map(|p| p.confining_stress_pa).fold(0.0, f64::max);
    let grid: Vec<f64> = (0..=80).map(|k| s3_max * k as f64 / 80.0).collect();
    let curve = |f: &dyn Fn(f64) -> f64| grid.iter().map(|&s| (mpa(s), mpa(f(s)))).collect::<Vec<_>>();
    let n_rep = env.points.iter().map(|p| p.replicate + 1).max().unwrap_or(1);
    let labels: Vec<String> = (0..n_rep).map(|r| if n_rep > 1 { format!("simulated peaks, packing {}", r + 1) } else { "simulated peaks".into() }).collect();
    let mut lines: Vec<(String, Vec<(f64, f64)>)> =
        (0..n_rep).map(|r| (labels[r].clone(), env.points.iter().filter(|p| p.replicate == r).map(|p| (mpa(p.confining_stress_pa), mpa(p.peak_axial_stress_pa))).collect())).collect();
    if let Some(mc) = &env.pooled.mohr_coulomb {
        lines.push((format!("Mohr–Coulomb: c = {:.1} MPa, φ = {:.1}°", mpa(mc.cohesion_pa), mc.friction_angle_deg), curve(&|s| mc.sigma1(s))));
    }
    if let Some(hb) = &env.pooled.hoek_brown {
        lines.push((format!("Hoek–Brown: σci = {:.1} MPa, mi = {:.1}", mpa(hb.sigma_ci_pa), hb.m_i), curve(&|s| hb.sigma1(s))));
    }
    if let Some(lab) = &env.lab {
        let hb = lab.hoek_brown;
        lines.push((format!("lab (Hoek–Brown σci = {:.0} MPa, mi = {:.1})", mpa(hb.sigma_ci_pa), hb.m_i), curve(&|s| hb.sigma1(s))));
    }
    let drawn: Vec<Series> = lines.iter().map(|(l, p)| Series { label: l, points: p.clone() }).collect();
    line_plot(path, &Axes { title: "Strength envelope: peak σ1 against σ3", x_label: "σ3 [MPa]", y_label: "σ1 at peak [MPa]", log_x: false }, &drawn)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a known Mohr–Coulomb line give back its c and φ.
    #[test]
    fn mohr_coulomb_recovers_cohesion_and_friction() {
        let (c, phi) = (30.0e6, 50f64.to_radians());
        let k = (1.0 + phi.sin()) / (1.0 - phi.sin());
        let sc = 2.0 * c * phi.cos() / (1.0 - phi.sin());
        let pts: Vec<(f64, f64)> = [0.0, 5e6, 10e6, 20e6, 40e6].iter().map(|&s3| (s3, sc + k * s3)).collect();
        let mc = fit_mohr_coulomb(&pts).unwrap();
        assert!((mc.cohesion_pa / c - 1.0).abs() < 1e-12, "c = {}", mc.cohesion_pa);
        assert!((mc.friction_angle_deg - 50.0).abs() < 1e-10, "φ = {}", mc.friction_angle_deg);
        assert!((mc.r_squared - 1.0).abs() < 1e-12);
        // k ≤ 1 has no friction angle.
        assert!(fit_mohr_coulomb(&[(0.0, 100e6), (10e6, 105e6)]).is_none());
        assert!(fit_mohr_coulomb(&[(10e6, 100e6), (10e6, 105e6)]).is_none());
    }

    /// Points on a Hoek–Brown curve (Lac du Bonnet-like σci = 200 MPa, mᵢ = 28) give back its
    /// parameters exactly: the linearised form is exact, not an approximation.
    #[test]
    fn hoek_brown_recovers_sigma_ci_and_mi() {
        let truth = HoekBrown { sigma_ci_pa: 200e6, m_i: 28.0, r_squared: 1.0 };
        let pts: Vec<(f64, f64)> = [0.0, 5e6, 10e6, 20e6, 40e6, 60e6].iter().map(|&s3| (s3, truth.sigma1(s3))).collect();
        let hb = fit_hoek_brown(&pts).unwrap();
        assert!((hb.sigma_ci_pa / 200e6 - 1.0).abs() < 1e-9, "σci = {}", hb.sigma_ci_pa);
        assert!((hb.m_i - 28.0).abs() < 1e-7, "mi = {}", hb.m_i);
        // The curve is concave: a straight Mohr–Coulomb line through it fits less well and,
        // lying above the curve at both ends of the range, passes above σci at σ3 = 0.
        let mc = fit_mohr_coulomb(&pts).unwrap();
        assert!(mc.r_squared < 1.0 && mc.intercept_pa > 200e6);
        // A deviator falling with σ3 has no mᵢ > 0.
        assert!(fit_hoek_brown(&[(0.0, 100e6), (10e6, 105e6), (20e6, 108e6)]).is_none());
    }

    /// Scatter about a line: the fit is the least-squares one (a hand-worked case).
    #[test]
    fn line_fit_is_least_squares() {
        let l = fit_line(&[(0.0, 1.0), (1.0, 3.0), (2.0, 4.0)]).unwrap();
        assert!((l.slope - 1.5).abs() < 1e-15 && (l.intercept - 7.0 / 6.0).abs() < 1e-15);
        // Sxx = 2, Sxy = 3, Syy = 14/3: r² = 9/(2·14/3) = 27/28.
        assert!((l.r_squared - 27.0 / 28.0).abs() < 1e-12);
        assert!(fit_line(&[(1.0, 2.0)]).is_none());
    }
}
