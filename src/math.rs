//! Small vector helpers shared by the kernels.

pub type Vec3 = nalgebra::Vector3<f64>;
pub type Mat3 = nalgebra::Matrix3<f64>;
pub type Quat = nalgebra::UnitQuaternion<f64>;

/// Deterministic chunk size for parallel reductions: sums are formed per fixed chunk and then
/// added in chunk order, so a result does not depend on the number of threads.
pub const REDUCE_CHUNK: usize = 512;

#[inline]
pub fn vec3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

/// Unit vector of `v`, or zero when `v` is (numerically) zero.
#[inline]
pub fn unit_or_zero(v: &Vec3) -> Vec3 {
    let n = v.norm();
    if n > 1e-300 { v / n } else { Vec3::zeros() }
}
