//! Geometry: triangle meshes (STL in/out, validation) and closest-point queries.

pub mod closest;
pub mod mesh;

pub use closest::{closest_point_on_triangle, Feature};
pub use mesh::{MeshError, TriMesh};
