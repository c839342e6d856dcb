//! Rigid walls: infinite planes and triangle meshes with prescribed kinematics. Walls use the
//! same contact laws as particle pairs (R → ∞, m → ∞); their forces, torques and work are
//! accumulated per wall for power and pressure measurements.

pub mod mesh_wall;
pub mod motion;

pub use mesh_wall::{MeshHit, MeshWall};
pub use motion::{Motion, RigidMotion};

use crate::geometry::TriMesh;
use crate::math::{Mat3, Vec3};

#[derive(Clone, Debug)]
pub enum WallShape {
    /// Half-space boundary: particles live on the side `normal` points to.
    Plane {
        point: Vec3,
        normal: Vec3,
    },
    Mesh(Box<MeshWall>),
}

/// Force, torque and power of one wall in one step, and its work since the start.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallLoad {
    /// Force exerted by the particles on the wall, N.
    pub force: Vec3,
    /// Torque exerted by the particles on the wall about its reference point c(t), N·m.
    pub torque: Vec3,
    /// Power delivered by the wall to the particles, Σ F·v_wall, W.
    pub power: f64,
    /// Number of contacts.
    pub contacts: usize,
    /// Sum of the normal-force magnitudes of all contacts, N (pressure = this / area).
    #[serde(default)]
    pub normal_force_sum: f64,
    /// For a wall with an [`Eccentric`] frame: torque about the vertical crusher axis of the
    /// radial force components only, N·m (seed 001 eq. 2–3). Zero otherwise.
    #[serde(default)]
    pub radial_torque: f64,
}

/// Frame for the crushing torque of a nutating mantle (seed 001 §2, eq. 2–3, 8–10): the
/// crusher (eccentric) axis is vertical through `pivot`; the mantle axis is the wall's body z
/// axis mapped by its current rotation. At a contact point A, the radial direction is the
/// horizontal unit vector from O′ (mantle axis at A's height) to A, and the torque arm is the
/// horizontal vector from O (crusher axis at A's height) to A.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eccentric {
    pub pivot: Vec3,
}

impl Eccentric {
    /// Vertical torque component `((A − O) × F_r) · ẑ` of force `f` (on the wall) at `a`, with
    /// `F_r = (F · ê_r) ê_r` (seed 001 eq. 2–3); `axis` is the current mantle axis (unit).
    #[inline]
    pub fn radial_torque(&self, axis: &Vec3, a: &Vec3, f: &Vec3) -> f64 {
        let Some(er) = self.radial_direction(axis, a) else { return 0.0 };
        let fr = er * f.dot(&er);
        let arm = Vec3::new(a.x - self.pivot.x, a.y - self.pivot.y, 0.0);
        arm.cross(&fr).z
    }

    /// The radial direction ê_r at `a`: the horizontal unit vector from O′ (the mantle axis
    /// `axis` at a's height) to a; None for a horizontal axis or a point on the axis.
    #[inline]
    pub fn radial_direction(&self, axis: &Vec3, a: &Vec3) -> Option<Vec3> {
        if axis.z.abs() < 1e-12 {
            return None;
        }
        let s = (a.z - self.pivot.z) / axis.z;
        let o_prime = self.pivot + axis * s;
        let mut er = a - o_prime;
        er.z = 0.0;
        let len = er.norm();
        if len == 0.0 {
            return None;
        }
        er /= len;
        Some(er)
    }
}

#[derive(Clone, Debug)]
pub struct Wall {
    pub name: String,
    pub shape: WallShape,
    pub material: u16,
    pub motion: Motion,
    /// Current pose and twist (updated by [`Wall::update`]).
    pub rotation: Mat3,
    pub translation: Vec3,
    pub angular_velocity: Vec3,
    pub linear_velocity: Vec3,
    /// Plane point and normal in world coordinates at the current pose (cached by `update`).
    plane_world: (Vec3, Vec3),
    /// Load of the last step.
    pub load: WallLoad,
    /// Work done by the wall on the particles since t = 0, J.
    pub work: f64,
    /// A disabled wall has no contacts (a temporary feed gate after its release).
    pub enabled: bool,
    /// Set for a nutating mantle: its loads include the radial crushing torque.
    pub eccentric: Option<Eccentric>,
}

/// One sphere–wall contact point, in world coordinates.
#[derive(Clone, Copy, Debug)]
pub struct WallHit {
    /// Triangle index, or `u32::MAX` for a plane.
    pub triangle: u32,
    /// Closest point on the wall surface.
    pub point: Vec3,
    /// Unit normal from the sphere centre towards the wall.
    pub normal: Vec3,
    /// Overlap r − distance, m (> 0).
    pub overlap: f64,
}

pub const PLANE_FEATURE: u32 = u32::MAX;

impl Wall {
    pub fn new(name: &str, shape: WallShape, material: u16, motion: Motion) -> Wall {
        let mut w = Wall {
            name: name.to_string(),
            shape,
            material,
            motion,
            rotation: Mat3::identity(),
            translation: Vec3::zeros(),
            angular_velocity: Vec3::zeros(),
            linear_velocity: Vec3::zeros(),
            plane_world: (Vec3::zeros(), Vec3::z()),
            load: WallLoad::default(),
            work: 0.0,
            enabled: true,
            eccentric: None,
        };
        w.update(0.0);
        w
    }

    pub fn plane(name: &str, point: Vec3, normal: Vec3, material: u16, motion: Motion) -> Wall {
        Wall::new(name, WallShape::Plane { point, normal: normal.normalize() }, material, motion)
    }

    pub fn mesh(name: &str, mesh: TriMesh, reach: f64, material: u16, motion: Motion) -> Wall {
        Wall::new(name, WallShape::Mesh(Box::new(MeshWall::new(mesh, reach))), material, motion)
    }

    /// Sets the pose and twist at time t.
    pub fn update(&mut self, t: f64) {
        let (r, c) = self.motion.pose(t);
        let (w, cdot) = self.motion.twist(t);
        self.rotation = r;
        self.translation = c;
        self.angular_velocity = w;
        self.linear_velocity = cdot;
        if let WallShape::Plane { point, normal } = &self.shape {
            self.plane_world = (r * point + c, r * normal);
        }
    }

    /// Velocity of the wall's material point at world position x: `ċ + ω × (x − c)`.
    #[inline]
    pub fn velocity_at(&self, x: &Vec3) -> Vec3 {
        self.linear_velocity + self.angular_velocity.cross(&(x - self.translation))
    }

    /// Current direction of the body z axis (a mantle's axis), unit.
    #[inline]
    pub fn axis(&self) -> Vec3 {
        self.rotation.column(2).into()
    }

    #[inline]
    pub fn to_world(&self, body: &Vec3) -> Vec3 {
        self.rotation * body + self.translation
    }

    #[inline]
    pub fn to_body(&self, world: &Vec3) -> Vec3 {
        self.rotation.transpose() * (world - self.translation)
    }

    /// Contacts of a sphere (world centre `x`, radius `r`) with this wall, appended to `out`.
    /// `scratch` is reused between calls to avoid allocation.
    #[inline]
    pub fn detect(&self, x: &Vec3, r: f64, out: &mut Vec<WallHit>, scratch: &mut Vec<MeshHit>) {
        if !self.enabled {
            return;
        }
        match &self.shape {
            WallShape::Plane { .. } => {
                let (p, n) = self.plane_world;
                let d = (x - p).dot(&n);
                if d < r {
                    out.push(WallHit { triangle: PLANE_FEATURE, point: x - n * d, normal: -n, overlap: r - d });
                }
            }
            WallShape::Mesh(m) => {
                let local = self.to_body(x);
                scratch.clear();
                m.contacts(&local, r, scratch);
                for h in scratch.iter() {
                    let point = self.to_world(&h.point);
                    let d = point - x;
                    let dist = d.norm();
                    if dist > 0.0 {
                        out.push(WallHit { triangle: h.triangle, point, normal: d / dist, overlap: r - dist });
                    }
                }
            }
        }
    }

    /// Whether a sphere at `x` (radius `r`) comes within `margin` of this wall's surface at its
    /// current pose. Used to cull wall tests between neighbour-list builds: a fixed wall is
    /// tested with the skin as the margin, a moving one with the skin plus the travel it is
    /// allowed before the candidates are found again ([`Wall::travel_since`]).
    pub fn may_touch(&self, x: &Vec3, r: f64, margin: f64) -> bool {
        match &self.shape {
            WallShape::Plane { .. } => {
                let (p, n) = self.plane_world;
                (x - p).dot(&n) < r + margin
            }
            WallShape::Mesh(m) => m.within(&self.to_body(x), r + margin),
        }
    }

    pub fn is_mesh(&self) -> bool {
        matches!(self.shape, WallShape::Mesh(_))
    }

    /// The pose (rotation, translation) the wall has now.
    pub fn pose(&self) -> (Mat3, Vec3) {
        (self.rotation, self.translation)
    }

    /// An upper bound on how far any point of the wall's surface has moved since it had pose
    /// `then`: |Δc| + 2 sin(θ/2) ρ, θ the angle of the relative rotation and ρ the largest
    /// distance of a mesh vertex from the body origin (2 sin(θ/2) = ‖R R₀ᵀ − I‖_F / √2, exact
    /// and free of the cancellation in 1 − cos θ). A plane that has turned is unbounded.
    pub fn travel_since(&self, then: &(Mat3, Vec3)) -> f64 {
        let shift = (self.translation - then.1).norm();
        let chord = (self.rotation * then.0.transpose() - Mat3::identity()).norm() * std::f64::consts::FRAC_1_SQRT_2;
        match &self.shape {
            WallShape::Plane { .. } if chord > 0.0 => f64::INFINITY,
            WallShape::Plane { .. } => shift,
            WallShape::Mesh(m) => shift + chord * m.body_radius(),
        }
    }

    /// The wall's surface in world coordinates, for output (planes as a square of side `size`).
    pub fn world_mesh(&self, size: f64) -> TriMesh {
        match &self.shape {
            WallShape::Plane { point, normal } => {
                let a = if normal.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
                let u = normal.cross(&a).normalize() * (0.5 * size);
                let v = normal.cross(&u);
                let c = *point;
                let mut m = TriMesh::default();
                m.vertices = vec![c - u - v, c + u - v, c + u + v, c - u + v].into_iter().map(|p| self.to_world(&p)).collect();
                m.triangles = vec![[0, 1, 2], [0, 2, 3]];
                m
            }
            WallShape::Mesh(mw) => TriMesh { vertices: mw.mesh.vertices.iter().map(|p| self.to_world(p)).collect(), triangles: mw.mesh.triangles.clone() },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The travel bound of a turning, translating mesh holds every vertex's displacement and is
    /// reached by the farthest vertex when it turns square to the axis.
    #[test]
    fn travel_bound_holds_every_point_of_a_turning_mesh() {
        let mesh = TriMesh::cuboid(Vec3::new(-0.3, -0.1, -0.05), Vec3::new(0.3, 0.1, 0.05));
        let body: Vec<Vec3> = mesh.vertices.clone();
        let motion = Motion::Rotate { point: Vec3::new(0.02, -0.01, 0.0), axis: Vec3::new(0.2, 0.1, 1.0), rate: 40.0 };
        let mut w = Wall::mesh("turning", mesh, 0.01, 0, motion);
        w.update(0.001);
        let then = w.pose();
        for t in [0.001, 0.0011, 0.0015, 0.003, 0.02, 0.08] {
            w.update(t);
            let bound = w.travel_since(&then);
            let moved = body.iter().map(|b| (w.to_world(b) - (then.0 * b + then.1)).norm()).fold(0.0, f64::max);
            assert!(moved <= bound * (1.0 + 1e-12) + 1e-15, "t = {t}: a vertex moved {moved} m, bound {bound} m");
            assert!(bound <= 2.0 * moved + 1e-15, "t = {t}: bound {bound} m far above the motion {moved} m");
        }
        // A pure translation: the bound is the shift; a turned plane is unbounded.
        let mut p = Wall::plane("platen", Vec3::zeros(), Vec3::z(), 0, Motion::Translate { velocity: Vec3::new(0.0, 0.0, -0.5) });
        let then = p.pose();
        p.update(0.01);
        assert!((p.travel_since(&then) - 0.005).abs() < 1e-15);
        let mut q = Wall::plane("tilting", Vec3::zeros(), Vec3::z(), 0, Motion::Rotate { point: Vec3::zeros(), axis: Vec3::x(), rate: 1.0 });
        let then = q.pose();
        q.update(0.01);
        assert!(q.travel_since(&then).is_infinite());
    }
}
