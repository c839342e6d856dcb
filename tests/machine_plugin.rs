//! A toy machine added through the public builder (issue 16 part 1): a piston that brings its
//! own column of spheres (stage 1), a plane pressing down on them (stage 2, after the
//! scenario's walls) and stops the run once it pushes with a set force (stage 3 and the
//! `Machine` trait). The machine is the 49 lines between the markers.

mod common;
use bpm::Vec3;
use bpm::config::ConfigError;
use bpm::machine::{Control, Machine, MachineBuild, MachineCfg, MachineFinish, Workshop};
use bpm::scene::Scene;
use bpm::walls::{Motion, Wall};

// --- the toy machine ---
struct PistonCfg {
    spheres: usize,
    radius: f64,
    gap: f64,
    speed: f64,
    stop_force: f64,
}
struct Piston(usize, f64); // its wall, the force it stops at
impl MachineCfg for PistonCfg {
    fn section(&self) -> &'static str {
        "piston"
    }
    fn start<'a>(&'a self, w: &mut Workshop) -> Result<Box<dyn MachineBuild + 'a>, ConfigError> {
        let m = w.material("piston.material", "rock")?;
        for k in 0..self.spheres {
            w.particles.push(Vec3::new(0.0, 0.0, (2 * k + 1) as f64 * self.radius), Vec3::zeros(), self.radius, w.densities[m as usize], m, *w.next_cluster);
        }
        *w.next_cluster += 1;
        Ok(Box::new(self))
    }
}
impl MachineBuild for &PistonCfg {
    fn add_walls(self: Box<Self>, w: &mut Workshop) -> Result<Box<dyn MachineFinish>, ConfigError> {
        let top = Vec3::new(0.0, 0.0, 2.0 * self.spheres as f64 * self.radius + self.gap);
        let m = w.material("piston.material", "steel")?;
        w.walls.push(Wall::plane("piston", top, -Vec3::z(), m, Motion::Translate { velocity: Vec3::new(0.0, 0.0, -self.speed) }));
        Ok(Box::new(Piston(w.walls.len() - 1, self.stop_force)))
    }
}
impl Machine for Piston {
    fn name(&self) -> &'static str {
        "piston"
    }
    fn header(&self) -> Vec<&'static str> {
        vec!["time", "force"]
    }
    fn after_step(&mut self, s: &mut Scene) -> Control {
        if s.walls[self.0].load.force.z >= self.1 { Control::Stop } else { Control::Continue }
    }
    fn row(&mut self, s: &Scene) -> Vec<f64> {
        vec![s.time, s.walls[self.0].load.force.z]
    }
    fn finish(&self, s: &Scene, _: &std::path::Path) -> anyhow::Result<serde_json::Value> {
        Ok(serde_json::json!({ "stopped_at": s.time }))
    }
    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any> {
        self
    }
}
// --- end of the toy machine ---

#[test]
fn a_toy_machine_plugs_in_through_the_builder() {
    let d = common::fresh_dir("machine-plugin");
    let text = std::fs::read_to_string(common::repo().join("scenarios/default.toml")).unwrap();
    // One sphere of the scenario's own, far from the column; no gravity, no bin.
    let text = text
        .replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, 0.0]")
        .replace("kind = \"box\"", "kind = \"plane\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]")
        .replace("min = [0.0, 0.0, 0.0]\nmax = [0.03, 0.03, 0.1]\n", "")
        .replace("count = 2000", "count = 1")
        .replace("region = { min = [0.0, 0.0, 0.005], max = [0.03, 0.03, 0.06] }", "region = { min = [0.05, 0.05, 0.0], max = [0.06, 0.06, 0.005] }");
    let f = d.join("piston.toml");
    std::fs::write(&f, text).unwrap();
    let loaded = bpm::config::load(&f).unwrap();
    let (r, gap, v) = (1e-3, 0.2e-3, 0.5);
    let cfg = PistonCfg { spheres: 3, radius: r, gap, speed: v, stop_force: 5.0 };
    let built = bpm::config::build_with(&loaded, Some(&cfg)).unwrap();
    let mut scene = built.scene;
    let mut machine = built.machine.expect("the toy machine was built");
    // Its spheres came before the scenario's insert; its wall after the scenario's floor.
    assert_eq!(scene.particles.len(), 4);
    assert_eq!(scene.walls.len(), 2);
    assert_eq!(scene.walls[1].name, "piston");
    // The run, as bpm run drives it: the piston touches the column at t = gap / v and stops it
    // at the force asked.
    scene.prepare();
    let (mut first_touch, dt) = (None, scene.settings.dt);
    loop {
        scene.step();
        if first_touch.is_none() && scene.walls[1].load.force.z > 0.0 {
            first_touch = Some(scene.time);
        }
        if machine.after_step(&mut scene) == Control::Stop || scene.time > 10.0 * gap / v {
            break;
        }
    }
    let touch = first_touch.expect("the piston reached the column");
    eprintln!("first touch {touch:.6e} s against gap/v = {:.6e} s (dt {dt:.2e}); stopped at {:.6e} s", gap / v, scene.time);
    assert!((touch - gap / v).abs() <= 2.0 * dt, "first touch {touch} vs {}", gap / v);
    assert!(scene.walls[1].load.force.z >= 5.0 && scene.time < 10.0 * gap / v);
    assert_eq!(machine.row(&scene), vec![scene.time, scene.walls[1].load.force.z]);
    // Two machines are refused with the second one's key.
    let two = std::fs::read_to_string(&f).unwrap() + "\n[ucs]\nlength_unit = \"mm\"\ndiameter = 4.0\nheight = 8.0\nplaten_material = \"steel\"\nplaten_speed = 0.1\n";
    std::fs::write(d.join("two.toml"), two).unwrap();
    let e = bpm::config::build_with(&bpm::config::load(&d.join("two.toml")).unwrap(), Some(&cfg)).err().unwrap().to_string();
    assert!(e.contains("piston") && e.contains("not several"), "{e}");
}
