//! A bounding-volume hierarchy over triangles for closest-point queries.

use crate::geometry::closest_point_on_triangle;
use glam::Vec3;

/// The closest point of a mesh to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestHit {
    /// Triangle index.
    pub triangle: u32,
    /// Barycentric weights on it.
    pub bary: Vec3,
    /// The point.
    pub point: Vec3,
    /// Distance from the query.
    pub distance: f32,
}

#[derive(Debug, Clone, Copy)]
struct Node {
    min: Vec3,
    max: Vec3,
    /// Leaf: first triangle in `order`; inner: index of the left child (right is left + 1).
    start: u32,
    /// Leaf: triangle count; inner: 0.
    count: u32,
}

/// An AABB tree over a triangle mesh (median split on the longest axis, leaves of up to 4).
#[derive(Debug, Clone)]
pub struct TriangleBvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

const LEAF: usize = 4;

impl TriangleBvh {
    /// Builds the tree.
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]]) -> Self {
        let centroids: Vec<Vec3> = triangles
            .iter()
            .map(|t| {
                (positions[t[0] as usize] + positions[t[1] as usize] + positions[t[2] as usize])
                    / 3.0
            })
            .collect();
        let mut bvh = TriangleBvh {
            nodes: Vec::with_capacity(2 * triangles.len() / LEAF + 1),
            order: (0..triangles.len() as u32).collect(),
            positions: positions.to_vec(),
            triangles: triangles.to_vec(),
        };
        bvh.nodes.push(Node {
            min: Vec3::ZERO,
            max: Vec3::ZERO,
            start: 0,
            count: 0,
        });
        bvh.build(0, 0, triangles.len(), &centroids);
        bvh
    }

    fn bounds(&self, range: &[u32]) -> (Vec3, Vec3) {
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for &t in range {
            for &v in &self.triangles[t as usize] {
                lo = lo.min(self.positions[v as usize]);
                hi = hi.max(self.positions[v as usize]);
            }
        }
        (lo, hi)
    }

    fn build(&mut self, node: usize, start: usize, end: usize, centroids: &[Vec3]) {
        let (lo, hi) = self.bounds(&self.order[start..end]);
        self.nodes[node].min = lo;
        self.nodes[node].max = hi;
        if end - start <= LEAF {
            self.nodes[node].start = start as u32;
            self.nodes[node].count = (end - start) as u32;
            return;
        }
        let ext = hi - lo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = (start + end) / 2;
        self.order[start..end].select_nth_unstable_by(mid - start, |a, b| {
            centroids[*a as usize][axis].total_cmp(&centroids[*b as usize][axis])
        });
        let left = self.nodes.len();
        let blank = Node {
            min: Vec3::ZERO,
            max: Vec3::ZERO,
            start: 0,
            count: 0,
        };
        self.nodes.push(blank);
        self.nodes.push(blank);
        self.nodes[node].start = left as u32;
        self.nodes[node].count = 0;
        self.build(left, start, mid, centroids);
        self.build(left + 1, mid, end, centroids);
    }

    fn box_distance_sq(n: &Node, p: Vec3) -> f32 {
        let d = (n.min - p).max(p - n.max).max(Vec3::ZERO);
        d.length_squared()
    }

    /// The closest point of the mesh to `p` (`None` for an empty mesh).
    pub fn closest(&self, p: Vec3) -> Option<ClosestHit> {
        if self.triangles.is_empty() {
            return None;
        }
        let mut best: Option<ClosestHit> = None;
        let mut best_d2 = f32::INFINITY;
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let n = self.nodes[i];
            if Self::box_distance_sq(&n, p) >= best_d2 {
                continue;
            }
            if n.count > 0 {
                for &t in &self.order[n.start as usize..(n.start + n.count) as usize] {
                    let [a, b, c] = self.triangles[t as usize].map(|v| self.positions[v as usize]);
                    let w = closest_point_on_triangle(p, a, b, c);
                    let q = a * w.x + b * w.y + c * w.z;
                    let d2 = q.distance_squared(p);
                    if d2 < best_d2 {
                        best_d2 = d2;
                        best = Some(ClosestHit {
                            triangle: t,
                            bary: w,
                            point: q,
                            distance: d2.sqrt(),
                        });
                    }
                }
            } else {
                let (l, r) = (n.start as usize, n.start as usize + 1);
                // Visit the nearer child first.
                let (dl, dr) = (
                    Self::box_distance_sq(&self.nodes[l], p),
                    Self::box_distance_sq(&self.nodes[r], p),
                );
                if dl < dr {
                    stack.push(r);
                    stack.push(l);
                } else {
                    stack.push(l);
                    stack.push(r);
                }
            }
        }
        best
    }

    /// The mesh's triangles.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The mesh's positions.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn agrees_with_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let positions: Vec<Vec3> = (0..300)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        let triangles: Vec<[u32; 3]> = (0..200)
            .map(|_| {
                [
                    rng.random_range(0..300),
                    rng.random_range(0..300),
                    rng.random_range(0..300),
                ]
            })
            .collect();
        let bvh = TriangleBvh::new(&positions, &triangles);
        for _ in 0..200 {
            let p = Vec3::new(
                rng.random_range(-0.5..1.5),
                rng.random_range(-0.5..1.5),
                rng.random_range(-0.5..1.5),
            );
            let hit = bvh.closest(p).unwrap();
            let brute = triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|v| positions[v as usize]);
                    let w = closest_point_on_triangle(p, a, b, c);
                    (a * w.x + b * w.y + c * w.z).distance(p)
                })
                .fold(f32::INFINITY, f32::min);
            assert!((hit.distance - brute).abs() < 1e-6);
        }
    }
}
