//! Range checks with errors that name the key and what is allowed.

use super::ConfigError;
use super::schema::*;
use std::collections::HashSet;
use std::path::Path;

struct Check<'a> {
    file: &'a Path,
}

impl Check<'_> {
    fn err(&self, key: &str, msg: String) -> ConfigError {
        ConfigError::invalid(self.file, key, msg)
    }
    fn positive(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        if v > 0.0 && v.is_finite() { Ok(()) } else { Err(self.err(key, format!("must be a positive number (got {v})"))) }
    }
    fn non_negative(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        if v >= 0.0 && v.is_finite() { Ok(()) } else { Err(self.err(key, format!("must be ≥ 0 (got {v})"))) }
    }
    fn range(&self, key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<(), ConfigError> {
        if v.is_finite() && v > lo && v <= hi { Ok(()) } else { Err(self.err(key, format!("must be in {what} (got {v})"))) }
    }
    fn finite3(&self, key: &str, v: &[f64; 3]) -> Result<(), ConfigError> {
        if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(self.err(key, format!("must be three finite numbers (got {v:?})"))) }
    }
    fn nonzero3(&self, key: &str, v: &[f64; 3]) -> Result<(), ConfigError> {
        self.finite3(key, v)?;
        if v.iter().any(|x| *x != 0.0) { Ok(()) } else { Err(self.err(key, "must be a non-zero vector".into())) }
    }
    fn material(&self, key: &str, name: &str, names: &HashSet<&str>) -> Result<(), ConfigError> {
        if names.contains(name) {
            Ok(())
        } else {
            let mut known: Vec<_> = names.iter().copied().collect();
            known.sort();
            Err(self.err(key, format!("unknown material \"{name}\"; defined materials: {known:?}")))
        }
    }
    fn region(&self, key: &str, r: &Region) -> Result<(), ConfigError> {
        self.finite3(&format!("{key}.min"), &r.min)?;
        self.finite3(&format!("{key}.max"), &r.max)?;
        if (0..3).all(|k| r.max[k] > r.min[k]) { Ok(()) } else { Err(self.err(key, format!("max must exceed min on every axis (min {:?}, max {:?})", r.min, r.max))) }
    }
    fn radius(&self, key: &str, r: Option<f64>, rmin: Option<f64>, rmax: Option<f64>) -> Result<(), ConfigError> {
        match (r, rmin, rmax) {
            (Some(r), None, None) => self.positive(&format!("{key}.radius"), r),
            (None, Some(a), Some(b)) => {
                self.positive(&format!("{key}.radius_min"), a)?;
                self.positive(&format!("{key}.radius_max"), b)?;
                if a <= b { Ok(()) } else { Err(self.err(&format!("{key}.radius_min"), format!("must not exceed radius_max ({a} > {b})"))) }
            }
            _ => Err(self.err(key, "give either `radius` or both `radius_min` and `radius_max` (m)".into())),
        }
    }
}

pub(super) fn validate(s: &Scenario, file: &Path) -> Result<(), ConfigError> {
    let c = Check { file };
    let sim = &s.simulation;
    if sim.name.trim().is_empty() {
        return Err(c.err("simulation.name", "must not be empty".into()));
    }
    c.positive("simulation.duration", sim.duration)?;
    if let Some(dt) = sim.time_step {
        c.positive("simulation.time_step", dt)?;
    }
    c.range("simulation.time_step_safety", sim.time_step_safety, 0.0, 1.0, "(0, 1]")?;
    c.finite3("simulation.gravity", &sim.gravity)?;
    if !(sim.local_damping >= 0.0 && sim.local_damping < 1.0) {
        return Err(c.err("simulation.local_damping", format!("must be in [0, 1) (got {})", sim.local_damping)));
    }
    if let Some(skin) = sim.skin {
        c.positive("simulation.skin", skin)?;
    }
    for (key, v) in [("output.interval", s.output.interval), ("output.vtk_interval", s.output.vtk_interval), ("output.checkpoint_interval", s.output.checkpoint_interval)] {
        if let Some(v) = v {
            c.positive(key, v)?;
        }
    }

    if s.materials.is_empty() {
        return Err(c.err("material", "at least one [[material]] is required".into()));
    }
    let mut names = HashSet::new();
    for (k, m) in s.materials.iter().enumerate() {
        let key = |f: &str| format!("material[{k}].{f}");
        if !names.insert(m.name.as_str()) {
            return Err(c.err(&key("name"), format!("duplicate material name \"{}\"", m.name)));
        }
        c.positive(&key("density"), m.density)?;
        c.positive(&key("youngs_modulus"), m.youngs_modulus)?;
        if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
            return Err(c.err(&key("poisson_ratio"), format!("must be in (−1, 0.5) (got {})", m.poisson_ratio)));
        }
    }

    let mut pairs = HashSet::new();
    for (k, it) in s.interactions.iter().enumerate() {
        let key = |f: &str| format!("interaction[{k}].{f}");
        let [a, b] = it.materials();
        c.material(&key("materials"), a, &names)?;
        c.material(&key("materials"), b, &names)?;
        let pair = if a <= b { (a.clone(), b.clone()) } else { (b.clone(), a.clone()) };
        if !pairs.insert(pair) {
            return Err(c.err(&key("materials"), format!("pair (\"{a}\", \"{b}\") is defined twice")));
        }
        it.params().check().map_err(|(k, msg)| c.err(&key(k), msg))?;
    }

    for (k, w) in s.walls.iter().enumerate() {
        let key = |f: &str| format!("wall[{k}].{f}");
        match w {
            WallCfg::Plane { point, normal, material, motion, .. } => {
                c.finite3(&key("point"), point)?;
                c.nonzero3(&key("normal"), normal)?;
                c.material(&key("material"), material, &names)?;
                check_motion(&c, &key("motion"), motion)?;
            }
            WallCfg::Mesh { file: f, offset, material, motion, .. } => {
                if f.trim().is_empty() {
                    return Err(c.err(&key("file"), "must name an STL file".into()));
                }
                c.finite3(&key("offset"), offset)?;
                c.material(&key("material"), material, &names)?;
                check_motion(&c, &key("motion"), motion)?;
            }
            WallCfg::Box { min, max, material, .. } => {
                c.region(&format!("wall[{k}]"), &Region { min: *min, max: *max })?;
                c.material(&key("material"), material, &names)?;
            }
        }
    }

    for (k, ins) in s.inserts.iter().enumerate() {
        let key = format!("insert[{k}]");
        c.material(&format!("{key}.material"), &ins.material, &names)?;
        if ins.count == 0 {
            return Err(c.err(&format!("{key}.count"), "must be at least 1".into()));
        }
        c.region(&format!("{key}.region"), &ins.region)?;
        c.radius(&key, ins.radius, ins.radius_min, ins.radius_max)?;
        c.finite3(&format!("{key}.velocity"), &ins.velocity)?;
    }
    for (k, inl) in s.inlets.iter().enumerate() {
        let key = format!("inlet[{k}]");
        c.material(&format!("{key}.material"), &inl.material, &names)?;
        c.positive(&format!("{key}.rate"), inl.rate)?;
        if inl.count == 0 {
            return Err(c.err(&format!("{key}.count"), "must be at least 1".into()));
        }
        c.non_negative(&format!("{key}.start"), inl.start)?;
        c.region(&format!("{key}.region"), &inl.region)?;
        c.radius(&key, inl.radius, inl.radius_min, inl.radius_max)?;
        c.finite3(&format!("{key}.velocity"), &inl.velocity)?;
    }
    for (k, csv) in s.csv.iter().enumerate() {
        c.material(&format!("particles_csv[{k}].material"), &csv.material, &names)?;
        c.finite3(&format!("particles_csv[{k}].offset"), &csv.offset)?;
        if let Some(v) = &csv.velocity {
            c.finite3(&format!("particles_csv[{k}].velocity"), v)?;
        }
    }
    for (k, r) in s.rocks.iter().enumerate() {
        let key = format!("rock[{k}]");
        c.material(&format!("{key}.material"), &r.material, &names)?;
        if r.count == 0 {
            return Err(c.err(&format!("{key}.count"), "must be at least 1".into()));
        }
        c.region(&format!("{key}.region"), &r.region)?;
        c.finite3(&format!("{key}.velocity"), &r.velocity)?;
    }
    for (k, b) in s.bonds.iter().enumerate() {
        let key = |f: &str| format!("bond[{k}].{f}");
        // The model's keys first: every key the table does not know lands among them, so a
        // mistyped common key is named here before a check misses the key it meant.
        let law = b.model_law().map_err(|(k2, m)| {
            let m = if m.starts_with("unknown field") { format!("{m}; the keys every bond has: {}", super::schema::BOND_COMMON_KEYS.join(", ")) } else { m };
            c.err(&key(&k2), m)
        })?;
        c.material(&key("material"), &b.material, &names)?;
        match b.rule {
            BondRuleCfg::ContactRadius => match b.contact_radius_factor {
                Some(f) if f.is_finite() && (1.0..=2.0).contains(&f) => {}
                Some(f) => return Err(c.err(&key("contact_radius_factor"), format!("must be in [1, 2] (got {f})"))),
                None => return Err(c.err(&key("contact_radius_factor"), "required for rule = \"contact_radius\" (e.g. 1.15)".into())),
            },
            BondRuleCfg::Gap => match b.gap {
                Some(g) => c.non_negative(&key("gap"), g)?,
                None => return Err(c.err(&key("gap"), "required for rule = \"gap\" (m)".into())),
            },
        }
        match (b.radius_multiplier, b.bond_radius) {
            (Some(l), None) => c.range(&key("radius_multiplier"), l, 0.0, 2.0, "(0, 2]")?,
            (None, Some(r)) => c.positive(&key("bond_radius"), r)?,
            _ => return Err(c.err(&format!("bond[{k}]"), "give either `radius_multiplier` (λ̄) or `bond_radius` (m)".into())),
        }
        c.positive(&key("normal_stiffness"), b.normal_stiffness)?;
        c.positive(&key("shear_stiffness"), b.shear_stiffness)?;
        c.positive(&key("tensile_strength"), b.tensile_strength)?;
        c.positive(&key("shear_strength"), b.shear_strength)?;
        match b.strength_scatter {
            ScatterCfg::None => {}
            ScatterCfg::Normal => match b.strength_cov {
                Some(v) => c.range(&key("strength_cov"), v, 0.0, 1.0, "(0, 1]")?,
                None => return Err(c.err(&key("strength_cov"), "required for strength_scatter = \"normal\"".into())),
            },
            ScatterCfg::Weibull => match b.weibull_modulus {
                Some(m) => c.range(&key("weibull_modulus"), m, 0.0, 100.0, "(0, 100]")?,
                None => return Err(c.err(&key("weibull_modulus"), "required for strength_scatter = \"weibull\"".into())),
            },
        }
        if !(b.damping_ratio.is_finite() && (0.0..=10.0).contains(&b.damping_ratio)) {
            return Err(c.err(&key("damping_ratio"), format!("must be in [0, 10] (fraction of critical damping; got {})", b.damping_ratio)));
        }
        if let Some(r) = &b.rate_strength {
            r.check().map_err(|(k2, m)| c.err(&key(&format!("rate_strength.{k2}")), m))?;
        }
        if let Some(z) = &b.size_strength {
            z.check().map_err(|(k2, m)| c.err(&key(&format!("size_strength.{k2}")), m))?;
        }
        if b.damping_ratio > 0.0 && !law.has_dashpots() {
            return Err(c.err(&key("damping_ratio"), format!("bond dashpots are not implemented for {} bonds; leave damping_ratio out (or 0)", law.name())));
        }
    }
    if s.inserts.is_empty() && s.inlets.is_empty() && s.csv.is_empty() && s.rocks.is_empty() && !crate::machine::tables(s).iter().any(|m| m.brings_particles()) {
        return Err(c.err("insert", "the scenario creates no particles: add an [[insert]], [[inlet]], [[particles_csv]] or [[rock]]".into()));
    }
    Ok(())
}

fn check_motion(c: &Check, key: &str, m: &MotionCfg) -> Result<(), ConfigError> {
    match m {
        MotionCfg::Fixed => Ok(()),
        MotionCfg::Translate { velocity } => c.finite3(&format!("{key}.velocity"), velocity),
        MotionCfg::Rotate { point, axis, rate, rpm } => {
            c.finite3(&format!("{key}.point"), point)?;
            c.nonzero3(&format!("{key}.axis"), axis)?;
            match (rate, rpm) {
                (Some(r), None) if r.is_finite() => Ok(()),
                (None, Some(n)) if n.is_finite() => Ok(()),
                (Some(_), None) => Err(c.err(&format!("{key}.rate"), "must be finite (rad/s)".into())),
                (None, Some(_)) => Err(c.err(&format!("{key}.rpm"), "must be finite (revolutions per minute)".into())),
                _ => Err(c.err(&format!("{key}.rate"), "give the rotation rate as `rate` (rad/s) or as `rpm`, one of the two".into())),
            }
        }
        MotionCfg::Oscillate { amplitude, frequency_hz } => {
            c.finite3(&format!("{key}.amplitude"), amplitude)?;
            c.positive(&format!("{key}.frequency_hz"), *frequency_hz)
        }
        MotionCfg::Compose { parts } => {
            if parts.len() < 2 {
                return Err(c.err(&format!("{key}.parts"), format!("a composed motion needs at least two parts (got {})", parts.len())));
            }
            for (k, m) in parts.iter().enumerate() {
                check_motion(c, &format!("{key}.parts[{k}]"), m)?;
            }
            Ok(())
        }
    }
}
