//! The crushing chamber: mantle and concave profiles, the mantle tilt γ that gives the
//! configured throw, and the concave height that gives the configured CSS (as an operator
//! sets a cone crusher by raising or lowering the top shell). Gaps are horizontal distances
//! between the liners at a height and azimuth, computed exactly on the tilted mantle.

use super::liner::Profile;
use super::nutation::{HeadSpin, Nutation};
use crate::math::{Mat3, Vec3};

/// What is moved to set the CSS.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Setting {
    /// The concave (a cone crusher's top shell), as an operator turns the bowl.
    #[default]
    Concave,
    /// The main shaft (a gyratory's hydraulic shaft position): the mantle slides up its axis.
    Shaft,
}

#[derive(Clone, Debug)]
pub struct Chamber {
    pub mantle: Profile,
    /// Concave profile after the CSS adjustment.
    pub concave: Profile,
    /// How far the concave was raised to reach the CSS, m (0 when the shaft is set).
    pub concave_shift: f64,
    /// How far the main shaft (the mantle, about the fixed pivot) was raised to reach the
    /// CSS, m (0 when the concave is set).
    pub mantle_shift: f64,
    pub pivot: Vec3,
    /// Mantle tilt, rad.
    pub gamma: f64,
    pub css_height: f64,
    pub exit_height: f64,
    pub css: f64,
    pub throw: f64,
}

/// A setting the profiles cannot realise, with the key to blame.
#[derive(Debug)]
pub struct ChamberError {
    pub key: &'static str,
    pub message: String,
}

fn fail<T>(key: &'static str, message: String) -> Result<T, ChamberError> {
    Err(ChamberError { key, message })
}

/// Horizontal distance from the crusher axis to the surface of a mantle posed by (R, c) at
/// azimuth θ and height z (bisection on the exact body-frame test), None if there is no mantle
/// there.
pub fn mantle_radius_world(mantle: &Profile, r: &Mat3, c: &Vec3, theta: f64, z: f64) -> Option<f64> {
    let (s, co) = theta.sin_cos();
    let rt = r.transpose();
    let inside = |rho: f64| {
        let b = rt * (Vec3::new(rho * co, rho * s, z) - c);
        let rb = (b.x * b.x + b.y * b.y).sqrt();
        match mantle.radius_at(b.z) {
            Some(rm) => rb < rm,
            None => false,
        }
    };
    if !inside(0.0) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, 2.0 * mantle.max_radius() + 1.0);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if inside(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

impl Chamber {
    /// Mantle-to-concave horizontal gap at azimuth θ and height z for a mantle pose.
    pub fn gap_for_pose(&self, r: &Mat3, c: &Vec3, theta: f64, z: f64) -> Option<f64> {
        let rc = self.concave.radius_at(z)?;
        Some(rc - mantle_radius_world(&self.mantle, r, c, theta, z)?)
    }

    /// Gap at azimuth θ and height z at time t of a nutation.
    pub fn gap(&self, nutation: &Nutation, t: f64, theta: f64, z: f64) -> Option<f64> {
        let (r, c) = crate::walls::RigidMotion::pose(nutation, t);
        self.gap_for_pose(&r, &c, theta, z)
    }

    /// (closed-side, open-side) gaps at height z for tilt γ.
    fn extreme_gaps(mantle: &Profile, concave: &Profile, pivot: Vec3, gamma: f64, z: f64) -> Option<(f64, f64)> {
        let n = Nutation::new(pivot, gamma, 1.0, 0.0, HeadSpin::None);
        let (r, c) = n.pose_with_spin(0.0, 0.0);
        let closed = n.closed_side_azimuth(0.0);
        let rc = concave.radius_at(z)?;
        let g_closed = rc - mantle_radius_world(mantle, &r, &c, closed, z)?;
        let g_open = rc - mantle_radius_world(mantle, &r, &c, closed + std::f64::consts::PI, z)?;
        Some((g_closed, g_open))
    }

    /// Solves γ from the throw and the concave height from the CSS, then checks the chamber.
    pub fn new(mantle: Profile, concave: Profile, pivot_height: f64, css: f64, throw: f64, css_height: Option<f64>, exit_height: Option<f64>) -> Result<Chamber, ChamberError> {
        Self::with_setting(mantle, concave, pivot_height, css, throw, css_height, exit_height, Setting::Concave)
    }

    /// [`Chamber::new`] with the CSS set either by the concave's height (a cone crusher's top
    /// shell) or by the main shaft's (a gyratory's hydraulic shaft position, seed 001 §4.3):
    /// the mantle slides up its axis through the fixed pivot, the concave, the exit and the
    /// CSS height stay where they are. With the shaft, γ is solved again on the raised mantle
    /// (its radius and slope at the CSS height change the throw a little).
    #[allow(clippy::too_many_arguments)]
    pub fn with_setting(
        mantle: Profile,
        concave: Profile,
        pivot_height: f64,
        css: f64,
        throw: f64,
        css_height: Option<f64>,
        exit_height: Option<f64>,
        setting: Setting,
    ) -> Result<Chamber, ChamberError> {
        if !(css > 0.0 && css.is_finite()) {
            return fail("crusher.css", format!("must be positive (got {} mm)", css * 1e3));
        }
        if !(throw > 0.0 && throw.is_finite()) {
            return fail("crusher.throw", format!("must be positive (got {} mm)", throw * 1e3));
        }
        if setting == Setting::Concave {
            return Self::set_by_concave(mantle, concave, pivot_height, css, throw, css_height, exit_height, true);
        }
        // For each raise Δ of the mantle (the pivot fixed): γ for the throw on the raised
        // mantle, then its closed-side gap; Δ is bracketed nearest to zero and bisected.
        let pivot = Vec3::new(0.0, 0.0, pivot_height);
        let (_, zc) = Self::exit_and_css_heights(&concave, exit_height, css_height);
        let closed_of = |raise: f64| {
            let moved = mantle.shifted(raise);
            let gamma = Self::solve_gamma(&moved, &concave, pivot, zc, throw).ok()?;
            Self::extreme_gaps(&moved, &concave, pivot, gamma, zc).map(|g| g.0)
        };
        let (m0, m1) = mantle.z_range();
        let raise = Self::shift_for(&closed_of, m1 - m0, css, zc, "raising or lowering the main shaft")?;
        // The chamber on the raised mantle: the concave's solver then finds no shift to make.
        let c = Self::set_by_concave(mantle.shifted(raise), concave, pivot_height, css, throw, css_height, exit_height, false)?;
        Ok(Chamber { mantle_shift: raise, ..c })
    }

    /// The shift (of the concave, or the shaft's raise) nearest to zero at which the
    /// closed-side gap `closed_of(shift)` is the CSS: bracketed over ±span/2, then bisected.
    fn shift_for(closed_of: &dyn Fn(f64) -> Option<f64>, span: f64, css: f64, zc: f64, how: &str) -> Result<f64, ChamberError> {
        let samples: Vec<(f64, f64)> = (-200..=200)
            .filter_map(|k| {
                let s = span * k as f64 / 400.0;
                closed_of(s).map(|g| (s, g))
            })
            .collect();
        // The bracket nearest to zero shift where the closed gap crosses the CSS.
        let bracket = samples.windows(2).filter(|w| (w[0].1 - css) * (w[1].1 - css) <= 0.0).min_by(|a, b| a[0].0.abs().total_cmp(&b[0].0.abs()));
        let Some(w) = bracket else {
            return fail("crusher.css", format!("{:.3} mm cannot be set by {how} with these profiles at css_height {:.2} mm", css * 1e3, zc * 1e3));
        };
        let (mut s_lo, mut s_hi) = (w[0].0, w[1].0);
        let f_lo = closed_of(s_lo).unwrap() - css;
        for _ in 0..60 {
            let s = 0.5 * (s_lo + s_hi);
            let f = closed_of(s).map_or(f64::NAN, |g| g - css);
            if f * f_lo > 0.0 {
                s_lo = s;
            } else {
                s_hi = s;
            }
        }
        Ok(0.5 * (s_lo + s_hi))
    }

    /// The exit (default: the concave's lowest point) and the height where CSS and throw are
    /// measured (default: the exit).
    fn exit_and_css_heights(concave: &Profile, exit_height: Option<f64>, css_height: Option<f64>) -> (f64, f64) {
        let exit = exit_height.unwrap_or(concave.z_range().0);
        (exit, css_height.unwrap_or(exit))
    }

    /// γ at which the throw (open minus closed gap at height zc) is the given one.
    fn solve_gamma(mantle: &Profile, concave: &Profile, pivot: Vec3, zc: f64, throw: f64) -> Result<f64, ChamberError> {
        let throw_of = |g: f64| Self::extreme_gaps(mantle, concave, pivot, g, zc).map(|(a, b)| b - a);
        let (mut g_lo, mut g_hi) = (0.0, 1e-4);
        loop {
            match throw_of(g_hi) {
                Some(t) if t >= throw => break,
                Some(_) if g_hi < 0.3 => {
                    g_lo = g_hi;
                    g_hi *= 1.5;
                }
                _ => return fail("crusher.throw", format!("{:.3} mm cannot be reached by tilting the mantle about the pivot", throw * 1e3)),
            }
        }
        for _ in 0..60 {
            let g = 0.5 * (g_lo + g_hi);
            if throw_of(g).is_some_and(|t| t < throw) {
                g_lo = g;
            } else {
                g_hi = g;
            }
        }
        Ok(0.5 * (g_lo + g_hi))
    }

    /// γ from the throw, the concave's height from the CSS when `solve_shift` (else the
    /// concave stays: the shaft's raise set the CSS already), and the chamber's checks.
    #[allow(clippy::too_many_arguments)]
    fn set_by_concave(
        mantle: Profile,
        concave: Profile,
        pivot_height: f64,
        css: f64,
        throw: f64,
        css_height: Option<f64>,
        exit_height: Option<f64>,
        solve_shift: bool,
    ) -> Result<Chamber, ChamberError> {
        // The profiles as given must not cross where both exist.
        let (m0, m1) = mantle.z_range();
        let (c0, c1) = concave.z_range();
        let (lo, hi) = (m0.max(c0), m1.min(c1));
        if hi <= lo {
            return fail("crusher.concave_profile", format!("mantle (z {m0}..{m1} m) and concave (z {c0}..{c1} m) share no height"));
        }
        for k in 0..=200 {
            let z = (lo + (hi - lo) * k as f64 / 200.0).clamp(lo, hi);
            let (rm, rc) = (mantle.radius_at(z).unwrap(), concave.radius_at(z).unwrap());
            if rc <= rm {
                return fail("crusher.concave_profile", format!("the mantle and concave profiles cross at z = {:.2} mm (mantle r = {:.2} mm, concave r = {:.2} mm)", z * 1e3, rm * 1e3, rc * 1e3));
            }
        }
        let (exit, zc) = Self::exit_and_css_heights(&concave, exit_height, css_height);
        if exit < lo || exit > hi {
            return fail("crusher.exit_height", format!("must lie where both liners exist, {:.2}..{:.2} mm (got {:.2} mm)", lo * 1e3, hi * 1e3, exit * 1e3));
        }
        if zc < lo || zc > hi {
            return fail("crusher.css_height", format!("must lie where both liners exist, {:.2}..{:.2} mm (got {:.2} mm)", lo * 1e3, hi * 1e3, zc * 1e3));
        }
        if pivot_height <= m1 {
            return fail("crusher.pivot_height", format!("must be above the mantle top ({:.2} mm), got {:.2} mm", m1 * 1e3, pivot_height * 1e3));
        }
        let pivot = Vec3::new(0.0, 0.0, pivot_height);
        // γ: the throw grows monotonically with the tilt.
        let gamma = Self::solve_gamma(&mantle, &concave, pivot, zc, throw)?;
        // Concave height: raising it narrows the gap where the concave widens upwards.
        let closed_of = |shift: f64| Self::extreme_gaps(&mantle, &concave.shifted(shift), pivot, gamma, zc).map(|g| g.0);
        if let Some(g) = closed_of(0.0)
            && g <= 0.0
        {
            return fail(
                "crusher.throw",
                format!(
                    "a throw of {:.3} mm closes the gap at css_height {:.2} mm (closed-side gap {:.3} mm with the profiles as given); reduce the throw or widen the profiles",
                    throw * 1e3,
                    zc * 1e3,
                    g * 1e3
                ),
            );
        }
        let shift = if solve_shift { Self::shift_for(&closed_of, (c1 - c0).max(m1 - m0), css, zc, "moving the concave up or down")? } else { 0.0 };
        let chamber = Chamber { mantle, concave: concave.shifted(shift), concave_shift: shift, mantle_shift: 0.0, pivot, gamma, css_height: zc, exit_height: exit, css, throw };
        // Over a cycle the gap must stay open over the whole chamber height.
        let n = Nutation::new(pivot, gamma, 1.0, 0.0, HeadSpin::None);
        let (r, c) = n.pose_with_spin(0.0, 0.0);
        let closed = n.closed_side_azimuth(0.0);
        let (lo, hi) = chamber.shared_heights();
        for k in 0..=100 {
            let z = lo + (hi - lo) * k as f64 / 100.0;
            if let Some(g) = chamber.gap_for_pose(&r, &c, closed, z)
                && g <= 0.0
            {
                return fail(
                    "crusher.throw",
                    format!("with a throw of {:.3} mm the mantle closes the gap at z = {:.2} mm (gap {:.3} mm); reduce the throw or widen the profiles", throw * 1e3, z * 1e3, g * 1e3),
                );
            }
        }
        Ok(chamber)
    }

    /// Whether a sphere has left the machine other than through the exit: above the exit,
    /// beyond the concave's surface at its height by more than its diameter (squeezed through
    /// the liner, which as a triangle mesh holds it from one side only while the overlap is
    /// below its radius), or outside a section of `section_angle_deg` by as much. Such a sphere
    /// never passed the CSS, so it is no product; flying on, it would also stretch the
    /// neighbour grid and force a list rebuild every few steps.
    pub fn escaped(&self, pos: &Vec3, radius: f64, section_angle_deg: f64) -> bool {
        if !(pos.z > self.exit_height) {
            return false;
        }
        let rho = pos.x.hypot(pos.y);
        if self.concave.radius_at(pos.z).is_some_and(|r| rho > r + 2.0 * radius) {
            return true;
        }
        let half = 0.5 * section_angle_deg.to_radians();
        section_angle_deg < 360.0 && (pos.y.atan2(pos.x).abs() - half) * rho > 2.0 * radius
    }

    /// Heights where both liners exist (after the CSS adjustment).
    pub fn shared_heights(&self) -> (f64, f64) {
        let (m0, m1) = self.mantle.z_range();
        let (c0, c1) = self.concave.z_range();
        (m0.max(c0), m1.min(c1))
    }

    /// The largest gap at height z over a cycle (open side).
    pub fn open_gap(&self, z: f64) -> Option<f64> {
        Self::extreme_gaps(&self.mantle, &self.concave, self.pivot, self.gamma, z).map(|g| g.1)
    }

    /// Sideways (azimuthal) speed of the mantle surface at the closed side at height z and
    /// time t, m/s, for a head-spin rate `spin_rate` (rad/s about the mantle axis): the
    /// component along ê_θ of `ω_vec × (x − P)` (nutation.rs), x the surface point at the
    /// closed-side azimuth. The concave is fixed, so this is the slip a rock gripped at the
    /// closed side feels. Without spin it is ≈ e·ω (e the eccentricity at z): the closed side
    /// sweeps round and drags the bed sideways, the false horizontal force of seed 004 §2.2.
    /// None where the mantle does not reach height z.
    pub fn closed_side_slip(&self, n: &Nutation, t: f64, z: f64, spin_rate: f64) -> Option<f64> {
        let (r, c) = n.pose_with_spin(t, 0.0);
        let th = n.closed_side_azimuth(t);
        let rho = mantle_radius_world(&self.mantle, &r, &c, th, z)?;
        let (s, co) = th.sin_cos();
        let x = Vec3::new(rho * co, rho * s, z);
        let m = n.axis(t);
        let w = (Vec3::z() - m) * n.omega + m * spin_rate;
        Some(w.cross(&(x - self.pivot)).dot(&Vec3::new(-s, co, 0.0)))
    }

    /// Seed 004 §2.2's counter-rotation as a ratio φ̇/ω: the head-spin rate at which the
    /// mantle rolls on the bed without sideways slip at the closed side at `css_height` (the
    /// planetary-gear picture of a freely turning mantle with rocks as teeth). The slip is
    /// linear in the spin rate, so the ratio is −slip(0) / (∂slip/∂φ̇ · ω). Negative: the
    /// mantle turns against the eccentric.
    pub fn rolling_ratio(&self) -> Result<f64, ChamberError> {
        let n = Nutation::new(self.pivot, self.gamma, 1.0, 0.0, HeadSpin::None);
        let (Some(s0), Some(s1)) = (self.closed_side_slip(&n, 0.0, self.css_height, 0.0), self.closed_side_slip(&n, 0.0, self.css_height, 1.0)) else {
            return fail("crusher.head_spin", format!("the mantle does not reach css_height {:.2} mm, where the rolling ratio is defined", self.css_height * 1e3));
        };
        Ok(-s0 / (s1 - s0))
    }

    /// Mean |closed-side slip| over the chamber's height (exit to the top of the shared
    /// liners, 41 heights) at time t for a spin rate, m/s.
    pub fn mean_closed_side_slip(&self, n: &Nutation, t: f64, spin_rate: f64) -> f64 {
        let (lo, hi) = self.shared_heights();
        let lo = lo.max(self.exit_height);
        let v: Vec<f64> = (0..=40).filter_map(|k| self.closed_side_slip(n, t, lo + (hi - lo) * k as f64 / 40.0, spin_rate)).map(f64::abs).collect();
        if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 }
    }
}
