//! Four triangles in SIMD lanes (structure of arrays) and the closest point of each to a query
//! point, all four at once and without branches: the leaves of [`crate::geometry::TriangleBvh`].
//!
//! The closest point of a triangle is its plane's foot point when that falls inside it, and
//! otherwise the nearest of the three edges' clamped projections; every lane computes all four
//! candidates and keeps the nearest, which on a CPU's vector unit costs less than one scalar
//! test's unpredictable branches (Ericson's region walk, `closest_point_on_triangle`).

use glam::{Vec3, Vec4};

/// Up to four triangles, a lane each: corner `a` and the edges `b - a`, `c - a`, each as three
/// lanes of x, y and z. Lanes past the leaf's triangles repeat its last one.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct TrianglePacket {
    a: Lanes3,
    ab: Lanes3,
    ac: Lanes3,
    /// The triangle in each lane.
    pub(crate) triangles: [u32; 4],
}

/// Squared distances from a point to a packet's four triangles, and where each closest point is
/// (barycentric weights of `b` and `c`; `a`'s is one minus both).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PacketDistances {
    pub(crate) distance_sq: Vec4,
    pub(crate) v: Vec4,
    pub(crate) w: Vec4,
}

impl PacketDistances {
    /// The lane of the smallest distance (the first of equal ones) and that distance.
    pub(crate) fn nearest(&self) -> (usize, f32) {
        let d = self.distance_sq;
        let m = d.min_element();
        let lane = d.cmpeq(Vec4::splat(m)).bitmask().trailing_zeros() as usize;
        // A NaN distance (a NaN query point) matches no lane: report lane 0 and the NaN.
        (lane.min(3), m)
    }
}

/// Four 3-vectors, a lane each. Plain fields and operators: `[Vec4; 3]` with array `map`s
/// compiled to closures that were not inlined.
#[derive(Debug, Clone, Copy, Default)]
struct Lanes3 {
    x: Vec4,
    y: Vec4,
    z: Vec4,
}

impl Lanes3 {
    fn splat(p: Vec3) -> Self {
        Lanes3 {
            x: Vec4::splat(p.x),
            y: Vec4::splat(p.y),
            z: Vec4::splat(p.z),
        }
    }

    fn set_lane(&mut self, lane: usize, p: Vec3) {
        self.x[lane] = p.x;
        self.y[lane] = p.y;
        self.z[lane] = p.z;
    }

    fn dot(self, o: Self) -> Vec4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    fn sub(self, o: Self) -> Self {
        Lanes3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }

    /// `self - s o`.
    fn sub_scaled(self, s: Vec4, o: Self) -> Self {
        Lanes3 {
            x: self.x - s * o.x,
            y: self.y - s * o.y,
            z: self.z - s * o.z,
        }
    }
}

impl TrianglePacket {
    /// The packet of `triangles` (one to four) of `positions`.
    pub(crate) fn new(positions: &[Vec3], triangles: &[[u32; 3]], ids: &[u32]) -> Self {
        assert!(
            (1..=4).contains(&ids.len()),
            "a packet holds one to four triangles"
        );
        let mut p = TrianglePacket::default();
        for lane in 0..4 {
            p.triangles[lane] = ids[lane.min(ids.len() - 1)];
        }
        p.refit(positions, triangles);
        p
    }

    /// Refills the packet from moved `positions` (the same triangles); returns its bounding box.
    pub(crate) fn refit(&mut self, positions: &[Vec3], triangles: &[[u32; 3]]) -> (Vec3, Vec3) {
        // Lanes past the leaf's triangles repeat the last one, so they leave the box as it is.
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        // One lane at a time straight into the packet: vectors built in a local and copied
        // stall on store forwarding.
        for lane in 0..4 {
            let [ia, ib, ic] = triangles[self.triangles[lane] as usize];
            let (a, b, c) = (
                positions[ia as usize],
                positions[ib as usize],
                positions[ic as usize],
            );
            lo = lo.min(a).min(b).min(c);
            hi = hi.max(a).max(b).max(c);
            self.a.set_lane(lane, a);
            self.ab.set_lane(lane, b - a);
            self.ac.set_lane(lane, c - a);
        }
        (lo, hi)
    }

    /// The closest point of each lane's triangle to `p`.
    pub(crate) fn closest(&self, p: Vec3) -> PacketDistances {
        let (ab, ac) = (self.ab, self.ac);
        let ap = Lanes3::splat(p).sub(self.a);
        let (d00, d01, d11) = (ab.dot(ab), ab.dot(ac), ac.dot(ac));
        let (e0, e1) = (ab.dot(ap), ac.dot(ap));
        // Squared length of ap - v ab - w ac.
        let residual = |v: Vec4, w: Vec4| {
            let r = ap.sub_scaled(v, ab).sub_scaled(w, ac);
            r.dot(r)
        };
        let (zero, one) = (Vec4::ZERO, Vec4::ONE);
        let tiny = Vec4::splat(f32::MIN_POSITIVE);
        // The plane's foot point, valid where it is inside a non-degenerate triangle.
        let det = d00 * d11 - d01 * d01;
        let (fv, fw) = ((d11 * e0 - d01 * e1) / det, (d00 * e1 - d01 * e0) / det);
        let inside = det.cmpgt(zero) & fv.cmpge(zero) & fw.cmpge(zero) & (fv + fw).cmple(one);
        let mut best = PacketDistances {
            distance_sq: Vec4::select(inside, residual(fv, fw), Vec4::INFINITY),
            v: fv,
            w: fw,
        };
        let mut keep = |v: Vec4, w: Vec4| {
            let d = residual(v, w);
            let nearer = d.cmplt(best.distance_sq);
            best.distance_sq = Vec4::select(nearer, d, best.distance_sq);
            best.v = Vec4::select(nearer, v, best.v);
            best.w = Vec4::select(nearer, w, best.w);
        };
        // Edge ab, then ac, then bc (b + u (c - b): weights 1 - u and u).
        let u = (e0 / d00.max(tiny)).clamp(zero, one);
        keep(u, zero);
        let u = (e1 / d11.max(tiny)).clamp(zero, one);
        keep(zero, u);
        let (bc, bp) = (ac.sub(ab), ap.sub(ab));
        let u = (bc.dot(bp) / bc.dot(bc).max(tiny)).clamp(zero, one);
        keep(one - u, u);
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::closest_point_on_triangle;
    use rand::{Rng, SeedableRng};

    #[test]
    fn every_lane_agrees_with_the_scalar_closest_point() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut r = |s: f32| Vec3::new(rng.random(), rng.random(), rng.random()) * s;
        let mut positions: Vec<Vec3> = (0..12).map(|_| r(1.0)).collect();
        // Lane 3: a degenerate triangle (two equal corners); lane 2 a sliver.
        positions[10] = positions[9];
        positions[8] = positions[6] + (positions[7] - positions[6]) * 0.5 + Vec3::splat(1e-4);
        let triangles = [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11]];
        let packet = TrianglePacket::new(&positions, &triangles, &[0, 1, 2, 3]);
        for _ in 0..500 {
            let p = r(3.0) - Vec3::ONE;
            let got = packet.closest(p);
            for (lane, t) in triangles.iter().enumerate() {
                let [a, b, c] = t.map(|v| positions[v as usize]);
                let w = closest_point_on_triangle(p, a, b, c);
                let mut want = (a * w.x + b * w.y + c * w.z).distance_squared(p);
                if !want.is_finite() {
                    // The scalar walk divides by zero on a degenerate triangle: its edges.
                    let segment = |x: Vec3, y: Vec3| {
                        let u = ((p - x).dot(y - x) / (y - x).length_squared()).clamp(0.0, 1.0);
                        (x + (y - x) * if u.is_finite() { u } else { 0.0 }).distance_squared(p)
                    };
                    want = segment(a, b).min(segment(b, c)).min(segment(a, c));
                }
                let d = got.distance_sq[lane];
                assert!(
                    (d - want).abs() <= 1e-5 * want.max(1e-3),
                    "lane {lane}: {d} vs {want}"
                );
                let (v, w) = (got.v[lane], got.w[lane]);
                let q = a * (1.0 - v - w) + b * v + c * w;
                assert!((q.distance_squared(p) - d).abs() <= 1e-5 * d.max(1e-3));
            }
        }
    }

    #[test]
    fn short_leaves_repeat_their_last_triangle_and_the_nearest_lane_is_the_first_of_ties() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let packet = TrianglePacket::new(&positions, &[[0, 1, 2]], &[0]);
        assert_eq!(packet.triangles, [0; 4]);
        let d = packet.closest(Vec3::new(0.25, 0.25, 2.0));
        assert_eq!(d.nearest(), (0, 4.0));
        let mut again = packet;
        let bounds = again.refit(&positions, &[[0, 1, 2]]);
        assert_eq!(bounds, (Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)));
    }
}
