//! Contact that remembers which side of the body a particle is on. The closest-point push of
//! [`MeshCollider::push_out`] is right while a particle is only a little inside; but a thin limb
//! that moves further than half its thickness in one step (a shin in a kick or a jog, an arm
//! swung through a sleeve) lands with the cloth in front of it past its middle, where the
//! closest surface is the far side, and the push puts the cloth out there: the limb has passed
//! through it, and a trouser leg then hangs beside the leg (BENCHMARKS.md, thirty-first and
//! fortieth sessions). The same would happen where a constraint pulls cloth most of the way
//! through a limb in one substep (a long-range limit is a straight line). A particle
//! therefore keeps the body point it was last outside of (a triangle and barycentric weights,
//! which move with the body), and when it is inside, behind that point, and the closest surface
//! faces the other way, it goes back out on the side it came from. A particle only a little
//! inside, or in a crease (where it is in front of the point it remembers), is pushed out by
//! the closest point as before.
//!
//! Asking that the body have moved past the particle (not the cloth into the body) kept the
//! leggings of the jog `002_03` outside their leg no better than the closest push did, so there
//! the cloth most likely went in by itself, carried by a constraint (BENCHMARKS.md, fortieth
//! session).

use crate::sim::MeshCollider;
use glam::Vec3;

/// A body point a particle was last outside of: a triangle of the collider's mesh and the
/// barycentric weights of the point on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceSide {
    /// Triangle index (the mesh's own order, kept by every collider of the same mesh).
    pub triangle: u32,
    /// Barycentric weights of the point on it.
    pub bary: Vec3,
}

/// A particle further than this from the body forgets its side (the cloth has left the body;
/// whatever it meets next is met afresh).
pub const SIDE_MEMORY_RANGE_M: f32 = 0.1;
/// A remembered point further than this from the particle is not used: more than a limb moves
/// in one step, so the memory no longer says where the particle came from.
pub const SIDE_MAX_RETURN_M: f32 = 0.15;

impl MeshCollider {
    /// The remembered point's position and interpolated normal on the mesh as it is now.
    pub fn surface_point(&self, side: SurfaceSide) -> (Vec3, Vec3) {
        let t = self.bvh.triangles()[side.triangle as usize];
        let p = self.bvh.positions();
        let w = side.bary;
        let q = p[t[0] as usize] * w.x + p[t[1] as usize] * w.y + p[t[2] as usize] * w.z;
        let n = (self.normals[t[0] as usize] * w.x
            + self.normals[t[1] as usize] * w.y
            + self.normals[t[2] as usize] * w.z)
            .normalize_or_zero();
        (q, n)
    }

    /// [`Collider::resolve`](crate::sim::Collider::resolve) for a particle at `p` whose last
    /// side is `side` (updated: the point it is outside of after the call, or `None` once it is
    /// further than [`SIDE_MEMORY_RANGE_M`] from the body).
    pub fn resolve_keeping_side(
        &self,
        p: Vec3,
        thickness: f32,
        side: &mut Option<SurfaceSide>,
    ) -> Option<(Vec3, Vec3)> {
        let hit = self.closest_hit(p, side.map(|s| s.triangle));
        if hit.distance >= thickness {
            *side = (hit.distance < SIDE_MEMORY_RANGE_M).then_some(hit.side);
            return None;
        }
        if hit.distance < 0.0
            && let Some(last) = *side
        {
            let (q, n) = self.surface_point(last);
            let behind = (p - q).dot(n) < 0.0;
            if behind && n.dot(hit.normal) < 0.0 && p.distance(q) < SIDE_MAX_RETURN_M {
                let out = self.push_out(q, n, last.triangle, thickness);
                return Some((out.point, out.push_normal));
            }
        }
        let out = self.push_out(hit.point, hit.normal, hit.side.triangle, thickness);
        *side = Some(hit.side);
        Some((out.point, out.push_normal))
    }
}

/// The closest point of the mesh to a query, with its side.
pub(crate) struct SideHit {
    /// Signed distance (negative inside).
    pub distance: f32,
    /// The point.
    pub point: Vec3,
    /// The interpolated normal there.
    pub normal: Vec3,
    /// The point as a triangle and weights.
    pub side: SurfaceSide,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Collider;

    /// A box 4 cm thick in x (a thin limb, seen edge on), 20 cm in y and z, centred at `x0`.
    fn slab(x0: f32) -> MeshCollider {
        let (hx, hy, hz) = (0.02, 0.1, 0.1);
        let mut v = Vec::new();
        for &z in &[-hz, hz] {
            for &y in &[-hy, hy] {
                for &x in &[-hx, hx] {
                    v.push(Vec3::new(x0 + x, y, z));
                }
            }
        }
        // Corners: index = xi + 2 yi + 4 zi; outward-wound quads as two triangles each.
        let quads = [
            [0, 4, 6, 2], // -x
            [1, 3, 7, 5], // +x
            [0, 1, 5, 4], // -y
            [2, 6, 7, 3], // +y
            [0, 2, 3, 1], // -z
            [4, 5, 7, 6], // +z
        ];
        let mut t = Vec::new();
        for [a, b, c, d] in quads {
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
        MeshCollider::new(&v, &t)
    }

    #[test]
    fn a_particle_the_limb_passes_goes_back_out_on_its_own_side() {
        let thickness = 0.003;
        // The particle rests 5 mm in front (+x) of the slab; it remembers that side.
        let before = slab(0.0);
        let p = Vec3::new(0.025, 0.0, 0.0);
        let mut side = None;
        assert_eq!(before.resolve_keeping_side(p, thickness, &mut side), None);
        assert!(side.is_some());
        // The slab moves 4 cm in +x in one step: the particle is now 3.5 cm behind its front
        // face and 5 mm inside the back one, whose push (the closest) would put it out behind.
        let after = slab(0.04);
        let (closest, _) = after.resolve(p, thickness).unwrap();
        assert!(
            closest.x < 0.02,
            "the closest push goes out the back: {closest}"
        );
        let (q, n) = after.resolve_keeping_side(p, thickness, &mut side).unwrap();
        assert!(
            (q.x - (0.06 + thickness)).abs() < 1e-4 && n.x > 0.99,
            "back out in front: {q} {n}"
        );
    }

    #[test]
    fn a_cloth_keeps_its_particles_sides_from_step_to_step_only_when_asked() {
        use crate::sim::{Cloth, ClothParams};
        let run = |keep_sides: bool| {
            let mut cloth = Cloth {
                x: vec![Vec3::new(0.025, 0.0, 0.0)],
                v: vec![Vec3::ZERO],
                inv_mass: vec![1.0],
                ..Default::default()
            };
            let params = ClothParams {
                gravity: Vec3::ZERO,
                substeps: 2,
                keep_sides,
                ..Default::default()
            };
            cloth.step(0.01, &params, &[&slab(0.0)]);
            // The limb jumps 4 cm past the particle between two steps.
            cloth.step(0.01, &params, &[&slab(0.04)]);
            cloth.x[0].x
        };
        assert!(run(false) < 0.02, "the closest push: out the back");
        assert!(run(true) > 0.06, "the side kept: out in front");
    }

    #[test]
    fn a_particle_pulled_nearly_through_a_still_limb_goes_back_to_its_side_too() {
        let thickness = 0.003;
        let body = slab(0.0);
        let mut side = None;
        body.resolve_keeping_side(Vec3::new(0.025, 0.0, 0.0), thickness, &mut side);
        // The body did not move; a constraint carried the cloth 3.5 cm in, 5 mm short of the
        // back face. The closest push would finish the crossing.
        let p = Vec3::new(-0.015, 0.0, 0.0);
        assert!(body.resolve(p, thickness).unwrap().0.x < -0.02);
        let (q, _) = body.resolve_keeping_side(p, thickness, &mut side).unwrap();
        assert!((q.x - (0.02 + thickness)).abs() < 1e-4, "{q}");
    }

    #[test]
    fn without_a_side_or_far_from_it_the_push_is_the_closest_one() {
        let thickness = 0.003;
        let after = slab(0.04);
        let p = Vec3::new(0.025, 0.0, 0.0);
        let mut side = None;
        let (q, _) = after.resolve_keeping_side(p, thickness, &mut side).unwrap();
        assert_eq!(Some(q), after.resolve(p, thickness).map(|x| x.0));
        // Far from the body it forgets its side.
        let mut side = Some(SurfaceSide {
            triangle: 0,
            bary: Vec3::splat(1.0 / 3.0),
        });
        assert_eq!(
            after.resolve_keeping_side(Vec3::new(1.0, 0.0, 0.0), thickness, &mut side),
            None
        );
        assert_eq!(side, None);
    }

    #[test]
    fn a_particle_only_a_little_inside_is_pushed_out_where_it_is() {
        let thickness = 0.003;
        let body = slab(0.0);
        let mut side = None;
        body.resolve_keeping_side(Vec3::new(0.022, 0.0, 0.0), thickness, &mut side);
        // 1 mm inside the front face: the closest push, as before, and the side stays in front.
        let (q, n) = body
            .resolve_keeping_side(Vec3::new(0.019, 0.01, 0.0), thickness, &mut side)
            .unwrap();
        assert!((q.x - 0.023).abs() < 1e-5 && n.x > 0.99, "{q} {n}");
        let (sq, sn) = body.surface_point(side.unwrap());
        assert!((sq.x - 0.02).abs() < 1e-5 && sn.x > 0.5, "{sq} {sn}");
    }
}
