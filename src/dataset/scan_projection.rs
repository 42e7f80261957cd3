//! The direct alternative to InferNet, the one the paper's Sec. 7 argues against: a posed scan
//! projected onto the garment's rest map as the dataset maps a garment. On the body chart each
//! point goes to its closest body point with its signed distance; for skirts each point is
//! carried to the rest pose along its closest body point and placed on the body's skirt
//! cylinder with its rest position. Nothing is learned, so it keeps the scan's holes and its
//! noise; InferNet's completion is measured against it.

use crate::dataset::BodyAnchor;
use crate::garment::{BodySurface, CylinderFrame, GarmentUvMap, PositionMap};
use crate::garment::{GarmentMapping, MapTensor, RestMapper};
use crate::uv::{MapResolution, MaskEncoding, bi_distance_transform, uv_to_texel};
use glam::{Vec2, Vec3};
use std::ops::{Add, Mul};

/// Texels a point is splatted over on the body chart, at 64² (scaled with the resolution):
/// scan points lie about 2 cm apart and a 64² texel spans about 3 cm of body, so one texel's
/// reach closes the gaps between points but not a hole.
const SPLAT_TEXELS_AT_64: f32 = 1.0;
/// The same on the skirt cylinder, whose texels are narrower round the skirt (about 1 cm at
/// the knee at 64²) than scan points are apart.
const CYLINDER_SPLAT_TEXELS_AT_64: f32 = 2.0;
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
    let on_chart = |a: &&BodyAnchor| {
        surface
            .on_chart
            .get(a.triangle as usize)
            .copied()
            .unwrap_or(false)
    };
    let samples: Vec<(Vec2, f32)> = anchors
        .iter()
        .filter(on_chart)
        .map(|a| (surface.uv(a.triangle, a.bary), a.distance))
        .collect();
    let (distance, mask) = splat(&samples, res, SPLAT_TEXELS_AT_64);
    let r = res.texels();
    GarmentUvMap {
        res: r,
        t_mask: bi_distance_transform(&mask, r, r),
        distance,
        mask,
        inner_distance: None,
    }
}

/// A scan projected as a network tensor on `mapper`'s body, on the chart `mapping` names (as
/// [`RestMapper::tensor`] maps a garment): the body chart, or the body's skirt cylinder with
/// the points placed about `rest_root`, the rest root joint.
pub fn project_scan_tensor(
    mapper: &RestMapper,
    mapping: &GarmentMapping,
    rest_root: Vec3,
    anchors: &[BodyAnchor],
    encoding: MaskEncoding,
) -> MapTensor {
    match mapping {
        GarmentMapping::Body => MapTensor::from_rest_map(
            &project_scan(&mapper.surface, anchors, mapper.res),
            encoding,
        ),
        GarmentMapping::Cylinder(_) => MapTensor::from_position_map(
            &project_skirt_scan(&mapper.skirt_frame, rest_root, anchors, mapper.res),
            &mapper.skirt_frame,
            encoding,
        ),
    }
}

/// The cylindrical rest map of a skirt scan: each point at its rest position (its anchor's
/// `rest_point`, about the rest root joint `rest_root`), splatted at that position's UV on
/// `frame` (the body's skirt cylinder, [`crate::garment::RestMapper::skirt_frame`]).
pub fn project_skirt_scan(
    frame: &CylinderFrame,
    rest_root: Vec3,
    anchors: &[BodyAnchor],
    res: MapResolution,
) -> PositionMap {
    let samples: Vec<(Vec2, Vec3)> = anchors
        .iter()
        .map(|a| {
            let p = a.rest_point + rest_root;
            (frame.uv(p), p)
        })
        .collect();
    let (positions, mask) = splat(&samples, res, CYLINDER_SPLAT_TEXELS_AT_64);
    let r = res.texels();
    PositionMap {
        res: r,
        t_mask: bi_distance_transform(&mask, r, r),
        positions,
        mask,
    }
}

/// Values splatted at their UVs over `reach_at_64` texels (scaled with the resolution),
/// averaged with weights falling off with distance, then dilated by [`DILATION_RINGS`]; the
/// texels some value reached are the mask.
fn splat<T>(samples: &[(Vec2, T)], res: MapResolution, reach_at_64: f32) -> (Vec<T>, Vec<bool>)
where
    T: Copy + Default + Add<Output = T> + Mul<f32, Output = T>,
{
    let r = res.texels();
    let reach = (reach_at_64 * r as f32 / 64.0).max(0.75);
    let (mut sum, mut weight) = (vec![T::default(); r * r], vec![0f32; r * r]);
    for &(uv, value) in samples {
        let t = uv_to_texel(uv, r);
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
                    sum[i] = sum[i] + value * w;
                    weight[i] += w;
                }
            }
        }
    }
    let mask: Vec<bool> = weight.iter().map(|&w| w > 0.0).collect();
    let mut values: Vec<T> = sum
        .iter()
        .zip(&weight)
        .map(|(&s, &w)| if w > 0.0 { s * (1.0 / w) } else { T::default() })
        .collect();
    let mut filled = mask.clone();
    for _ in 0..DILATION_RINGS {
        let before = filled.clone();
        for y in 0..r {
            for x in 0..r {
                if before[y * r + x] {
                    continue;
                }
                let (mut s, mut n) = (T::default(), 0);
                for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                    let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                    if nx >= 0 && ny >= 0 && (nx as usize) < r && (ny as usize) < r {
                        let i = ny as usize * r + nx as usize;
                        if before[i] {
                            s = s + values[i];
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    values[y * r + x] = s * (1.0 / n as f32);
                    filled[y * r + x] = true;
                }
            }
        }
    }
    (values, mask)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::{BodyModel, MacroParams};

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

    #[test]
    fn a_skirt_scan_lands_on_the_cylinder_at_its_rest_positions_and_keeps_its_hole() {
        let frame = CylinderFrame {
            centre: Vec2::ZERO,
            y0: 1.0,
            max_length: 1.0,
        };
        let root = Vec3::new(0.0, 0.1, 0.0);
        let anchor = |theta: f32, y: f32| BodyAnchor {
            triangle: 0,
            bary: Vec3::X,
            rest: Vec3::ZERO,
            distance: 0.0,
            rest_point: Vec3::new(0.3 * theta.cos(), y, 0.3 * theta.sin()) - root,
        };
        // A tube of radius 0.3 m from 0.6 m down to 0.3 m, points about 5 mm apart; the holed
        // scan misses the angles 0 to 0.8.
        let (mut full, mut holed) = (Vec::new(), Vec::new());
        for i in 0..360 {
            let theta = i as f32 / 360.0 * std::f32::consts::TAU - std::f32::consts::PI;
            for j in 0..60 {
                let a = anchor(theta, 0.6 - 0.3 * j as f32 / 59.0);
                full.push(a);
                if !(0.0..0.8).contains(&theta) {
                    holed.push(a);
                }
            }
        }
        let res = MapResolution::R64;
        let map = project_skirt_scan(&frame, root, &full, res);
        let covered: Vec<usize> = (0..64 * 64).filter(|&i| map.mask[i]).collect();
        assert!(covered.len() > 500, "{} texels", covered.len());
        for &i in &covered {
            let p = map.positions[i];
            let radius = (p.x * p.x + p.z * p.z).sqrt();
            assert!((radius - 0.3).abs() < 3e-3, "texel {i}: radius {radius}");
            assert!((0.299..=0.601).contains(&p.y), "texel {i}: height {}", p.y);
            let centre = Vec2::new((i % 64) as f32, (i / 64) as f32);
            let back = uv_to_texel(frame.uv(p), 64);
            assert!(
                (back - centre).length() < 2.5,
                "texel {i}: {back} from {centre}"
            );
        }
        let with_hole = project_skirt_scan(&frame, root, &holed, res);
        let lost: Vec<usize> = covered
            .iter()
            .copied()
            .filter(|&i| !with_hole.mask[i])
            .collect();
        assert!(lost.len() > 30, "{} texels lost", lost.len());
        assert!(lost.iter().all(|&i| {
            let p = map.positions[i];
            (-0.25..1.05).contains(&p.z.atan2(p.x))
        }));
    }
}
