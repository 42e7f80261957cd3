//! The direct alternative to InferNet, the one the paper's Sec. 7 argues against: a posed scan
//! projected onto the body's UV chart as the dataset projects a garment, each point at its
//! closest body point with its signed distance. Nothing is learned, so it keeps the scan's
//! holes and its noise; InferNet's completion is measured against it.

use crate::dataset::BodyAnchor;
use crate::garment::{BodySurface, GarmentUvMap};
use crate::uv::{MapResolution, bi_distance_transform, uv_to_texel};

/// Texels a point is splatted over, at 64² (scaled with the resolution): scan points lie about
/// 2 cm apart and a 64² texel spans about 3 cm of body, so one texel's reach closes the gaps
/// between points but not a hole.
const SPLAT_TEXELS_AT_64: f32 = 1.0;
/// Rings of texels past the mask filled from their neighbours, so bilinear reads at the
/// boundary stay valid, as in the dataset's maps.
const DILATION_RINGS: usize = 2;

/// The rest map of a scan whose points sit at `anchors` on the body `surface` (the body the
/// scan was posed from, at rest): each point's signed distance splatted at its UV, averaged,
/// weighted by closeness. Points whose closest body point is off the UV chart are left out.
pub fn project_scan(
    surface: &BodySurface,
    anchors: &[BodyAnchor],
    res: MapResolution,
) -> GarmentUvMap {
    let r = res.texels();
    let reach = (SPLAT_TEXELS_AT_64 * r as f32 / 64.0).max(0.75);
    let (mut sum, mut weight) = (vec![0f32; r * r], vec![0f32; r * r]);
    for a in anchors {
        if !surface
            .on_chart
            .get(a.triangle as usize)
            .copied()
            .unwrap_or(false)
        {
            continue;
        }
        let t = uv_to_texel(surface.uv(a.triangle, a.bary), r);
        let span = |c: f32| {
            let lo = (c - reach).ceil().max(0.0) as i64;
            let hi = (c + reach).floor().min(r as f32 - 1.0) as i64;
            lo..=hi
        };
        for y in span(t.y) {
            for x in span(t.x) {
                let d = ((x as f32 - t.x).powi(2) + (y as f32 - t.y).powi(2)).sqrt();
                if d <= reach {
                    let i = y as usize * r + x as usize;
                    let w = 1.0 - d / (reach + 1.0);
                    sum[i] += w * a.distance;
                    weight[i] += w;
                }
            }
        }
    }
    let mask: Vec<bool> = weight.iter().map(|&w| w > 0.0).collect();
    let mut distance: Vec<f32> = sum
        .iter()
        .zip(&weight)
        .map(|(s, w)| if *w > 0.0 { s / w } else { 0.0 })
        .collect();
    let mut filled = mask.clone();
    for _ in 0..DILATION_RINGS {
        let before = filled.clone();
        for y in 0..r {
            for x in 0..r {
                if before[y * r + x] {
                    continue;
                }
                let (mut s, mut n) = (0f32, 0);
                for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                    let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                    if nx >= 0 && ny >= 0 && (nx as usize) < r && (ny as usize) < r {
                        let i = ny as usize * r + nx as usize;
                        if before[i] {
                            s += distance[i];
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    distance[y * r + x] = s / n as f32;
                    filled[y * r + x] = true;
                }
            }
        }
    }
    GarmentUvMap {
        res: r,
        t_mask: bi_distance_transform(&mask, r, r),
        distance,
        mask,
        inner_distance: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::{BodyModel, MacroParams};
    use glam::Vec3;

    #[test]
    fn a_dense_scan_gives_its_distance_and_a_hole_stays_a_hole() {
        let m = BodyModel::load_default().unwrap();
        let body = m.shape(&MacroParams::default()).unwrap();
        let surface = BodySurface::new(&m, &body);
        let res = MapResolution::R64;
        // A sheet 12 mm off the body, three points a triangle; the holed scan misses a strip.
        let in_strip = |u: f32| u > 0.40 && u < 0.45;
        let (mut full, mut holed) = (Vec::new(), Vec::new());
        for t in 0..surface.triangles.len() as u32 {
            for bary in [
                Vec3::new(0.6, 0.2, 0.2),
                Vec3::new(0.2, 0.6, 0.2),
                Vec3::splat(1.0 / 3.0),
            ] {
                let a = BodyAnchor {
                    triangle: t,
                    bary,
                    rest: Vec3::ZERO,
                    distance: 0.012,
                    rest_point: Vec3::ZERO,
                };
                full.push(a);
                if !in_strip(surface.uv(t, bary).x) {
                    holed.push(a);
                }
            }
        }
        let map = project_scan(&surface, &full, res);
        let covered: Vec<usize> = (0..64 * 64).filter(|&i| map.mask[i]).collect();
        assert!(covered.len() > 64 * 64 / 4, "{} texels", covered.len());
        assert!(
            covered
                .iter()
                .all(|&i| (map.distance[i] - 0.012).abs() < 1e-6)
        );
        assert!(map.t_mask.iter().any(|&t| t < 0.0) && map.t_mask.iter().any(|&t| t > 0.0));
        // Texels the full scan covers and the holed one does not are all in the strip.
        let with_hole = project_scan(&surface, &holed, res);
        let lost: Vec<usize> = covered
            .iter()
            .copied()
            .filter(|&i| !with_hole.mask[i])
            .collect();
        assert!(lost.len() > 20, "{} texels lost", lost.len());
        assert!(lost.iter().all(|&i| {
            let u = ((i % 64) as f32 + 0.5) / 64.0;
            u > 0.38 && u < 0.47
        }));
    }
}
