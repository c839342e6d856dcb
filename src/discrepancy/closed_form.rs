//! Closed-form simulators behind the same interface as the DEM: analytic stand-ins for the
//! lab battery and the crusher, with every library effect in closed form (and its twin's
//! form), replicate "packings" as fixed ±2–3 % offsets and a small deterministic jitter per
//! parameter set standing in for the DEM's chaotic response. They exercise every decision
//! rule of the workflow in seconds (tests/discrepancy_workflow.rs); they make no claim about
//! rock.
//!
//! `lab`: tests `ucs` (σc, E, ν) and `brazilian` (σt); base parameters k̄n and σ̄c; conditions
//! `platen_speed` (m/s, default 0.1) and `diameter` (specimen size, mm; default 8 for the
//! disc, 4 for the cylinder).
//! `crusher`: test `crusher` (power, mass flow, P80, passing curve); base parameter the
//! breakage strength `scenario:breakage.granite.e_inf`; conditions `eccentric_speed_hz`
//! (default 15) and `css` (mm, default 2.2).

use super::data::{Defaults, Point};
use super::simulator::{Job, Record, Simulator};
use super::study::{BaseParam, Study, TestSpec};
use crate::calibrate::config::Scale;
use anyhow::{Result, anyhow};
use std::sync::atomic::{AtomicUsize, Ordering};

pub const MODELS: [&str; 2] = ["lab", "crusher"];

pub struct Model {
    name: &'static str,
}

pub fn model(name: &str) -> Option<Model> {
    MODELS.iter().find(|m| **m == name).map(|m| Model { name: m })
}

impl Model {
    /// The model's tests with `replicates` replicate packings each.
    pub fn tests(&self, replicates: usize) -> Vec<TestSpec> {
        let t = |n: &str| TestSpec { name: n.into(), machine: n.into(), scenario: None, packings: vec![None; replicates], truth_packings: vec![None; 20], seeds: vec![], truth_seeds: vec![] };
        match self.name {
            "lab" => vec![t("ucs"), t("brazilian")],
            _ => vec![t("crusher")],
        }
    }

    pub fn params(&self) -> Vec<BaseParam> {
        let p = |n: &str, v: f64, lo: f64, hi: f64| BaseParam { name: n.into(), value: v, lower: lo, upper: hi, scale: Scale::Log };
        match self.name {
            "lab" => vec![p("bond.normal_stiffness", 1.67e13, 5e12, 8e13), p("bond.tensile_strength", 18e6, 5e6, 1e8)],
            _ => vec![p("scenario:breakage.granite.e_inf", 213.5, 50.0, 1000.0)],
        }
    }

    /// The level of a condition where the data leave it empty.
    fn default_level(&self, test: &str, condition: &str) -> Option<f64> {
        match (self.name, condition) {
            ("lab", "platen_speed") => Some(0.1),
            ("lab", "diameter") => Some(if test == "ucs" { 4.0 } else { 8.0 }),
            ("crusher", "eccentric_speed_hz") => Some(15.0),
            ("crusher", "css") => Some(2.2),
            _ => None,
        }
    }
}

pub struct ClosedForm<'a> {
    study: &'a Study,
    model: Model,
    runs: AtomicUsize,
}

impl<'a> ClosedForm<'a> {
    pub fn new(study: &'a Study) -> Result<ClosedForm<'a>> {
        let name = study.simulator.model.as_deref().unwrap_or("");
        let model = model(name).ok_or_else(|| anyhow!("unknown closed-form model {name}"))?;
        Ok(ClosedForm { study, model, runs: AtomicUsize::new(0) })
    }

    fn level(&self, p: &Point, name: &str) -> Option<f64> {
        let c = self.study.conditions.iter().position(|c| c.name == name)?;
        p.conditions[c]
    }
}

/// A deterministic pseudo-random number in [−1, 1] from a text (well mixed: the replicate
/// packings "…-0" and "…-1" must differ as much as any two).
fn jitter(text: &str) -> f64 {
    (crate::output::mixed_hash(text) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

impl ClosedForm<'_> {
    fn simulate(&self, job: &Job) -> Record {
        let test = &self.study.tests[job.point.test].name;
        let phi = |name: &str| job.effects.iter().find(|(c, _)| c.name() == name).map(|(_, v)| v[0]);
        let setting = |name: &str, key: &str| job.effects.iter().find(|(c, _)| c.name() == name).map_or(f64::NAN, |(c, _)| c.setting(key));
        // Replicate offsets: the study's packings and the truth's are different specimens.
        let rep = format!("{}-{}-{}", test, job.truth, job.replicate);
        let packing = 1.0 + 0.02 * jitter(&rep);
        let chaos = |o: &str| 1.0 + 0.004 * jitter(&format!("{rep}-{o}-{:?}-{:?}-{:?}", job.base, job.point.conditions, job.effects.iter().map(|(c, v)| (c.name(), v.clone())).collect::<Vec<_>>()));
        let mut rec = Record::default();
        match self.model.name {
            "lab" => {
                let (kn, sc) = (job.base[0], job.base[1]);
                let v = self.level(&job.point, "platen_speed").unwrap_or(0.1);
                let d_mm = self.level(&job.point, "diameter").unwrap_or(if test == "ucs" { 4.0 } else { 8.0 });
                let lv = (v / 0.1).ln();
                let mut strength = 1.0;
                let mut modulus = 1.0;
                let (mut fc, mut ft) = (1.0, 1.0);
                if let Some(c) = phi("rate_strength") {
                    // Bond strain rates at failure ~ 2000 × the platen speed (as in the DEM).
                    let x = 2000.0 * v / setting("rate_strength", "reference_rate");
                    strength *= if job.truth { x.powf(c) } else { (1.0 + c * x.ln()).max(0.05) };
                }
                if let Some(z) = phi("bond_damping") {
                    modulus *= 1.0 + 0.05 * z * v / 0.1;
                    strength *= 1.0 + 0.03 * z * v / 0.1;
                }
                // Equivalent diameter of a disc 3 mm thick or a cylinder twice its diameter,
                // solid fraction 0.55.
                let vol = if test == "ucs" { std::f64::consts::PI / 4.0 * d_mm * d_mm * 2.0 * d_mm } else { std::f64::consts::PI / 4.0 * d_mm * d_mm * 3.0 };
                let d = crate::bond::laws::equivalent_diameter(0.55 * vol) * 1e-3;
                rec.cluster_diameters = vec![d];
                if let Some(a) = phi("size_strength") {
                    let d_ref = setting("size_strength", "reference_size");
                    strength *= if job.truth {
                        let d0 = if a > 0.0 && a < 0.5 { d_ref * (1.0 - 2.0 * a) / (2.0 * a) } else { setting("size_strength", "transition_size") };
                        crate::bond::SizeStrength::Bazant { transition_size: d0, reference_size: d_ref }.factor(d)
                    } else {
                        (d / d_ref).powf(-a)
                    };
                }
                if let Some(cov) = phi("strength_scatter") {
                    ft *= 1.0 - 0.9 * cov;
                    fc *= 1.0 - 0.5 * cov;
                    modulus *= 1.0 - 0.05 * cov;
                }
                if let Some(mu) = phi("rolling_resistance") {
                    fc *= 1.0 + 1.2 * mu;
                    ft *= 1.0 + 0.1 * mu;
                }
                let size = (d_mm / if test == "ucs" { 4.0 } else { 8.0 }).powf(-0.05);
                if test == "ucs" {
                    let ucs = 2.7 * sc * (kn / 1.67e13).powf(0.03) * (1.0 - 0.02 * lv) * strength * fc * size * packing;
                    let e = 0.61e-3 * kn * (1.0 + 0.01 * lv) * modulus * packing.sqrt();
                    rec.values.insert("ucs_strength".into(), ucs * chaos("ucs"));
                    rec.values.insert("youngs_modulus".into(), e * chaos("e"));
                    rec.values.insert("poisson_ratio".into(), 0.158 * chaos("nu"));
                } else {
                    let st = 0.373 * sc * (1.0 + 0.01 * lv) * strength * ft * size * packing;
                    rec.values.insert("tensile_strength".into(), st * chaos("st"));
                }
                rec.failure_rate = Some(2000.0 * v);
            }
            _ => {
                let e_inf = job.base[0];
                let f = self.level(&job.point, "eccentric_speed_hz").unwrap_or(15.0);
                let css = self.level(&job.point, "css").unwrap_or(2.2) + phi("css_offset").unwrap_or(0.0);
                let density = 1.0 + phi("rock_density").unwrap_or(0.0);
                let spin = phi("head_spin").unwrap_or(0.0);
                let de = phi("restitution").unwrap_or(0.0);
                let mu = phi("rolling_resistance").unwrap_or(0.0);
                let strength = phi("rate_strength").map_or(1.0, |c| 1.0 + 0.5 * c * (f / 15.0).ln()) * (1.0 + 0.1 * phi("bond_damping").unwrap_or(0.0));
                let p80 = 2.1 * (css / 2.2).powf(0.9) * (f / 15.0).powf(-0.35) * (e_inf / 213.5 * strength).powf(0.15) * (1.0 + 0.1 * de) * packing;
                let flow = 0.12 * (f / 15.0).powf(0.2) * (css / 2.2).powf(1.1) * density * (1.0 + 2.0 * spin) * (1.0 - 0.8 * mu) * packing;
                let power = 300.0 * (f / 15.0).powf(1.3) * (css / 2.2).powf(-0.5) * (e_inf / 213.5 * strength).powf(0.3) * density.powf(0.8) * (1.0 - 4.0 * spin) * (1.0 - 0.3 * de) * packing;
                rec.values.insert("p80".into(), p80 * chaos("p80"));
                rec.values.insert("mass_flow".into(), flow * chaos("flow"));
                rec.values.insert("power".into(), power * chaos("power"));
                rec.values.insert("specific_energy".into(), power / flow);
                // Rosin–Rammler product curve with this P80 (shape 1.5).
                let x63 = p80 / (-(0.2f64).ln()).powf(1.0 / 1.5);
                rec.psd = (0..12).map(|k| 0.5 * 2f64.powf(k as f64 / 2.0)).map(|x| (x, 1.0 - (-(x / x63).powf(1.5)).exp())).collect();
                rec.keys.insert("crusher.eccentric_speed_hz".into(), f);
                rec.keys.insert("crusher.css".into(), css);
            }
        }
        rec
    }
}

impl Simulator for ClosedForm<'_> {
    fn job_key(&self, job: &Job) -> Result<String> {
        Ok(format!("{:?}|{:?}|{:?}|{}|{}", job.point, job.base, job.effects.iter().map(|(c, v)| (c.name(), v.clone())).collect::<Vec<_>>(), job.replicate, job.truth))
    }

    fn run(&self, jobs: &[Job]) -> Result<Vec<Record>> {
        self.runs.fetch_add(jobs.len(), Ordering::Relaxed);
        Ok(jobs.iter().map(|j| self.simulate(j)).collect())
    }
    fn replicates(&self, test: usize, truth: bool) -> usize {
        self.study.tests[test].replicates(truth)
    }
    fn cached(&self, _: &Job) -> bool {
        false
    }
    fn counts(&self) -> (usize, usize) {
        (self.runs.load(Ordering::Relaxed), 0)
    }
    fn defaults(&self, study: &Study) -> Result<Defaults> {
        Ok(study.tests.iter().enumerate().map(|(t, spec)| study.conditions.iter().map(|c| c.keys[t].as_ref().and_then(|_| self.model.default_level(&spec.name, &c.name))).collect()).collect())
    }
}
