//! Geometry queries on triangle meshes: closest points and a bounding-volume hierarchy.

mod bvh;
mod bvh_build;
mod closest_point;
mod triangle_packet;

pub use bvh::{ClosestHit, TriangleBvh};
pub use closest_point::closest_point_on_triangle;
