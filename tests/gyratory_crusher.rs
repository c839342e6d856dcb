//! The gyratory crusher of seed 001 (scenarios/gyratory-60-110.toml on the crusher machine):
//! the shipped liners, pivot and throw give the seed's tilt and the eccentricities it quotes
//! at three heights; OSS − CSS is the throw over a cycle; the feed's draw holds table 2's mass
//! shares; the OSS and no-load power keys are checked by name.

mod common;

use bpm::crusher::chamber::Setting;
use bpm::crusher::liner::Profile;
use bpm::crusher::{Chamber, HeadSpin, Nutation};
use std::f64::consts::TAU;

fn liner(key: &str) -> Profile {
    let text = std::fs::read_to_string(common::repo().join("scenarios/liners/metso-60-110.toml")).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    Profile::new(v[key].as_array().unwrap().iter().map(|p| (p[0].as_float().unwrap(), p[1].as_float().unwrap())).collect()).unwrap()
}

/// The shipped scenario's chamber for an exact OSS: pivot 5.19 m above the exit, 67.9 mm
/// exact throw (the seed's 0.35°), the setting made by the main shaft's height.
fn chamber(oss: f64) -> Chamber {
    Chamber::with_setting(liner("mantle_profile"), liner("concave_profile"), 5.19, oss - 0.0679, 0.0679, Some(0.0), Some(0.0), Setting::Shaft).unwrap()
}

/// Largest and smallest gap over one eccentric cycle at height z.
fn gap_range(ch: &Chamber, z: f64) -> (f64, f64) {
    let n = Nutation::new(ch.pivot, ch.gamma, TAU * 2.5, 0.0, HeadSpin::None);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..1440 {
        let g = ch.gap(&n, 0.4 * k as f64 / 1440.0, 0.2, z).unwrap();
        lo = lo.min(g);
        hi = hi.max(g);
    }
    (lo, hi)
}

#[test]
fn metso_60_110_has_the_seeds_tilt_eccentricities_and_settings() {
    let ch = chamber(0.2423);
    let gamma = ch.gamma;
    eprintln!("γ = {:.4}°, concave shift {:.1} mm", gamma.to_degrees(), ch.concave_shift * 1e3);
    // Closed form of the solved tilt: tilting a sloped mantle by γ about a pivot H above the
    // exit moves its surface at the exit horizontally by (H + r|dr/dz|) sin γ a side, so the
    // exact throw is 2 (H + r|dr/dz|) sin γ; r = 1.5431 m, dr/dz = −0.2375 there.
    let closed = (0.0679f64 / (2.0 * (5.19 + 1.5431 * 0.2375))).asin();
    assert!((gamma - closed).abs() < 0.003 * closed, "γ {gamma} vs closed form {closed}");
    // Seed 001 §4.1 / table 1: γ = 0.35°.
    assert!((gamma.to_degrees() - 0.35).abs() < 0.002, "tilt {}°", gamma.to_degrees());
    // The axis offsets the seed quotes: e = (H − z) tan γ = 31.7 mm at the exit (table 5:
    // OSS − CSS = 63.4 mm), 27.8 mm at 0.63 m (§5.5), 46.6 mm at the base of the main shaft.
    let e = |z: f64| (5.19 - z) * gamma.tan();
    assert!((2.0 * e(0.0) - 0.0634).abs() < 0.003 * 0.0634, "2e(0) = {}", 2.0 * e(0.0));
    assert!((e(0.63) - 0.0278).abs() < 0.005 * 0.0278, "e(0.63 m) = {}", e(0.63));
    // At the exit the exact gap spans CSS..OSS: its centre is the seed's (176.6 + 240)/2 mm.
    let (css, oss) = gap_range(&ch, 0.0);
    eprintln!("exit: css {:.2} mm, oss {:.2} mm", css * 1e3, oss * 1e3);
    assert!((oss - css - 0.0679).abs() < 0.005 * 0.0679 && (oss - 0.2423).abs() < 0.002 * 0.2423, "css {css}, oss {oss}");
    assert!((0.5 * (css + oss) - 0.2083).abs() < 0.5e-3, "centre gap {}", 0.5 * (css + oss));
    // Table 5's smallest setting (OSS 175 mm by the seed's measure): the shaft rises so that
    // the mantle's radius at the exit grows by the centre gap's change, Δ ≈ (206.9 − 143.3 mm)/|dr/dz|
    // (the straight mantle's slope 0.2375), the concave does not move, the gap spans CSS..OSS.
    let narrow = chamber(0.1772);
    let expect = ((1.75 - 1.5431) - (0.1772 - 0.5 * 0.0679)) / 0.2375;
    eprintln!("OSS 177.2 mm: shaft raised {:.1} mm (closed form {:.1} mm), γ = {:.4}°", narrow.mantle_shift * 1e3, expect * 1e3, narrow.gamma.to_degrees());
    assert_eq!(narrow.concave_shift, 0.0);
    assert!((narrow.mantle_shift - expect).abs() < 0.015 * expect, "raise {} vs {expect}", narrow.mantle_shift);
    let (css_n, oss_n) = gap_range(&narrow, 0.0);
    assert!((css_n - 0.1093).abs() < 0.003 * 0.1093 && (oss_n - 0.1772).abs() < 0.003 * 0.1772, "{css_n} {oss_n}");
    // Higher up the gap widens and its swing shrinks with the eccentricity: at 2 m the swing
    // is 2 (H − z + r|dr/dz|) sin γ with the liners' r(2 m) = 1.0681 m.
    let (lo2, hi2) = gap_range(&ch, 2.0);
    let swing2 = 2.0 * (5.19 - 2.0 + 1.0681 * 0.2375) * gamma.sin();
    assert!(((hi2 - lo2) - swing2).abs() < 0.01 * swing2, "swing at 2 m {} vs {swing2}", hi2 - lo2);
}

#[test]
fn the_feed_draws_table_2s_mass_shares() {
    let text = std::fs::read_to_string(common::repo().join("scenarios/gyratory-60-110.toml")).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let rocks = v["crusher"]["feed"]["rocks"].as_array().unwrap();
    let mut masses = Vec::new();
    for r in rocks {
        let path = common::repo().join("scenarios").join(r["file"].as_str().unwrap());
        let csv = std::fs::read_to_string(&path).unwrap();
        let radius: f64 = csv.lines().nth(1).unwrap().split(',').nth(3).unwrap().parse().unwrap();
        let w = r["weight"].as_integer().unwrap() as f64;
        masses.push((2.0 * radius, w * 2930.0 * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)));
    }
    let total: f64 = masses.iter().map(|m| m.1).sum();
    // Seed 001 table 2: sizes 1.22, 0.732, 0.5, 0.122, 0.07 m; cumulative 100, 86.1, 79.39, 50,
    // 39.42 % — each size's share is the step.
    let shares = [13.9, 6.71, 29.39, 10.58, 39.42];
    for ((d, m), (size, share)) in masses.iter().zip([1.22, 0.732, 0.5, 0.122, 0.07].iter().zip(shares)) {
        let got = 100.0 * m / total;
        eprintln!("{size} m: {got:.2} % (table 2: {share} %)");
        assert!((d - size).abs() < 1e-12);
        assert!((got - share).abs() < 0.02 * share, "{size} m: {got} % vs {share} %");
    }
}

#[test]
fn open_side_setting_and_no_load_power_keys_are_checked_by_name() {
    let abs = |t: String| {
        let root = common::repo();
        t.replace("\"liners/", &format!("\"{}/scenarios/liners/", root.display())).replace("\"../rocks/", &format!("\"{}/rocks/", root.display()))
    };
    let check = |name: &str, edit: &dyn Fn(String) -> String, key: &str| {
        let f = common::edited_scenario("gyratory-60-110", name, |t| edit(abs(t)));
        let o = common::bpm(&["check", f.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        if key.is_empty() {
            assert!(o.status.success(), "{name}: {err}");
        } else {
            assert!(!o.status.success() && err.contains(key), "{name}: {err}");
        }
        eprintln!("{name}: {}", err.lines().next().unwrap_or("ok"));
    };
    check("as-shipped", &|t| t, "");
    check("both", &|t| t.replace("oss = 0.2423", "oss = 0.2423\ncss = 0.18"), "crusher.oss");
    check("oss-below-throw", &|t| t.replace("oss = 0.2423", "oss = 0.05"), "crusher.oss");
    check("neither", &|t| t.replace("oss = 0.2423\n", ""), "crusher.css");
    check("negative-idle", &|t| t.replace("no_load_power = 443.0e3", "no_load_power = -1.0"), "crusher.no_load_power");
}
