//! The impact crusher of seed 002 (issue 16 part 2): its kinematics against closed forms (the
//! blade tip speed ω D/2, the frame turned by ω t), the impact energy a blade gives a sphere at
//! rest (½ m (ω a)², a the contact point's distance from the shaft along the blade face) with
//! the useful-impact counter splitting it at ±1 %, a short run whose counts agree with the
//! spectrum and whose energy balances, and bad input named by key.

mod common;
use bpm::Vec3;
use bpm::impact::ImpactCrusher;
use bpm::machine::Machine;

fn scenario(name: &str, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    common::edited_scenario("impact-single-2080", name, edit)
}

fn built(file: &std::path::Path) -> (bpm::scene::Scene, Box<dyn Machine>) {
    common::built_machine(file)
}

#[test]
fn the_rotor_turns_at_its_speed_and_the_feed_starts_clear_of_it() {
    let f = scenario("kinematics", |t| t);
    let (mut scene, machine) = built(&f);
    let feed: Vec<usize> = (0..scene.particles.len()).collect();
    let crusher = machine.into_any().downcast::<ImpactCrusher>().unwrap();
    let rotor = &crusher.rotors[0];
    let omega = 2080.0 * std::f64::consts::TAU / 60.0;
    assert!(common::rel_err(rotor.tip_speed(), omega * 0.092) < 1e-12);
    // A point on the blade's outer face at mid-height: after t it has turned by ω t, and moves
    // tangentially at ω D/2.
    let tip = Vec3::new(0.092, 0.0, 0.1);
    let t = 1.234e-3;
    let wall = &mut scene.walls[rotor.wall];
    wall.update(t);
    let x = wall.to_world(&tip);
    let expect = Vec3::new(0.092 * (omega * t).cos(), 0.092 * (omega * t).sin(), 0.1);
    assert!((x - expect).norm() < 1e-12, "{x:?} vs {expect:?}");
    let v = wall.velocity_at(&x);
    let tangent = Vec3::new(-(omega * t).sin(), (omega * t).cos(), 0.0);
    assert!((v - tangent * rotor.tip_speed()).norm() < 1e-9 * rotor.tip_speed(), "{v:?}");
    scene.walls[rotor.wall].update(0.0);
    // The chamber's facets lie outside the nominal diameter; no sphere starts touching a wall
    // or another sphere.
    let p = &scene.particles;
    let mut hits = Vec::new();
    let mut scratch = Vec::new();
    for &k in &feed {
        hits.clear();
        for w in &scene.walls {
            w.detect(&p.pos[k], p.radius[k], &mut hits, &mut scratch);
        }
        assert!(hits.is_empty(), "sphere {k} at {:?} starts touching a wall", p.pos[k]);
        let rho = (p.pos[k].x.powi(2) + p.pos[k].y.powi(2)).sqrt();
        assert!(rho + p.radius[k] < 0.108 && p.pos[k].z > p.radius[k] && p.pos[k].z + p.radius[k] < 0.2);
        for &j in &feed[..k] {
            assert!((p.pos[k] - p.pos[j]).norm() > p.radius[k] + p.radius[j]);
        }
    }
    assert_eq!(feed.len(), 120);
    let d: Vec<f64> = feed.iter().map(|&k| 2.0 * p.radius[k]).collect();
    assert!(d.iter().all(|d| (0.0167..=0.019).contains(d)));
}

#[test]
fn a_blade_hits_a_resting_sphere_with_half_m_omega_a_squared() {
    // No gravity; one sphere just ahead of the blade's leading face (y = +bar/2 at t = 0 for a
    // counter-clockwise rotor), at mid-height so only the tip bar can reach it.
    let f = scenario("one-hit", |t| t.replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, 0.0]").replace("count = 120", "count = 1"));
    let (mut scene, _machine) = built(&f);
    let (b, r, s) = (0.02, scene.particles.radius[0], 0.082);
    let y0 = 0.5 * b + r + 1e-3;
    scene.particles.pos[0] = Vec3::new(s, y0, 0.1);
    scene.particles.vel[0] = Vec3::zeros();
    let m = scene.particles.mass[0];
    let omega = 2080.0 * std::f64::consts::TAU / 60.0;
    // At first touch the face is tangent to the sphere: the contact point lies a = √(ρ² −
    // (b/2 + r)²) from the shaft along the face, which moves normal to itself at ω a.
    let a = ((s * s + y0 * y0) - (0.5 * b + r).powi(2)).sqrt();
    let e = 0.5 * m * (omega * a).powi(2);
    scene.collisions.count_above(&[0.99 * e, 1.01 * e]);
    scene.prepare();
    let steps = (3e-3 / scene.settings.dt) as usize;
    let (mut touched, mut speed) = (None, None);
    for _ in 0..steps {
        scene.step();
        let touching = scene.wall_contact_count() > 0;
        if touched.is_none() && touching {
            touched = Some(scene.time);
        }
        if touched.is_some() && !touching && speed.is_none() {
            speed = Some(scene.particles.vel[0].norm());
        }
    }
    let (_, walls) = scene.collisions.total();
    eprintln!(
        "impact energy ½ m (ω a)² = {e:.4} J (a = {a:.5} m, v_n = {:.3} m/s), first touch at {:.3e} s; counts above 0.99/1.01 of it: {:?}",
        omega * a,
        touched.unwrap(),
        scene.collisions.wall_above
    );
    assert_eq!(scene.collisions.wall_above, vec![1, 0], "one impact within ±1 % of ½ m (ω a)²");
    assert!(walls >= 1);
    // The sphere leaves faster than the blade's normal speed (1 + e with e = 0.2, less what
    // the face's turning during the contact takes).
    let speed = speed.expect("the contact ended");
    eprintln!("exit speed {speed:.3} m/s = {:.3} ω a", speed / (omega * a));
    assert!(speed > 1.1 * omega * a && speed < 1.3 * omega * a, "exit speed {speed} vs ω a {}", omega * a);
}

#[test]
fn a_short_run_counts_what_its_spectrum_holds_and_balances_its_energy() {
    let f = scenario("short", |t| t.replace("duration = 1.0", "duration = 0.05").replace("count = 120", "count = 40"));
    let out = f.parent().unwrap().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_bpm")).args(["run", f.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let c = &s["impact_crusher"];
    let n = |k: &str| c[k].as_f64().unwrap_or_else(|| panic!("{k} in {c}"));
    // The spectrum's bins bracket the exact count above E_x0.
    let text = std::fs::read_to_string(out.join("collision_spectrum.csv")).unwrap();
    let (mut surely, mut maybe, mut total) = (0.0, 0.0, 0.0);
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let count = v[2] + v[4];
        total += count;
        if v[0] >= 0.747 {
            surely += count;
        }
        if v[1] > 0.747 {
            maybe += count;
        }
    }
    eprintln!("impacts {} (spectrum {total}), useful {} (bins {surely} … {maybe}), power {} W", n("impacts"), n("useful_impacts"), n("mean_power_w"));
    assert_eq!(n("impacts"), total);
    assert!(surely <= n("useful_impacts") && n("useful_impacts") <= maybe);
    assert_eq!(n("impacts"), n("impacts_particle_particle") + n("impacts_particle_wall"));
    assert!(common::rel_err(n("impacts_per_s"), n("impacts") / n("simulated_time_s")) < 1e-12);
    // The rotor's work is the power it draws; it goes into the spheres' motion and the contacts.
    let rotor = &c["rotors"][0];
    assert!(common::rel_err(rotor["mean_power_w"].as_f64().unwrap(), rotor["work_j"].as_f64().unwrap() / n("simulated_time_s")) < 1e-9);
    assert!(n("mean_power_w") > 0.0);
    let residual = s["energy"]["relative_residual"].as_f64().unwrap();
    assert!(residual.abs() < 0.01, "energy residual {residual}");
    assert!(out.join("impact_spectrum.png").is_file() && out.join("impact_crusher.csv").is_file() && out.join("psd.csv").is_file());
    // Unbreakable spheres of the −19.0 + 16.7 mm class: the product is the feed, on sieves of
    // a 2^(1/4) series (16.0, 19.03 mm) both F80 and P80 fall between them; nothing broke.
    let (f80, p80) = (n("f80_mm"), n("p80_mm"));
    assert!((16.0..19.1).contains(&f80) && f80 == p80 && n("broken_percent") == 0.0, "F80 {f80}, P80 {p80}");
    // `bpm compare` sets it beside a second run of the machine (half the speed) with the
    // impact crusher's rows; a cone-crusher run is not compared with it.
    let slow = scenario("short-slow", |t| t.replace("duration = 1.0", "duration = 0.05").replace("count = 120", "count = 40").replace("rpm = 2080.0", "rpm = 1040.0"));
    let slow_out = slow.parent().unwrap().join("out");
    let bin = env!("CARGO_BIN_EXE_bpm");
    assert!(std::process::Command::new(bin).args(["run", slow.to_str().unwrap(), "--out", slow_out.to_str().unwrap(), "--quiet"]).status().unwrap().success());
    let cmp = f.parent().unwrap().join("compare");
    let o = std::process::Command::new(bin).args(["compare", out.to_str().unwrap(), slow_out.to_str().unwrap(), "--out", cmp.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(cmp.join("compare.md")).unwrap();
    let row = md.lines().find(|l| l.starts_with("| rotor power, mean |")).expect("the power row");
    let cells: Vec<f64> = row.split('|').skip(3).filter_map(|c| c.trim().parse().ok()).collect();
    assert_eq!(cells.len(), 2, "{row}");
    assert!(common::rel_err(cells[0], n("mean_power_w")) < 1e-3 && cells[1] < cells[0], "{row}");
    assert!(md.contains("| useful impacts per second (above E_x0) |") && cmp.join("power.png").is_file() && cmp.join("psd.png").is_file());
}

type Edit = Box<dyn Fn(String) -> String>;

#[test]
fn bonded_rocks_are_fed_only_clear_of_the_bars() {
    // The shipped bonded scenario, with its rock paths made absolute for the test folder.
    let rocks = common::repo().join("rocks").display().to_string();
    let text = std::fs::read_to_string(common::repo().join("scenarios/impact-single-2080-bonded.toml")).unwrap().replace("../rocks", &rocks);
    let d = common::fresh_dir("impact-bonded");
    let write = |name: &str, t: &str| {
        let f = d.join(format!("{name}.toml"));
        std::fs::write(&f, t).unwrap();
        f
    };
    let (scene, machine) = built(&write("ok", &text));
    assert_eq!(scene.particles.len(), 1800);
    assert!(scene.bonds.len() > 1800, "{} bonds", scene.bonds.len());
    let c = machine.into_any().downcast::<ImpactCrusher>().unwrap();
    // 40 rocks of sieve size 12.47 mm (intermediate extent).
    assert_eq!(c.feed_sizes.len(), 40);
    assert!(c.feed_sizes.iter().all(|(s, _)| (s * 1e3 - 12.47).abs() < 1.5), "{:?}", c.feed_sizes);
    // A region across the blades (y = 0) is refused with its key.
    let bad = text.replacen("region = { min = [-0.05, 0.015, 0.012]", "region = { min = [-0.05, -0.02, 0.012]", 1);
    let e = bpm::config::build(&bpm::config::load(&write("across", &bad)).unwrap()).err().expect("refused").to_string();
    assert!(e.contains("rock.region") && e.contains("in an impeller"), "{e}");
    // Without a screen class the threshold must be an energy.
    let fit = text.replace("threshold = { energy = 0.43 }", "threshold = { a = 0.33, b = 0.37 }");
    let e = bpm::config::build(&bpm::config::load(&write("fit", &fit)).unwrap()).err().expect("refused").to_string();
    assert!(e.contains("impact_crusher.threshold") && e.contains("energy"), "{e}");
}

#[test]
fn bad_impact_crusher_input_names_the_key() {
    let cases: [(&str, Edit, &str); 5] = [
        ("rotor-too-wide", Box::new(|t: String| t.replace("diameter = 0.184", "diameter = 0.25")), "impact_crusher.rotor[0].diameter"),
        ("both-thresholds", Box::new(|t: String| t.replace("threshold = { energy = 0.747 }", "threshold = { energy = 0.747, a = 0.33, b = 0.37 }")), "impact_crusher.threshold"),
        ("too-many", Box::new(|t: String| t.replace("count = 120", "count = 5000")), "impact_crusher.feed.count"),
        ("sizes", Box::new(|t: String| t.replace("size_max = 0.019", "size_max = 0.015")), "impact_crusher.feed.size_max"),
        ("stacked", Box::new(|t: String| t + "\n[[impact_crusher.rotor]]\ndiameter = 0.184\nheight = 0.05\nbar = 0.02\nbottom = 0.1\nrpm = -510.0\n"), "impact_crusher.rotor[1].bottom"),
    ];
    for (name, edit, key) in cases {
        let f = scenario(name, edit);
        let e = bpm::config::build(&bpm::config::load(&f).unwrap()).err().unwrap_or_else(|| panic!("{name} was accepted")).to_string();
        assert!(e.contains(key) && e.contains(f.file_name().unwrap().to_str().unwrap()), "{name}: {e}");
    }
}

#[test]
fn the_threshold_follows_the_drop_weight_fit() {
    // Seed 002 table 3: dolomite (a = 0.33, b = 0.37, Sg 2.85) of lower screen size 16.0 mm
    // weighs 6.11 g and has E_x0 = 0.65 J (0.33 · 6.11^0.37 = 0.645: the table rounds up).
    let f = scenario("fit", |t| t.replace("threshold = { energy = 0.747 }", "threshold = { a = 0.33, b = 0.37 }").replace("size_min = 0.0167", "size_min = 0.016"));
    let (_, machine) = built(&f);
    let c = machine.into_any().downcast::<ImpactCrusher>().unwrap();
    assert!((c.lower_mass * 1e3 - 6.11).abs() < 0.005, "{} g", c.lower_mass * 1e3);
    assert!((c.threshold - 0.645).abs() < 0.001 && (c.threshold - 0.65).abs() < 0.01, "{} J", c.threshold);
}
