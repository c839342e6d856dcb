//! Cone crusher runs end to end (DESIGN §4.7): a short run breaks bonds and discharges
//! product while the mass balance closes at every output time and a killed run resumes to the
//! same result; a wedge scaled by 360°/angle reproduces a full-circle granular run; bad
//! settings are refused with the key named.

mod common;
use common::{bpm, repo};

use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("crusher-{name}"))
}

/// A cubic lattice of n³ touching spheres of radius r (one cluster), as a particle CSV.
fn lattice_csv(path: &Path, n: usize, r: f64) {
    let mut s = String::from("x,y,z,radius,cluster\n");
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                s += &format!("{},{},{},{r},0\n", 2.0 * r * i as f64, 2.0 * r * j as f64, 2.0 * r * k as f64);
            }
        }
    }
    std::fs::write(path, s).unwrap();
}

struct Case<'a> {
    duration: f64,
    rock: &'a str,
    count: usize,
    gate: f64,
    fill: f64,
    angle: f64,
    css: f64,
    throw: f64,
    youngs: f64,
    bonded: bool,
    extra: &'a str,
}

fn scenario(dir: &Path, c: &Case) -> PathBuf {
    let liner = repo().join("scenarios/liners/b90-like.toml");
    let bond = if c.bonded {
        r#"
[[bond]]
material = "granite"
rule = "contact_radius"
contact_radius_factor = 1.15
radius_multiplier = 1.0
normal_stiffness = 1.67e12
shear_stiffness = 6.70e11
tensile_strength = 36.0e6
shear_strength = 24.0e6
"#
    } else {
        ""
    };
    let text = format!(
        r#"
[simulation]
name = "crusher-test"
seed = 3
duration = {duration}
time_step_safety = 0.3

[output]
interval = 0.001

[[material]]
name = "granite"
density = 2650.0
youngs_modulus = {youngs}
poisson_ratio = 0.25

[[material]]
name = "steel"
density = 7800.0
youngs_modulus = 2.0e11
poisson_ratio = 0.3

[[material]]
name = "section"
density = 7800.0
youngs_modulus = 2.0e11
poisson_ratio = 0.3

[[interaction]]
model = "hertz_mindlin"
materials = ["granite", "granite"]
restitution = 0.5
friction = 0.5

[[interaction]]
model = "hertz_mindlin"
materials = ["granite", "section"]
restitution = 0.5
friction = 0.05

[[interaction]]
model = "hertz_mindlin"
materials = ["granite", "steel"]
restitution = 0.5
friction = 0.3
{bond}
[crusher]
length_unit = "mm"
liner = "{liner}"
css = {css}
throw = {throw}
exit_height = 0.0
pivot_height = 160.0
eccentric_speed_hz = 20.0
section_angle_deg = {angle}
mantle_material = "steel"
concave_material = "steel"
section_material = "section"
{extra}

[crusher.feed]
material = "granite"
gate_height = {gate}
fill_height = {fill}
release_time = 0.0
drop_speed = 0.3
rocks = [{{ file = "{rock}", count = {count} }}]
"#,
        duration = c.duration,
        youngs = c.youngs,
        liner = liner.display(),
        css = c.css,
        throw = c.throw,
        angle = c.angle,
        gate = c.gate,
        fill = c.fill,
        rock = c.rock,
        count = c.count,
        extra = c.extra,
    );
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(scn: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut a = vec!["run", scn.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    a.extend_from_slice(extra);
    bpm(&a)
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path).unwrap().lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect()
}

fn small_bonded_case(rock: &str) -> Case<'_> {
    // 3 mm lattice cubes released low in the chamber, where the closed side squeezes them
    // below their size when it passes the section (t ≈ 0.025 s).
    Case { duration: 0.06, rock, count: 6, gate: 4.0, fill: 8.0, angle: 40.0, css: 2.2, throw: 4.3, youngs: 1.39e9, bonded: true, extra: "" }
}

#[test]
fn short_bonded_run_breaks_discharges_conserves_mass_and_resumes() {
    let d = tmp("smoke");
    lattice_csv(&d.join("cube.csv"), 3, 0.5e-3);
    // 0.08 s rather than 0.06: by 0.06 s only one or two of the 162 spheres have left, so
    // whether 5 % of the feed is out then depends on round-off (measured 3–9 % across
    // summation orders); by 0.08 s it is 8–19 %.
    let case = Case { duration: 0.08, ..small_bonded_case("cube.csv") };
    let scn = scenario(&d, &case);
    let out = d.join("out");
    let o = run(&scn, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out);
    let c = &s["crusher"];
    eprintln!("smoke: {}", serde_json::to_string_pretty(c).unwrap());
    let failed = s["bonds"]["failed_tension"].as_u64().unwrap() + s["bonds"]["failed_shear"].as_u64().unwrap();
    assert!(failed > 0, "the crusher must break bonds");
    assert_eq!(c["bond_failures"].as_u64().unwrap(), failed);
    let discharged = c["discharged_mass_kg"]["section"].as_f64().unwrap();
    let feed = c["feed_mass_kg"]["section"].as_f64().unwrap();
    assert!(discharged > 0.05 * feed, "product must leave the chamber ({discharged} of {feed} kg)");
    assert!(c["product_clusters"].as_u64().unwrap() > 0);
    // Feed = discharged + in chamber at every output time.
    let rs = rows(&out.join("crusher.csv"));
    assert!(rs.len() > 50);
    for r in &rs {
        assert!((r[1] - r[2] - r[3]).abs() <= 1e-12 * r[1], "mass balance at t = {}: {} vs {} + {}", r[0], r[1], r[2], r[3]);
    }
    // Discharged particles file holds every discharged sphere, product PSD exists.
    let dp = std::fs::read_to_string(out.join("discharged_particles.csv")).unwrap();
    assert!(dp.lines().count() > 1);
    for f in ["psd.csv", "psd.png", "power.png", "mass_flow.png", "discharge.csv", "failures_by_height.csv", "mantle_force_map.csv", "mantle_pressure_polar.png", "mantle_radial_force_polar.png"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // The mantle force map (sampled every 0.1 ms) holds the same mean normal force as the
    // crusher.csv rows (sampled every 1 ms): two samplings of one signal.
    let scale = c["scale_to_full_machine"].as_f64().unwrap();
    let map = std::fs::read_to_string(out.join("mantle_force_map.csv")).unwrap();
    let map_normal: f64 = map.lines().skip(1).map(|l| l.split(',').nth(7).unwrap().parse::<f64>().unwrap()).sum::<f64>() / scale;
    let after: Vec<&Vec<f64>> = rs.iter().filter(|r| r[0] > 0.0).collect();
    let rows_normal = after.windows(2).map(|w| w[1][8] * (w[1][0] - w[0][0])).sum::<f64>() / (after.last().unwrap()[0] - after[0][0]);
    eprintln!(
        "mean mantle normal force: map {map_normal:.3} N, rows {rows_normal:.3} N; loaded-area pressure {} Pa over {} % of the mantle",
        c["mantle_pressure_loaded_pa"], c["mantle_loaded_area_percent"]
    );
    assert!((map_normal - rows_normal).abs() < 0.2 * rows_normal, "map {map_normal} vs rows {rows_normal}");
    // The map's torque of the radial forces (seed 001 eq. 3, per cell, the torque the drive
    // works against) × ω is the radial-torque crushing power of the rows (eq. 4), two samplings
    // of one signal; the summary's power draw is that power plus the no-load power (none here),
    // and an RMS is never below the mean's magnitude.
    let omega = std::f64::consts::TAU * c["eccentric_speed_hz"].as_f64().unwrap();
    let map_power: f64 = map.lines().skip(1).map(|l| l.split(',').nth(10).unwrap().parse::<f64>().unwrap()).sum::<f64>() / scale * omega;
    let rows_power = after.windows(2).map(|w| w[1][6] * (w[1][0] - w[0][0])).sum::<f64>() / (after.last().unwrap()[0] - after[0][0]);
    eprintln!("radial-torque power: map {map_power:.4} W, rows {rows_power:.4} W");
    assert!(rows_power > 0.0 && (map_power - rows_power).abs() < 0.1 * rows_power, "map {map_power} vs rows {rows_power}");
    let radial_full = c["power_radial_mean_w"]["full_machine"].as_f64().unwrap();
    assert!((c["power_draw_w"].as_f64().unwrap() - radial_full).abs() <= 1e-9 * radial_full.abs());
    for key in ["power_radial", "power_fv"] {
        let (m, r) = (c[format!("{key}_mean_w")]["section"].as_f64().unwrap(), c[format!("{key}_rms_w")]["section"].as_f64().unwrap());
        assert!(r >= m.abs() * (1.0 - 1e-9), "{key}: rms {r} below |mean| {m}");
    }
    let (p_mean, p_loaded, share) = (c["mantle_pressure_mean_pa"].as_f64().unwrap(), c["mantle_pressure_loaded_pa"].as_f64().unwrap(), c["mantle_loaded_area_percent"].as_f64().unwrap());
    assert!(share > 0.0 && share < 100.0 && p_loaded > p_mean, "loaded-area pressure {p_loaded} vs mean {p_mean}, share {share} %");
    let by_height: u64 = std::fs::read_to_string(out.join("failures_by_height.csv")).unwrap().lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse::<u64>().unwrap()).sum();
    assert_eq!(by_height, failed);
    // Killed halfway and resumed: the same crusher record and summary numbers.
    let out2 = d.join("out2");
    let k = (s["steps"].as_u64().unwrap() / 2).to_string();
    let ck = format!("{}", 0.01);
    let scn_text = std::fs::read_to_string(&scn).unwrap().replace("interval = 0.001\n", &format!("interval = 0.001\ncheckpoint_interval = {ck}\n"));
    let scn2 = d.join("scenario2.toml");
    std::fs::write(&scn2, &scn_text).unwrap();
    let o = run(&scn2, &out2, &["--halt-at-step", &k]);
    assert!(!o.status.success());
    assert!(!out2.join("summary.json").exists());
    let o = run(&scn2, &out2, &["--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(out.join("crusher.csv")).unwrap(), std::fs::read_to_string(out2.join("crusher.csv")).unwrap());
    assert_eq!(std::fs::read_to_string(out.join("discharge.csv")).unwrap(), std::fs::read_to_string(out2.join("discharge.csv")).unwrap());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn wedge_scaled_by_its_angle_matches_the_full_circle() {
    // Soft unbonded 1.6 mm spheres (smaller than the CSS) flowing through: rotationally
    // symmetric on average over a cycle. A 90° wedge × 4 vs the full turn, same feed density.
    let d = tmp("section");
    std::fs::write(d.join("sphere.csv"), "x,y,z,radius,cluster\n0,0,0,0.0008,0\n").unwrap();
    let mut res = Vec::new();
    for (angle, count) in [(360.0, 1200), (90.0, 300)] {
        let case = Case { duration: 0.16, rock: "sphere.csv", count, gate: 42.0, fill: 30.0, angle, css: 2.2, throw: 4.3, youngs: 5e7, bonded: false, extra: "" };
        let dd = d.join(format!("a{angle}"));
        std::fs::create_dir_all(&dd).unwrap();
        std::fs::copy(d.join("sphere.csv"), dd.join("sphere.csv")).unwrap();
        let scn = scenario(&dd, &case);
        let out = dd.join("out");
        let o = run(&scn, &out, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let c = summary(&out)["crusher"].clone();
        let scale = c["scale_to_full_machine"].as_f64().unwrap();
        // Discharged mass (full machine) at every output time.
        let curve: Vec<(f64, f64)> = rows(&out.join("crusher.csv")).iter().map(|r| (r[0], r[2] * scale)).collect();
        let feed = c["feed_mass_kg"]["full_machine"].as_f64().unwrap();
        eprintln!("{angle}°: feed {feed:.4e} kg, discharged (full machine) {:.4e} kg", curve.last().unwrap().1);
        res.push((feed, curve));
    }
    let (full, wedge) = (&res[0], &res[1]);
    assert!((full.0 - wedge.0).abs() < 1e-9 * full.0, "same feed mass once scaled");
    // A wedge discharges in bursts as the closed side passes it, the full circle steadily, so
    // compare over whole eccentric cycles (20 Hz: 50 output rows). Statistics: about 140
    // spheres leave the wedge per cycle, a Poisson spread of ±8 %.
    let per_cycle = 50;
    let n = full.1.len();
    let flow = |c: &[(f64, f64)]| (c[n - 1].1 - c[n - 1 - per_cycle].1) / (c[n - 1].0 - c[n - 1 - per_cycle].0);
    let (qf, qw) = (flow(&full.1), flow(&wedge.1));
    let cycle_mean = |c: &[(f64, f64)]| c[n - per_cycle..].iter().map(|p| p.1).sum::<f64>() / per_cycle as f64;
    let (mf, mw) = (cycle_mean(&full.1), cycle_mean(&wedge.1));
    eprintln!("mass flow over the last cycle: full {qf:.4e} kg/s, wedge × 4 {qw:.4e} kg/s ({:+.1} %)", 100.0 * (qw - qf) / qf);
    eprintln!("discharged mass averaged over the last cycle: full {mf:.4e} kg, wedge × 4 {mw:.4e} kg ({:+.1} %)", 100.0 * (mw - mf) / mf);
    assert!(mf > 0.3 * full.0, "the case must discharge a good part of its feed");
    assert!((qw - qf).abs() < 0.15 * qf, "mass flow: wedge × 4 {qw} vs full {qf}");
    assert!((mw - mf).abs() < 0.10 * mf, "discharged mass: wedge × 4 {mw} vs full {mf}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_crusher_settings_name_the_key() {
    let d = tmp("bad");
    lattice_csv(&d.join("cube.csv"), 3, 0.5e-3);
    // A 19 × 19 mm plate of spheres.
    std::fs::write(d.join("big.csv"), {
        let mut s = String::from("x,y,z,radius,cluster\n");
        for i in 0..12 {
            for j in 0..12 {
                s += &format!("{},{},0,0.0008,0\n", 1.6e-3 * i as f64, 1.6e-3 * j as f64);
            }
        }
        s
    })
    .unwrap();
    let base = small_bonded_case("cube.csv");
    let check = |c: &Case, key: &str| {
        let scn = scenario(&d, c);
        let o = bpm(&["check", scn.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!o.status.success(), "accepted a bad {key}");
        assert!(err.contains(key), "error for {key} does not name it: {err}");
        eprintln!("{err}");
    };
    check(&Case { css: 0.0, ..small_bonded_case("cube.csv") }, "crusher.css");
    check(&Case { css: -1.0, ..small_bonded_case("cube.csv") }, "crusher.css");
    check(&Case { throw: 12.0, ..small_bonded_case("cube.csv") }, "crusher.throw");
    check(&Case { angle: 0.0, ..small_bonded_case("cube.csv") }, "crusher.section_angle_deg");
    check(&Case { angle: 400.0, ..small_bonded_case("cube.csv") }, "crusher.section_angle_deg");
    // A 19 mm feed rock cannot enter a ~15 mm opening.
    check(&Case { rock: "big.csv", count: 1, gate: 42.0, fill: 40.0, ..small_bonded_case("cube.csv") }, "crusher.feed.rocks[0].file");
    // Choke balls small enough to enter the chamber would jam between the liners.
    check(&Case { extra: "[crusher.choke]\nmaterial = \"granite\"\nradius = 3.0\ncount = 1", ..small_bonded_case("cube.csv") }, "crusher.choke.radius");
    // Choke feeding, steady window and Bond's power: out-of-range keys are named.
    check(&Case { extra: "[crusher.feed.continuous]\nlevel_height = 500.0", ..small_bonded_case("cube.csv") }, "crusher.feed.continuous.level_height");
    check(&Case { extra: "[crusher.feed.continuous]\nlevel_height = 20.0\nzone_depth = 0.5", ..small_bonded_case("cube.csv") }, "crusher.feed.continuous.zone_depth");
    check(&Case { extra: "[crusher.feed.continuous]\nlevel_height = 20.0\ncheck_interval = 0.0", ..small_bonded_case("cube.csv") }, "crusher.feed.continuous.check_interval");
    check(&Case { extra: "[crusher.feed.continuous]\nlevel_height = 20.0\nmax_rocks_per_check = 0", ..small_bonded_case("cube.csv") }, "crusher.feed.continuous.max_rocks_per_check");
    check(&Case { extra: "[crusher.feed.continuous]\nlevel_height = 20.0\nhold_up = -1.0e-3", ..small_bonded_case("cube.csv") }, "crusher.feed.continuous.hold_up");
    check(&Case { extra: "[crusher.steady]\nmax_drift = 1.5", ..small_bonded_case("cube.csv") }, "crusher.steady.max_drift");
    check(&Case { extra: "[crusher.steady]\nmin_cycles = 1", ..small_bonded_case("cube.csv") }, "crusher.steady.min_cycles");
    check(&Case { extra: "[crusher.bond_power]\nwork_index = -3.0", ..small_bonded_case("cube.csv") }, "crusher.bond_power.work_index");
    check(&Case { extra: "head_spin = { mode = \"rolling\", ratio = 0.1 }", ..small_bonded_case("cube.csv") }, "head_spin");
    // Crossing profiles, inline.
    let crossing = "mantle_profile = [[45.0, 0.0], [25.0, 40.0]]\nconcave_profile = [[49.5, 0.0], [20.0, 40.0]]";
    let scn = scenario(&d, &base);
    let text = std::fs::read_to_string(&scn).unwrap();
    let liner_line = text.lines().find(|l| l.starts_with("liner = ")).unwrap().to_string();
    std::fs::write(&scn, text.replace(&liner_line, crossing)).unwrap();
    let o = bpm(&["check", scn.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("crusher.concave_profile") && err.contains("cross"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn stl_liners_give_the_chamber_of_their_profiles() {
    use bpm::crusher::liner::Profile;
    let d = tmp("stl");
    lattice_csv(&d.join("cube.csv"), 3, 0.5e-3);
    let mm = |pts: &[[f64; 2]]| Profile::new(pts.iter().map(|p| (p[0] * 1e-3, p[1] * 1e-3)).collect()).unwrap();
    let mantle = mm(&[[47.5, -5.0], [45.0, 0.0], [25.0, 40.0], [15.0, 50.0], [0.0, 56.0]]);
    let concave = mm(&[[50.1, -2.0], [49.5, 0.0], [37.5, 40.0], [40.0, 46.0], [40.0, 160.0]]);
    mantle.revolve(0.0, std::f64::consts::TAU, 2e-3, true).write_stl(&d.join("mantle.stl"), 1e-3).unwrap();
    concave.revolve(0.0, std::f64::consts::TAU, 2e-3, false).write_stl(&d.join("concave.stl"), 1e-3).unwrap();
    let from_profiles = scenario(&d, &small_bonded_case("cube.csv"));
    let text = std::fs::read_to_string(&from_profiles).unwrap();
    let liner_line = text.lines().find(|l| l.starts_with("liner = ")).unwrap().to_string();
    let stl = d.join("stl.toml");
    std::fs::write(&stl, text.replace(&liner_line, "mantle_stl = \"mantle.stl\"\nconcave_stl = \"concave.stl\"")).unwrap();
    let build = |p: &Path| bpm::config::build(&bpm::config::load(p).unwrap()).unwrap().machine.unwrap().into_any().downcast::<bpm::crusher::Crusher>().unwrap();
    let (a, b) = (build(&from_profiles), build(&stl));
    eprintln!("γ {:.9}° vs {:.9}°, concave shift {:.6} vs {:.6} mm", a.chamber.gamma.to_degrees(), b.chamber.gamma.to_degrees(), a.chamber.concave_shift * 1e3, b.chamber.concave_shift * 1e3);
    assert!((a.chamber.gamma - b.chamber.gamma).abs() < 1e-6 * a.chamber.gamma);
    assert!((a.chamber.concave_shift - b.chamber.concave_shift).abs() < 1e-8);
    // Half-specified STL liners are refused with the key.
    std::fs::write(&stl, text.replace(&liner_line, "mantle_stl = \"mantle.stl\"")).unwrap();
    let e = bpm::config::build(&bpm::config::load(&stl).unwrap()).err().unwrap().to_string();
    assert!(e.contains("crusher.mantle_stl"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Choke feeding (issue 14): a hopper refilled whenever the bed's top reads below the set
/// level keeps the level within a band — its mean over each half cycle no more than 2 mm below
/// the set height and never above the fill zone — while the mass balance (feed including the
/// added rocks = discharged + in chamber) stays exact at every row, and a run killed after
/// rocks were added resumes to the same record (and `bench crusher --from` starts from its
/// checkpoint).
#[test]
fn continuous_feed_keeps_the_level_in_a_band_and_resumes() {
    let d = tmp("choke");
    lattice_csv(&d.join("cube.csv"), 3, 0.5e-3);
    let extra = "[crusher.feed.continuous]\nlevel_height = 14.0\nzone_depth = 8.0\ncheck_interval = 0.005\n";
    let case = Case { duration: 0.12, count: 4, ..small_bonded_case("cube.csv") };
    let scn = scenario(&d, &case);
    // [crusher.feed] is the file's last table: its sub-table goes at the end.
    let with_gravity = |t: String| t.replace("time_step_safety = 0.3\n", "time_step_safety = 0.3\ngravity = [0.0, 0.0, -9.81]\n");
    let text = with_gravity(std::fs::read_to_string(&scn).unwrap()) + "\n" + extra;
    std::fs::write(&scn, &text).unwrap();
    let out = d.join("out");
    let o = run(&scn, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out);
    let c = &s["crusher"];
    let added = c["feed_rocks_added"].as_u64().unwrap();
    let rs = rows(&out.join("crusher.csv"));
    for r in &rs {
        assert!((r[1] - r[2] - r[3]).abs() <= 1e-12 * r[1], "mass balance at t = {}: {} vs {} + {}", r[0], r[1], r[2], r[3]);
    }
    assert!(c["discharged_mass_kg"]["section"].as_f64().unwrap() > 0.0, "the chamber must discharge while it is fed");
    assert!(added >= 5, "the hopper must be refilled ({added} rocks added)");
    // Level read at the checks (5 ms), by half cycle (25 ms at 20 Hz) after the first fill.
    let level: Vec<(f64, f64)> = rs.iter().filter(|r| r[14].is_finite()).map(|r| (r[0], r[14] * 1e3)).collect();
    for k in 0..4 {
        let (a, b) = (0.02 + 0.025 * k as f64, 0.045 + 0.025 * k as f64);
        let w: Vec<f64> = level.iter().filter(|(t, _)| *t > a && *t <= b).map(|l| l.1).collect();
        let mean = w.iter().sum::<f64>() / w.len() as f64;
        let hi = w.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        eprintln!("level {a:.3}..{b:.3} s: mean {mean:.2} mm, highest {hi:.2} mm (set 14, zone to 22); {added} rocks added");
        assert!(mean > 14.0 - 2.0 && hi < 22.0 + 0.5, "level outside the band: mean {mean:.2}, highest {hi:.2} mm");
    }
    // Killed after rocks were added (checkpoints every 10 ms), resumed: the same record.
    let out2 = d.join("out2");
    let scn2 = d.join("scenario2.toml");
    std::fs::write(&scn2, text.replace("interval = 0.001\n", "interval = 0.001\ncheckpoint_interval = 0.01\n")).unwrap();
    let k = (s["steps"].as_u64().unwrap() * 2 / 3).to_string();
    let o = run(&scn2, &out2, &["--halt-at-step", &k]);
    assert!(!o.status.success());
    // `bench crusher --from` times the chamber as the halted run left it, and refuses the
    // checkpoint of another scenario text.
    let ck_path = out2.join("checkpoint.json");
    let ck: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&ck_path).unwrap()).unwrap();
    let (t_ck, n_ck) = (ck["state"]["time"].as_f64().unwrap(), ck["state"]["particles"]["pos"].as_array().unwrap().len());
    assert!(t_ck > 0.0);
    let bench = |scenario: &Path| bpm(&["bench", "crusher", scenario.to_str().unwrap(), "--from", ck_path.to_str().unwrap(), "--warmup", "0", "--steps", "5", "--threads", "1"]);
    let b = bench(&scn2);
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let printed = String::from_utf8_lossy(&b.stdout);
    assert!(printed.contains(&format!("at t = {t_ck:.4} s: {n_ck} particles")), "{printed}");
    let b = bench(&scn);
    assert!(!b.status.success() && String::from_utf8_lossy(&b.stderr).contains("different scenario text"), "{}", String::from_utf8_lossy(&b.stderr));
    let o = run(&scn2, &out2, &["--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(out.join("crusher.csv")).unwrap(), std::fs::read_to_string(out2.join("crusher.csv")).unwrap());
    assert_eq!(std::fs::read_to_string(out.join("discharge.csv")).unwrap(), std::fs::read_to_string(out2.join("discharge.csv")).unwrap());
    let _ = std::fs::remove_dir_all(&d);
}

/// A regulated feed (issue 14, the main job's small chamber): with `hold_up` the hopper adds
/// rocks until the feed in the section weighs the hold-up — never more than one rock over it
/// — and `max_rocks_per_check` caps each check (the feeder's capacity): 4 rocks to start, a
/// hold-up of 8, one rock per check at most, so the fill takes four checks and the section then
/// holds 8 rocks' mass less what left since the last check.
#[test]
fn hold_up_feed_keeps_the_section_mass_one_rock_per_check() {
    let d = tmp("hold-up");
    lattice_csv(&d.join("cube.csv"), 3, 0.5e-3);
    let rock = 27.0 * 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.5e-3f64.powi(3);
    let hold = 8.0 * rock;
    let extra = format!("[crusher.feed.continuous]\nlevel_height = 14.0\nzone_depth = 8.0\ncheck_interval = 0.005\nmax_rocks_per_check = 1\nhold_up = {hold:e}\n");
    let case = Case { duration: 0.06, count: 4, ..small_bonded_case("cube.csv") };
    let scn = scenario(&d, &case);
    let text = std::fs::read_to_string(&scn).unwrap().replace("time_step_safety = 0.3\n", "time_step_safety = 0.3\ngravity = [0.0, 0.0, -9.81]\n") + "\n" + &extra;
    std::fs::write(&scn, &text).unwrap();
    let out = d.join("out");
    let o = run(&scn, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rs = rows(&out.join("crusher.csv"));
    let mut fed = 0.0;
    for r in &rs {
        assert!(r[15] - fed <= 1.0, "more than one rock in one check at t = {}: {} after {fed}", r[0], r[15]);
        fed = r[15];
        assert!(r[3] <= hold + rock * (1.0 + 1e-9), "section holds {} kg at t = {}, over the hold-up {hold} + one rock", r[3], r[0]);
    }
    assert!(fed >= 4.0, "the hold-up needs at least 4 rocks ({fed} added)");
    // After the fourth check (checks at 0, 5, 10, 15 ms; 25 ms leaves a margin), the section
    // stays within one rock.
    let late: Vec<&Vec<f64>> = rs.iter().filter(|r| r[0] > 0.025).collect();
    let low = late.iter().map(|r| r[3]).fold(f64::INFINITY, f64::min);
    let discharged = rs.last().unwrap()[2];
    eprintln!("hold-up {hold:.3e} kg: lowest after the fill {low:.3e}, {fed} rocks added, {discharged:.3e} kg discharged");
    assert!(low >= hold - rock * (1.0 + 1e-9), "the section fell to {low} kg, more than a rock below the hold-up {hold}");
    // Every check found room (none starved).
    let c = &summary(&out)["crusher"];
    assert_eq!((c["feed_checks"].as_u64(), c["feed_checks_starved"].as_u64()), (Some(12), Some(0)));
    let _ = std::fs::remove_dir_all(&d);
}

/// A hopper zone where the liners' gap cannot pass a rock (just above the exit: CSS 2.2 mm against
/// 5.2 mm cubes) places none: each check that wanted feed is counted as starved and `bpm run`
/// says so, instead of a run that reads as fed.
#[test]
fn a_zone_too_narrow_for_the_rocks_is_reported_starved() {
    let d = tmp("starved");
    lattice_csv(&d.join("cube.csv"), 3, 0.5e-3);
    let extra = "[crusher.feed.continuous]\nlevel_height = 0.5\nzone_depth = 6.0\ncheck_interval = 0.005\nhold_up = 1.0\n";
    let case = Case { duration: 0.02, count: 2, ..small_bonded_case("cube.csv") };
    let scn = scenario(&d, &case);
    let text = std::fs::read_to_string(&scn).unwrap() + "\n" + extra;
    std::fs::write(&scn, &text).unwrap();
    let out = d.join("out");
    let o = run(&scn, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c = &summary(&out)["crusher"];
    assert_eq!((c["feed_checks"].as_u64(), c["feed_checks_starved"].as_u64(), c["feed_rocks_added"].as_u64()), (Some(4), Some(4), Some(0)));
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(printed.contains("4 of the 4 feed checks wanted rocks and found no place"), "{printed}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn density_correction_weighs_rocks_by_their_shape_and_reports_the_flow_both_ways() {
    // 3 mm lattice cubes of 27 touching 1 mm spheres: solid fraction π/6 of the cube. With
    // mass_correction = "density" each rock weighs its cube, 27 mm³ × 2650 kg/m³, and the
    // hopper's added rocks are corrected alike (the mass balance closes at every row only if
    // the added spheres carry the recorded rock mass).
    let d = tmp("density");
    lattice_csv(&d.join("cube.csv"), 3, 0.5e-3);
    let phi = std::f64::consts::PI / 6.0;
    // The solid fraction from the packing's summary.json (as `bpm pack` writes it).
    std::fs::write(d.join("summary.json"), format!("{{\"spheres\": 27, \"solid_fraction\": {phi}}}")).unwrap();
    let case = Case { duration: 0.08, count: 4, ..small_bonded_case("cube.csv") };
    let scn = scenario(&d, &case);
    let with_gravity = |t: String| t.replace("time_step_safety = 0.3\n", "time_step_safety = 0.3\ngravity = [0.0, 0.0, -9.81]\n");
    let text = with_gravity(std::fs::read_to_string(&scn).unwrap()) + "mass_correction = \"density\"\n[crusher.feed.continuous]\nlevel_height = 14.0\nzone_depth = 8.0\ncheck_interval = 0.005\n";
    std::fs::write(&scn, &text).unwrap();
    let out = d.join("out");
    let o = run(&scn, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c = summary(&out)["crusher"].clone();
    let cube = 27e-9 * 2650.0;
    let rocks = c["feed_rocks"].as_u64().unwrap() as f64;
    let feed = c["feed_mass_kg"]["section"].as_f64().unwrap();
    eprintln!("feed {feed:.6e} kg in {rocks} rocks ({} added), cube {cube:.6e} kg", c["feed_rocks_added"]);
    assert!(c["feed_rocks_added"].as_u64().unwrap() >= 1, "the hopper must add rocks");
    assert!((feed - rocks * cube).abs() < 1e-12 * feed, "feed {feed} vs {rocks} cubes of {cube} kg");
    assert!((c["solid_fraction_of_rocks"][0].as_f64().unwrap() - phi).abs() < 1e-15);
    for r in rows(&out.join("crusher.csv")) {
        assert!((r[1] - r[2] - r[3]).abs() <= 1e-12 * r[1], "mass balance at t = {}: {} vs {} + {}", r[0], r[1], r[2], r[3]);
    }
    // The flow with the spheres' own mass is φ of the corrected one (one packing: every
    // discharged piece, cluster or liberated sphere, carries the same factor).
    let flow = c["mass_flow_mean_kg_s"]["section"].as_f64().unwrap();
    let spheres = c["mass_flow_mean_spheres_kg_s"]["section"].as_f64().unwrap();
    eprintln!("mass flow {flow:.4e} kg/s corrected, {spheres:.4e} kg/s by the spheres' own mass");
    assert!(flow > 0.0, "the chamber must discharge");
    assert!((spheres / flow - phi).abs() < 1e-9, "ratio {} vs φ {phi}", spheres / flow);
    // The same rocks uncorrected weigh φ of the cube (the check's feed line).
    std::fs::write(&scn, text.replace("mass_correction = \"density\"\n", "")).unwrap();
    let o = bpm(&["check", scn.to_str().unwrap()]);
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success() && report.contains("mass correction: none"), "{report}");
    let kg: f64 = report.split("rocks, ").nth(1).unwrap().split(" kg").next().unwrap().parse().unwrap();
    assert!((kg - 4.0 * cube * phi).abs() < 1e-4 * kg, "uncorrected batch {kg} kg vs {}", 4.0 * cube * phi);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_feed_resolution_and_mass_correction_are_refused() {
    let d = tmp("bad-feed");
    lattice_csv(&d.join("cube.csv"), 3, 0.5e-3);
    let base = small_bonded_case("cube.csv");
    let check = |text: String, key: &str, words: &str| {
        let scn = d.join("scenario.toml");
        std::fs::write(&scn, text).unwrap();
        let o = bpm(&["check", scn.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!o.status.success(), "accepted a bad {key}");
        assert!(err.contains(key) && err.contains(words), "error for {key} does not name it ({words}): {err}");
        eprintln!("{err}");
    };
    let text = std::fs::read_to_string(scenario(&d, &base)).unwrap();
    // No summary.json beside the packing and no solid_fraction given.
    check(text.clone() + "mass_correction = \"density\"\n", "crusher.feed.rocks[0].solid_fraction", "summary.json");
    check(text.replace("count = 6 }", "count = 6, solid_fraction = 1.5 }") + "mass_correction = \"density\"\n", "crusher.feed.rocks[0].solid_fraction", "(0, 1]");
    check(text.clone() + "mass_correction = \"volume\"\n", "mass_correction", "density");
    // A 2.4 mm fraction sphere cannot pass the 2.2 mm closed side.
    std::fs::write(d.join("big.csv"), "x,y,z,radius,cluster\n0,0,0,0.0012,0\n0.0024,0,0,0.0012,0\n").unwrap();
    let big = Case { rock: "big.csv", count: 2, gate: 42.0, fill: 30.0, ..small_bonded_case("big.csv") };
    check(std::fs::read_to_string(scenario(&d, &big)).unwrap(), "crusher.feed.rocks", "CSS");
    let _ = std::fs::remove_dir_all(&d);
}

/// A sphere squeezed out through the concave (as one was in the 20 Hz B90 run) is removed at
/// the next discharge check and booked as escaped, not as product: the mass balance closes
/// with it, and the ledger books its energy (kinetic and potential) as removed.
#[test]
fn a_sphere_beyond_the_concave_is_removed_and_booked_as_escaped() {
    let d = tmp("escaped");
    lattice_csv(&d.join("cube.csv"), 3, 0.5e-3);
    let scn = scenario(&d, &small_bonded_case("cube.csv"));
    let built = bpm::config::build(&bpm::config::load(&scn).unwrap()).unwrap();
    let mut scene = built.scene;
    let mut crusher = *built.machine.expect("a crusher").into_any().downcast::<bpm::crusher::Crusher>().expect("the cone crusher");
    let (n, feed) = (scene.particles.len(), crusher.total_feed_mass());
    assert!((crusher.chamber_mass(&scene) - feed).abs() < 1e-12 * feed);
    // One feed sphere 0.1 m out at mid height, flying on at 15 m/s.
    let k = 5;
    scene.particles.pos[k] = bpm::Vec3::new(0.1, 0.0, 0.02);
    scene.particles.vel[k] = bpm::Vec3::new(15.0, 0.0, 1.0);
    let (m, inertia, w) = (scene.particles.mass[k], scene.particles.inertia[k], scene.particles.omega[k]);
    let energy = 0.5 * m * (15.0f64.powi(2) + 1.0) + 0.5 * inertia * w.norm_squared() + m * 9.81 * 0.02;
    let removed_before = scene.energy.removed;
    crusher.discharge(&mut scene);
    assert_eq!(scene.particles.len(), n - 1);
    assert_eq!(crusher.state.escaped_spheres, 1);
    assert!((crusher.state.escaped_mass - m).abs() <= 1e-15 * m);
    assert!((crusher.chamber_mass(&scene) + crusher.state.escaped_mass - feed).abs() < 1e-12 * feed, "feed = in chamber + escaped");
    assert!(crusher.discharged_mass() == 0.0, "an escaped sphere is no product");
    let booked = scene.energy.removed - removed_before;
    assert!((booked - energy).abs() < 1e-9 * energy, "energy removed {booked} J vs {energy} J");
    // Nothing else is outside: a second check removes nothing.
    crusher.discharge(&mut scene);
    assert_eq!((scene.particles.len(), crusher.state.escaped_spheres), (n - 1, 1));
    let _ = std::fs::remove_dir_all(&d);
}
