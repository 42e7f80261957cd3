//! Collision resolve (the runtime stage after the deformation): garment vertices inside the
//! posed body, or closer than `epsilon` to it, move out along the body normal to `epsilon`.
//! Cheap and explicit, as the paper's post-process after AnimNet.

use crate::sim::MeshCollider;
use glam::Vec3;

/// Default clearance above the skin, metres.
pub const DEFAULT_EPSILON_M: f32 = 0.003;

/// What a resolve did.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ResolveReport {
    /// Fraction of vertices inside the body before.
    pub inside_before: f32,
    /// Fraction of vertices inside the body after.
    pub inside_after: f32,
    /// Vertices moved.
    pub moved: usize,
}

/// A vertex's relation to the body after the resolve: signed distance and body normal.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyContact {
    /// Signed distance to the body surface, metres (negative inside).
    pub distance: f32,
    /// Unit body normal at the closest point.
    pub normal: Vec3,
    /// The closest body triangle.
    pub triangle: u32,
}

/// Pushes `points` out of `body` to at least `epsilon` in place.
pub fn resolve_body_collisions(
    points: &mut [Vec3],
    body: &MeshCollider,
    epsilon: f32,
) -> ResolveReport {
    resolve_body_collisions_into(points, body, epsilon, |_| None, &mut Vec::new())
}

/// [`resolve_body_collisions`], also giving each point's contact after the resolve (what the
/// layer resolve needs, so it does not query the body again). Moved points are queried again,
/// the others keep their first query. `hint(i)` (a body triangle for point `i`, such as its
/// binding's) only speeds the queries up.
pub fn resolve_body_collisions_into(
    points: &mut [Vec3],
    body: &MeshCollider,
    epsilon: f32,
    hint: impl Fn(usize) -> Option<u32>,
    contacts: &mut Vec<BodyContact>,
) -> ResolveReport {
    let n = points.len().max(1) as f32;
    let (mut inside, mut moved, mut after) = (0usize, 0usize, 0usize);
    contacts.clear();
    for (i, p) in points.iter_mut().enumerate() {
        let (mut d, q, mut normal, mut triangle) = body.signed_distance_near(*p, hint(i));
        if d < 0.0 {
            inside += 1;
        }
        if d < epsilon {
            let out = body.push_out(q, normal, triangle, epsilon);
            *p = out.point;
            moved += 1;
            (d, normal, triangle) = out.checked.unwrap_or_else(|| {
                let (d, _, n, t) = body.signed_distance_near(out.point, Some(out.triangle));
                (d, n, t)
            });
        }
        if d < 0.0 {
            after += 1;
        }
        contacts.push(BodyContact {
            distance: d,
            normal,
            triangle,
        });
    }
    ResolveReport {
        inside_before: inside as f32 / n,
        inside_after: after as f32 / n,
        moved,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An octahedron of radius 1 (outward winding).
    fn octahedron() -> MeshCollider {
        let v = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
        let t = [
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        MeshCollider::new(&v, &t)
    }

    #[test]
    fn points_inside_or_too_close_move_out_and_others_stay() {
        let body = octahedron();
        let mut pts = vec![
            Vec3::splat(0.1),
            Vec3::new(0.0, 0.0, 1.005),
            Vec3::new(0.0, 3.0, 0.0),
        ];
        let r = resolve_body_collisions(&mut pts, &body, 0.01);
        assert_eq!(r.moved, 2);
        assert!((r.inside_before - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(r.inside_after, 0.0);
        for p in &pts[..2] {
            let d = body.signed_distance(*p).0;
            assert!((d - 0.01).abs() < 1e-4, "distance {d}");
        }
        assert_eq!(pts[2], Vec3::new(0.0, 3.0, 0.0));
    }
}
