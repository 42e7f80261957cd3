//! A bounding-volume hierarchy over triangles for closest-point queries.

use crate::geometry::closest_point_on_triangle;
use glam::{Vec3, Vec3A};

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
    // SIMD-aligned: box distances are most of a query's work.
    min: Vec3A,
    max: Vec3A,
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
        Self::new_grouped(positions, triangles, None)
    }

    /// Builds the tree keeping each group of triangles (`groups[t]`, such as the bone that
    /// moves a body triangle most) in subtrees of its own below the levels that split groups:
    /// a tree to be refitted as the groups move rigidly-ish then keeps tight boxes, where a
    /// plain median split would mix an arm's and the torso's triangles in one box.
    pub fn new_grouped(positions: &[Vec3], triangles: &[[u32; 3]], groups: Option<&[u32]>) -> Self {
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
            min: Vec3A::ZERO,
            max: Vec3A::ZERO,
            start: 0,
            count: 0,
        });
        let groups = groups.filter(|g| g.len() == triangles.len());
        bvh.build(0, 0, triangles.len(), &centroids, groups);
        bvh
    }

    /// Splits `order[start..end]`, which holds several groups, between two sets of whole
    /// groups (ordered by their centroids along the axis they spread most on, cut near half
    /// the triangles). `None` if the range holds a single group.
    fn split_groups(
        &mut self,
        start: usize,
        end: usize,
        centroids: &[Vec3],
        groups: &[u32],
    ) -> Option<usize> {
        let mut sums: std::collections::BTreeMap<u32, (Vec3, usize)> = Default::default();
        for &t in &self.order[start..end] {
            let e = sums.entry(groups[t as usize]).or_insert((Vec3::ZERO, 0));
            e.0 += centroids[t as usize];
            e.1 += 1;
        }
        if sums.len() < 2 {
            return None;
        }
        let mut gs: Vec<(u32, Vec3, usize)> = sums
            .into_iter()
            .map(|(g, (s, n))| (g, s / n as f32, n))
            .collect();
        let (lo, hi) = gs.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(l, h), g| (l.min(g.1), h.max(g.1)),
        );
        let axis = (hi - lo).max_position();
        gs.sort_by(|a, b| a.1[axis].total_cmp(&b.1[axis]).then(a.0.cmp(&b.0)));
        let half = (end - start) / 2;
        let (mut taken, mut cut) = (0usize, 1usize);
        for (k, g) in gs.iter().enumerate().take(gs.len() - 1) {
            taken += g.2;
            cut = k + 1;
            if taken >= half {
                break;
            }
        }
        let first: std::collections::HashSet<u32> = gs[..cut].iter().map(|g| g.0).collect();
        self.order[start..end].sort_by_key(|&t| !first.contains(&groups[t as usize]));
        Some(start + gs[..cut].iter().map(|g| g.2).sum::<usize>())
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

    fn build(
        &mut self,
        node: usize,
        start: usize,
        end: usize,
        centroids: &[Vec3],
        groups: Option<&[u32]>,
    ) {
        let (lo, hi) = self.bounds(&self.order[start..end]);
        self.nodes[node].min = lo.into();
        self.nodes[node].max = hi.into();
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
        let mid = match groups.and_then(|g| self.split_groups(start, end, centroids, g)) {
            Some(mid) => mid,
            None => {
                let mid = (start + end) / 2;
                self.order[start..end].select_nth_unstable_by(mid - start, |a, b| {
                    centroids[*a as usize][axis].total_cmp(&centroids[*b as usize][axis])
                });
                mid
            }
        };
        let left = self.nodes.len();
        let blank = Node {
            min: Vec3A::ZERO,
            max: Vec3A::ZERO,
            start: 0,
            count: 0,
        };
        self.nodes.push(blank);
        self.nodes.push(blank);
        self.nodes[node].start = left as u32;
        self.nodes[node].count = 0;
        self.build(left, start, mid, centroids, groups);
        self.build(left + 1, mid, end, centroids, groups);
    }

    fn box_distance_sq(n: &Node, p: Vec3A) -> f32 {
        let d = (n.min - p).max(p - n.max).max(Vec3A::ZERO);
        d.length_squared()
    }

    /// The closest point of the mesh to `p` (`None` for an empty mesh).
    pub fn closest(&self, p: Vec3) -> Option<ClosestHit> {
        self.closest_near(p, None)
    }

    fn hit(&self, p: Vec3, t: u32) -> ClosestHit {
        let [a, b, c] = self.triangles[t as usize].map(|v| self.positions[v as usize]);
        let w = closest_point_on_triangle(p, a, b, c);
        let q = a * w.x + b * w.y + c * w.z;
        ClosestHit {
            triangle: t,
            bary: w,
            point: q,
            distance: q.distance_squared(p),
        }
    }

    /// [`TriangleBvh::closest`] starting from triangle `hint` (a good guess, such as last
    /// frame's answer or the vertex's binding, prunes most of the tree; any hint is correct).
    pub fn closest_near(&self, p: Vec3, hint: Option<u32>) -> Option<ClosestHit> {
        if self.triangles.is_empty() {
            return None;
        }
        // `distance` holds the squared distance until the end.
        let mut best: Option<ClosestHit> = hint
            .filter(|&t| (t as usize) < self.triangles.len())
            .map(|t| self.hit(p, t));
        let mut best_d2 = best.map_or(f32::INFINITY, |h| h.distance);
        let pa = Vec3A::from(p);
        // Depth is at most about log2(n / LEAF) + a few for a median split: 64 is ample. Each
        // entry keeps its box distance, so a popped node is not measured twice.
        let mut stack = [(0u32, 0f32); 64];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let (i, box_d2) = stack[top];
            if box_d2 >= best_d2 {
                continue;
            }
            let n = self.nodes[i as usize];
            if n.count > 0 {
                for &t in &self.order[n.start as usize..(n.start + n.count) as usize] {
                    let h = self.hit(p, t);
                    if h.distance < best_d2 {
                        best_d2 = h.distance;
                        best = Some(h);
                    }
                }
            } else {
                let (l, r) = (n.start, n.start + 1);
                let (dl, dr) = (
                    Self::box_distance_sq(&self.nodes[l as usize], pa),
                    Self::box_distance_sq(&self.nodes[r as usize], pa),
                );
                // Visit the nearer child first.
                let (near, far) = if dl < dr {
                    ((l, dl), (r, dr))
                } else {
                    ((r, dr), (l, dl))
                };
                if top + 2 > stack.len() {
                    // Never for trees built here; fall back to the exhaustive answer.
                    return self.closest_brute(p);
                }
                if far.1 < best_d2 {
                    stack[top] = far;
                    top += 1;
                }
                if near.1 < best_d2 {
                    stack[top] = near;
                    top += 1;
                }
            }
        }
        best.map(|mut h| {
            h.distance = h.distance.sqrt();
            h
        })
    }

    fn closest_brute(&self, p: Vec3) -> Option<ClosestHit> {
        (0..self.triangles.len() as u32)
            .map(|t| self.hit(p, t))
            .min_by(|a, b| a.distance.total_cmp(&b.distance))
            .map(|mut h| {
                h.distance = h.distance.sqrt();
                h
            })
    }

    /// Moves the mesh's vertices to `positions` (same count, same triangles) and refits the
    /// boxes bottom-up, keeping the tree's structure: linear time, where a build sorts. The
    /// tree stays exact for queries; only its pruning degrades if the mesh deforms far from
    /// the shape it was built on (a posed body against its rest pose is fine).
    pub fn refit(&mut self, positions: &[Vec3]) {
        assert_eq!(
            positions.len(),
            self.positions.len(),
            "refit keeps the vertex count"
        );
        self.positions.copy_from_slice(positions);
        // Children are allocated after their parents, so a reverse sweep sees children first.
        for i in (0..self.nodes.len()).rev() {
            let n = self.nodes[i];
            let (lo, hi) = if n.count > 0 {
                let (lo, hi) =
                    self.bounds(&self.order[n.start as usize..(n.start + n.count) as usize]);
                (lo.into(), hi.into())
            } else {
                let (a, b) = (
                    self.nodes[n.start as usize],
                    self.nodes[n.start as usize + 1],
                );
                (a.min.min(b.min), a.max.max(b.max))
            };
            self.nodes[i].min = lo;
            self.nodes[i].max = hi;
        }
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

    fn brute_distance(p: Vec3, positions: &[Vec3], triangles: &[[u32; 3]]) -> f32 {
        triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| positions[v as usize]);
                let w = closest_point_on_triangle(p, a, b, c);
                (a * w.x + b * w.y + c * w.z).distance(p)
            })
            .fold(f32::INFINITY, f32::min)
    }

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
            let brute = brute_distance(p, &positions, &triangles);
            assert!((hit.distance - brute).abs() < 1e-6);
        }
    }

    #[test]
    fn a_refitted_tree_and_hinted_queries_agree_with_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut positions: Vec<Vec3> = (0..300)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        let triangles: Vec<[u32; 3]> = (0..200)
            .map(|_| [0, 0, 0].map(|_: u32| rng.random_range(0..300)))
            .collect();
        // Grouped by which third of the cube a triangle's first corner is in.
        let groups: Vec<u32> = triangles
            .iter()
            .map(|t| (positions[t[0] as usize].x * 3.0) as u32)
            .collect();
        let mut grouped = TriangleBvh::new_grouped(&positions, &triangles, Some(&groups));
        let mut bvh = TriangleBvh::new(&positions, &triangles);
        // Deform: a twist and a stretch, then refit.
        for p in positions.iter_mut() {
            let a = p.y * 1.5;
            *p = Vec3::new(
                p.x * a.cos() - p.z * a.sin(),
                p.y * 2.0,
                p.x * a.sin() + p.z * a.cos(),
            );
        }
        bvh.refit(&positions);
        grouped.refit(&positions);
        for k in 0..200 {
            let p = Vec3::new(
                rng.random_range(-1.0..1.5),
                rng.random_range(-0.5..2.5),
                rng.random_range(-1.0..1.5),
            );
            let brute = brute_distance(p, &positions, &triangles);
            let hinted = bvh.closest_near(p, Some(k % 200)).unwrap();
            assert!((bvh.closest(p).unwrap().distance - brute).abs() < 1e-6);
            assert!((hinted.distance - brute).abs() < 1e-6);
            assert!((grouped.closest(p).unwrap().distance - brute).abs() < 1e-6);
        }
    }
}
