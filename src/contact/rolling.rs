//! Rolling resistance, EDEM type C (constant directional torque; EDEM Theory Reference Guide;
//! DESIGN §4.1): `τr = −μr Fn Ri ω̂_rel` on body i, `+μr Fn Rj ω̂_rel` on body j.
//!
//! A constant torque chatters when ω_rel ≈ 0: we cap it so that it can at most stop the
//! relative rotation within one step (|τ| ≤ I_eff |ω_rel| / Δt), never reverse it.

use crate::math::Vec3;

/// Rolling-resistance torques (on i, on j).
#[inline]
pub fn rolling_torques(
    rolling_friction: f64,
    normal_force: f64,
    radius_i: f64,
    radius_j: f64,
    rel_omega: &Vec3,
    eff_inertia: f64,
    dt: f64,
) -> (Vec3, Vec3) {
    let w = rel_omega.norm();
    if rolling_friction <= 0.0 || w <= 0.0 || normal_force <= 0.0 {
        return (Vec3::zeros(), Vec3::zeros());
    }
    let dir = rel_omega / w;
    let cap = eff_inertia * w / dt;
    let ti = (rolling_friction * normal_force * radius_i).min(cap);
    let tj = if radius_j.is_finite() { (rolling_friction * normal_force * radius_j).min(cap) } else { 0.0 };
    (-dir * ti, dir * tj)
}
