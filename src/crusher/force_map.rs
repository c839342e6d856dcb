//! The particles' force on the mantle mapped in the eccentric's frame (seed 001 §3.3, fig. 10):
//! azimuth ε measured from the closed side, height z along the mantle. Sampled at the discharge
//! interval and time-averaged, so a section crusher fills the whole turn: as the closed side
//! sweeps round, every ε passes through the section, each for 1/scale of the time (the map's
//! full-machine figures are the section's × scale). The map gives the mantle pressure over the
//! loaded area (cells touched by a contact at a sample) besides the mean over the whole
//! mantle, and a polar PNG: a top view of the mantle, ε round the centre with the closed side
//! to the right, radius the mantle's r(z).

use super::liner::Profile;
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// Cells of 2° by 2 mm: about a fraction sphere's size on the B90 mantle (1.6 mm of arc at
/// r = 45 mm), so "loaded" means touched by a contact, not smeared over a wide panel. A
/// mantle taller than 0.2 m gets 100 rows instead (a gyratory's 4 m: 40 mm rows, still below
/// its smallest particles), so the map stays a few ten thousand cells.
pub const AZIMUTH_BINS: usize = 180;
pub const HEIGHT_BIN: f64 = 2e-3;
pub const MAX_ROWS: usize = 100;

/// Geometry of the map (not checkpointed: rebuilt from the chamber).
#[derive(Clone, Debug)]
pub struct ForceMapGrid {
    pub z0: f64,
    pub heights: usize,
    /// Height of a row, m.
    pub height_bin: f64,
    /// Area of one cell of each height row (the frustum band's lateral area / AZIMUTH_BINS), m².
    pub cell_area: Vec<f64>,
    /// Mantle radius at each row's lower and upper edge, m.
    pub radius_edges: Vec<(f64, f64)>,
}

/// Accumulated sums (checkpointed with the crusher state).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ForceMapSums {
    /// Σ inward radial force × sample interval per cell (row-major: height, then azimuth), N·s.
    pub radial: Vec<f64>,
    /// Σ normal-force magnitude × sample interval per cell, N·s.
    pub normal: Vec<f64>,
    /// Σ vertical torque of the radial force about the crusher axis, ((A − O) × F_r)·ẑ of the
    /// force on the mantle (seed 001 eq. 3), × sample interval per cell, N·m·s. Empty in a
    /// checkpoint written before it existed.
    #[serde(default)]
    pub torque: Vec<f64>,
    /// The loaded-area sums of each eccentric cycle after the release, so a steady window's
    /// cycles can be read alone (the whole run is their sum).
    #[serde(default)]
    pub per_cycle: Vec<LoadedSums>,
}

/// One cycle's loaded-area sums.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct LoadedSums {
    /// Σ (Σ|F_n| / loaded area) × interval over the samples with contacts, Pa·s.
    pub pressure_time: f64,
    /// Σ loaded area × interval, m²·s.
    pub area_time: f64,
    /// Σ interval over the samples with contacts, s.
    pub loaded_time: f64,
    /// Σ interval over all samples, s.
    pub time: f64,
}

impl LoadedSums {
    /// Mean pressure over the loaded cells while loaded, Pa; and the loaded share of
    /// `section_area`, time-averaged.
    fn loaded(&self, section_area: f64) -> (f64, f64) {
        let pressure = if self.loaded_time > 0.0 { self.pressure_time / self.loaded_time } else { 0.0 };
        let share = if self.time > 0.0 && section_area > 0.0 { self.area_time / self.time / section_area } else { 0.0 };
        (pressure, share)
    }
}

impl ForceMapGrid {
    /// Rows from `z_low` up to the mantle's top, 2 mm each.
    pub fn new(mantle: &Profile, z_low: f64) -> ForceMapGrid {
        let (_, top) = mantle.z_range();
        let z0 = z_low.max(mantle.z_range().0);
        let bin = HEIGHT_BIN.max((top - z0) / MAX_ROWS as f64);
        let heights = (((top - z0) / bin).ceil() as usize).max(1);
        let r = |z: f64| mantle.radius_at(z.min(top)).unwrap_or(0.0);
        let radius_edges: Vec<(f64, f64)> = (0..heights).map(|h| (r(z0 + h as f64 * bin), r(z0 + (h + 1) as f64 * bin))).collect();
        let cell_area = (0..heights)
            .map(|h| {
                let (za, zb) = (z0 + h as f64 * bin, (z0 + (h + 1) as f64 * bin).min(top));
                // Lateral area of the profile between za and zb, summed over its vertices.
                let mut zs = vec![za];
                zs.extend(mantle.points.iter().map(|p| p.1).filter(|&z| z > za && z < zb));
                zs.push(zb);
                let band: f64 = zs.windows(2).map(|w| std::f64::consts::PI * (r(w[0]) + r(w[1])) * ((r(w[1]) - r(w[0])).powi(2) + (w[1] - w[0]).powi(2)).sqrt()).sum();
                band / AZIMUTH_BINS as f64
            })
            .collect();
        ForceMapGrid { z0, heights, height_bin: bin, cell_area, radius_edges }
    }

    pub fn cells(&self) -> usize {
        self.heights * AZIMUTH_BINS
    }

    /// The cell of a point at azimuth ε from the closed side (rad) and height z, if on the map.
    pub fn cell(&self, eps: f64, z: f64) -> Option<usize> {
        let h = ((z - self.z0) / self.height_bin).floor();
        if !(h >= 0.0 && (h as usize) < self.heights) {
            return None;
        }
        let a = (eps.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU * AZIMUTH_BINS as f64) as usize;
        Some(h as usize * AZIMUTH_BINS + a.min(AZIMUTH_BINS - 1))
    }
}

/// Azimuth from the closed side (rad, wrapped to [0, 2π)) and the inward radial force of a
/// contact at `a` with force `f` on the mantle, whose axis passes through `pivot` along `axis`
/// (the radial direction as for the crushing torque, seed 001 eq. 2–3: horizontal, from the
/// mantle axis at the point's height).
pub fn azimuth_and_radial(a: &Vec3, f: &Vec3, pivot: &Vec3, axis: &Vec3, closed_side: f64) -> (f64, f64) {
    let inward = crate::walls::Eccentric { pivot: *pivot }.radial_direction(axis, a).map_or(0.0, |er| -f.dot(&er));
    ((a.y - pivot.y).atan2(a.x - pivot.x) - closed_side, inward)
}

impl ForceMapSums {
    pub fn new(grid: &ForceMapGrid) -> ForceMapSums {
        ForceMapSums { radial: vec![0.0; grid.cells()], normal: vec![0.0; grid.cells()], torque: vec![0.0; grid.cells()], ..Default::default() }
    }

    /// Adds one sample: contacts (point, force on the mantle, normal force) held for
    /// `interval` seconds, in eccentric cycle `cycle` after the release.
    #[allow(clippy::too_many_arguments)]
    pub fn sample(&mut self, grid: &ForceMapGrid, contacts: &[(Vec3, Vec3, f64)], pivot: &Vec3, axis: &Vec3, closed_side: f64, interval: f64, cycle: usize) {
        if self.radial.len() != grid.cells() {
            *self = ForceMapSums::new(grid);
        }
        if self.torque.len() != grid.cells() {
            self.torque = vec![0.0; grid.cells()];
        }
        if self.per_cycle.len() <= cycle {
            self.per_cycle.resize(cycle + 1, LoadedSums::default());
        }
        self.per_cycle[cycle].time += interval;
        let mut touched: Vec<usize> = Vec::with_capacity(contacts.len());
        let mut total = 0.0;
        for (a, f, fn_) in contacts {
            let (eps, inward) = azimuth_and_radial(a, f, pivot, axis, closed_side);
            let Some(c) = grid.cell(eps, a.z) else { continue };
            self.radial[c] += inward * interval;
            self.torque[c] += crate::walls::Eccentric { pivot: *pivot }.radial_torque(axis, a, f) * interval;
            self.normal[c] += fn_ * interval;
            total += fn_;
            touched.push(c);
        }
        touched.sort_unstable();
        touched.dedup();
        let area: f64 = touched.iter().map(|&c| grid.cell_area[c / AZIMUTH_BINS]).sum();
        if area > 0.0 {
            let sums = &mut self.per_cycle[cycle];
            sums.pressure_time += total / area * interval;
            sums.area_time += area * interval;
            sums.loaded_time += interval;
        }
    }

    /// Sampled time after the release, s.
    pub fn time(&self) -> f64 {
        self.per_cycle.iter().map(|c| c.time).sum()
    }

    /// Mean pressure over the loaded cells while loaded (time-weighted over the samples with
    /// contacts), Pa; and the loaded share of the section's mantle area, time-averaged.
    pub fn loaded(&self, section_area: f64) -> (f64, f64) {
        self.loaded_in_cycles(0, self.per_cycle.len(), section_area)
    }

    /// [`ForceMapSums::loaded`] over the cycles `first..last` after the release only.
    pub fn loaded_in_cycles(&self, first: usize, last: usize, section_area: f64) -> (f64, f64) {
        let c = &self.per_cycle[first.min(self.per_cycle.len())..last.min(self.per_cycle.len())];
        let sum = |part: fn(&LoadedSums) -> f64| c.iter().map(part).sum::<f64>();
        LoadedSums { pressure_time: sum(|x| x.pressure_time), area_time: sum(|x| x.area_time), loaded_time: sum(|x| x.loaded_time), time: sum(|x| x.time) }.loaded(section_area)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cone() -> Profile {
        // A frustum r = 45 → 25 mm over z = 0 → 40 mm, then a flat-ish cap to the axis.
        Profile::new(vec![(0.045, 0.0), (0.025, 0.04), (0.0, 0.05)]).unwrap()
    }

    #[test]
    fn cells_tile_the_mantle_surface() {
        let p = cone();
        let g = ForceMapGrid::new(&p, 0.0);
        let lateral = |r0: f64, r1: f64, dz: f64| std::f64::consts::PI * (r0 + r1) * ((r1 - r0).powi(2) + dz * dz).sqrt();
        let exact = lateral(0.045, 0.025, 0.04) + lateral(0.025, 0.0, 0.01);
        let sum: f64 = g.cell_area.iter().sum::<f64>() * AZIMUTH_BINS as f64;
        assert_eq!(g.heights, 25);
        assert!((sum - exact).abs() < 1e-12 * exact, "{sum} vs {exact}");
    }

    #[test]
    fn a_contact_lands_in_its_cell_with_its_radial_force_and_pressure() {
        let p = cone();
        let g = ForceMapGrid::new(&p, 0.0);
        let mut m = ForceMapSums::new(&g);
        // Untilted mantle, pivot on the axis; closed side at azimuth 30°. A contact at
        // azimuth 75° (45° past the closed side), z = 5.5 mm, pushed inwards by 3 N and up by 4 N.
        let (pivot, axis) = (Vec3::new(0.0, 0.0, 0.16), Vec3::z());
        let th = 75f64.to_radians();
        let at = Vec3::new(0.04 * th.cos(), 0.04 * th.sin(), 0.0055);
        let f = Vec3::new(-3.0 * th.cos(), -3.0 * th.sin(), 4.0);
        m.sample(&g, &[(at, f, 2.5)], &pivot, &axis, 30f64.to_radians(), 1e-4, 0);
        m.sample(&g, &[], &pivot, &axis, 30f64.to_radians(), 1e-4, 2);
        let cell = 2 * AZIMUTH_BINS + 22; // row 2 (4–6 mm), 44–46°
        assert!((m.radial[cell] - 3.0e-4).abs() < 1e-15, "{}", m.radial[cell]);
        assert!((m.normal[cell] - 2.5e-4).abs() < 1e-15);
        assert_eq!(m.radial.iter().filter(|&&v| v != 0.0).count(), 1);
        let (pressure, share) = m.loaded(g.cell_area.iter().sum::<f64>() * AZIMUTH_BINS as f64);
        assert!((pressure - 2.5 / g.cell_area[2]).abs() < 1e-9 * pressure);
        // Loaded in one of two samples: the share halves, the pressure while loaded does not.
        assert!((share - 0.5 * g.cell_area[2] / (g.cell_area.iter().sum::<f64>() * AZIMUTH_BINS as f64)).abs() < 1e-12);
        // Per cycle: cycle 0 holds the loaded sample, cycle 2 the empty one, cycle 1 nothing.
        let whole = g.cell_area.iter().sum::<f64>() * AZIMUTH_BINS as f64;
        assert_eq!(m.loaded_in_cycles(0, 1, whole).0, pressure);
        assert_eq!(m.loaded_in_cycles(1, 3, whole), (0.0, 0.0));
        assert_eq!(m.loaded_in_cycles(0, 3, whole), m.loaded(whole));
        // Below the map: not counted, and no loaded area.
        let mut m2 = ForceMapSums::new(&g);
        m2.sample(&g, &[(Vec3::new(0.04, 0.0, -0.01), f, 2.5)], &pivot, &axis, 0.0, 1e-4, 0);
        assert_eq!(m2.loaded(1.0), (0.0, 0.0));
    }
}
