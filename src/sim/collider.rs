//! Colliders: a sphere (for tests) and the posed body (a BVH of its triangles, rebuilt from the
//! posed vertices; signed distance from the closest point and the interpolated normal).

use crate::geometry::TriangleBvh;
use glam::Vec3;
use std::collections::HashMap;

/// Something particles must stay outside of, by `thickness`.
pub trait Collider: Sync {
    /// If `p` is closer than `thickness` (or inside), the point it must move to and the
    /// surface normal there.
    fn resolve(&self, p: Vec3, thickness: f32) -> Option<(Vec3, Vec3)>;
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

/// A closed triangle mesh (the posed body). The inside test uses angle-weighted pseudonormals
/// (Bærentzen and Aanæs 2005): the face normal inside a triangle, the mean of the two face
/// normals on an edge, the angle-weighted normal at a vertex, which is exact for closed meshes
/// even in creases, where interpolated vertex normals can point the wrong way.
#[derive(Debug, Clone)]
pub struct MeshCollider {
    bvh: TriangleBvh,
    face_normals: Vec<Vec3>,
    vertex_normals: Vec<Vec3>,
    edge_normals: HashMap<(u32, u32), Vec3>,
}

impl MeshCollider {
    /// A collider over `positions`/`triangles` (outward winding).
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]]) -> Self {
        let mut vertex_normals = vec![Vec3::ZERO; positions.len()];
        let mut edge_normals: HashMap<(u32, u32), Vec3> = HashMap::new();
        let mut face_normals = Vec::with_capacity(triangles.len());
        for t in triangles {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            face_normals.push(n);
            for k in 0..3 {
                let (p, q, r) = (
                    positions[t[k] as usize],
                    positions[t[(k + 1) % 3] as usize],
                    positions[t[(k + 2) % 3] as usize],
                );
                let angle = (q - p).angle_between(r - p);
                if angle.is_finite() {
                    vertex_normals[t[k] as usize] += n * angle;
                }
                let (i, j) = (t[k], t[(k + 1) % 3]);
                *edge_normals.entry((i.min(j), i.max(j))).or_default() += n;
            }
        }
        vertex_normals
            .iter_mut()
            .for_each(|n| *n = n.normalize_or_zero());
        edge_normals
            .values_mut()
            .for_each(|n| *n = n.normalize_or_zero());
        MeshCollider {
            bvh: TriangleBvh::new(positions, triangles),
            face_normals,
            vertex_normals,
            edge_normals,
        }
    }

    /// Signed distance of `p` (negative inside), its closest point and the outward normal there.
    pub fn signed_distance(&self, p: Vec3) -> (f32, Vec3, Vec3) {
        let hit = self.bvh.closest(p).expect("the collider has triangles");
        let t = self.bvh.triangles()[hit.triangle as usize];
        const EPS: f32 = 1e-4;
        let zero: Vec<usize> = (0..3).filter(|&k| hit.bary[k] < EPS).collect();
        let n = match zero.len() {
            0 => self.face_normals[hit.triangle as usize],
            1 => {
                let k = zero[0];
                let (i, j) = (t[(k + 1) % 3], t[(k + 2) % 3]);
                self.edge_normals
                    .get(&(i.min(j), i.max(j)))
                    .copied()
                    .unwrap_or(self.face_normals[hit.triangle as usize])
            }
            _ => {
                let k = (0..3).find(|k| !zero.contains(k)).unwrap_or(0);
                self.vertex_normals[t[k] as usize]
            }
        };
        let side = (p - hit.point).dot(n);
        (hit.distance.copysign(side), hit.point, n)
    }
}

impl Collider for MeshCollider {
    fn resolve(&self, p: Vec3, thickness: f32) -> Option<(Vec3, Vec3)> {
        let (d, q, n) = self.signed_distance(p);
        (d < thickness).then(|| (q + n * thickness, n))
    }
}
