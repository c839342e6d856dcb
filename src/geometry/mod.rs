//! Geometry: triangle meshes (STL in/out, validation), closest-point queries, convex hulls,
//! point-in-mesh tests and procedural rock shapes.

pub mod closest;
pub mod hull;
pub mod inside;
pub mod mesh;
pub mod rock;

pub use closest::{Feature, closest_point_on_triangle};
pub use mesh::{MeshError, TriMesh};
