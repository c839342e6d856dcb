//! Crusher results: product size distribution from the discharged clusters (exact, DESIGN
//! §4.8), P80/F80, mass flow, power (F·v and radial torque), specific energy, pressure; the
//! summary section, CSV files and PNG plots.

use super::{CRUSHER_HEADER, Crusher};
use crate::output::plot::{Axes, Series, line_plot};
use crate::psd::{passing, percentile_size, sqrt2_classes};
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::Path;

/// Largest mean over a window of length `w` of a step signal sampled as (time, rate) rows.
fn peak_window_mean(rows: &[(f64, f64)], w: f64) -> f64 {
    let mut best: f64 = 0.0;
    for (a, &(t0, _)) in rows.iter().enumerate() {
        let mut acc = 0.0;
        let mut prev = t0;
        for &(t, v) in &rows[a + 1..] {
            let t_end = t.min(t0 + w);
            acc += v * (t_end - prev);
            prev = t_end;
            if t >= t0 + w {
                break;
            }
        }
        if prev - t0 >= w * 0.999 {
            best = best.max(acc / w);
        }
    }
    best
}

#[derive(Serialize)]
pub struct Both {
    pub section: f64,
    pub full_machine: f64,
}

#[derive(Serialize)]
pub struct CrusherSummary {
    pub css_mm: f64,
    pub throw_mm: f64,
    pub css_height_mm: f64,
    pub exit_height_mm: f64,
    pub mantle_tilt_deg: f64,
    pub concave_shift_mm: f64,
    /// How far the main shaft was raised to set the CSS (`setting = "shaft"`), mm.
    pub mantle_shift_mm: f64,
    pub eccentric_speed_hz: f64,
    pub section_angle_deg: f64,
    pub scale_to_full_machine: f64,
    pub feed_rocks: usize,
    /// Of them, added during the run by the continuous feed.
    pub feed_rocks_added: usize,
    /// Continuous feed: level checks made, and of them those that wanted feed but could place
    /// no rock in the hopper zone (`bpm run` says so at the end: the zone is too narrow or
    /// full, and the run is then not choke or regulated fed as its scenario says).
    pub feed_checks: u64,
    pub feed_checks_starved: u64,
    pub feed_mass_kg: Both,
    pub discharged_mass_kg: Both,
    pub chamber_mass_kg: f64,
    /// Spheres that left the machine through a liner or the section's sides (not product;
    /// `Chamber::escaped`) and their mass, kg (section).
    pub escaped_spheres: u64,
    pub escaped_mass_kg: f64,
    /// feed − discharged − in chamber − escaped (should be 0 up to rounding), kg.
    pub mass_balance_error_kg: f64,
    pub product_clusters: usize,
    /// Share of the product mass in liberated fraction spheres (below the resolvable size), %.
    pub liberated_mass_percent: f64,
    pub f80_mm: Option<f64>,
    /// Product P80/P50 with liberated fraction spheres counted as fines (they pass every sieve).
    pub p80_mm: Option<f64>,
    pub p50_mm: Option<f64>,
    /// Seed 004's convention: surviving clusters only (liberated spheres disregarded), above
    /// 0.5 mm: exact, and from images (singulated; as discharged, looking down at 20 px/mm).
    pub p80_clusters_exact_mm: Option<f64>,
    pub p80_clusters_image_singulated_mm: Option<f64>,
    pub p80_clusters_image_discharged_mm: Option<f64>,
    /// The same with one frame per eccentric cycle (overlapping clusters merge more often).
    pub p80_clusters_image_one_frame_per_cycle_mm: Option<f64>,
    /// The camera's frame interval chosen from the discharge rate, s, and the field coverage
    /// one frame per cycle would have had.
    pub image_frame_interval_s: f64,
    pub image_coverage_per_cycle: f64,
    pub reduction_ratio: Option<f64>,
    /// The feed's fraction spheres against the CSS (bonded feed only).
    pub fraction_spheres: Option<super::FractionResolution>,
    /// The meta-particles' mass correction and each batch rock's packing solid fraction.
    pub mass_correction: super::config::MassCorrection,
    pub solid_fraction_of_rocks: Vec<f64>,
    /// Mean over the discharge period (first to last discharge), kg/s.
    pub mass_flow_mean_kg_s: Both,
    /// The same with the fraction spheres' own mass (no packing-density correction): what
    /// the flow would read with `mass_correction = "none"`, kg/s.
    pub mass_flow_mean_spheres_kg_s: Both,
    /// Largest one-cycle mean, kg/s (seed 003/004 use the peak for short batches).
    pub mass_flow_peak_kg_s: Both,
    /// Mean after the release, W: Σ F·v over mantle contacts.
    pub power_fv_mean_w: Both,
    pub power_fv_peak_w: Both,
    /// Mean after the release, W: radial-force torque × ω (seed 001 eq. 2–4).
    pub power_radial_mean_w: Both,
    pub power_radial_peak_w: Both,
    /// Root mean square after the release of the F·v and radial-torque powers (seed 001
    /// tables 6–7 quote RMS crushing powers), W; and the crushing torque's RMS, N·m (seed 001
    /// eq. 3: radial-force power / ω).
    pub power_fv_rms_w: Both,
    pub power_radial_rms_w: Both,
    pub torque_radial_rms_nm: Both,
    /// Power draw, full machine, W: the radial-torque crushing power (mean after the release)
    /// plus `crusher.no_load_power` (seed 001 table 8).
    pub power_draw_w: f64,
    /// Mean head-spin rate after the release, rpm (seed 001 fig. 11c, table 8).
    pub head_spin_mean_rpm: f64,
    /// Mean after the release, W: the eccentric's power −ω T_z from the full torque on the
    /// mantle about the pivot (Nutation::eccentric_power: what the drive supplies, without
    /// the prescribed spin's work that Σ F·v holds, with the bushing's loss when spin is held).
    pub power_eccentric_mean_w: Both,
    /// Mantle work after the release per discharged mass, J/kg.
    pub specific_energy_j_kg: Option<f64>,
    /// Mean F·v power over mean mass flow, J/kg (seed 004 table 2's definition).
    pub specific_energy_power_over_flow_j_kg: Option<f64>,
    pub specific_energy_radial_j_kg: Option<f64>,
    pub mantle_pressure_mean_pa: f64,
    pub mantle_pressure_peak_pa: f64,
    /// Mean normal force over the loaded area (2° × 2 mm cells touched by a contact,
    /// force_map.rs) while loaded, after the release, Pa; and the loaded share of the
    /// section's mantle area, %.
    pub mantle_pressure_loaded_pa: f64,
    pub mantle_loaded_area_percent: f64,
    pub bond_failures: u64,
    pub head_spin_final_rate_rad_s: f64,
    pub closed_side_slip: SlipSummary,
    /// Bond's power (seed 001 eq. 1) at the mean mass flow, P80 and F80 (full machine), W.
    pub bond_power_w: Option<f64>,
    /// Means over the steady window only (crusher/steady.rs), or why there is none.
    pub steady: Option<SteadySummary>,
    pub not_steady: Option<super::steady::NotSteady>,
    pub released_at_s: f64,
    /// Collisions counted in the energy spectrum (particle–particle, particle–wall).
    pub collisions: (u64, u64),
}

/// Sideways slip of the mantle surface at the closed side (Chamber::closed_side_slip), mm/s:
/// at `css_height` and averaged over the chamber's height, by the nutation alone and with the
/// run's head spin (its mean rate after the release).
#[derive(Serialize)]
pub struct SlipSummary {
    pub head_spin_ratio: f64,
    pub wobble_only_at_css_height_mm_s: f64,
    pub with_head_spin_at_css_height_mm_s: f64,
    pub wobble_only_chamber_mean_mm_s: f64,
    pub with_head_spin_chamber_mean_mm_s: f64,
}

/// The run's figures over its steady window only.
#[derive(Serialize)]
pub struct SteadySummary {
    pub window: super::steady::SteadyWindow,
    pub mass_flow_kg_s: Both,
    /// With the fraction spheres' own mass (no packing-density correction), kg/s.
    pub mass_flow_spheres_kg_s: Both,
    pub power_fv_w: Both,
    pub power_radial_w: Both,
    /// Radial-torque power (full machine) plus `crusher.no_load_power`, W.
    pub power_draw_w: f64,
    pub power_eccentric_w: Both,
    pub chamber_mass_kg: f64,
    pub mantle_pressure_pa: f64,
    /// Over the loaded area while loaded, the window's cycles only (force_map.rs), Pa; and the
    /// loaded share of the section's mantle area, %.
    pub mantle_pressure_loaded_pa: f64,
    pub mantle_loaded_area_percent: f64,
    /// Σ F·v over mass flow, both from the window, J/kg (seed 004 table 2's power over flow;
    /// the whole run's `specific_energy_j_kg` is Σ F·v's too).
    pub specific_energy_j_kg: Option<f64>,
    /// The eccentric's −ω T_z over mass flow, J/kg (negative where a prescribed head spin's
    /// axis takes the bed's friction torque: the spin's drive then supplies the work).
    pub specific_energy_eccentric_j_kg: Option<f64>,
    pub product_clusters: usize,
    /// Of the product discharged in the window (a replacement model's accounted fines, which
    /// carry no time, prorated by the window's share of the discharged mass).
    pub p80_mm: Option<f64>,
    pub p80_clusters_exact_mm: Option<f64>,
    /// Bond's power (seed 001 eq. 1) at the window's mass flow and P80 (full machine), W.
    pub bond_power_w: Option<f64>,
}

/// Writes psd.csv, discharge.csv, discharged_particles.csv, failures_by_height.csv and the
/// plots, and returns the summary section. Reads crusher.csv back for the time averages.
pub fn finish(c: &Crusher, scene: &crate::scene::Scene, out: &Path) -> Result<CrusherSummary> {
    let st = &c.state;
    let product: Vec<_> = st.discharged.iter().filter(|d| d.material == c.feed_material).collect();
    // Sieve size and mass of a discharged piece: a liberated fraction sphere passes every
    // sieve (a replacement model's lone sphere is a product particle of its own size).
    let sieve_item = |d: &&super::Discharged| (if d.fractions > 1 || c.replaced { d.extents[1] } else { 0.0 }, d.mass);
    let mut items: Vec<(f64, f64)> = product.iter().map(sieve_item).collect();
    // A replacement model's accounted fines pass every sieve.
    let fines = scene.fines_of(c.feed_material);
    items.push((0.0, fines));
    let liberated: f64 = if c.replaced { fines } else { product.iter().filter(|d| d.fractions == 1).map(|d| d.mass).sum() };
    let total: f64 = product.iter().map(|d| d.mass).sum::<f64>() + fines;
    // Surviving clusters (≥ 2 spheres) only, as seed 004 measured them, exact and from images.
    let mut groups: Vec<Vec<(crate::math::Vec3, f64)>> = vec![Vec::new(); st.discharged.len()];
    for sp in &st.spheres {
        groups[sp.cluster as usize].push((crate::math::Vec3::from(sp.pos), sp.radius));
    }
    let (surviving, surviving_times): (Vec<Vec<(crate::math::Vec3, f64)>>, Vec<f64>) =
        st.discharged.iter().zip(groups).filter(|(d, _)| d.material == c.feed_material && d.fractions > 1).map(|(d, g)| (g, d.time)).unzip();
    let density = scene.interactions.materials[c.feed_material as usize].density;
    // The share of a set of clusters' (corrected) mass that is the spheres' own material.
    let sphere_share = |set: &[&super::Discharged]| -> f64 {
        let m: f64 = set.iter().map(|d| d.mass).sum();
        if c.mass_correction == super::config::MassCorrection::None || m <= 0.0 {
            return 1.0;
        }
        set.iter().map(|d| d.sphere_mass).sum::<f64>() / m
    };
    let cycle = std::f64::consts::TAU / c.omega();
    let base_opts = crate::psd::cli::PsdOptions::seed004(out.join("discharged_particles.csv"), out.to_path_buf(), density);
    // The camera over the discharge: its frame rate chosen from the discharge rate so that
    // one frame's clusters cover ≤ 2 % of the field (at most one frame per cycle).
    let (frame_s, cycle_coverage) = crate::psd::cli::frame_interval_for(&surviving, &surviving_times, &crate::math::Vec3::from(base_opts.direction), cycle, 0.02);
    let image_opts = crate::psd::cli::PsdOptions { frame_interval: Some(frame_s), ..base_opts.clone() };
    let per_cycle_opts = crate::psd::cli::PsdOptions { frame_interval: Some(cycle), ..base_opts };
    let cut = 0.5e-3;
    let to_items = |v: &[crate::psd::cli::Sized]| v.iter().map(|s| (s.size, s.mass)).collect::<Vec<_>>();
    let exact_clusters = crate::psd::cli::exact(&surviving, density);
    let (sing, _) = crate::psd::cli::image_singulated(&surviving, &image_opts);
    let (disc, _, disc_imgs) = crate::psd::cli::image_discharged_frames(&surviving, Some(&surviving_times), &image_opts);
    let (disc_cycle, _, _) = crate::psd::cli::image_discharged_frames(&surviving, Some(&surviving_times), &per_cycle_opts);
    if !surviving.is_empty() {
        crate::psd::cli::mosaic(&disc_imgs).save(out.join("product_image_discharged.png"))?;
    }
    // Sieves up to the largest size any method saw.
    let feed_sizes = c.all_feed_sizes();
    let upper = feed_sizes.iter().map(|f| f.0).chain(items.iter().map(|i| i.0)).chain(sing.iter().chain(&disc).map(|s| s.size)).fold(1e-3, f64::max);
    let sieves = sqrt2_classes(0.5e-3, upper);
    let pass = passing(&items, &sieves);
    let feed_pass = passing(&feed_sizes, &sieves);
    let clusters_exact = crate::psd::passing_above(&to_items(&exact_clusters), &sieves, cut);
    let clusters_sing = crate::psd::passing_above(&to_items(&sing), &sieves, cut);
    let clusters_disc = crate::psd::passing_above(&to_items(&disc), &sieves, cut);
    let clusters_disc_cycle = crate::psd::passing_above(&to_items(&disc_cycle), &sieves, cut);
    let p80 = percentile_size(&sieves, &pass, 80.0);
    let p50 = percentile_size(&sieves, &pass, 50.0);
    let f80 = c.feed_f80();

    let mut w = csv::Writer::from_path(out.join("psd.csv"))?;
    w.write_record([
        "sieve_mm",
        "product_passing_percent",
        "feed_passing_percent",
        "clusters_exact_passing_percent",
        "clusters_image_singulated_passing_percent",
        "clusters_image_discharged_passing_percent",
        "clusters_image_one_frame_per_cycle_passing_percent",
    ])?;
    for k in 0..sieves.len() {
        w.write_record([
            format!("{:.4}", sieves[k] * 1e3),
            pass[k].to_string(),
            feed_pass[k].to_string(),
            clusters_exact[k].to_string(),
            clusters_sing[k].to_string(),
            clusters_disc[k].to_string(),
            clusters_disc_cycle[k].to_string(),
        ])?;
    }
    w.flush()?;
    let mut w = csv::Writer::from_path(out.join("discharge.csv"))?;
    w.write_record(["time", "cluster", "rock", "material", "fractions", "mass", "extent_1", "extent_2", "extent_3", "cx", "cy", "cz"])?;
    for (k, d) in st.discharged.iter().enumerate() {
        let rock = if d.rock == u32::MAX { "-1".to_string() } else { d.rock.to_string() };
        w.write_record([
            d.time.to_string(),
            k.to_string(),
            rock,
            scene.interactions.materials[d.material as usize].name.clone(),
            d.fractions.to_string(),
            d.mass.to_string(),
            d.extents[0].to_string(),
            d.extents[1].to_string(),
            d.extents[2].to_string(),
            d.centroid[0].to_string(),
            d.centroid[1].to_string(),
            d.centroid[2].to_string(),
        ])?;
    }
    w.flush()?;
    // The product as a clustered particle CSV (positions at discharge): input for `bpm psd`.
    let mut w = csv::Writer::from_path(out.join("discharged_particles.csv"))?;
    w.write_record(["x", "y", "z", "radius", "cluster", "time"])?;
    for s in &st.spheres {
        let t = st.discharged[s.cluster as usize].time;
        w.write_record([s.pos[0].to_string(), s.pos[1].to_string(), s.pos[2].to_string(), s.radius.to_string(), s.cluster.to_string(), t.to_string()])?;
    }
    w.flush()?;
    let mut w = csv::Writer::from_path(out.join("failures_by_height.csv"))?;
    w.write_record(["z_low_mm", "z_high_mm", "bond_failures"])?;
    let z0 = c.chamber.exit_height - 0.02;
    for (k, n) in st.failures_by_height.iter().enumerate() {
        let lo = z0 + k as f64 * c.height_bin;
        w.write_record([format!("{:.2}", lo * 1e3), format!("{:.2}", (lo + c.height_bin) * 1e3), n.to_string()])?;
    }
    w.flush()?;

    // Time averages from crusher.csv.
    let mut rd = csv::Reader::from_path(out.join("crusher.csv")).context("reading crusher.csv back")?;
    let col = |name: &str| CRUSHER_HEADER.iter().position(|h| *h == name).expect("column");
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for r in rd.records() {
        rows.push(r?.iter().map(|x| x.parse::<f64>().unwrap_or(f64::NAN)).collect());
    }
    let after: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] > c.release_time).collect();
    let series = |name: &str| -> Vec<(f64, f64)> { after.iter().map(|r| (r[0], r[col(name)])).collect() };
    let last = after.last().map_or(0.0, |r| r[0]);
    let duration = last - c.release_time;
    // Time-weighted mean of a crusher.csv rate column from the release to the last row.
    let mean = |name: &str| super::steady::window_mean(&series(name), c.release_time, last);
    let both = |v: f64| Both { section: v, full_machine: v * c.scale };
    let pf = mean("power_fv_section");
    let pr = mean("power_radial_section");
    let rms = |name: &str| {
        let squares: Vec<(f64, f64)> = series(name).into_iter().map(|(t, v)| (t, v * v)).collect();
        super::steady::window_mean(&squares, c.release_time, last).max(0.0).sqrt()
    };
    let times: Vec<f64> = product.iter().map(|d| d.time).collect();
    let flow_mean = match (times.first(), times.last()) {
        (Some(a), Some(b)) if b > a => total / (b - a),
        _ => 0.0,
    };
    let mut flow_peak: f64 = 0.0;
    for (a, &t0) in times.iter().enumerate() {
        let m: f64 = product[a..].iter().take_while(|d| d.time < t0 + cycle).map(|d| d.mass).sum();
        flow_peak = flow_peak.max(m / cycle);
    }
    let pressures = series("mantle_pressure");
    // Steady window: cycle means from the release on.
    let cm = |name: &str| super::steady::cycle_means(&series(name), c.release_time, cycle);
    use super::steady::{Evidence, Signal};
    let flow_cycles = cm("mass_flow_section");
    // The cycle after the one whose flow first was not zero (none: no window).
    let began = super::steady::first_window_cycle(&flow_cycles);
    let signals = [
        Signal { name: "mass_flow", values: flow_cycles, evidence: Evidence::NoDrift },
        // Σ F·v, the work done on the rock: with a prescribed head spin the eccentric's share
        // −ω T_z changes sign from cycle to cycle (the spin's axis takes the bed's friction
        // torque), and the drift of a mean near zero says nothing.
        Signal { name: "power", values: cm("power_fv_section"), evidence: Evidence::NoDrift },
        Signal { name: "chamber_mass", values: cm("chamber_mass"), evidence: Evidence::Level },
    ];
    let (steady, not_steady) = match super::steady::find_from(&signals, c.release_time, cycle, c.steady_rule, began) {
        Ok(win) => {
            let wm = |name: &str| super::steady::window_mean(&series(name), win.start_s, win.end_s);
            let inside: Vec<&super::Discharged> = product.iter().copied().filter(|d| d.time > win.start_s && d.time <= win.end_s).collect();
            let clustered: f64 = product.iter().map(|d| d.mass).sum();
            let in_mass: f64 = inside.iter().map(|d| d.mass).sum();
            let mut w_items: Vec<(f64, f64)> = inside.iter().map(sieve_item).collect();
            if clustered > 0.0 {
                w_items.push((0.0, fines * in_mass / clustered));
            }
            let w_clusters: Vec<(f64, f64)> = inside.iter().filter(|d| d.fractions > 1).map(|d| (d.extents[1], d.mass)).collect();
            let flow = wm("mass_flow_section");
            let pe = wm("power_eccentric_section");
            let w_p80 = percentile_size(&sieves, &passing(&w_items, &sieves), 80.0);
            let first_cycle = ((win.start_s - c.release_time) / cycle).round() as usize;
            let (w_loaded, w_share) = st.force_map.loaded_in_cycles(first_cycle, first_cycle + win.cycles, c.mantle_area);
            let s = SteadySummary {
                mass_flow_kg_s: both(flow),
                mass_flow_spheres_kg_s: both(flow * sphere_share(&inside)),
                power_fv_w: both(wm("power_fv_section")),
                power_radial_w: both(wm("power_radial_section")),
                power_draw_w: c.power_draw(wm("power_radial_section")),
                power_eccentric_w: both(pe),
                chamber_mass_kg: wm("chamber_mass"),
                mantle_pressure_pa: wm("mantle_pressure"),
                mantle_pressure_loaded_pa: w_loaded,
                mantle_loaded_area_percent: 100.0 * w_share,
                specific_energy_j_kg: (flow > 0.0).then(|| wm("power_fv_section") / flow),
                specific_energy_eccentric_j_kg: (flow > 0.0).then(|| pe / flow),
                product_clusters: inside.len(),
                p80_mm: w_p80.map(|x| x * 1e3),
                bond_power_w: w_p80.zip(f80).and_then(|(p, f)| c.bond_power(flow * c.scale, p, f)),
                p80_clusters_exact_mm: percentile_size(&sieves, &crate::psd::passing_above(&w_clusters, &sieves, cut), 80.0).map(|x| x * 1e3),
                window: win,
            };
            (Some(s), None)
        }
        Err(e) => (None, Some(e)),
    };
    let spin_rate = match c.nutation.spin_mode {
        super::HeadSpin::None => 0.0,
        super::HeadSpin::Ratio(k) => k * c.omega(),
        super::HeadSpin::Free { .. } => mean("head_spin_rate"),
    };
    let slip = |z: Option<f64>, rate: f64| {
        1e3 * match z {
            Some(z) => c.chamber.closed_side_slip(&c.nutation, 0.0, z, rate).unwrap_or(0.0).abs(),
            None => c.chamber.mean_closed_side_slip(&c.nutation, 0.0, rate),
        }
    };
    let zc = Some(c.chamber.css_height);
    let closed_side_slip = SlipSummary {
        head_spin_ratio: spin_rate / c.omega(),
        wobble_only_at_css_height_mm_s: slip(zc, 0.0),
        with_head_spin_at_css_height_mm_s: slip(zc, spin_rate),
        wobble_only_chamber_mean_mm_s: slip(None, 0.0),
        with_head_spin_chamber_mean_mm_s: slip(None, spin_rate),
    };
    let work_after = pf * duration;
    let (loaded_pressure, loaded_share) = st.force_map.loaded(c.mantle_area);
    write_force_map(c, out)?;
    let summary = CrusherSummary {
        css_mm: c.chamber.css * 1e3,
        throw_mm: c.chamber.throw * 1e3,
        css_height_mm: c.chamber.css_height * 1e3,
        exit_height_mm: c.chamber.exit_height * 1e3,
        mantle_tilt_deg: c.chamber.gamma.to_degrees(),
        concave_shift_mm: c.chamber.concave_shift * 1e3,
        mantle_shift_mm: c.chamber.mantle_shift * 1e3,
        eccentric_speed_hz: c.omega() / std::f64::consts::TAU,
        section_angle_deg: c.section_angle,
        scale_to_full_machine: c.scale,
        feed_rocks: feed_sizes.len(),
        feed_rocks_added: c.state.fed.len(),
        feed_checks: c.state.feed_checks,
        feed_checks_starved: c.state.feed_checks_starved,
        feed_mass_kg: both(c.total_feed_mass()),
        discharged_mass_kg: both(total),
        chamber_mass_kg: c.chamber_mass(scene),
        escaped_spheres: st.escaped_spheres,
        escaped_mass_kg: st.escaped_mass,
        mass_balance_error_kg: c.total_feed_mass() - total - c.chamber_mass(scene) - st.escaped_mass,
        product_clusters: product.len(),
        liberated_mass_percent: if total > 0.0 { 100.0 * liberated / total } else { 0.0 },
        f80_mm: f80.map(|x| x * 1e3),
        p80_mm: p80.map(|x| x * 1e3),
        p50_mm: p50.map(|x| x * 1e3),
        p80_clusters_exact_mm: percentile_size(&sieves, &clusters_exact, 80.0).map(|x| x * 1e3),
        p80_clusters_image_singulated_mm: percentile_size(&sieves, &clusters_sing, 80.0).map(|x| x * 1e3),
        p80_clusters_image_discharged_mm: percentile_size(&sieves, &clusters_disc, 80.0).map(|x| x * 1e3),
        p80_clusters_image_one_frame_per_cycle_mm: percentile_size(&sieves, &clusters_disc_cycle, 80.0).map(|x| x * 1e3),
        image_frame_interval_s: frame_s,
        image_coverage_per_cycle: cycle_coverage,
        reduction_ratio: f80.zip(p80).map(|(f, p)| f / p),
        fraction_spheres: (!c.replaced).then(|| c.resolution.clone()),
        mass_correction: c.mass_correction,
        solid_fraction_of_rocks: c.solid_fractions.iter().copied().filter(|x| x.is_finite()).collect(),
        mass_flow_mean_kg_s: both(flow_mean),
        mass_flow_mean_spheres_kg_s: both(flow_mean * sphere_share(&product)),
        mass_flow_peak_kg_s: both(flow_peak),
        power_fv_mean_w: both(pf),
        power_fv_peak_w: both(peak_window_mean(&series("power_fv_section"), cycle)),
        power_radial_mean_w: both(pr),
        power_radial_peak_w: both(peak_window_mean(&series("power_radial_section"), cycle)),
        power_eccentric_mean_w: both(mean("power_eccentric_section")),
        power_fv_rms_w: both(rms("power_fv_section")),
        power_radial_rms_w: both(rms("power_radial_section")),
        torque_radial_rms_nm: both(rms("power_radial_section") / c.omega().abs()),
        power_draw_w: c.power_draw(pr),
        head_spin_mean_rpm: spin_rate * 60.0 / std::f64::consts::TAU,
        specific_energy_j_kg: (total > 0.0).then(|| work_after / total),
        specific_energy_power_over_flow_j_kg: (flow_mean > 0.0).then(|| pf / flow_mean),
        specific_energy_radial_j_kg: (total > 0.0).then(|| pr * duration / total),
        mantle_pressure_mean_pa: mean("mantle_pressure"),
        mantle_pressure_peak_pa: pressures.iter().map(|p| p.1).fold(0.0, f64::max),
        mantle_pressure_loaded_pa: loaded_pressure,
        mantle_loaded_area_percent: 100.0 * loaded_share,
        bond_failures: st.failures_by_height.iter().sum(),
        head_spin_final_rate_rad_s: st.spin.rate,
        closed_side_slip,
        bond_power_w: p80.zip(f80).and_then(|(p, f)| c.bond_power(flow_mean * c.scale, p, f)),
        steady,
        not_steady,
        released_at_s: c.release_time,
        collisions: scene.collisions.total(),
    };

    // Plots.
    let all = |name: &str| -> Vec<(f64, f64)> { rows.iter().map(|r| (r[0], r[col(name)] * c.scale)).collect() };
    line_plot(
        &out.join("power.png"),
        &Axes { title: "Mantle power (full machine)", x_label: "time [s]", y_label: "power [W]", log_x: false },
        &[
            Series { label: "Σ F·v", points: all("power_fv_section") },
            Series { label: "radial torque × ω", points: all("power_radial_section") },
            Series { label: "eccentric −ω T_z", points: all("power_eccentric_section") },
        ],
    )?;
    line_plot(
        &out.join("mass_flow.png"),
        &Axes { title: "Discharge (full machine)", x_label: "time [s]", y_label: "mass flow [kg/s]", log_x: false },
        &[Series { label: "mass flow", points: all("mass_flow_section") }],
    )?;
    let mm = |v: &[f64]| -> Vec<(f64, f64)> { sieves.iter().zip(v).map(|(s, p)| (s * 1e3, *p)).collect() };
    line_plot(
        &out.join("psd.png"),
        &Axes { title: "Size distributions (exact from clusters, and from images)", x_label: "sieve size [mm]", y_label: "cumulative passing [%]", log_x: true },
        &[
            Series { label: "product (liberated spheres as fines)", points: mm(&pass) },
            Series { label: "feed", points: mm(&feed_pass) },
            Series { label: "surviving clusters, exact", points: mm(&clusters_exact) },
            Series { label: "surviving clusters, image singulated", points: mm(&clusters_sing) },
            Series { label: "surviving clusters, image as discharged", points: mm(&clusters_disc) },
        ],
    )?;
    let sp = &scene.collisions;
    let centre = |k: usize| {
        let (a, b) = sp.edges(k);
        (a * b).sqrt()
    };
    let used: Vec<usize> = (0..sp.particle_count.len()).filter(|&k| sp.particle_count[k] + sp.wall_count[k] > 0).collect();
    let pick = |v: &[u64]| -> Vec<(f64, f64)> { used.iter().map(|&k| (centre(k), v[k] as f64)).collect() };
    line_plot(
        &out.join("energy_spectrum.png"),
        &Axes { title: "Collision energy spectrum (impact energy ½ m* vn²)", x_label: "impact energy [J]", y_label: "collisions per bin (10 per decade)", log_x: true },
        &[Series { label: "particle–particle", points: pick(&sp.particle_count) }, Series { label: "particle–wall", points: pick(&sp.wall_count) }],
    )?;
    Ok(summary)
}

/// mantle_force_map.csv and the polar maps (seed 001 fig. 10) of the mean inward radial force,
/// the mean normal pressure and the radial force's torque per cell, full machine (the
/// section's time means × scale: each azimuth from the closed side is inside the section
/// 1/scale of the time). The torque is the one the drive works against (−sign ω × T_z), so
/// its sum over the cells × |ω| is the mean radial-force crushing power (eq. 4).
fn write_force_map(c: &Crusher, out: &Path) -> Result<()> {
    use super::force_map::AZIMUTH_BINS;
    let (g, m) = (&c.force_grid, &c.state.force_map);
    let t = m.time().max(1e-300);
    let n = g.cells();
    let per_cell = |v: &[f64], k: usize| if v.len() == n { v[k] / t * c.scale } else { 0.0 };
    let resisting = -c.omega().signum();
    let mut radial_stress = vec![0.0; n];
    let mut pressure = vec![0.0; n];
    let mut torque = vec![0.0; n];
    let mut w = csv::Writer::from_path(out.join("mantle_force_map.csv"))?;
    w.write_record([
        "z_low_mm",
        "z_high_mm",
        "r_low_mm",
        "r_high_mm",
        "azimuth_from_closed_side_deg",
        "cell_area_mm2",
        "radial_force_n",
        "normal_force_n",
        "radial_stress_pa",
        "pressure_pa",
        "radial_torque_nm",
    ])?;
    for k in 0..n {
        let (row, a) = (k / AZIMUTH_BINS, k % AZIMUTH_BINS);
        let area = g.cell_area[row];
        let (fr, fnorm) = (per_cell(&m.radial, k), per_cell(&m.normal, k));
        radial_stress[k] = fr / area;
        pressure[k] = fnorm / area;
        torque[k] = resisting * per_cell(&m.torque, k);
        let z = g.z0 + row as f64 * g.height_bin;
        let (r0, r1) = g.radius_edges[row];
        w.write_record([
            format!("{:.2}", z * 1e3),
            format!("{:.2}", (z + g.height_bin) * 1e3),
            format!("{:.3}", r0 * 1e3),
            format!("{:.3}", r1 * 1e3),
            format!("{:.1}", (a as f64 + 0.5) * 360.0 / AZIMUTH_BINS as f64),
            format!("{:.4}", area * 1e6),
            fr.to_string(),
            fnorm.to_string(),
            radial_stress[k].to_string(),
            pressure[k].to_string(),
            torque[k].to_string(),
        ])?;
    }
    w.flush()?;
    let note = format!("mean over {:.3} s after the release, full machine", m.time());
    crate::output::plot::polar_map(&out.join("mantle_radial_force_polar.png"), "Radial stress on the mantle (eccentric frame)", &note, "Pa", &g.radius_edges, AZIMUTH_BINS, &radial_stress)?;
    crate::output::plot::polar_map(&out.join("mantle_pressure_polar.png"), "Pressure on the mantle (eccentric frame)", &note, "Pa", &g.radius_edges, AZIMUTH_BINS, &pressure)?;
    let torque_note = format!("{note}; sum {:.4e} N·m", torque.iter().sum::<f64>());
    crate::output::plot::polar_map(&out.join("mantle_radial_torque_polar.png"), "Torque of the radial forces per cell (eccentric frame)", &torque_note, "N·m", &g.radius_edges, AZIMUTH_BINS, &torque)?;
    Ok(())
}
