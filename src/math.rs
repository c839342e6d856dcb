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

/// (sin θ, cos θ), by a Taylor series for the tiny angles of one time step (error < θ⁵/120
/// below 0.01 rad) and by the library otherwise: keeps sin/cos out of the hot loops.
#[inline]
pub fn sin_cos_small(theta: f64) -> (f64, f64) {
    if theta.abs() < 1e-2 {
        let t2 = theta * theta;
        (theta * (1.0 - t2 / 6.0), 1.0 - 0.5 * t2 * (1.0 - t2 / 12.0))
    } else {
        theta.sin_cos()
    }
}

/// A column of 3-vectors stored as three arrays (x, y, z): the kernels that batch items into
/// lanes copy a run of them with three straight copies instead of a gather per item. Serialised
/// as a list of vectors, like `Vec<Vec3>`, so checkpoints do not depend on the layout.
#[derive(Clone, Default, PartialEq)]
pub struct Vec3Column {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

impl Vec3Column {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    #[inline]
    pub fn get(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }

    #[inline]
    pub fn set(&mut self, k: usize, v: Vec3) {
        (self.x[k], self.y[k], self.z[k]) = (v.x, v.y, v.z);
    }

    pub fn push(&mut self, v: Vec3) {
        self.x.push(v.x);
        self.y.push(v.y);
        self.z.push(v.z);
    }

    pub fn extend_from(&mut self, other: &Vec3Column) {
        self.x.extend_from_slice(&other.x);
        self.y.extend_from_slice(&other.y);
        self.z.extend_from_slice(&other.z);
    }

    /// Keeps entry k where `keep[k]`.
    pub fn retain_flagged(&mut self, keep: &[bool]) {
        for c in [&mut self.x, &mut self.y, &mut self.z] {
            crate::particles::retain_flagged(c, keep);
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = Vec3> + '_ {
        (0..self.len()).map(|k| self.get(k))
    }

    /// Mutable views of consecutive runs of `size` entries (the last may be shorter).
    pub fn chunks_mut(&mut self, size: usize) -> impl Iterator<Item = Vec3ColumnMut<'_>> {
        self.x.chunks_mut(size).zip(self.y.chunks_mut(size)).zip(self.z.chunks_mut(size)).map(|((x, y), z)| Vec3ColumnMut { x, y, z })
    }

    /// Mutable views of consecutive runs of `size` entries (the last may be shorter), for rayon.
    pub fn par_chunks_mut(&mut self, size: usize) -> impl rayon::iter::IndexedParallelIterator<Item = Vec3ColumnMut<'_>> {
        use rayon::prelude::*;
        self.x.par_chunks_mut(size).zip(self.y.par_chunks_mut(size)).zip(self.z.par_chunks_mut(size)).map(|((x, y), z)| Vec3ColumnMut { x, y, z })
    }
}

impl FromIterator<Vec3> for Vec3Column {
    fn from_iter<I: IntoIterator<Item = Vec3>>(iter: I) -> Self {
        let mut c = Vec3Column::default();
        for v in iter {
            c.push(v);
        }
        c
    }
}

impl std::fmt::Debug for Vec3Column {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl serde::Serialize for Vec3Column {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.iter())
    }
}

impl<'de> serde::Deserialize<'de> for Vec3Column {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Vec::<Vec3>::deserialize(d)?.into_iter().collect())
    }
}

/// A mutable run of a [`Vec3Column`].
pub struct Vec3ColumnMut<'a> {
    pub x: &'a mut [f64],
    pub y: &'a mut [f64],
    pub z: &'a mut [f64],
}

impl Vec3ColumnMut<'_> {
    #[inline]
    pub fn get(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }

    #[inline]
    pub fn set(&mut self, k: usize, v: Vec3) {
        (self.x[k], self.y[k], self.z[k]) = (v.x, v.y, v.z);
    }
}
