//! Topology-aware UV-position maps (the paper's Sec. 4 and 6): a garment rasterized on the
//! body's UV chart through its correspondences. The rest map holds the signed normal distance
//! (1 channel) and the mask, whose bi-distance transform T(M) carries the topology; the posed
//! map holds the 3-channel shift from the posed body point at the same UV, in the root frame.
//! Where two layers of one garment cover the same texels at least [`LAYER_GAP_M`] apart, the
//! outer one is kept in the map the networks read, and the outermost of those under it in a
//! second, inner layer (a collar over its shirt, a pocket flap over its pocket: the second
//! depth peel); a vertex of an inner sheet reads that layer. Layers closer than the gap are one
//! thick sheet and the map holds their mean (each within half the gap, where keeping the outer
//! one would leave the inner up to a gap off).

use crate::garment::{BodySurface, Correspondence};
use crate::uv::{
    MapResolution, RasterPlan, TexelSample, bi_distance_transform,
    rasterize_triangles_with_overlaps_by, sample_bilinear,
};
use glam::{Vec2, Vec3};

/// Layers further apart than this, over the same texels, count as separate layers.
pub const LAYER_GAP_M: f32 = 0.010;

/// Rings the inner layer grows past its own texels.
const INNER_DILATION: usize = 2;

/// A garment's rest-pose UV map.
#[derive(Debug, Clone, PartialEq)]
pub struct GarmentUvMap {
    /// Texels per side.
    pub res: usize,
    /// Signed normal distance, metres (dilated past the mask so border reads stay valid).
    pub distance: Vec<f32>,
    /// Texels the garment covers.
    pub mask: Vec<bool>,
    /// Bi-distance transform of the mask, texels.
    pub t_mask: Vec<f32>,
    /// The inner layer's distance, metres: the second depth peel where the garment has one, the
    /// outer layer elsewhere (where an inner sheet comes out from under a collar it is the
    /// outer one). `None` for a single-layer garment and for maps a network decoded.
    pub inner_distance: Option<Vec<f32>>,
}

/// A garment's posed shift map.
#[derive(Debug, Clone, PartialEq)]
pub struct PosedShiftMap {
    /// Texels per side.
    pub res: usize,
    /// Garment point minus body point, root frame, metres (dilated like the distance).
    pub shift: Vec<Vec3>,
    /// Texels the garment covers.
    pub mask: Vec<bool>,
    /// The inner layer's shift, as [`GarmentUvMap::inner_distance`] is to the distance.
    pub inner_shift: Option<Vec<Vec3>>,
}

/// The rasterization of one garment at one resolution (fixed by its correspondences).
#[derive(Debug, Clone)]
pub struct GarmentMapPlan {
    /// The texel plan over the kept triangles (the outermost sample of each texel).
    pub plan: RasterPlan,
    /// More samples of covered texels: layers under the kept one by less than
    /// [`LAYER_GAP_M`], averaged with it.
    pub merged: Vec<TexelSample>,
    /// The inner layer: at each texel where one lies at least [`LAYER_GAP_M`] under the kept
    /// sample, the outermost such sample.
    pub inner: Vec<TexelSample>,
    /// Garment vertex indices of each kept triangle.
    pub corners: Vec<[u32; 3]>,
    /// Triangles whose corners fall on both sides of a UV seam (unfolded onto each side).
    pub seam_triangles: usize,
    /// Seam triangles that could not be unfolded onto any side and are left out.
    pub dropped_triangles: usize,
    /// Resolution.
    pub res: usize,
}

/// The `overlaps` of `plan` (samples it did not keep) split by their depth under the sample it
/// kept at their texel (by `distance(triangle, bary)`): those less than [`LAYER_GAP_M`] under
/// it (merged with it), and at each texel the outermost of the others (the inner layer).
pub fn split_layers(
    plan: &RasterPlan,
    overlaps: Vec<TexelSample>,
    distance: impl Fn(u32, Vec3) -> f32,
) -> (Vec<TexelSample>, Vec<TexelSample>) {
    let mut outer = vec![f32::NAN; plan.res * plan.res];
    for s in &plan.samples[..plan.covered] {
        outer[s.texel as usize] = distance(s.triangle, s.bary);
    }
    let mut inner: Vec<Option<(f32, TexelSample)>> = vec![None; plan.res * plan.res];
    let mut merged = Vec::new();
    for s in overlaps {
        let d = distance(s.triangle, s.bary);
        let t = s.texel as usize;
        if outer[t] - d < LAYER_GAP_M {
            merged.push(s);
        } else if inner[t].is_none_or(|(best, _)| d > best) {
            inner[t] = Some((d, s));
        }
    }
    (
        merged,
        inner.into_iter().flatten().map(|(_, s)| s).collect(),
    )
}

impl GarmentMapPlan {
    /// Plans the maps of a garment with `triangles` over vertices at `rest` with `corrs`.
    ///
    /// A triangle whose corners land on both sides of a UV seam would span the layout; it is
    /// unfolded instead, once on each side: its corners' body points are expressed in the
    /// barycentric frame of one corner's body triangle (extrapolating past its edges) and take
    /// that triangle's UVs, so the seam is covered from both sides.
    pub fn new(
        surface: &BodySurface,
        rest: &[Vec3],
        triangles: &[[u32; 3]],
        corrs: &[Correspondence],
        res: MapResolution,
    ) -> Self {
        let edge_ratio = |uv: &[Vec2; 3], t: &[u32; 3], k: usize| {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            uv[k].distance(uv[(k + 1) % 3]) / rest[a].distance(rest[b]).max(1e-6)
        };
        let direct: Vec<[Vec2; 3]> = triangles
            .iter()
            .map(|t| t.map(|v| corrs[v as usize].uv))
            .collect();
        let mut ratios: Vec<f32> = triangles
            .iter()
            .zip(&direct)
            .flat_map(|(t, uv)| (0..3).map(move |k| edge_ratio(uv, t, k)))
            .collect();
        ratios.sort_by(f32::total_cmp);
        let limit = 4.0 * ratios.get(ratios.len() / 2).copied().unwrap_or(1.0);
        let ok = |uv: &[Vec2; 3], t: &[u32; 3]| (0..3).all(|k| edge_ratio(uv, t, k) < limit);
        let mut corners = Vec::new();
        let mut uvs = Vec::new();
        let mut seam_triangles = 0;
        let mut dropped = 0;
        for (t, uv) in triangles.iter().zip(&direct) {
            if ok(uv, t) {
                corners.push(*t);
                uvs.push(*uv);
                continue;
            }
            seam_triangles += 1;
            let mut any = false;
            for r in 0..3 {
                let reference = corrs[t[r] as usize].triangle;
                let local = t.map(|v| {
                    let c = &corrs[v as usize];
                    let (q, _) = surface.point_normal(c.triangle, c.bary);
                    surface.uv(reference, surface.plane_barycentric(reference, q))
                });
                if ok(&local, t) {
                    corners.push(*t);
                    uvs.push(local);
                    any = true;
                }
            }
            if !any {
                dropped += 1;
            }
        }
        let dist: Vec<[f32; 3]> = corners
            .iter()
            .map(|t| t.map(|v| corrs[v as usize].distance))
            .collect();
        let at = |t: u32, w: Vec3| {
            let d = dist[t as usize];
            d[0] * w.x + d[1] * w.y + d[2] * w.z
        };
        let (plan, overlaps) =
            rasterize_triangles_with_overlaps_by(&uvs, res.texels(), res.dilation(), at);
        let (merged, inner) = split_layers(&plan, overlaps, at);
        GarmentMapPlan {
            merged,
            inner,
            seam_triangles,
            dropped_triangles: dropped,
            plan,
            corners,
            res: res.texels(),
        }
    }

    fn gather<T>(&self, per_vertex: &[T], zero: T) -> Vec<T>
    where
        T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
    {
        let value = |s: &TexelSample| {
            let [a, b, c] = self.corners[s.triangle as usize].map(|v| per_vertex[v as usize]);
            a * s.bary.x + b * s.bary.y + c * s.bary.z
        };
        let mut out = vec![zero; self.res * self.res];
        for s in &self.plan.samples {
            out[s.texel as usize] = value(s);
        }
        if !self.merged.is_empty() {
            let mut count = vec![1u16; self.res * self.res];
            for s in &self.merged {
                out[s.texel as usize] = out[s.texel as usize] + value(s);
                count[s.texel as usize] += 1;
            }
            for s in &self.plan.samples {
                let n = count[s.texel as usize];
                if n > 1 {
                    out[s.texel as usize] = out[s.texel as usize] * (1.0 / n as f32);
                }
            }
        }
        out
    }

    /// The inner layer of per-vertex values: `outer` (their gathered map) with the inner
    /// samples' values where there are any; `None` for a single-layer garment.
    fn gather_inner<T>(&self, per_vertex: &[T], outer: &[T]) -> Option<Vec<T>>
    where
        T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
    {
        if self.inner.is_empty() {
            return None;
        }
        let mut out = outer.to_vec();
        let mut known = vec![false; out.len()];
        for s in &self.inner {
            let [a, b, c] = self.corners[s.triangle as usize].map(|v| per_vertex[v as usize]);
            out[s.texel as usize] = a * s.bary.x + b * s.bary.y + c * s.bary.z;
            known[s.texel as usize] = true;
        }
        // Grow the inner layer by INNER_DILATION rings, so that its border vertices (and those on
        // the walls between the sheets) read it rather than the outer layer.
        let r = self.res;
        for _ in 0..INNER_DILATION {
            let before = known.clone();
            let prev = out.clone();
            for t in 0..r * r {
                if before[t] {
                    continue;
                }
                let (x, y) = (t % r, t / r);
                let near = [(0i32, 1i32), (0, -1), (1, 0), (-1, 0)]
                    .into_iter()
                    .filter_map(|(dx, dy)| {
                        let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                        ((0..r as i32).contains(&nx) && (0..r as i32).contains(&ny))
                            .then(|| ny as usize * r + nx as usize)
                            .filter(|&n| before[n])
                    });
                let (mut sum, mut n) = (None, 0u32);
                for k in near {
                    sum = Some(sum.map_or(prev[k], |s: T| s + prev[k]));
                    n += 1;
                }
                if let Some(sum) = sum {
                    out[t] = sum * (1.0 / n as f32);
                    known[t] = true;
                }
            }
        }
        Some(out)
    }

    fn mask(&self) -> Vec<bool> {
        self.plan.coverage.iter().map(|&c| c == 1).collect()
    }

    /// The rest map: distances gathered through the plan, the mask and T(mask).
    pub fn rest_map(&self, corrs: &[Correspondence]) -> GarmentUvMap {
        let d: Vec<f32> = corrs.iter().map(|c| c.distance).collect();
        let mask = self.mask();
        let t_mask = bi_distance_transform(&mask, self.res, self.res);
        let distance = self.gather(&d, 0.0);
        GarmentUvMap {
            res: self.res,
            inner_distance: self.gather_inner(&d, &distance),
            distance,
            mask,
            t_mask,
        }
    }

    /// The posed map from per-vertex root-frame shifts.
    pub fn posed_map(&self, shifts: &[Vec3]) -> PosedShiftMap {
        let shift = self.gather(shifts, Vec3::ZERO);
        PosedShiftMap {
            res: self.res,
            inner_shift: self.gather_inner(shifts, &shift),
            shift,
            mask: self.mask(),
        }
    }

    /// Vertices represented by the map (single layer) and those under an outer layer at least
    /// [`LAYER_GAP_M`] further out (multi-layer).
    pub fn layer_counts(&self, corrs: &[Correspondence], map: &GarmentUvMap) -> (usize, usize) {
        let multi = self.multi_layer(corrs, map).iter().filter(|&&m| m).count();
        (corrs.len() - multi, multi)
    }

    /// How many of the inner-layer vertices (`inner`, from [`Self::multi_layer`]) the inner layer
    /// misses too, by at least [`LAYER_GAP_M`].
    pub fn beyond_layers(
        &self,
        corrs: &[Correspondence],
        inner: &[bool],
        map: &GarmentUvMap,
    ) -> usize {
        let layer = map.inner_distance.as_ref().unwrap_or(&map.distance);
        corrs
            .iter()
            .zip(inner)
            .filter(|(c, m)| {
                **m && (sample_bilinear(layer, map.res, c.uv) - c.distance).abs() >= LAYER_GAP_M
            })
            .count()
    }

    /// Per vertex: whether an outer layer hides it in the map (it belongs to the inner layer:
    /// [`Correspondence::inner_layer`]).
    pub fn multi_layer(&self, corrs: &[Correspondence], map: &GarmentUvMap) -> Vec<bool> {
        corrs
            .iter()
            .map(|c| sample_bilinear(&map.distance, map.res, c.uv) - c.distance >= LAYER_GAP_M)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two copies of one square (two triangles each) at distances `inner` and `outer`.
    fn two_layers(inner: f32, outer: f32) -> GarmentUvMap {
        let q = [
            Vec2::new(0.2, 0.2),
            Vec2::new(0.8, 0.2),
            Vec2::new(0.8, 0.8),
            Vec2::new(0.2, 0.8),
        ];
        let square = [[q[0], q[1], q[2]], [q[0], q[2], q[3]]];
        let uvs = [square, square].concat();
        let corners = vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
        let d: Vec<f32> = [[inner; 4], [outer; 4]].concat();
        let at = |t: u32, w: Vec3| {
            let c = corners[t as usize].map(|v| d[v as usize]);
            c[0] * w.x + c[1] * w.y + c[2] * w.z
        };
        let (plan, overlaps) = rasterize_triangles_with_overlaps_by(&uvs, 16, 2, at);
        let (merged, inner) = split_layers(&plan, overlaps, at);
        let plan = GarmentMapPlan {
            plan,
            merged,
            inner,
            corners: corners.clone(),
            seam_triangles: 0,
            dropped_triangles: 0,
            res: 16,
        };
        let corrs: Vec<Correspondence> = d
            .iter()
            .map(|&distance| Correspondence {
                triangle: 0,
                bary: Vec3::X,
                distance,
                uv: Vec2::ZERO,
                path: crate::garment::CorrespondencePath::Projected,
                off_chart: false,
                inner_layer: false,
            })
            .collect();
        plan.rest_map(&corrs)
    }

    #[test]
    fn close_layers_are_averaged_and_distant_ones_are_peeled() {
        let centre = 8 * 16 + 8;
        let close = two_layers(0.004, 0.012);
        assert!(
            (close.distance[centre] - 0.008).abs() < 1e-6,
            "{}",
            close.distance[centre]
        );
        assert!(
            close.inner_distance.is_none(),
            "one thick sheet has no inner layer"
        );
        let apart = two_layers(0.004, 0.025);
        assert!(
            (apart.distance[centre] - 0.025).abs() < 1e-6,
            "{}",
            apart.distance[centre]
        );
        // The sheet under it is the inner layer, which is the outer one past its edge.
        let inner = apart
            .inner_distance
            .as_ref()
            .expect("two sheets, two layers");
        assert!((inner[centre] - 0.004).abs() < 1e-6, "{}", inner[centre]);
        assert_eq!(inner[0], apart.distance[0]);
        // Every covered texel is a mean of the layers over it, never beyond them.
        for (m, d) in close.mask.iter().zip(&close.distance) {
            if *m {
                assert!((0.004..=0.012).contains(d), "{d}");
            }
        }
    }
}
