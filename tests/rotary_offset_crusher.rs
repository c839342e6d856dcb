//! The rotary offset crusher of seed 000 (issue 16 part 2): its kinematics against closed forms
//! (the top disc turning about its own, offset axis; the gap under the cone at the offset's two
//! sides; rim speed ω R), a short run whose mass balances and whose energy split and E_cs follow
//! from the ledger, and bad input named by key.

mod common;
use bpm::Vec3;
use bpm::machine::Machine;
use bpm::roc::RotaryOffsetCrusher;

fn scenario(name: &str, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    common::edited_scenario("roc-both-1000", name, edit)
}

fn built(file: &std::path::Path) -> (bpm::scene::Scene, Box<dyn Machine>) {
    common::built_machine(file)
}

#[test]
fn the_discs_turn_about_their_own_axes_and_the_gap_follows_the_offset() {
    let (mut scene, machine) = built(&scenario("kinematics", |t| t.replace("top_rpm = 1000.0", "top_rpm = 550.0")));
    let c = machine.into_any().downcast::<RotaryOffsetCrusher>().unwrap();
    let (wb, wt) = (1000.0 * std::f64::consts::TAU / 60.0, 550.0 * std::f64::consts::TAU / 60.0);
    assert!(common::rel_err(c.bottom.rim_speed(), wb * 0.25) < 1e-12);
    // A point of the top disc's rim turns about the offset axis (x = 10 mm), not the bottom's.
    let t = 2.5e-3;
    let top = &mut scene.walls[c.top.wall];
    top.update(t);
    let body = Vec3::new(0.010 + 0.25, 0.0, 0.004);
    let x = top.to_world(&body);
    let expect = Vec3::new(0.010 + 0.25 * (wt * t).cos(), 0.25 * (wt * t).sin(), 0.004);
    assert!((x - expect).norm() < 1e-12, "{x:?} vs {expect:?}");
    let v = top.velocity_at(&x);
    assert!((v - Vec3::new(-(wt * t).sin(), (wt * t).cos(), 0.0) * wt * 0.25).norm() < 1e-9, "{v:?}");
    let bottom = &mut scene.walls[c.bottom.wall];
    bottom.update(t);
    let p = Vec3::new(0.1, 0.05, 0.0);
    assert!((bottom.velocity_at(&p) - Vec3::new(-0.05, 0.1, 0.0) * wb).norm() < 1e-9);
    // The gap: the exit gap at the top disc's rim, the gape at the feed opening, and at 0.9 R of
    // the bottom disc wider on the offset's side by 2 × offset × the cone's slope.
    assert!((c.gap_at(0.010 + 0.25, 0.0).unwrap() - 0.004).abs() < 1e-15);
    assert!((c.gap_at(0.010 - 0.05, 0.0).unwrap() - 0.030).abs() < 1e-15);
    assert!(c.gap_at(0.010, 0.0).is_none() && c.gap_at(-0.25, 0.0).is_none());
    let slope = (0.030 - 0.004) / (0.25 - 0.05);
    let (plus, minus) = (c.gap_at(0.225, 0.0).unwrap(), c.gap_at(-0.225, 0.0).unwrap());
    assert!(((plus - minus) - 2.0 * 0.010 * slope).abs() < 1e-12, "{plus} − {minus}");
    // The cone's mesh lies on that surface: every vertex at its gap above the bottom disc's face.
    let m = match &scene.walls[c.top.wall].shape {
        bpm::walls::WallShape::Mesh(m) => &m.mesh,
        _ => panic!("a mesh"),
    };
    for v in &m.vertices {
        let g = c.gap_at(v.x, v.y).unwrap_or_else(|| panic!("vertex {v:?} off the cone"));
        assert!((v.z - g).abs() < 1e-12);
    }
    // The feed particle rests on the bottom disc under the opening, on the top disc's axis.
    let p = &scene.particles;
    assert_eq!(p.len(), 1);
    assert!((p.pos[0].x - 0.010).abs() < 1e-12 && (p.pos[0].z - p.radius[0]) > 0.0 && p.pos[0].z - p.radius[0] < 1e-4);
    assert!((0.0066..=0.0095).contains(&p.radius[0]));
}

#[test]
fn a_short_run_balances_mass_and_books_its_energy_split() {
    let f = scenario("short", |t| t.replace("duration = 3.0", "duration = 0.15"));
    let out = f.parent().unwrap().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_bpm")).args(["run", f.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let c = &s["rotary_offset_crusher"];
    let n = |k: &str| c[k].as_f64().unwrap_or_else(|| panic!("{k} in {c}"));
    // Mass: what is left on the discs (spheres) + what was discharged (clusters and fines) =
    // the feed.
    let text = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let r = head.iter().position(|h| *h == "radius").unwrap();
    let left: f64 = lines.map(|l| l.split(',').nth(r).unwrap().parse::<f64>().unwrap()).map(|r| 3320.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
    eprintln!("feed {} g, discharged {} g, left {} g", n("feed_mass_g"), n("discharged_mass_g"), left * 1e3);
    assert!(common::rel_err(n("discharged_mass_g") + left * 1e3, n("feed_mass_g")) < 1e-9);
    // The split adds up to the ledger's contact dissipation, and E_cs is eq. 3 of it.
    let e = &s["energy"];
    let split: f64 = c["energy_split"].as_array().unwrap().iter().map(|x| x["impact_j"].as_f64().unwrap() + x["shear_j"].as_f64().unwrap()).sum();
    let contacts = e["dissipated_particle_contacts"].as_f64().unwrap() + e["dissipated_wall_contacts"].as_f64().unwrap();
    assert!(common::rel_err(split, contacts) < 1e-12, "{split} vs {contacts}");
    assert!(common::rel_err(n("specific_comminution_energy_kwh_t"), split / (3.6 * n("feed_mass_g"))) < 1e-12);
    let shear: f64 = c["energy_split"].as_array().unwrap().iter().map(|x| x["shear_j"].as_f64().unwrap()).sum();
    assert!(shear > 0.0 && common::rel_err(n("shear_over_impact"), shear / (split - shear)) < 1e-12);
    // The discs drove it: their work is the input, and it covers what the contacts dissipated.
    assert!(n("work_bottom_disc_j") > 0.0 && n("work_bottom_disc_j") + n("work_top_disc_j") >= split);
    assert!(e["relative_residual"].as_f64().unwrap().abs() < 0.01);
    assert!(out.join("psd.csv").is_file() && out.join("discharge.csv").is_file() && out.join("rotary_offset_crusher.csv").is_file());
}

#[test]
fn bad_rotary_offset_crusher_input_names_the_key() {
    let cases: [(&str, &str, &str, &str); 5] = [
        ("offset", "offset = 0.010", "offset = 0.2", "rotary_offset_crusher.offset"),
        ("gape", "gape = 0.030", "gape = 0.003", "rotary_offset_crusher.gape"),
        ("big-feed", "size_max = 0.019", "size_max = 0.035", "rotary_offset_crusher.feed.size_max"),
        ("opening", "feed_opening = 0.100", "feed_opening = 0.3", "rotary_offset_crusher.feed_opening"),
        ("material", "disc_material = \"steel\"", "disc_material = \"iron\"", "rotary_offset_crusher.disc_material"),
    ];
    for (name, from, to, key) in cases {
        let f = scenario(name, |t| t.replace(from, to));
        let e = bpm::config::build(&bpm::config::load(&f).unwrap()).err().unwrap_or_else(|| panic!("{name} was accepted")).to_string();
        assert!(e.contains(key), "{name}: {e}");
    }
}

#[test]
fn a_bonded_rock_is_fed_only_through_the_opening() {
    let rocks = common::repo().join("rocks").display().to_string();
    let text = std::fs::read_to_string(common::repo().join("scenarios/roc-both-1000-bonded.toml")).unwrap().replace("../rocks", &rocks);
    let d = common::fresh_dir("roc-bonded");
    let write = |name: &str, t: &str| {
        let f = d.join(format!("{name}.toml"));
        std::fs::write(&f, t).unwrap();
        f
    };
    let (scene, machine) = built(&write("ok", &text));
    assert_eq!(scene.particles.len(), 45);
    assert!(!scene.bonds.is_empty());
    let c = machine.into_any().downcast::<RotaryOffsetCrusher>().unwrap();
    let mass: f64 = scene.particles.mass.iter().sum();
    assert!(common::rel_err(c.feed_mass, mass) < 1e-12);
    // A rock beside the opening (under the cone) is refused with its key.
    let bad = text.replace("region = { min = [-0.0005, -0.0105, 0.0005], max = [0.0205, 0.0105, 0.035] }", "region = { min = [0.1, -0.0105, 0.0005], max = [0.1205, 0.0105, 0.035] }");
    let e = bpm::config::build(&bpm::config::load(&write("beside", &bad)).unwrap()).err().expect("refused").to_string();
    assert!(e.contains("rock.region") && e.contains("feed opening"), "{e}");
}
