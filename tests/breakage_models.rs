//! Replacement breakage models (issue 7) against their equations: Ab–t10 (seed 000), Tavares
//! (seed 001 eq. A5–A11, table 3 copper ore), drop-weight threshold (seed 002 eq. 2–3, table 3);
//! the progeny's mass and momentum balance; a DEM impact series; bad input naming the key.

mod common;
use common::repo;

use bpm::breakage::Outcome;
use bpm::breakage::ab_t10::AbT10;
use bpm::breakage::drop_weight::{DOLOMITE, DropWeight, SILICA};
use bpm::breakage::progeny::{fragment, place, sphere_mass};
use bpm::breakage::tavares::Tavares;
use bpm::breakage::tfamily::{Row, TFamily};
use bpm::math::Vec3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::PathBuf;

fn copper_rows() -> Vec<Row> {
    [(1.2, 0.51, 11.95), (1.5, 1.07, 13.87), (2.0, 1.01, 8.09), (4.0, 1.08, 3.03), (25.0, 1.01, 0.53), (50.0, 1.03, 0.36), (75.0, 1.03, 0.30)]
        .iter()
        .map(|&(n, alpha, beta)| Row { n, alpha, beta })
        .collect()
}

/// ∫0^x t^(a−1)(1−t)^(b−1) dt for x ≤ ½ by the substitution t = x·s^(1/a) (removes the
/// endpoint singularity of a < 1) and composite Simpson: an independent check of statrs.
fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    assert!(x <= 0.5);
    let n = 20000;
    let f = |s: f64| -> f64 {
        let t = x * s.powf(1.0 / a);
        x.powf(a) / a * (1.0 - t).powf(b - 1.0)
    };
    let h = 1.0 / n as f64;
    let mut sum = f(0.0) + f(1.0);
    for k in 1..n {
        sum += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

/// B(a, b) = ∫0^½ + ∫½^1, the second by the symmetry t → 1 − t.
fn complete_beta(a: f64, b: f64) -> f64 {
    incomplete_beta(a, b, 0.5) + incomplete_beta(b, a, 0.5)
}

#[test]
fn ab_t10_follows_its_formula() {
    let m = AbT10 { a: 55.0, b: 1.2, selection: 0.002 };
    for ecs_kwh in [0.1, 0.5, 1.0, 3.0] {
        let e = ecs_kwh * 3600.0;
        assert!((m.t10(e) - 55.0 * (1.0 - (-1.2 * ecs_kwh).exp())).abs() < 1e-12);
        assert!((m.probability(e) - (1.0 - (-0.002 * e).exp())).abs() < 1e-12);
    }
    assert!(m.t10(1e9) <= 55.0 && m.t10(0.0) == 0.0);
}

#[test]
fn tavares_formulas_at_sample_points() {
    let m = Tavares::copper_ore();
    // A7: E50(10 mm) = 213.5 (1 + 0.807^1.22).
    let e50 = 213.5 * (1.0 + (8.07f64 / 10.0).powf(1.22));
    assert!((m.e50(0.01) - e50).abs() < 1e-9 * e50);
    assert!((m.e50(0.1) - 213.5 * (1.0 + 0.0807f64.powf(1.22))).abs() < 1e-9);
    // A5 at E = E50: E* = Emax E50/(Emax − E50) > E50, so P0 > ½; check the number.
    let emax = 10.0 * e50;
    let star = emax * e50 / (emax - e50);
    let p = 0.5 * (1.0 + statrs::function::erf::erf((star.ln() - e50.ln()) / (2.0 * 0.799f64 * 0.799).sqrt()));
    assert!((m.p0(e50, 0.01) - p).abs() < 1e-12);
    assert_eq!(m.p0(emax, 0.01), 1.0);
    // The sampler inverts A5–A6.
    for u in [0.01, 0.3, 0.5, 0.9, 0.999] {
        let s = m.sample(0.01, u);
        assert!((m.p0(s.initial, 0.01) - u).abs() < 1e-9, "u {u}");
    }
    // A9's right-hand side with D* = 0: (2γ/(2γ + 5) · ΔE/E)^(2γ/5).
    let d = m.damage(50.0, 200.0, 0.0);
    assert!((d - (10.0 / 15.0 * 0.25f64).powf(2.0)).abs() < 1e-12);
    // A9 solved implicitly (γ̃ = 5): D (3 − D)² = 4 r², r = ΔE/E, checked against the least
    // root of that cubic in closed form, for r from tiny to near breaking.
    for r in [1e-4, 0.05, 0.25, 0.6, 0.9, 0.99] {
        let di = m.damage_implicit(r * 200.0, 200.0);
        // In y = D − 2 the cubic is y³ − 3y + (2 − 4r²) = 0, three real roots
        // y_k = 2 cos(φ/3 − 2πk/3), φ = acos(2r² − 1); the least D is k = 2.
        let phi = (2.0 * r * r - 1.0f64).acos();
        let x = 2.0 + 2.0 * (phi / 3.0 - 4.0 * std::f64::consts::PI / 3.0).cos();
        assert!((di - x).abs() < 1e-12, "r = {r}: implicit A9 {di} vs closed form {x}");
        assert!(di > m.damage(r * 200.0, 200.0, 0.0), "the implicit damage exceeds the explicit first-order one");
    }
    assert_eq!(m.damage_implicit(200.0, 200.0), 1.0);
    // A10.
    assert!((m.t10(300.0, 0.01) - 67.7 * (1.0 - (-0.029 * 300.0 / e50).exp())).abs() < 1e-12);
}

#[test]
fn incomplete_beta_t_family_matches_quadrature() {
    let fam = TFamily::new(&copper_rows()).unwrap();
    for row in fam.rows() {
        for t10 in [5.0, 20.0, 45.0] {
            let x = t10 / 100.0;
            let full = complete_beta(row.alpha, row.beta);
            let reference = 100.0 * incomplete_beta(row.alpha, row.beta, x) / full;
            let tn = TFamily::tn(row, t10);
            assert!((tn - reference).abs() < 2e-3 * reference.max(1.0), "n {} t10 {t10}: {tn} vs {reference}", row.n);
        }
    }
    // α = 1 has the closed form I_x(1, β) = 1 − (1 − x)^β.
    let r = Row { n: 4.0, alpha: 1.0, beta: 3.03 };
    assert!((TFamily::tn(&r, 30.0) - 100.0 * (1.0 - 0.7f64.powf(3.03))).abs() < 1e-10);
    // The passing curve is monotone, 1 at the parent size and t10 at a tenth of it.
    let c = fam.curve(25.0);
    assert_eq!(c[0], (1.0, 1.0));
    assert!(c.windows(2).all(|w| w[1].1 <= w[0].1 && w[1].0 < w[0].0));
    assert!((TFamily::passing(&c, 0.1) - 0.25).abs() < 1e-12);
}

#[test]
fn tavares_impact_series_reproduces_p0_and_t10() {
    for e in [100.0, 300.0, 1000.0] {
        impact_series(e);
    }
}

/// 20 000 fresh Ø 20 mm particles, each hit once at `e` J/kg: the broken fraction is P0(e)
/// within 4 binomial standard deviations, and every break has t10 = A10(e).
fn impact_series(e: f64) {
    let m = Tavares::copper_ore();
    let (d, n) = (0.02, 20_000);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let mut broken = 0;
    for _ in 0..n {
        let mut s = m.sample(d, rng.random::<f64>());
        if let Outcome::Breaks { t10 } = m.impact(&mut s, e, d) {
            broken += 1;
            assert!((t10 - m.t10(e, d)).abs() < 1e-12);
        }
    }
    let p = m.p0(e, d);
    let sd = (p * (1.0 - p) / n as f64).sqrt();
    let f = broken as f64 / n as f64;
    eprintln!("broken {f:.4} vs P0 {p:.4} (σ {sd:.4}); t10 {:.3} %", m.t10(e, d));
    assert!((f - p).abs() < 4.0 * sd);
}

#[test]
fn repeated_subcritical_impacts_break_as_a8_a9_predict() {
    let m = Tavares::copper_ore();
    let d = 0.02;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    for _ in 0..50 {
        let s0 = m.sample(d, rng.random::<f64>());
        let de = 0.6 * s0.initial; // each impact is 60 % of the fresh strength
        // Expected number of impacts from iterating A8–A9 by hand: with γ̃ = 5, A9 reads
        // D = (2r / (3 − D))², r = ΔE/E, i.e. the cubic D (3 − D)² = 4r², whose least root in
        // [0, 1) is found here by bisection on [0, 1] (the cubic rises from 0 at D = 0 to 4 at
        // D = 1 and 4r² < 4).
        let (mut e, mut expected) = (s0.initial, 0);
        while de < e {
            let r = de / e;
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if mid * (3.0 - mid).powi(2) < 4.0 * r * r { lo = mid } else { hi = mid }
            }
            let dmg = 0.5 * (lo + hi);
            e *= 1.0 - dmg;
            expected += 1;
            assert!(expected < 1000);
        }
        let mut s = s0;
        let mut count = 0;
        loop {
            count += 1;
            if let Outcome::Breaks { .. } = m.impact(&mut s, de, d) {
                break;
            }
        }
        assert_eq!(count, expected + 1, "breaks on the impact after the damage brought E below ΔE");
        assert!(expected >= 1, "60 % of the strength never breaks a fresh particle at once");
    }
}

#[test]
fn drop_weight_threshold_and_probability() {
    // Seed 002 table 3: Ex0 = a m^b with m in g.
    for ((a, b), cases) in [(SILICA, [(5.68, 1.68), (1.95, 0.58), (0.71, 0.21)]), (DOLOMITE, [(6.11, 0.65), (2.10, 0.43), (0.76, 0.30)])] {
        let m = DropWeight { a, b, c: 0.5, d: 1.0 };
        for (grams, ex0) in cases {
            assert!((m.threshold(grams * 1e-3) - ex0).abs() < 0.006, "{grams} g: {} vs table {ex0}", m.threshold(grams * 1e-3));
        }
    }
    let m = DropWeight { a: 0.33, b: 0.37, c: 0.5, d: 1.0 };
    let mass = 6.11e-3;
    let x0 = m.threshold(mass);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut count = 0;
    for _ in 0..10_000 {
        assert!(!m.impact(mass, 0.999 * x0, &mut count, rng.random::<f64>()), "below Ex0 never breaks");
    }
    assert_eq!(count, 0);
    // Above it: P = 1 − exp(−c n^d (E − Ex0)/Ex0), rising with n.
    let e = 1.5 * x0;
    assert!((m.probability(mass, e, 1) - (1.0 - (-0.5f64 * 0.5).exp())).abs() < 1e-12);
    assert!(m.probability(mass, e, 3) > m.probability(mass, e, 1));
}

#[test]
fn progeny_conserve_mass_and_momentum_and_respect_the_minimum_size() {
    let fam = TFamily::new(&copper_rows()).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    for (d, t10, min) in [(0.02, 10.0, 0.002), (0.02, 40.0, 0.002), (0.007, 25.0, 0.0003), (0.05, 60.0, 0.01)] {
        let density = 2930.0;
        let mass = sphere_mass(d, density);
        let curve = fam.curve(t10);
        let f = fragment(d, mass, density, min, |x| TFamily::passing(&curve, x));
        assert!(f.diameters.iter().all(|s| *s >= min && *s < d));
        let progeny: f64 = f.diameters.iter().map(|s| sphere_mass(*s, density)).sum();
        assert!((progeny + f.fines_mass - mass).abs() < 1e-12 * mass, "mass balance");
        assert!(f.fines_mass >= -1e-15);
        // t10 of the progeny (with fines counted as finer than d/10) is close to the model's.
        let below: f64 = f.diameters.iter().filter(|s| **s < 0.1 * d).map(|s| sphere_mass(*s, density)).sum::<f64>() + f.fines_mass;
        eprintln!("d {d} t10 {t10}: {} progeny, fines {:.1} %, progeny t10 {:.1} %", f.diameters.len(), 100.0 * f.fines_mass / mass, 100.0 * below / mass);
        if min < 0.05 * d {
            // Resolved well below d/10: the progeny's own t10 is the model's within the √2
            // classes' quantisation (3 percentage points).
            assert!((100.0 * below / mass - t10).abs() < 3.0, "progeny t10 {} vs {t10}", 100.0 * below / mass);
        }
        let (x, v, w) = (Vec3::new(0.1, 0.2, 0.3), Vec3::new(3.0, -1.0, 2.0), Vec3::new(50.0, 0.0, -20.0));
        let pl = place(x, 0.5 * d, v, w, &f.diameters, 0.5, &mut rng);
        let masses: Vec<f64> = f.diameters.iter().map(|s| sphere_mass(*s, density)).collect();
        let total: f64 = masses.iter().sum();
        let p: Vec3 = pl.velocities.iter().zip(&masses).fold(Vec3::zeros(), |a, (u, m)| a + u * *m);
        assert!((p - v * total).norm() < 1e-12 * (v.norm() * total), "momentum");
        assert!(pl.positions.iter().zip(&f.diameters).all(|(q, s)| (q - x).norm() + 0.5 * s <= 0.5 * d * (1.0 + 1e-12)), "inside the parent");
    }
}

/// Runs the shipped impact series with the restitution of both contact laws set to `e` (and
/// optionally the stored-energy judgement); returns the summary, the output folder and the
/// number of first breaks among the 100 spheres. `test` names the calling test: its folder
/// is its own (tests of one binary run at once).
fn impact_series_run(test: &str, e: f64, extra: &str) -> (serde_json::Value, PathBuf, usize) {
    let out = common::fresh_dir(&format!("dropweight-{test}-{e}-{}", extra.len()));
    let text = std::fs::read_to_string(repo().join("scenarios/drop-weight-tavares.toml"))
        .unwrap()
        .replace("restitution = 0.5\n", &format!("restitution = {e}\n"))
        .replace("model = \"tavares\"\n", &format!("model = \"tavares\"\n{extra}"));
    let scn = out.join("scenario.toml");
    std::fs::write(&scn, text).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_bpm")).args(["run", scn.to_str().unwrap(), "--out", out.join("run").to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = out.join("run");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    let mut rd = csv::Reader::from_path(run.join("breakage.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let ci = h.iter().position(|x| x == "particle").unwrap();
    let first = rd.records().filter(|r| r.as_ref().unwrap().get(ci).unwrap().parse::<f64>().unwrap() < 100.0).count();
    (s, run, first)
}

/// The energy a copper-ore sphere absorbs from the steel plate: ½v² times its share of the
/// Hertz approach, (1 − ν²)/E over the pair's sum (forces.rs).
fn judged_impact_energy() -> f64 {
    let c = |e: f64, nu: f64| (1.0 - nu * nu) / e;
    0.5 * 25.0 * 25.0 * c(1.0e9, 0.25) / (c(1.0e9, 0.25) + c(2.0e11, 0.3))
}

#[test]
fn dem_impact_series_breaks_as_the_model_says_and_keeps_the_books() {
    let (s, out, first) = impact_series_run("books", 0.5, "");
    let m = Tavares::copper_ore();
    let mut rd = csv::Reader::from_path(out.join("breakage.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (ci, cd, ce, ct, cm, cp, cf, cs) = (col("particle"), col("diameter"), col("specific_energy"), col("t10"), col("mass"), col("progeny_mass"), col("fines_mass"), col("smallest_progeny"));
    for r in rd.records() {
        let r = r.unwrap();
        let g = |k: usize| r.get(k).unwrap().parse::<f64>().unwrap_or(f64::NAN);
        let (d, e) = (g(cd), g(ce));
        assert!((g(ct) - m.t10(e, d)).abs() < 1e-9, "t10 = A10 at the breaking energy");
        assert!((g(cp) + g(cf) - g(cm)).abs() < 1e-12 * g(cm), "event mass balance");
        assert!(g(cs).is_nan() || g(cs) >= 2.0e-3 - 1e-12, "no progeny below min_size");
        assert!(e <= 0.5 * 25.0 * 25.0 * 1.0001 || g(ci) >= 100.0, "a first break cannot hold more than the impact's kinetic energy");
    }
    let p = m.p0(judged_impact_energy(), 0.02);
    let sd = (p * (1.0 - p) / 100.0).sqrt();
    eprintln!("e = 0.5: first breaks {first}/100; P0 at {:.1} J/kg {p:.3}; {}", judged_impact_energy(), s["breakage"]);
    assert!((first as f64 / 100.0 - p).abs() < 3.0 * sd);
    // Mass: what is in the scene plus the accounted fines is the feed.
    let feed = 100.0 * sphere_mass(0.02, 2930.0);
    let mut rd = csv::Reader::from_path(out.join("particles.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let rc = h.iter().position(|x| x == "radius").unwrap();
    let in_scene: f64 = rd.records().map(|r| sphere_mass(2.0 * r.unwrap().get(rc).unwrap().parse::<f64>().unwrap(), 2930.0)).sum();
    let fines = s["breakage"]["fines_mass_kg"].as_f64().unwrap();
    assert!((in_scene + fines - feed).abs() < 1e-9 * feed, "{in_scene} + {fines} vs {feed}");
    assert!(s["energy"]["relative_residual"].as_f64().unwrap().abs() < 0.02);
}

/// Issue 14: judged on the impact energy, the breakage fraction is the model's P0 at ½v²
/// whatever the restitution (0.95 as at 0.5, the same spheres and draws); judged on the held
/// contact energy, at e = 0.5 it falls to P0 at a fraction of it.
#[test]
fn impact_energy_makes_the_breakage_fraction_independent_of_restitution() {
    let m = Tavares::copper_ore();
    let p = m.p0(judged_impact_energy(), 0.02);
    let sd = (p * (1.0 - p) / 100.0).sqrt();
    let (_, _, elastic) = impact_series_run("restitution", 0.95, "");
    let (_, _, stored) = impact_series_run("restitution", 0.5, "loading_energy = \"stored\"\n");
    let (_, _, plastic) = impact_series_run("restitution", 0.5, "");
    eprintln!("first breaks: e = 0.95 {elastic}, e = 0.5 {plastic} (impact energy), e = 0.5 stored energy {stored}; P0 {p:.3}");
    assert!((elastic as f64 / 100.0 - p).abs() < 3.0 * sd);
    assert!((plastic as f64 / 100.0 - p).abs() < 3.0 * sd);
    // The held peak at e = 0.5 is about half the impact: far fewer break.
    assert!((stored as f64) < plastic as f64 - 6.0 * 100.0 * sd, "stored-energy judgement at e = 0.5 must break fewer ({stored} vs {plastic})");
}

fn scenario_error(edit: impl Fn(String) -> String) -> String {
    let file = repo().join("scenarios/drop-weight-tavares.toml");
    let text = edit(std::fs::read_to_string(&file).unwrap());
    let loaded = match bpm::config::parse(&text, &file) {
        Ok(l) => l,
        Err(e) => return e.to_string(),
    };
    match bpm::config::build(&loaded) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_breakage_parameters_name_the_key() {
    let e = scenario_error(|t| t.replace("a = 67.7  ", "a = 120.0 "));
    assert!(e.contains("breakage[0].a") && e.contains("(0, 100]"), "{e}");
    let e = scenario_error(|t| t.replace("a = 67.7  ", "a = -1.0  "));
    assert!(e.contains("breakage[0].a"), "{e}");
    let e = scenario_error(|t| t.replace("{ n = 4.0, alpha = 1.08, beta = 3.03 }", "{ n = 4.0, alpha = 1.08 }"));
    assert!(e.contains("breakage[0]") && e.contains("beta"), "{e}");
    let e = scenario_error(|t| t.replace("{ n = 4.0, alpha = 1.08, beta = 3.03 }", "{ n = 4.0, alpha = 1.08, beta = -3.0 }"));
    assert!(e.contains("breakage[0].t_family[3]"), "{e}");
    let e = scenario_error(|t| t.replace("min_size = 2.0e-3", "min_size = 0.03"));
    assert!(e.contains("breakage[0].min_size") && e.contains("largest feed sphere"), "{e}");
    let e = scenario_error(|t| t.replace("model = \"tavares\"", "model = \"tavaress\""));
    assert!(e.contains("breakage[0].model") && e.contains("ab_t10, tavares, drop_weight"), "{e}");
    let e = scenario_error(|t| t.replace("e_max_ratio = 10.0", "e_max_ratio = 0.5"));
    assert!(e.contains("breakage[0].e_max_ratio"), "{e}");
    let e = scenario_error(|t| t.replace("e_max_ratio = 10.0", "e_max_ratio = 10.0\nloading_energy = \"peak\""));
    assert!(e.contains("breakage[0].loading_energy") && e.contains("\"impact\" or \"stored\""), "{e}");
}

#[test]
fn loading_thresholds_are_the_models_probabilities() {
    let ab = AbT10 { a: 60.0, b: 1.0, selection: 0.002 };
    for e in [10.0, 300.0, 2000.0] {
        assert!((ab.threshold(ab.probability(e)) - e).abs() < 1e-9 * e);
    }
    let dw = DropWeight { a: 0.33, b: 0.37, c: 0.5, d: 1.2 };
    let m = 2.1e-3;
    for n in [1, 2, 5] {
        for e in [0.5, 1.0, 3.0] {
            let p = dw.probability(m, e, n);
            if p > 0.0 {
                assert!((dw.breaking_energy(m, n, p) - e).abs() < 1e-9 * e, "n {n} e {e}");
            }
        }
    }
    assert!(dw.breaking_energy(m, 1, 0.0) >= dw.threshold(m), "never below Ex0");
}

fn run_scenario(name: &str, extra: &[&str]) -> (PathBuf, serde_json::Value) {
    let out = common::fresh_dir(&format!("prm-{name}"));
    let mut args = vec!["run".to_string(), repo().join(format!("scenarios/{name}.toml")).display().to_string(), "--out".into(), out.display().to_string(), "--quiet".into()];
    args.extend(extra.iter().map(|s| s.to_string()));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_bpm")).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (out, s)
}

#[test]
fn double_plate_compression_breaks_the_sphere_at_its_strength() {
    let (out, s) = run_scenario("double-plate-tavares", &[]);
    let m = Tavares::copper_ore();
    let text = std::fs::read_to_string(out.join("breakage.csv")).unwrap();
    let first = text.lines().nth(1).expect("the sphere breaks");
    let f: Vec<&str> = first.split(',').collect();
    let (id, e) = (f[1].parse::<u64>().unwrap(), f[5].parse::<f64>().unwrap());
    eprintln!("parent breaks at {e:.1} J/kg (E50 {:.1}, Emax {:.1}); {}", m.e50(0.02), m.e_max(0.02), s["breakage"]);
    assert_eq!(id, 0, "the original sphere breaks first");
    assert!(e > 0.0 && e < m.e_max(0.02), "a sampled strength lies below Emax");
    assert!(s["energy"]["relative_residual"].as_f64().unwrap().abs() < 0.01);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_interrupted_replacement_run_resumes_identically() {
    let (full, _) = run_scenario("drop-weight-tavares", &["--threads", "1"]);
    let out = common::fresh_dir("prm-resume");
    let scn = repo().join("scenarios/drop-weight-tavares.toml");
    let base = ["run", scn.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "1"];
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_bpm")).args(base).args(["--halt-at-step", "1500"]).output().unwrap();
    assert!(!o.status.success() && out.join("checkpoint.json").exists());
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_bpm")).args(base).arg("--resume").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["breakage.csv", "particles.csv"] {
        assert_eq!(std::fs::read_to_string(out.join(f)).unwrap(), std::fs::read_to_string(full.join(f)).unwrap(), "{f} differs after resume");
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&full);
}

/// Progeny start unloaded: their birth overlaps are offsets (ContactState::offset). A removal
/// of particles below them in the same step — a crusher's discharge runs after the breakage
/// hook — shifts their indices, and the newborn range must follow: two progeny born 20 %
/// overlapped stay at rest after two older particles are removed (before the fix they were
/// pushed apart by the full birth overlap, energy from nothing).
#[test]
fn progeny_keep_their_birth_offsets_when_older_particles_are_removed() {
    let r = 0.01;
    let spheres =
        [(Vec3::new(-1.0, 0.0, 0.0), Vec3::zeros(), r), (Vec3::new(1.0, 0.0, 0.0), Vec3::zeros(), r), (Vec3::new(0.0, 0.0, 0.0), Vec3::zeros(), r), (Vec3::new(1.6 * r, 0.0, 0.0), Vec3::zeros(), r)];
    let table = common::hertz_table(0.5, 0.5, 0.0);
    let mut scene = common::scene(&spheres, vec![], table, common::settings(1e-6, Vec3::zeros()));
    scene.newborn = 2..4;
    scene.remove_particles(&[true, true, false, false]);
    assert_eq!(scene.newborn, 0..2, "the newborn range follows the progeny");
    for _ in 0..200 {
        scene.step();
    }
    let v = scene.particles.vel[0].norm().max(scene.particles.vel[1].norm());
    assert!(v < 1e-12, "the progeny were pushed apart at {v} m/s");
}
