//! Colliders: a sphere (for tests) and the posed body (a BVH of its triangles, rebuilt from the
//! posed vertices; signed distance from the closest point and the interpolated normal).

use crate::geometry::TriangleBvh;
use crate::mesh::vertex_normals;
use crate::sim::contact_side::{SideHit, SurfaceSide};
use glam::Vec3;

/// Something particles must stay outside of, by `thickness`.
pub trait Collider: Sync {
    /// If `p` is closer than `thickness` (or inside), the point it must move to and the
    /// surface normal there.
    fn resolve(&self, p: Vec3, thickness: f32) -> Option<(Vec3, Vec3)>;

    /// [`resolve`](Self::resolve) for a particle that remembers the surface point it was last
    /// outside of (`side`, kept by the caller from call to call; see `contact_side.rs`). The
    /// default ignores it.
    fn resolve_from_side(
        &self,
        p: Vec3,
        thickness: f32,
        side: &mut Option<SurfaceSide>,
    ) -> Option<(Vec3, Vec3)> {
        let _ = side;
        self.resolve(p, thickness)
    }
}

/// A solid sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereCollider {
    /// Centre.
    pub centre: Vec3,
    /// Radius.
    pub radius: f32,
}

impl Collider for SphereCollider {
    fn resolve(&self, p: Vec3, thickness: f32) -> Option<(Vec3, Vec3)> {
        let d = p - self.centre;
        let len = d.length();
        let n = if len > 1e-9 { d / len } else { Vec3::Y };
        (len < self.radius + thickness).then(|| (self.centre + n * (self.radius + thickness), n))
    }
}

/// A closed triangle mesh (the posed body).
#[derive(Debug, Clone)]
pub struct MeshCollider {
    pub(crate) bvh: TriangleBvh,
    pub(crate) normals: Vec<Vec3>,
}

impl MeshCollider {
    /// A collider over `positions`/`triangles` (outward winding).
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]]) -> Self {
        MeshCollider {
            normals: vertex_normals(positions, triangles),
            bvh: TriangleBvh::new(positions, triangles),
        }
    }

    /// A collider whose tree keeps each group of triangles together (see
    /// `TriangleBvh::new_grouped`): for a body refitted every frame, group by bone.
    pub fn new_grouped(positions: &[Vec3], triangles: &[[u32; 3]], groups: &[u32]) -> Self {
        MeshCollider {
            normals: vertex_normals(positions, triangles),
            bvh: TriangleBvh::new_grouped(positions, triangles, Some(groups)),
        }
    }

    /// Signed distance of `p` (negative inside), its closest point and normal.
    pub fn signed_distance(&self, p: Vec3) -> (f32, Vec3, Vec3) {
        let (d, q, n, _) = self.signed_distance_near(p, None);
        (d, q, n)
    }

    /// [`MeshCollider::signed_distance`] starting the search at triangle `hint` (see
    /// `TriangleBvh::closest_near`), also giving the closest triangle.
    pub fn signed_distance_near(&self, p: Vec3, hint: Option<u32>) -> (f32, Vec3, Vec3, u32) {
        let h = self.closest_hit(p, hint);
        (h.distance, h.point, h.normal, h.side.triangle)
    }

    /// The closest point to `p` with its signed distance, normal and weights.
    pub(crate) fn closest_hit(&self, p: Vec3, hint: Option<u32>) -> SideHit {
        let hit = self
            .bvh
            .closest_near(p, hint)
            .expect("the collider has triangles");
        let side = SurfaceSide {
            triangle: hit.triangle,
            bary: hit.bary,
        };
        let (_, n) = self.surface_point(side);
        let sign = (p - hit.point).dot(n);
        SideHit {
            distance: hit.distance.copysign(sign),
            point: hit.point,
            normal: n,
            side,
        }
    }

    /// Moves the collider to new vertex positions of the same mesh (the next frame of a posed
    /// body): the tree is refitted, not rebuilt, and `normals` (area-weighted vertex normals of
    /// the new positions, which the posed body already has) replace the old ones.
    pub fn refit(&mut self, positions: &[Vec3], normals: &[Vec3]) {
        assert_eq!(normals.len(), positions.len(), "one normal a vertex");
        self.bvh.refit(positions);
        self.normals.clear();
        self.normals.extend_from_slice(normals);
    }
}

/// Pushes that land inside the body again are retried from where they landed at most this
/// many times.
const CREASE_RETRIES: usize = 2;
/// Steps of one clearance each along a crease's bisector before a push gives up.
const CREASE_BISECTOR_STEPS: usize = 8;

/// Where [`MeshCollider::push_out`] put a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PushOut {
    /// The point, `clearance` above the body along the normal of the last push.
    pub point: Vec3,
    /// The normal of the last push.
    pub push_normal: Vec3,
    /// The body triangle of the last push.
    pub triangle: u32,
    /// Signed distance, normal and triangle at `point` if the last retry already measured them
    /// (`None` when the retries ran out after a push).
    pub checked: Option<(f32, Vec3, u32)>,
}

impl MeshCollider {
    /// Moves a point whose closest body point is `q` (normal `n`, triangle `t`) to `clearance`
    /// above it. In a crease (an armpit, the crotch) the push along one side's interpolated
    /// normal can land inside the other side: it is pushed again from there. Where the two
    /// sides are closer than two clearances those pushes bounce from side to side; the point
    /// then walks out of the crease along the bisector of the two sides' normals (the way the
    /// crease opens) until it is outside both. Without the walk, 1-1.4 % of a tight top's
    /// vertices stayed up to 1.4 mm inside the armpit (female_sportsuit01/upper on 01_03).
    pub fn push_out(&self, q: Vec3, n: Vec3, t: u32, clearance: f32) -> PushOut {
        let mut out = PushOut {
            point: q + n * clearance,
            push_normal: n,
            triangle: t,
            checked: None,
        };
        for _ in 0..CREASE_RETRIES {
            let (d, q2, n2, t2) = self.signed_distance_near(out.point, Some(out.triangle));
            if d >= 0.0 {
                out.checked = Some((d, n2, t2));
                break;
            }
            out = PushOut {
                point: q2 + n2 * clearance,
                push_normal: n2,
                triangle: t2,
                checked: None,
            };
        }
        if out.checked.is_some() {
            return out;
        }
        let (d, _, n2, t2) = self.signed_distance_near(out.point, Some(out.triangle));
        if d >= 0.0 {
            out.checked = Some((d, n2, t2));
            return out;
        }
        let bisector = (n + n2).normalize_or_zero();
        if bisector == Vec3::ZERO {
            return out;
        }
        let mut x = out.point;
        for _ in 0..CREASE_BISECTOR_STEPS {
            x += bisector * clearance;
            let (d, _, n3, t3) = self.signed_distance_near(x, Some(out.triangle));
            if d >= 0.0 {
                return PushOut {
                    point: x,
                    push_normal: bisector,
                    triangle: t3,
                    checked: Some((d, n3, t3)),
                };
            }
        }
        out
    }
}

impl Collider for MeshCollider {
    fn resolve(&self, p: Vec3, thickness: f32) -> Option<(Vec3, Vec3)> {
        let (d, q, n, t) = self.signed_distance_near(p, None);
        if d >= thickness {
            return None;
        }
        let out = self.push_out(q, n, t, thickness);
        Some((out.point, out.push_normal))
    }

    fn resolve_from_side(
        &self,
        p: Vec3,
        thickness: f32,
        side: &mut Option<SurfaceSide>,
    ) -> Option<(Vec3, Vec3)> {
        self.resolve_keeping_side(p, thickness, side)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A prism (z from -5 to 5 cm) whose cross-section is a V with a 20° notch cut into its
    /// top, the notch's apex 10 mm above the V's bottom point: a crease, like an armpit. The
    /// notch's sides have a vertex a quarter of the way up, in a layer at z = 0, where they are
    /// 3.5 mm apart, so the vertex normals there are the sides' own.
    fn notched_prism() -> MeshCollider {
        let (a, h, apex, l) = (0.05f32, 0.05f32, 0.01f32, 0.05f32);
        let tan = 10f32.to_radians().tan();
        let (inner, quarter) = (tan * (h - apex), apex + 0.25 * (h - apex));
        let outline = [
            (-a, h),
            (0.0, 0.0),
            (a, h),
            (inner, h),
            (tan * (quarter - apex), quarter),
            (0.0, apex),
            (-tan * (quarter - apex), quarter),
            (-inner, h),
        ];
        let n = outline.len() as u32;
        let positions: Vec<Vec3> = [-l, 0.0, l]
            .iter()
            .flat_map(|&z| outline.iter().map(move |&(x, y)| Vec3::new(x, y, z)))
            .collect();
        // The outline runs counter-clockwise seen from +z; the caps are its two convex halves.
        let cap = [
            [0u32, 1, 5],
            [0, 5, 6],
            [0, 6, 7],
            [1, 2, 3],
            [1, 3, 4],
            [1, 4, 5],
        ];
        let mut triangles = Vec::new();
        for t in cap {
            triangles.push(t.map(|i| i + 2 * n));
            triangles.push([t[0], t[2], t[1]]);
        }
        for layer in 0..2u32 {
            let (lo, hi) = (layer * n, (layer + 1) * n);
            for i in 0..n {
                let j = (i + 1) % n;
                triangles.push([lo + i, lo + j, hi + j]);
                triangles.push([lo + i, hi + j, hi + i]);
            }
        }
        MeshCollider::new(&positions, &triangles)
    }

    #[test]
    fn a_point_in_a_crease_narrower_than_the_clearance_walks_out_of_it() {
        let prism = notched_prism();
        // 10 mm above the notch's apex its sides are 3.5 mm apart: a push of 5 mm off either
        // side along its normal lands inside the other, and so does the retry.
        let clearance = 0.005;
        for x in [-0.001f32, 0.0005, 0.0012] {
            let p = Vec3::new(x, 0.02, 0.0);
            assert!(prism.signed_distance(p).0 > 0.0, "{p:?} starts in the gap");
            let (out, normal) = prism
                .resolve(p, clearance)
                .expect("closer than the clearance");
            let (d, _, _) = prism.signed_distance(out);
            assert!(d >= 0.0, "{p:?} ended {:.2} mm inside at {out:?}", -d * 1e3);
            assert!(
                out.y > p.y && normal.y > 0.99,
                "it leaves the crease the way it opens: {out:?} along {normal:?}"
            );
        }
    }
}
