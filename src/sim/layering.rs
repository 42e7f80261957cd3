//! Layer resolve: an outfit's garments kept in order, texel by texel on the body's UV chart.
//! All garments of a character live on the same body UV, so the inner garments' posed normal
//! distances, rasterized through their map plans, give the surface an outer garment must stay
//! `gap` above. Garments go inner to outer; each one is pushed out along the body normal where
//! it is below that surface plus the gap, then adds its own distances to the surface.

use crate::garment::Correspondence;
use crate::garment::GarmentMapPlan;
use crate::sim::BodyContact;
use crate::sim::MeshCollider;
use crate::uv::uv_to_texel;
use glam::Vec3;

/// Default gap between layers, metres.
pub const DEFAULT_LAYER_GAP_M: f32 = 0.003;

/// One garment of an outfit for the layer resolve.
pub struct LayeredGarment<'a> {
    /// Posed vertices (after the body resolve); moved in place.
    pub positions: &'a mut [Vec3],
    /// Each vertex's contact with the body (from the body resolve); updated where moved.
    pub contacts: &'a mut [BodyContact],
    /// Rest correspondences (their UVs place the vertices on the chart).
    pub correspondences: &'a [Correspondence],
    /// The garment's map plan on the body chart.
    pub plan: &'a GarmentMapPlan,
}

/// What the layer resolve did to one garment.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct LayerReport {
    /// Fraction of the garment's vertices below an inner garment before.
    pub inside_before: f32,
    /// The same after.
    pub inside_after: f32,
    /// Vertices moved.
    pub moved: usize,
}

/// The highest inner surface over the texels around `uv` (bilinear footprint), if any inner
/// garment covers one of them.
fn inner_surface(surface: &[f32], res: usize, uv: glam::Vec2) -> Option<f32> {
    let t = uv_to_texel(uv, res).clamp(glam::Vec2::ZERO, glam::Vec2::splat((res - 1) as f32));
    let (x0, y0) = (t.x.floor() as usize, t.y.floor() as usize);
    let mut best = f32::NEG_INFINITY;
    for (x, y) in [(x0, y0), (x0 + 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1)] {
        if x < res && y < res {
            best = best.max(surface[y * res + x]);
        }
    }
    best.is_finite().then_some(best)
}

/// Keeps `garments` (inner first) in order with at least `gap` between layers; one report a
/// garment (the first garment, on the body only, is never moved). All plans must share one
/// resolution.
pub fn resolve_layers(
    garments: &mut [LayeredGarment<'_>],
    body: &MeshCollider,
    gap: f32,
) -> Vec<LayerReport> {
    let Some(res) = garments.first().map(|g| g.plan.res) else {
        return Vec::new();
    };
    let mut surface = vec![f32::NEG_INFINITY; res * res];
    let mut reports = Vec::with_capacity(garments.len());
    for (k, g) in garments.iter_mut().enumerate() {
        assert_eq!(g.plan.res, res, "layered garments share one map resolution");
        let n = g.positions.len().max(1) as f32;
        let mut report = LayerReport::default();
        if k > 0 {
            let (mut before, mut after) = (0usize, 0usize);
            for ((p, c), corr) in g
                .positions
                .iter_mut()
                .zip(g.contacts.iter_mut())
                .zip(g.correspondences)
            {
                let Some(s) = inner_surface(&surface, res, corr.uv) else {
                    continue;
                };
                if c.distance < s {
                    before += 1;
                }
                if c.distance < s + gap {
                    *p += c.normal * (s + gap - c.distance);
                    report.moved += 1;
                    let (d, _, normal, triangle) = body.signed_distance_near(*p, Some(c.triangle));
                    *c = BodyContact {
                        distance: d,
                        normal,
                        triangle,
                    };
                    if d < s {
                        after += 1;
                    }
                }
            }
            report.inside_before = before as f32 / n;
            report.inside_after = after as f32 / n;
        }
        for s in &g.plan.plan.samples[..g.plan.plan.covered] {
            let [a, b, c] = g.plan.corners[s.triangle as usize].map(|v| g.contacts[v as usize]);
            let d = a.distance * s.bary.x + b.distance * s.bary.y + c.distance * s.bary.z;
            let t = &mut surface[s.texel as usize];
            *t = t.max(d);
        }
        reports.push(report);
    }
    reports
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::garment::CorrespondencePath;
    use crate::uv::rasterize_triangles_by;
    use glam::{Vec2, Vec3};

    /// A big flat "body": a box whose top face is y = 0 over [-20, 20]² (so its interpolated
    /// normals are close to +Y over the test sheets).
    fn floor() -> MeshCollider {
        let (a, h) = (20.0, 1.0);
        let v = [
            Vec3::new(-a, 0.0, -a),
            Vec3::new(a, 0.0, -a),
            Vec3::new(a, 0.0, a),
            Vec3::new(-a, 0.0, a),
            Vec3::new(-a, -h, -a),
            Vec3::new(a, -h, -a),
            Vec3::new(a, -h, a),
            Vec3::new(-a, -h, a),
        ];
        let t = [
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        MeshCollider::new(&v, &t)
    }

    /// A square sheet over x, z in [-0.5, 0.5] at height `h`, with UV = (x, z) + 0.5, and its
    /// plan at 16².
    fn sheet(h: f32) -> (Vec<Vec3>, Vec<Correspondence>, GarmentMapPlan) {
        let m = 5;
        let mut pos = Vec::new();
        let mut corrs = Vec::new();
        for j in 0..m {
            for i in 0..m {
                let (x, z) = (
                    i as f32 / (m - 1) as f32 - 0.5,
                    j as f32 / (m - 1) as f32 - 0.5,
                );
                pos.push(Vec3::new(x, h, z));
                corrs.push(Correspondence {
                    triangle: 0,
                    bary: Vec3::X,
                    distance: h,
                    uv: Vec2::new(x + 0.5, z + 0.5),
                    path: CorrespondencePath::Projected,
                    off_chart: false,
                    inner_layer: false,
                });
            }
        }
        let mut tris = Vec::new();
        for j in 0..m - 1 {
            for i in 0..m - 1 {
                let a = (j * m + i) as u32;
                tris.push([a, a + 1, a + m as u32 + 1]);
                tris.push([a, a + m as u32 + 1, a + m as u32]);
            }
        }
        let uvs: Vec<[Vec2; 3]> = tris
            .iter()
            .map(|t: &[u32; 3]| t.map(|v| corrs[v as usize].uv))
            .collect();
        let plan = rasterize_triangles_by(&uvs, 16, 2, |_, _| 0.0);
        let plan = GarmentMapPlan {
            plan,
            merged: Vec::new(),
            inner: Vec::new(),
            corners: tris,
            seam_triangles: 0,
            dropped_triangles: 0,
            res: 16,
        };
        (pos, corrs, plan)
    }

    fn contacts(body: &MeshCollider, pos: &[Vec3]) -> Vec<BodyContact> {
        pos.iter()
            .map(|p| {
                let (distance, _, normal, triangle) = body.signed_distance_near(*p, None);
                BodyContact {
                    distance,
                    normal,
                    triangle,
                }
            })
            .collect()
    }

    /// Two sheets over the floor, inner at `h_in` and outer at `h_out`, layer-resolved with a
    /// 3 mm gap: the reports and both sheets after.
    fn resolve_two(h_in: f32, h_out: f32) -> (Vec<LayerReport>, Vec<Vec3>, Vec<Vec3>) {
        let body = floor();
        let (mut inner, ci, pi) = sheet(h_in);
        let (mut outer, co, po) = sheet(h_out);
        let mut cti = contacts(&body, &inner);
        let mut cto = contacts(&body, &outer);
        let reports = resolve_layers(
            &mut [
                LayeredGarment {
                    positions: &mut inner,
                    contacts: &mut cti,
                    correspondences: &ci,
                    plan: &pi,
                },
                LayeredGarment {
                    positions: &mut outer,
                    contacts: &mut cto,
                    correspondences: &co,
                    plan: &po,
                },
            ],
            &body,
            0.003,
        );
        (reports, inner, outer)
    }

    #[test]
    fn an_outer_garment_under_the_inner_one_is_lifted_above_it_by_the_gap() {
        let (reports, inner, outer) = resolve_two(0.02, 0.01);
        assert_eq!(reports[0], LayerReport::default());
        assert_eq!(reports[1].inside_before, 1.0);
        assert_eq!(reports[1].inside_after, 0.0);
        assert_eq!(reports[1].moved, 25);
        for p in &outer {
            assert!((p.y - 0.023).abs() < 2e-4, "outer at {}", p.y);
        }
        assert!(inner.iter().all(|p| p.y == 0.02), "the inner garment stays");
    }

    #[test]
    fn an_outer_garment_already_above_the_gap_does_not_move() {
        let (reports, _, outer) = resolve_two(0.01, 0.02);
        assert_eq!(reports[1], LayerReport::default());
        assert_eq!(outer, sheet(0.02).0);
    }
}
