//! Skirts and dresses are not homotopic to the body, so they get the paper's cylindrical UV
//! (Sec. 9): a vertex at (r, y, θ) around the body's vertical axis maps to
//! t = (ρ cos θ + ½, ρ sin θ + ½) with ρ = ½ (y0 − y) / L, y0 at or above the garment's top
//! (0.2 m above the root joint, as in the paper) and L the type's maximum length, so UVs stay
//! inside the unit square. Texels hold positions (rest, or posed in the root frame).

use crate::body::ShapedBody;
use crate::uv::{MapResolution, RasterPlan, bi_distance_transform, rasterize_triangles};
use glam::{Vec2, Vec3};

/// The cylinder a skirt is mapped on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderFrame {
    /// Axis position (x, z).
    pub centre: Vec2,
    /// Height of the disk centre (at or above the garment's top).
    pub y0: f32,
    /// Maximum length of the type below `y0`.
    pub max_length: f32,
}

impl CylinderFrame {
    /// The frame for skirts on `body`: axis through the root joint, `y0` 0.2 m above it (or the
    /// garment's top, if higher), and a maximum length reaching the floor.
    pub fn for_body(body: &ShapedBody, garment: &[Vec3]) -> Self {
        let s = &body.skeleton;
        let root = s.heads[s.root()];
        let top = garment.iter().map(|p| p.y).fold(f32::MIN, f32::max);
        let floor = body.rest.iter().map(|p| p.y).fold(f32::MAX, f32::min);
        let y0 = (root.y + 0.2).max(top + 1e-3);
        CylinderFrame {
            centre: Vec2::new(root.x, root.z),
            y0,
            max_length: (y0 - floor).max(1e-3),
        }
    }

    /// The UV of a point.
    pub fn uv(&self, p: Vec3) -> Vec2 {
        let theta = (p.z - self.centre.y).atan2(p.x - self.centre.x);
        let rho = 0.5 * ((self.y0 - p.y) / self.max_length).clamp(0.0, 1.0);
        Vec2::new(rho * theta.cos() + 0.5, rho * theta.sin() + 0.5)
    }
}

/// A skirt's position map: 3-channel positions, mask and T(mask).
#[derive(Debug, Clone, PartialEq)]
pub struct PositionMap {
    /// Texels per side.
    pub res: usize,
    /// Positions (dilated past the mask).
    pub positions: Vec<Vec3>,
    /// Covered texels.
    pub mask: Vec<bool>,
    /// Bi-distance transform of the mask, texels.
    pub t_mask: Vec<f32>,
}

/// The rasterization of a skirt in its cylindrical UV.
#[derive(Debug, Clone)]
pub struct CylinderMapPlan {
    /// The texel plan.
    pub plan: RasterPlan,
    /// Garment triangles.
    pub corners: Vec<[u32; 3]>,
    /// Each vertex's UV.
    pub uvs: Vec<Vec2>,
}

impl CylinderMapPlan {
    /// Plans the map of a garment at rest positions `rest`.
    pub fn new(
        frame: &CylinderFrame,
        rest: &[Vec3],
        triangles: &[[u32; 3]],
        res: MapResolution,
    ) -> Self {
        let uvs: Vec<Vec2> = rest.iter().map(|p| frame.uv(*p)).collect();
        let tri_uvs: Vec<[Vec2; 3]> = triangles
            .iter()
            .map(|t| t.map(|v| uvs[v as usize]))
            .collect();
        let plan = rasterize_triangles(&tri_uvs, res.texels(), res.dilation());
        CylinderMapPlan {
            plan,
            corners: triangles.to_vec(),
            uvs,
        }
    }

    /// The map of per-vertex positions.
    pub fn map(&self, positions: &[Vec3]) -> PositionMap {
        let r = self.plan.res;
        let mut out = vec![Vec3::ZERO; r * r];
        for s in &self.plan.samples {
            let [a, b, c] = self.corners[s.triangle as usize].map(|v| positions[v as usize]);
            out[s.texel as usize] = a * s.bary.x + b * s.bary.y + c * s.bary.z;
        }
        let mask: Vec<bool> = self.plan.coverage.iter().map(|&c| c == 1).collect();
        let t_mask = bi_distance_transform(&mask, r, r);
        PositionMap {
            res: r,
            positions: out,
            mask,
            t_mask,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uvs_stay_in_the_square_and_go_round() {
        let f = CylinderFrame {
            centre: Vec2::ZERO,
            y0: 1.0,
            max_length: 1.0,
        };
        assert_eq!(f.uv(Vec3::new(0.2, 1.0, 0.0)), Vec2::splat(0.5));
        let a = f.uv(Vec3::new(0.2, 0.0, 0.0));
        assert!((a - Vec2::new(1.0, 0.5)).length() < 1e-6);
        let b = f.uv(Vec3::new(0.0, 0.5, 0.3));
        assert!((b - Vec2::new(0.5, 0.75)).length() < 1e-6);
        let far = f.uv(Vec3::new(-1.0, -5.0, -1.0));
        assert!(far.min_element() >= 0.0 && far.max_element() <= 1.0);
    }
}
