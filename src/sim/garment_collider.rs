//! An inner garment as a collider for the garments over it: its current surface (a BVH of its
//! triangles, interpolated normals turned to face away from the body), which particles must
//! stay `thickness` outside of. A cloth is an open sheet, so only points over or under the
//! surface count (not points beside its border), and only down to a depth, below which a
//! point is some other part of the outfit rather than a penetration.

use crate::geometry::TriangleBvh;
use crate::mesh::vertex_normals;
use crate::sim::{Collider, MeshCollider};
use glam::Vec3;

/// Deeper than this under an inner garment, a point is not taken as penetrating it.
pub const MAX_LAYER_DEPTH_M: f32 = 0.02;

/// An inner garment's surface in one frame.
#[derive(Debug, Clone)]
pub struct GarmentSurfaceCollider {
    bvh: TriangleBvh,
    normals: Vec<Vec3>,
    max_depth: f32,
}

impl GarmentSurfaceCollider {
    /// The surface of `positions`/`triangles`; `outward` is +1 if the triangles' winding faces
    /// away from the body, −1 if it faces the body.
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]], outward: f32) -> Self {
        let normals = vertex_normals(positions, triangles)
            .into_iter()
            .map(|n| n * outward.signum())
            .collect();
        GarmentSurfaceCollider {
            bvh: TriangleBvh::new(positions, triangles),
            normals,
            max_depth: MAX_LAYER_DEPTH_M,
        }
    }

    /// The surface of `positions`/`triangles` where it is outside `body`: a triangle whose
    /// centre is inside the body is left out. Collision is per vertex, so an inner garment's
    /// triangle can pass through a hand or forearm pressed on it between its vertices; a garment
    /// kept outside that triangle would be pushed into the hand, and a point under it is inside
    /// the hand, not under the garment anyone sees. Without this, 1.1–1.8 % of an outer
    /// garment's vertices ended 2–6 mm inside a hand or forearm (`male_casualsuit01/upper` on
    /// 01_01, the overalls on Boxing_Toes).
    pub fn outside_body(
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        outward: f32,
        body: &MeshCollider,
    ) -> Self {
        let kept: Vec<[u32; 3]> = triangles
            .iter()
            .copied()
            .filter(|t| {
                let centre = t.iter().map(|&i| positions[i as usize]).sum::<Vec3>() / 3.0;
                body.signed_distance(centre).0 >= 0.0
            })
            .collect();
        Self::new(positions, &kept, outward)
    }

    /// Signed distance of `p` to the surface (negative under it), the closest point and the
    /// outward normal, or `None` where `p` is beside the surface's border or deeper than the
    /// depth limit.
    pub fn signed_distance(&self, p: Vec3) -> Option<(f32, Vec3, Vec3)> {
        let hit = self.bvh.closest(p)?;
        let t = self.bvh.triangles()[hit.triangle as usize];
        let n = (self.normals[t[0] as usize] * hit.bary.x
            + self.normals[t[1] as usize] * hit.bary.y
            + self.normals[t[2] as usize] * hit.bary.z)
            .normalize_or_zero();
        let off = p - hit.point;
        let along = off.dot(n);
        // Beside the border the offset runs along the sheet, not through it.
        if hit.distance > 1e-6 && along.abs() < 0.7 * hit.distance {
            return None;
        }
        let d = hit.distance.copysign(along);
        (d > -self.max_depth).then_some((d, hit.point, n))
    }
}

impl Collider for GarmentSurfaceCollider {
    fn resolve(&self, p: Vec3, thickness: f32) -> Option<(Vec3, Vec3)> {
        let (d, q, n) = self.signed_distance(p)?;
        (d < thickness).then(|| (q + n * thickness, n))
    }
}

/// +1 if the winding of `triangles` faces away from the body (`body_normal_at(p)` gives the
/// body's outward normal nearest to `p`), −1 otherwise, by the vote of the vertex normals.
pub fn outward_winding(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    body_normal_at: impl Fn(Vec3) -> Vec3,
) -> f32 {
    let vote: f32 = vertex_normals(positions, triangles)
        .iter()
        .zip(positions)
        .map(|(n, p)| n.dot(body_normal_at(*p)))
        .sum();
    if vote >= 0.0 { 1.0 } else { -1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square sheet at y = 0 wound to face +Y.
    fn sheet() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        (p, vec![[0, 2, 1], [0, 3, 2]])
    }

    #[test]
    fn points_under_the_sheet_move_over_it_and_points_beside_it_stay() {
        let (p, t) = sheet();
        assert_eq!(outward_winding(&p, &t, |_| Vec3::Y), 1.0);
        assert_eq!(outward_winding(&p, &t, |_| -Vec3::Y), -1.0);
        let c = GarmentSurfaceCollider::new(&p, &t, 1.0);
        // Under the sheet by 5 mm: pushed to 3 mm over it.
        let (q, n) = c.resolve(Vec3::new(0.5, -0.005, 0.5), 0.003).unwrap();
        assert!(q.distance(Vec3::new(0.5, 0.003, 0.5)) < 1e-6 && n == Vec3::Y);
        // Well over it: untouched.
        assert!(c.resolve(Vec3::new(0.5, 0.05, 0.5), 0.003).is_none());
        // Beside its border, level with it: not a penetration.
        assert!(c.resolve(Vec3::new(1.2, -0.001, 0.5), 0.003).is_none());
        // Far under it: another part of the outfit, not a penetration.
        assert!(c.resolve(Vec3::new(0.5, -0.1, 0.5), 0.003).is_none());
        // Flipped winding: the same sheet facing -Y pushes the other way.
        let flipped = GarmentSurfaceCollider::new(&p, &t, -1.0);
        let (q, _) = flipped.resolve(Vec3::new(0.5, 0.005, 0.5), 0.003).unwrap();
        assert!((q.y + 0.003).abs() < 1e-6);
    }

    /// A closed box from `lo` to `hi`, wound outward.
    fn box_collider(lo: Vec3, hi: Vec3) -> MeshCollider {
        let p: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let t: Vec<[u32; 3]> = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        MeshCollider::new(&p, &t)
    }

    #[test]
    fn the_part_of_a_sheet_inside_the_body_pushes_nothing() {
        let (p, t) = sheet();
        // A "hand" through the sheet's middle of the far triangle [0, 3, 2] (centre x 1/3,
        // z 2/3), clear of the near one's centre.
        let hand = box_collider(Vec3::new(0.1, -0.05, 0.5), Vec3::new(0.45, 0.05, 0.9));
        assert!(hand.signed_distance(Vec3::new(1.0 / 3.0, 0.0, 2.0 / 3.0)).0 < 0.0);
        assert!(hand.signed_distance(Vec3::new(2.0 / 3.0, 0.0, 1.0 / 3.0)).0 > 0.0);
        let c = GarmentSurfaceCollider::outside_body(&p, &t, 1.0, &hand);
        // Under the far triangle, inside the hand: not pushed out over the sheet.
        assert!(c.resolve(Vec3::new(0.3, -0.005, 0.7), 0.003).is_none());
        // Under the near triangle, outside the hand: pushed as before.
        let (q, _) = c.resolve(Vec3::new(0.7, -0.005, 0.3), 0.003).unwrap();
        assert!(q.distance(Vec3::new(0.7, 0.003, 0.3)) < 1e-6);
    }
}
