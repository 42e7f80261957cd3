//! The body normal map and position map (the stage "body normal-map render"), both in the
//! character's root frame, rasterized on the body's main UV chart.

use crate::body::{BodyModel, MeshId, PosedBody};
use crate::uv::chart::UvChart;
use crate::uv::raster::{RasterPlan, rasterize_triangles};
use crate::{Error, Result};
use glam::{Vec2, Vec3};

/// Supported map resolutions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum MapResolution {
    /// 64 x 64.
    R64,
    /// 128 x 128 (the default, as in the paper).
    #[default]
    R128,
    /// 256 x 256.
    R256,
}

impl MapResolution {
    /// Texels per side.
    pub fn texels(self) -> usize {
        match self {
            MapResolution::R64 => 64,
            MapResolution::R128 => 128,
            MapResolution::R256 => 256,
        }
    }
    /// Parses 64, 128 or 256.
    pub fn from_texels(r: usize) -> Result<Self> {
        match r {
            64 => Ok(MapResolution::R64),
            128 => Ok(MapResolution::R128),
            256 => Ok(MapResolution::R256),
            _ => Err(Error::InvalidArgument(format!(
                "map resolution {r}: use 64, 128 or 256"
            ))),
        }
    }
    /// Rings of texels dilated past the chart border: enough for bilinear reads and seams.
    pub fn dilation(self) -> usize {
        match self {
            MapResolution::R64 => 2,
            MapResolution::R128 => 3,
            MapResolution::R256 => 4,
        }
    }
}

/// The rasterization of the body's main chart at one resolution, built once and reused.
#[derive(Debug, Clone)]
pub struct BodyUvRaster {
    /// The chart and its fit into the square.
    pub chart: UvChart,
    /// The texel plan.
    pub plan: RasterPlan,
    /// Body-mesh vertex indices of each chart triangle (parallel to the plan's triangles).
    pub corners: Vec<[u32; 3]>,
    /// Square UVs of each chart triangle's corners.
    pub corner_uvs: Vec<[Vec2; 3]>,
    /// Resolution.
    pub res: MapResolution,
}

/// A posed body's maps in the root frame. Empty texels hold zero.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BodyMaps {
    /// Texels per side.
    pub res: usize,
    /// Unit normals.
    pub normals: Vec<Vec3>,
    /// Positions, metres.
    pub positions: Vec<Vec3>,
    /// Per texel: 0 empty, 1 on the body, 2 dilated past the chart border.
    pub coverage: Vec<u8>,
}

impl BodyUvRaster {
    /// Builds the plan for `model`'s body mesh at `res`.
    pub fn new(model: &BodyModel, res: MapResolution) -> Self {
        let mesh = model.mesh(MeshId::Body);
        let chart = UvChart::main_chart(mesh);
        let corners: Vec<[u32; 3]> = chart
            .triangles
            .iter()
            .map(|&t| mesh.triangles[t as usize])
            .collect();
        let corner_uvs: Vec<[Vec2; 3]> = chart
            .triangles
            .iter()
            .map(|&t| mesh.triangle_uvs[t as usize].map(|i| chart.to_square(mesh.uvs[i as usize])))
            .collect();
        let plan = rasterize_triangles(&corner_uvs, res.texels(), res.dilation());
        BodyUvRaster {
            chart,
            plan,
            corners,
            corner_uvs,
            res,
        }
    }

    /// Renders both maps of `body` (posed by [`crate::body::ShapedBody::pose`]) into `out`.
    pub fn render(&self, model: &BodyModel, body: &PosedBody, out: &mut BodyMaps) {
        let r = self.plan.res;
        out.res = r;
        out.normals.clear();
        out.normals.resize(r * r, Vec3::ZERO);
        out.positions.clear();
        out.positions.resize(r * r, Vec3::ZERO);
        out.coverage.clone_from(&self.plan.coverage);
        let pos = body.mesh_positions(model, MeshId::Body);
        let nrm = &body.body_normals;
        let root = body.root;
        let inv = root.heading.inverse();
        let shift = root.rest_root - inv * root.posed_root;
        for s in &self.plan.samples {
            let [a, b, c] = self.corners[s.triangle as usize].map(|i| i as usize);
            let w = s.bary;
            let p = pos[a] * w.x + pos[b] * w.y + pos[c] * w.z;
            let n = nrm[a] * w.x + nrm[b] * w.y + nrm[c] * w.z;
            out.positions[s.texel as usize] = inv * p + shift;
            out.normals[s.texel as usize] = (inv * n).normalize_or_zero();
        }
    }

    /// Renders into new maps.
    pub fn render_new(&self, model: &BodyModel, body: &PosedBody) -> BodyMaps {
        let mut m = BodyMaps::default();
        self.render(model, body, &mut m);
        m
    }
}

/// Planar `[3, R, R]` of a texel grid of vectors, divided by `scale`.
pub(crate) fn planar(v: &[Vec3], scale: f32) -> Vec<f32> {
    let n = v.len();
    let mut out = vec![0.0; 3 * n];
    for (t, p) in v.iter().enumerate() {
        out[t] = p.x / scale;
        out[n + t] = p.y / scale;
        out[2 * n + t] = p.z / scale;
    }
    out
}

/// Channels of the body's position map as a network input.
pub const POSITION_CHANNELS: usize = 3;

/// The body's position map as a network input: planar `[3, R, R]` root-frame positions about
/// the rest root joint `rest_root` (so a texel reads where that body point is relative to the
/// hips, which normals alone do not say: a hand near the hip and one held out look alike to
/// them), metres. Empty texels hold zero.
pub fn position_channels(maps: &BodyMaps, rest_root: Vec3) -> Vec<f32> {
    let about_root: Vec<Vec3> = maps
        .positions
        .iter()
        .zip(&maps.coverage)
        .map(|(p, &c)| if c != 0 { *p - rest_root } else { Vec3::ZERO })
        .collect();
    planar(&about_root, 1.0)
}

/// The four texels a bilinear read at `uv` takes, and its fractions between them: `[x0, y0,
/// x1, y1]` (clamped at the edge) and `(fx, fy)`. [`sample_bilinear`] reads through it and
/// [`bilinear_footprint`] splats through it, so the two stay each other's adjoint.
fn bilinear_corners(uv: Vec2, res: usize) -> ([usize; 4], (f32, f32)) {
    let t = crate::uv::raster::uv_to_texel(uv, res);
    let max = (res - 1) as f32;
    let t = t.clamp(Vec2::ZERO, Vec2::splat(max));
    let (x0, y0) = (t.x.floor() as usize, t.y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(res - 1), (y0 + 1).min(res - 1));
    ([x0, y0, x1, y1], (t.x - x0 as f32, t.y - y0 as f32))
}

/// Bilinear read of a map at a square UV (texel centres as in `raster.rs`), clamped at the edge.
pub fn sample_bilinear<T>(map: &[T], res: usize, uv: Vec2) -> T
where
    T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    let ([x0, y0, x1, y1], (fx, fy)) = bilinear_corners(uv, res);
    let at = |x: usize, y: usize| map[y * res + x];
    let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
    let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// The adjoint of [`sample_bilinear`] over a set of reads: per texel, the sum of the bilinear
/// weights with which the reads at `uvs` take it. `Σ_t footprint[t]·map[t]` equals
/// `Σ_uv sample_bilinear(map, uv)`, so a per-texel loss weighted by it counts every read (every
/// garment vertex) once, as per-vertex errors do, instead of every texel once.
pub fn bilinear_footprint(uvs: impl IntoIterator<Item = Vec2>, res: usize) -> Vec<f32> {
    let mut w = vec![0.0f32; res * res];
    for uv in uvs {
        let ([x0, y0, x1, y1], (fx, fy)) = bilinear_corners(uv, res);
        w[y0 * res + x0] += (1.0 - fx) * (1.0 - fy);
        w[y0 * res + x1] += fx * (1.0 - fy);
        w[y1 * res + x0] += (1.0 - fx) * fy;
        w[y1 * res + x1] += fx * fy;
    }
    w
}

/// The normal map as RGB8 (n * 0.5 + 0.5), black where empty.
pub fn normal_map_rgb(maps: &BodyMaps) -> Vec<u8> {
    let mut rgb = vec![0u8; maps.res * maps.res * 3];
    for (i, n) in maps.normals.iter().enumerate() {
        if maps.coverage[i] != 0 {
            let c = (*n * 0.5 + Vec3::splat(0.5)) * 255.0;
            rgb[i * 3..i * 3 + 3].copy_from_slice(&[c.x as u8, c.y as u8, c.z as u8]);
        }
    }
    rgb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_footprint_is_the_adjoint_of_the_bilinear_read() {
        let res = 4;
        let map: Vec<f32> = (0..res * res).map(|i| ((i * 7) % 5) as f32 - 1.5).collect();
        // Inside, on a texel centre, and past both edges (clamped reads).
        let uvs = [
            Vec2::new(0.31, 0.62),
            Vec2::new(0.375, 0.125),
            Vec2::new(-0.2, 0.5),
            Vec2::new(0.99, 1.3),
        ];
        let footprint = bilinear_footprint(uvs, res);
        let splatted: f32 = footprint.iter().zip(&map).map(|(w, m)| w * m).sum();
        let read: f32 = uvs.iter().map(|uv| sample_bilinear(&map, res, *uv)).sum();
        assert!((splatted - read).abs() < 1e-5, "{splatted} against {read}");
        assert!((footprint.iter().sum::<f32>() - uvs.len() as f32).abs() < 1e-5);
        assert!(footprint.iter().all(|w| *w >= 0.0));
    }

    #[test]
    fn position_channels_are_about_the_rest_root_and_zero_off_the_body() {
        let maps = BodyMaps {
            res: 2,
            normals: vec![Vec3::Y; 4],
            positions: vec![
                Vec3::new(1.0, 2.0, 3.0),
                Vec3::new(0.5, 1.0, 0.0),
                Vec3::ZERO,
                Vec3::new(9.0, 9.0, 9.0),
            ],
            coverage: vec![1, 2, 0, 0],
        };
        let c = position_channels(&maps, Vec3::new(0.0, 1.0, 0.0));
        assert_eq!(
            c,
            vec![1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0]
        );
    }
}
