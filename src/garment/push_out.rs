//! Pushing a rest-pose garment out of the body: tight garments (the female outfits) start
//! partly inside the skin; every vertex closer than `thickness` to the body, or inside it, moves
//! to the closest body point plus `thickness` along the interpolated normal.

use crate::garment::BodySurface;
use glam::Vec3;

/// Default garment thickness above the skin, metres.
pub const DEFAULT_THICKNESS_M: f32 = 0.002;

/// Pushes `points` out in place; returns how many moved.
pub fn push_out(surface: &BodySurface, points: &mut [Vec3], thickness: f32) -> usize {
    let mut moved = 0;
    for g in points.iter_mut() {
        let hit = surface.closest(*g);
        let (p, n) = surface.point_normal(hit.triangle, hit.bary);
        let d = (*g - p).dot(n);
        if d < thickness {
            *g = p + n * thickness;
            moved += 1;
        }
    }
    moved
}
