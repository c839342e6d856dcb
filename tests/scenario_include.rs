//! `[[bond]] include`: a scenario that takes its bond set from a committed file runs with the
//! included values, and its run text (hashed for resume and caches, copied into the run folder)
//! holds them, so that an edited include file is a different run and not a stale cache hit.

mod common;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `scenarios/granite-ucs.toml` with its packing as an absolute path, so that it parses as a
/// file in a temporary folder whose `bonds/granite-flat-joint.toml` the test writes.
fn granite_ucs_elsewhere() -> String {
    let packing = root().join("rocks/packed/ucs-4x8mm/packing.csv");
    std::fs::read_to_string(root().join("scenarios/granite-ucs.toml")).unwrap().replace("../rocks/packed/ucs-4x8mm/packing.csv", packing.to_str().unwrap())
}

#[test]
fn the_granite_scenarios_share_one_flat_joint_set() {
    let set: toml::Table = std::fs::read_to_string(root().join("scenarios/bonds/granite-flat-joint.toml")).unwrap().parse().unwrap();
    let kn = set["bond"]["normal_stiffness"].as_float().unwrap();
    let slit = set["bond"]["slit_fraction"].as_float().unwrap();
    for name in ["granite-ucs", "granite-brazilian", "granite-triaxial"] {
        let loaded = bpm::config::load(&root().join(format!("scenarios/{name}.toml"))).unwrap();
        let b = &loaded.scenario.bonds[0];
        assert_eq!(b.normal_stiffness, kn, "{name}: k̄n");
        assert_eq!(b.model_keys.get("slit_fraction").and_then(toml::Value::as_float), Some(slit), "{name}: slit fraction");
        assert!(!loaded.text.contains("include ="), "{name}: the run text must be the resolved scenario");
        assert!(loaded.text.contains(&format!("normal_stiffness = {kn:?}")) || loaded.text.contains(&format!("normal_stiffness = {kn}")), "{name}: the run text must hold the included k̄n");
        // The resolved text loads by itself to the same scenario (a run folder's copy stands alone).
        let again = bpm::config::parse(&loaded.text, &root().join(format!("scenarios/{name}.toml"))).unwrap();
        assert_eq!(again.scenario.bonds[0].normal_stiffness, kn);
        assert_eq!(again.text, loaded.text);
    }
}

#[test]
fn an_edited_include_file_is_a_different_run_and_scenario_keys_win() {
    let d = common::fresh_dir("include");
    let scn = granite_ucs_elsewhere();
    std::fs::create_dir_all(d.join("bonds")).unwrap();
    let set = std::fs::read_to_string(root().join("scenarios/bonds/granite-flat-joint.toml")).unwrap();
    std::fs::write(d.join("bonds/granite-flat-joint.toml"), &set).unwrap();
    let file = d.join("s.toml");
    let first = bpm::config::parse(&scn, &file).unwrap();
    let edited = set.replace("elements_angular = 4", "elements_angular = 6");
    assert_ne!(edited, set);
    std::fs::write(d.join("bonds/granite-flat-joint.toml"), &edited).unwrap();
    let second = bpm::config::parse(&scn, &file).unwrap();
    assert_eq!(angular(&second.scenario.bonds[0]), Some(6));
    assert_ne!(bpm::output::fnv1a(&first.text), bpm::output::fnv1a(&second.text), "the run hash must follow the included file");
    // A key set in the scenario's own [[bond]] wins over the included one.
    let own = scn.replace("contact_radius_factor = 1.15\n", "contact_radius_factor = 1.15\nelements_angular = 3\n");
    assert_eq!(angular(&bpm::config::parse(&own, &file).unwrap().scenario.bonds[0]), Some(3));
    // A sweep can vary an included key (its edits act on the resolved scenario).
    std::fs::write(&file, &scn).unwrap();
    std::fs::write(
        d.join("sweep.toml"),
        "[study]\nname = \"inc\"\nfigures = [\"ucs.strength\"]\n\n[[scenario]]\nfile = \"s.toml\"\n\n[[vary]]\nkey = \"bond.0.tensile_strength\"\nlevels = [1.5e7, 2.5e7]\n",
    )
    .unwrap();
    let study = bpm::study::load(&d.join("sweep.toml")).unwrap();
    let sigma: Vec<f64> = study.runs.iter().map(|r| r.loaded.scenario.bonds[0].tensile_strength).collect();
    assert_eq!(sigma, vec![1.5e7, 2.5e7]);
    assert!(study.runs.iter().all(|r| angular(&r.loaded.scenario.bonds[0]) == Some(6)), "the rest of the included set stays");
    std::fs::remove_dir_all(&d).ok();
}

/// `[[test]] bonds` in a calibration: a stage names the set it starts from, so it reruns as
/// it ran after the scenario's shipped set has moved on; a bad path or a scenario with no
/// include to replace is refused with the key named.
#[test]
fn a_calibration_test_may_name_the_bond_set_it_starts_from() {
    let d = common::fresh_dir("test-bonds");
    let start = std::fs::read_to_string(root().join("scenarios/bonds/granite-flat-joint.toml")).unwrap().replace("elements_angular = 4", "elements_angular = 5");
    std::fs::write(d.join("start.toml"), &start).unwrap();
    let scn = root().join("scenarios/granite-ucs.toml");
    let cal = |bonds: &str, scenario: &std::path::Path| {
        format!(
            "[calibration]\nname = \"t\"\n\n[[test]]\nscenario = {scenario:?}\n{bonds}\n[[target]]\nproperty = \"ucs\"\nvalue = 2.0e8\nuncertainty = 2.0e7\n\n[[parameter]]\nname = \"bond.tensile_strength\"\nlower = 1.4e7\nupper = 2.1e7\n\n[driver]\ndoe = {{ design = \"latin_hypercube\", samples = 3 }}\n"
        )
    };
    let file = d.join("cal.toml");
    std::fs::write(&file, cal("bonds = \"start.toml\"", &scn)).unwrap();
    let c = bpm::calibrate::load(&file).unwrap();
    let text = bpm::calibrate::evaluate::scenario_text(&c, &c.tests[0], None, &[1.5e7]).unwrap();
    let doc: toml::Table = text.parse().unwrap();
    let b = &doc["bond"].as_array().unwrap()[0];
    assert_eq!(b["elements_angular"].as_integer(), Some(5), "the test's own set replaces the scenario's include");
    assert_eq!(b["tensile_strength"].as_float(), Some(1.5e7), "free parameters still apply");
    // Without the key the scenario's shipped set is used.
    std::fs::write(&file, cal("", &scn)).unwrap();
    let c = bpm::calibrate::load(&file).unwrap();
    let text = bpm::calibrate::evaluate::scenario_text(&c, &c.tests[0], None, &[1.5e7]).unwrap();
    assert!(text.contains("elements_angular = 4"));
    // Bad input names the key.
    std::fs::write(&file, cal("bonds = \"missing.toml\"", &scn)).unwrap();
    let e = bpm::calibrate::load(&file).unwrap_err().to_string();
    assert!(e.contains("test[0].bonds") && e.contains("missing.toml"), "{e}");
    std::fs::write(&file, cal("bonds = \"start.toml\"", &root().join("scenarios/ucs-small.toml"))).unwrap();
    let e = bpm::calibrate::load(&file).unwrap_err().to_string();
    assert!(e.contains("test[0].bonds") && e.contains("no `[[bond]] include`"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

/// A calibration test's `set` writes scenario keys after the bond set (the granite stages 1–5
/// read σt at the peak while the shipped Brazilian reads the split); a key the scenario lacks
/// or a value it refuses names `test[0].set` when the file loads.
#[test]
fn a_calibration_test_may_set_scenario_keys() {
    let d = common::fresh_dir("test-set");
    let scn = root().join("scenarios/granite-brazilian.toml");
    let cal = |set: &str| {
        format!(
            "[calibration]\nname = \"t\"\n\n[[test]]\nscenario = {scn:?}\n{set}\n[[target]]\nproperty = \"tensile_strength\"\nvalue = 9.3e6\nuncertainty = 1.3e6\n\n[[parameter]]\nname = \"bond.tensile_strength\"\nlower = 1.4e7\nupper = 2.1e7\n\n[driver]\ndoe = {{ design = \"latin_hypercube\", samples = 3 }}\n"
        )
    };
    let file = d.join("cal.toml");
    let text_of = |set: &str| {
        std::fs::write(&file, cal(set)).unwrap();
        let c = bpm::calibrate::load(&file).unwrap();
        bpm::calibrate::evaluate::scenario_text(&c, &c.tests[0], None, &[1.5e7]).unwrap().parse::<toml::Table>().unwrap()
    };
    assert_eq!(text_of("")["brazilian"]["strength_at"].as_str(), Some("split"), "the shipped scenario reads the split");
    let doc = text_of("set = { \"brazilian.strength_at\" = \"peak\", \"brazilian.split_window\" = 2.5e-4 }");
    assert_eq!(doc["brazilian"]["strength_at"].as_str(), Some("peak"));
    assert_eq!(doc["brazilian"]["split_window"].as_float(), Some(2.5e-4), "a key the scenario did not have is added");
    assert_eq!(doc["bond"].as_array().unwrap()[0]["tensile_strength"].as_float(), Some(1.5e7), "free parameters still apply");
    for (set, needle) in [
        ("set = { \"brazilian.strength_at\" = \"top\" }", "unknown variant `top`"),
        ("set = { \"brazilian.no_table.key\" = 1.0 }", "no `brazilian.no_table`"),
        ("set = { brazilian.strength_at = \"peak\" }", "quotes"),
    ] {
        std::fs::write(&file, cal(set)).unwrap();
        let e = bpm::calibrate::load(&file).unwrap_err().to_string();
        assert!(e.contains("test[0].set") && e.contains(needle), "{e}");
    }
    std::fs::remove_dir_all(&d).ok();
}

/// Every kept bond set (`scenarios/bonds/*.toml`: the shipped one and those earlier stages
/// start from) loads where the granite scenarios include it, so a stage or a held-out
/// comparison that names one cannot find it broken.
#[test]
fn every_kept_bond_set_loads_in_the_granite_scenarios() {
    let d = common::fresh_dir("bond-sets");
    std::fs::create_dir_all(d.join("bonds")).unwrap();
    let scn = granite_ucs_elsewhere();
    let mut sets = 0;
    for e in std::fs::read_dir(root().join("scenarios/bonds")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let table: toml::Table = text.parse().unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let sigma = table["bond"]["tensile_strength"].as_float().unwrap_or_else(|| panic!("{}: no [bond] tensile_strength", p.display()));
        std::fs::write(d.join("bonds/granite-flat-joint.toml"), &text).unwrap();
        let loaded = bpm::config::parse(&scn, &d.join("s.toml")).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(loaded.scenario.bonds[0].tensile_strength, sigma, "{}", p.display());
        sets += 1;
    }
    assert!(sets >= 4, "only {sets} bond sets found");
    std::fs::remove_dir_all(&d).ok();
}

/// A flat-joint table's `elements_angular`, as written.
fn angular(b: &bpm::config::BondCfg) -> Option<i64> {
    b.model_keys.get("elements_angular").and_then(toml::Value::as_integer)
}
