//! Rolling resistance, EDEM type C (constant directional torque; EDEM Theory Reference Guide;
//! DESIGN §4.1) as one couple: `τr = −μr Fn R* ω̂_rel` on body i and `+μr Fn R* ω̂_rel` on body
//! j, with the pair's effective rolling radius R* = Ri Rj / (Ri + Rj) (Ri against a wall), as
//! LIGGGHTS' rolling models use. EDEM's per-body Ri and Rj leave a net torque μr Fn (Rj − Ri)
//! on a pair of unequal spheres, which no force balances: angular momentum drifted.
//!
//! A constant torque chatters when ω_rel ≈ 0: we cap it so that it can at most stop the
//! relative rotation within one step (|τ| ≤ I_eff |ω_rel| / Δt), never reverse it.

use crate::math::Vec3;

/// Rolling-resistance torques (on i, on j).
#[inline]
pub fn rolling_torques(rolling_friction: f64, normal_force: f64, radius_i: f64, radius_j: f64, rel_omega: &Vec3, eff_inertia: f64, dt: f64) -> (Vec3, Vec3) {
    let w = rel_omega.norm();
    if rolling_friction <= 0.0 || w <= 0.0 || normal_force <= 0.0 {
        return (Vec3::zeros(), Vec3::zeros());
    }
    let dir = rel_omega / w;
    let cap = eff_inertia * w / dt;
    let r_eff = if radius_j.is_finite() { radius_i * radius_j / (radius_i + radius_j) } else { radius_i };
    let t = (rolling_friction * normal_force * r_eff).min(cap);
    // A wall takes its reaction through its own load (scene/forces.rs), not as a body here.
    (-dir * t, if radius_j.is_finite() { dir * t } else { Vec3::zeros() })
}
