//! Geometry queries on triangle meshes: closest points and a bounding-volume hierarchy.

mod bvh;
mod closest_point;

pub use bvh::{ClosestHit, TriangleBvh};
pub use closest_point::closest_point_on_triangle;
