//! `bpm discrepancy twin`: measured data in which effects were hidden on purpose, to test the
//! tester (DESIGN §4.10). Data made by the very model that is fitted prove little (the
//! inverse crime), so the truth differs from the study's model in every way a lab does:
//! - other packings than the study's (`[twin] packings`, the lab's specimens), averaged, the
//!   same specimens at every condition or each condition its own;
//! - a smaller time step (`twin.time_step_factor`);
//! - the hidden effects in another functional form where one exists (each effect's
//!   `truth_form`: a power law of rate where the library fits a log-linear one, Bažant's size
//!   law where it fits a power law, normal scatter for Weibull, a faster-growing idle power);
//! - a nuisance bias of the base parameters (log-normal, `twin.nuisance`) that the base fit
//!   should absorb, plus any `--shift` given;
//! - lab-like noise per specimen (`--seed`): the measured file's relative sd, or
//!   `twin.noise`.
//!
//! The nuisance is fixed by the study's seed and the hidden effects, so the noise seeds of one
//! case share its truth simulations. `measured.csv` has the study's rows with new values;
//! `truth.json` (kept apart) the hidden effects, their library equivalents, the base shift
//! and every datum's noise-free truth.

use super::data::{self, Datum, Point};
use super::effects::{EquivCtx, Kind, PointInfo};
use super::simulator::{Job, Record, bare_candidate};
use super::study::Candidate;
use anyhow::{Context, Result, anyhow, bail};
use rand::SeedableRng;
use serde_json::json;
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Clone, Debug)]
pub struct TwinArgs {
    pub study: PathBuf,
    /// EFFECT=VALUE[,VALUE…]
    pub hide: Vec<String>,
    /// NAME=FACTOR: the truth's base parameter × FACTOR (a base shift).
    pub shift: Vec<String>,
    pub seed: u64,
    pub out: PathBuf,
    pub cache: Option<PathBuf>,
    pub threads: Option<usize>,
    pub progress: bool,
}

fn parse_assign(s: &str, what: &str) -> Result<(String, Vec<f64>)> {
    let (name, vals) = s.split_once('=').ok_or_else(|| anyhow!("{what} `{s}`: expected NAME=VALUE"))?;
    let v: Vec<f64> = vals.split(',').map(|x| x.trim().parse::<f64>().map_err(|_| anyhow!("{what} `{s}`: \"{x}\" is not a number"))).collect::<Result<_>>()?;
    if v.iter().any(|x| !x.is_finite()) {
        bail!("{what} `{s}`: values must be finite");
    }
    Ok((name.trim().to_string(), v))
}

pub fn twin(args: &TwinArgs) -> Result<serde_json::Value> {
    let study = super::study::load(&args.study).map_err(|e| anyhow!("{e}"))?;
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let _ = std::fs::remove_file(out.join("truth.json"));
    let _ = std::fs::remove_file(out.join("measured.csv"));
    // Hidden effects: library effects (in their twin forms) or decoys.
    let mut hidden: Vec<(Candidate, Vec<f64>)> = Vec::new();
    for h in &args.hide {
        let (name, v) = parse_assign(h, "--hide")?;
        let effect = super::effects::find_any(&name).ok_or_else(|| {
            anyhow!(
                "--hide {name}: unknown effect; the library: {}; decoys (in no library): {}",
                super::effects::library().iter().map(|e| e.name()).collect::<Vec<_>>().join(", "),
                super::effects::decoys::all().iter().map(|e| e.name()).collect::<Vec<_>>().join(", ")
            )
        })?;
        let want = effect.truth_parameters();
        if v.len() != want {
            bail!("--hide {name}: takes {want} value(s) in its twin form ({}); got {}", effect.truth_form(), v.len());
        }
        let cand = study.candidates.iter().find(|c| c.name() == effect.name()).cloned().unwrap_or_else(|| bare_candidate(effect));
        hidden.push((cand, v));
    }
    // The truth's base: the study's base point, a nuisance shift, and any given shift.
    let case_seed = crate::output::fnv1a(&format!("{}|{:?}", study.seed, args.hide));
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(case_seed);
    let mut base: Vec<f64> = study.params.iter().map(|p| p.value * (study.twin.nuisance * super::stats::gauss(&mut rng)).exp()).collect();
    for sh in &args.shift {
        let (name, v) = parse_assign(sh, "--shift")?;
        let k = study
            .params
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| anyhow!("--shift {name}: not a base parameter of the study ({})", study.params.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")))?;
        if v.len() != 1 || !(v[0] > 0.0) {
            bail!("--shift {name}: give one positive factor");
        }
        base[k] *= v[0];
    }
    let cache = args.cache.clone().unwrap_or_else(|| out.join("cache"));
    let sim = super::simulator(&study, &cache, &out.join("runs"), args.threads)?;
    let defaults = sim.defaults(&study)?;
    let template = data::read(&study.measured, &study, &defaults)?;
    let points = data::points(&template);
    let physics: Vec<(Candidate, Vec<f64>)> = hidden.iter().filter(|(c, _)| c.effect.kind() == Kind::Physics).cloned().collect();
    let mut jobs = Vec::new();
    let mut slots = Vec::new();
    let n = study.twin.specimens;
    for (pi, p) in points.iter().enumerate() {
        let pool = sim.replicates(p.test, true);
        if pool == 0 {
            bail!("{}: key `twin.packings.{}`: the twin's truth needs other packings than the study's for this test", study.file.display(), study.tests[p.test].name);
        }
        // The same specimens at every condition, or each condition its own in turn; with
        // `specimens_per_seed` each noise seed starts its own set further along the pool.
        if study.twin.specimens_per_seed && pool < 2 * n {
            bail!(
                "{}: key `twin.specimens_per_seed`: test {} has {pool} truth packings or seeds, fewer than two sets of `twin.specimens` = {n}; every seed would test the same specimens",
                study.file.display(),
                study.tests[p.test].name
            );
        }
        let per_seed = if study.twin.specimens_per_seed { (args.seed.saturating_sub(1) as usize % (pool / n)) * n } else { 0 };
        let first = per_seed
            + match study.twin.specimens_across_conditions {
                super::study::SpecimenMode::Same => 0,
                super::study::SpecimenMode::Different => pi * n,
            };
        for r in 0..n {
            jobs.push(Job { point: p.clone(), base: base.clone(), effects: physics.clone(), replicate: first + r, truth: true });
            slots.push(pi);
        }
    }
    let recs = super::simulator::all_ok(sim.run_progress(&jobs, args.progress, "truth")?)?;
    let specimens_used: Vec<usize> = {
        let mut r: Vec<usize> = jobs.iter().map(|j| j.replicate).collect();
        r.sort_unstable();
        r.dedup();
        r
    };
    let by_point: Vec<Vec<&Record>> = (0..points.len()).map(|pi| slots.iter().zip(&recs).filter(|(s, _)| **s == pi).map(|(_, r)| r).collect()).collect();
    // Noise: the measured file's relative sd per specimen, or the study's.
    let mut noise_rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(args.seed);
    let infos: Vec<PointInfo> = points.iter().zip(&by_point).map(|(p, r)| PointInfo { conditions: data::named_conditions(&study, p), keys: r[0].keys.clone() }).collect();
    // Noise-free specimen values after the hidden measurement effects.
    let specimen = |d: &Datum, rec: &Record, info: &PointInfo| -> Option<f64> {
        let mut v = rec.value(d.observable, d.x)?;
        let slope = d.x.map_or(0.0, |x| rec.passing_slope(x));
        for (c, phi) in &hidden {
            if c.effect.kind() == Kind::Measurement {
                let settings = |k: &str| c.setting(k);
                v = c.effect.measure(d.observable, v, slope, info, phi, &settings, true);
            }
        }
        Some(v)
    };
    // The specimens' scatter, pooled per (test, observable), in ln units: with the same
    // specimens at every condition, what is left after removing each condition's mean and
    // each specimen's offset (the runs' own scatter: a two-way layout); with different
    // specimens, the spread within each condition.
    let mut groups: std::collections::BTreeMap<(usize, String), Vec<Vec<f64>>> = std::collections::BTreeMap::new();
    for d in &template {
        let pi = points.iter().position(|p| p.same(&Point::of(d))).expect("point");
        let vals: Vec<f64> = by_point[pi].iter().filter_map(|r| specimen(d, r, &infos[pi])).filter(|v| *v > 0.0).map(f64::ln).collect();
        if vals.len() == n {
            groups.entry(super::design::part_key(d)).or_default().push(vals);
        }
    }
    let spread: std::collections::BTreeMap<(usize, String), f64> = groups
        .into_iter()
        .filter_map(|(k, rows)| {
            let (pn, rn) = (rows.len(), n);
            if rn < 2 {
                return None;
            }
            let point_mean: Vec<f64> = rows.iter().map(|r| r.iter().sum::<f64>() / rn as f64).collect();
            let var = match study.twin.specimens_across_conditions {
                super::study::SpecimenMode::Same => {
                    if pn < 2 {
                        return None;
                    }
                    let offset: Vec<f64> = (0..rn).map(|j| rows.iter().zip(&point_mean).map(|(r, m)| r[j] - m).sum::<f64>() / pn as f64).collect();
                    let ss: f64 = rows.iter().zip(&point_mean).map(|(r, m)| r.iter().zip(&offset).map(|(v, o)| (v - m - o).powi(2)).sum::<f64>()).sum();
                    ss / ((pn - 1) * (rn - 1)) as f64
                }
                super::study::SpecimenMode::Different => rows.iter().zip(&point_mean).map(|(r, m)| r.iter().map(|v| (v - m).powi(2)).sum::<f64>()).sum::<f64>() / (pn * (rn - 1)) as f64,
            };
            Some((k, var.sqrt()))
        })
        .collect();
    let mut csv = String::from("test");
    for c in &study.conditions {
        write!(csv, ",{}", c.name)?;
    }
    csv.push_str(",observable,x,value,sd,n,source\n");
    let mut truth_rows = Vec::new();
    for d in &template {
        let pi = points.iter().position(|p| p.same(&Point::of(d))).expect("point");
        let vals: Vec<f64> = by_point[pi].iter().filter_map(|r| specimen(d, r, &infos[pi])).collect();
        if vals.is_empty() {
            bail!("the truth simulation at row {} does not report {}", d.row, d.observable.name());
        }
        let truth = vals.iter().sum::<f64>() / vals.len() as f64;
        let t = study.transform(d.observable);
        let rel = study.twin.noise.unwrap_or(d.sd / d.value.abs());
        let noisy: Vec<f64> = vals
            .iter()
            .map(|v| {
                let e = rel * super::stats::gauss(&mut noise_rng);
                match t {
                    super::observable::Transform::Log => v * e.exp(),
                    super::observable::Transform::Identity => v + e * d.value.abs(),
                }
            })
            .collect();
        let value = noisy.iter().sum::<f64>() / noisy.len() as f64;
        // One specimen's sd: the noise and the runs' own scatter (relative, as pooled).
        let scatter = spread.get(&super::design::part_key(d)).copied().unwrap_or(0.0);
        let sd = (rel * rel + scatter * scatter).sqrt() * truth.abs();
        write!(csv, "{}", study.tests[d.test].name)?;
        for c in &d.conditions {
            write!(csv, ",{}", c.map_or(String::new(), |v| v.to_string()))?;
        }
        writeln!(csv, ",{},{},{value},{sd},{},twin seed {}", d.observable.name(), d.x.map_or(String::new(), |x| x.to_string()), vals.len(), args.seed)?;
        truth_rows.push(json!({ "row": d.row, "test": study.tests[d.test].name, "observable": d.observable.name(), "x": d.x, "conditions": data::named_conditions(&study, &Point::of(d)), "truth": truth, "measured": value, "sd": sd, "n": vals.len() }));
    }
    // What the hidden effects are in the library's terms.
    let ctx = EquivCtx {
        points: infos.clone(),
        failure_rates: recs.iter().filter_map(|r| r.failure_rate).collect(),
        cluster_diameters: {
            let mut d: Vec<f64> = recs.iter().flat_map(|r| r.cluster_diameters.iter().copied()).collect();
            d.sort_by(f64::total_cmp);
            d.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
            d
        },
    };
    let hidden_json: Vec<serde_json::Value> = hidden
        .iter()
        .map(|(c, v)| {
            let settings = |k: &str| c.setting(k);
            let eq = c.effect.equivalent(v, &ctx, &settings);
            let in_library = super::effects::find(c.name()).is_some();
            json!({
                "effect": c.name(),
                "in_library": in_library,
                "kind": format!("{:?}", c.effect.kind()).to_lowercase(),
                "truth_form": c.effect.truth_form(),
                "values": v,
                "library_equivalent": eq,
                "headline_equivalent": if in_library { Some(c.effect.headline(&eq, &ctx, &settings)) } else { None },
                "parameters": c.effect.parameters().iter().map(|p| p.name).collect::<Vec<_>>(),
            })
        })
        .collect();
    std::fs::write(out.join("measured.csv"), csv)?;
    let truth = json!({
        "study": study.file.display().to_string(),
        "seed": args.seed,
        "hidden": hidden_json,
        "base": study.params.iter().zip(&base).map(|(p, v)| json!({ "name": p.name, "study_base_point": p.value, "truth": v, "ratio": v / p.value })).collect::<Vec<_>>(),
        "nuisance_sd": study.twin.nuisance,
        "shift": args.shift,
        "time_step_factor": study.twin.time_step_factor,
        "truth_packings": study.tests.iter().map(|t| json!({ "test": t.name, "packings": t.truth_packings.iter().map(|p| p.as_ref().map(|p| p.display().to_string())).collect::<Vec<_>>() })).collect::<Vec<_>>(),
        "specimens": specimens_used,
        "specimens_per_seed": study.twin.specimens_per_seed,
        "noise": study.twin.noise.map_or("the measured file's relative sd per specimen".to_string(), |n| format!("{n} relative sd per specimen")),
        "failure_strain_rates": ctx.failure_rates,
        "cluster_diameters_m": ctx.cluster_diameters,
        "data": truth_rows,
        "simulations": { "run": sim.counts().0, "cached": sim.counts().1 },
    });
    crate::output::write_atomic(&out.join("truth.json"), serde_json::to_string_pretty(&truth)?.as_bytes())?;
    Ok(truth)
}
