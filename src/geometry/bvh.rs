//! A bounding-volume hierarchy over triangles for closest-point queries: a 4-wide tree whose
//! nodes keep their children's boxes in SIMD lanes and whose leaves are SIMD packets of up to
//! four triangles, so a query measures four boxes, or four triangles, at a time.

use crate::geometry::bvh_build::{BinaryKind, BinaryTree, build_binary};
use crate::geometry::closest_point_on_triangle;
use crate::geometry::triangle_packet::TrianglePacket;
use glam::{Vec3, Vec4};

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

/// A child slot: an inner node's index, a leaf's packet with [`LEAF_BIT`] set, or [`EMPTY`].
type Child = u32;
const LEAF_BIT: u32 = 1 << 31;
const EMPTY: u32 = u32::MAX;
/// An empty slot's box: never near anything.
const INVERTED: (Vec3, Vec3) = (Vec3::INFINITY, Vec3::NEG_INFINITY);

/// Four children's boxes, a lane each (an empty slot's box is inverted, so it is never near).
#[derive(Debug, Clone, Copy)]
struct WideNode {
    min: [Vec4; 3],
    max: [Vec4; 3],
    child: [Child; 4],
}

impl WideNode {
    const EMPTY: WideNode = WideNode {
        min: [Vec4::INFINITY; 3],
        max: [Vec4::NEG_INFINITY; 3],
        child: [EMPTY; 4],
    };

    /// Sets all four boxes at once (empty slots inverted).
    fn set_boxes(&mut self, b: &[(Vec3, Vec3); 4]) {
        for k in 0..3 {
            self.min[k] = Vec4::new(b[0].0[k], b[1].0[k], b[2].0[k], b[3].0[k]);
            self.max[k] = Vec4::new(b[0].1[k], b[1].1[k], b[2].1[k], b[3].1[k]);
        }
    }

    /// The box around all four children.
    fn bounds(&self) -> (Vec3, Vec3) {
        let [x, y, z] = &self.min;
        let [u, v, w] = &self.max;
        (
            Vec3::new(x.min_element(), y.min_element(), z.min_element()),
            Vec3::new(u.max_element(), v.max_element(), w.max_element()),
        )
    }

    /// Squared distances from `p` (splatted, x y z) to the four boxes.
    fn distances_sq(&self, p: &[Vec4; 3]) -> Vec4 {
        let mut d2 = Vec4::ZERO;
        for ((&lo, &hi), &q) in self.min.iter().zip(&self.max).zip(p) {
            let d = (lo - q).max(q - hi).max(Vec4::ZERO);
            d2 += d * d;
        }
        d2
    }
}

/// An AABB tree over a triangle mesh (built as a binary median-split tree, see
/// `bvh_build`, then collapsed two levels a node into a 4-wide one).
#[derive(Debug, Clone)]
pub struct TriangleBvh {
    /// Node 0 is the root; children come after their parents.
    nodes: Vec<WideNode>,
    packets: Vec<TrianglePacket>,
    /// Each triangle's packet (where a hinted query starts).
    packet_of: Vec<u32>,
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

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
        let mut bvh = TriangleBvh {
            nodes: Vec::new(),
            packets: Vec::with_capacity(triangles.len() / 3 + 1),
            packet_of: vec![0; triangles.len()],
            positions: positions.to_vec(),
            triangles: triangles.to_vec(),
        };
        if !triangles.is_empty() {
            let tree = build_binary(positions, triangles, groups);
            bvh.collapse(&tree, 0);
        }
        bvh
    }

    /// Makes the wide node over binary node `b` (its children, or their children where they
    /// are inner nodes: up to four slots) and returns its index.
    fn collapse(&mut self, tree: &BinaryTree, b: u32) -> u32 {
        let index = self.nodes.len();
        self.nodes.push(WideNode::EMPTY);
        let mut kids = Vec::with_capacity(4);
        match tree.nodes[b as usize].kind {
            BinaryKind::Leaf { .. } => kids.push(b),
            BinaryKind::Inner { left, right } => {
                for c in [left, right] {
                    match tree.nodes[c as usize].kind {
                        BinaryKind::Inner { left, right } => kids.extend([left, right]),
                        BinaryKind::Leaf { .. } => kids.push(c),
                    }
                }
            }
        }
        let mut boxes = [INVERTED; 4];
        for (slot, &k) in kids.iter().enumerate() {
            let node = tree.nodes[k as usize];
            let child = match node.kind {
                BinaryKind::Leaf { start, end } => {
                    let ids = &tree.order[start as usize..end as usize];
                    let packet = self.packets.len() as u32;
                    self.packets
                        .push(TrianglePacket::new(&self.positions, &self.triangles, ids));
                    for &t in ids {
                        self.packet_of[t as usize] = packet;
                    }
                    packet | LEAF_BIT
                }
                BinaryKind::Inner { .. } => self.collapse(tree, k),
            };
            self.nodes[index].child[slot] = child;
            boxes[slot] = (node.lo, node.hi);
        }
        self.nodes[index].set_boxes(&boxes);
        index as u32
    }

    /// The closest point of the mesh to `p` (`None` for an empty mesh).
    pub fn closest(&self, p: Vec3) -> Option<ClosestHit> {
        self.closest_near(p, None)
    }

    /// Triangle `t`'s closest point to `p` by the scalar walk (`distance` squared).
    fn hit(&self, p: Vec3, t: u32) -> ClosestHit {
        let [a, b, c] = self.corners(t);
        self.hit_at(p, t, closest_point_on_triangle(p, a, b, c))
    }

    /// The point of triangle `t` with barycentric weights `w` (`distance` squared).
    fn hit_at(&self, p: Vec3, t: u32, w: Vec3) -> ClosestHit {
        let [a, b, c] = self.corners(t);
        let q = a * w.x + b * w.y + c * w.z;
        ClosestHit {
            triangle: t,
            bary: w,
            point: q,
            distance: q.distance_squared(p),
        }
    }

    fn corners(&self, t: u32) -> [Vec3; 3] {
        self.triangles[t as usize].map(|v| self.positions[v as usize])
    }

    /// [`TriangleBvh::closest`] starting from triangle `hint` (a good guess, such as last
    /// frame's answer or the vertex's binding, prunes most of the tree; any hint is correct).
    pub fn closest_near(&self, p: Vec3, hint: Option<u32>) -> Option<ClosestHit> {
        if self.triangles.is_empty() {
            return None;
        }
        // The hint's whole packet first: its four triangles cost one test.
        let hinted = hint
            .filter(|&t| (t as usize) < self.triangles.len())
            .map(|t| self.packet_of[t as usize] | LEAF_BIT);
        // The nearest triangle so far, with its closest point's weights of b and c.
        let (mut best, mut best_d2) = (None, f32::INFINITY);
        let test = |child: Child, best: &mut Option<(u32, f32, f32)>, best_d2: &mut f32| {
            let packet = &self.packets[(child & !LEAF_BIT) as usize];
            let d = packet.closest(p);
            let (lane, d2) = d.nearest();
            if d2 < *best_d2 {
                *best = Some((packet.triangles[lane], d.v[lane], d.w[lane]));
                *best_d2 = d2;
            }
        };
        if let Some(h) = hinted {
            test(h, &mut best, &mut best_d2);
        }
        let splat = [Vec4::splat(p.x), Vec4::splat(p.y), Vec4::splat(p.z)];
        // A wide tree over a median split is about log4(n / 4) deep and each level leaves at
        // most three entries behind: 64 is ample. Entries keep their box distance, so a popped
        // entry that a closer hit has since ruled out costs no box test.
        let mut stack = [(0 as Child, 0f32); 64];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let (child, box_d2) = stack[top];
            if box_d2 >= best_d2 {
                continue;
            }
            if child & LEAF_BIT != 0 {
                if Some(child) != hinted {
                    test(child, &mut best, &mut best_d2);
                }
                continue;
            }
            let node = &self.nodes[child as usize];
            let d2 = node.distances_sq(&splat).to_array();
            // The slots still in reach, farthest first so the nearest is popped next.
            let mut near = [(EMPTY, 0f32); 4];
            let mut count = 0;
            for (slot, &d) in d2.iter().enumerate() {
                if d < best_d2 {
                    let mut j = count;
                    while j > 0 && near[j - 1].1 < d {
                        near[j] = near[j - 1];
                        j -= 1;
                    }
                    near[j] = (node.child[slot], d);
                    count += 1;
                }
            }
            if top + count > stack.len() {
                // Never for trees built here; fall back to the exhaustive answer.
                return self.closest_brute(p);
            }
            stack[top..top + count].copy_from_slice(&near[..count]);
            top += count;
        }
        // The winner measured again by the scalar test, so an answer does not depend on the
        // lanes' rounding (nor on the tree at all, for a given triangle); the lanes' own answer
        // where the scalar walk fails (it divides by zero on a degenerate triangle).
        match best {
            Some((t, v, w)) if best_d2.is_finite() => {
                let mut h = self.hit(p, t);
                if !h.distance.is_finite() {
                    h = self.hit_at(p, t, Vec3::new(1.0 - v - w, v, w));
                }
                h.distance = h.distance.sqrt();
                Some(h)
            }
            // A NaN or infinite query point: the exhaustive answer says what it can.
            _ => self.closest_brute(p),
        }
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
        // Children come after their parents, so a reverse sweep sees children first.
        for i in (0..self.nodes.len()).rev() {
            let mut boxes = [INVERTED; 4];
            for (slot, b) in boxes.iter_mut().enumerate() {
                let child = self.nodes[i].child[slot];
                if child == EMPTY {
                    continue;
                }
                *b = if child & LEAF_BIT != 0 {
                    let packet = &mut self.packets[(child & !LEAF_BIT) as usize];
                    packet.refit(&self.positions, &self.triangles)
                } else {
                    self.nodes[child as usize].bounds()
                };
            }
            self.nodes[i].set_boxes(&boxes);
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

    #[test]
    fn a_degenerate_triangle_nearest_gives_a_finite_answer() {
        // Triangle 0 has two equal corners (a segment along x); triangle 1 is far below.
        let positions = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(0.0, -5.0, 0.0),
            Vec3::new(1.0, -5.0, 0.0),
            Vec3::new(0.0, -5.0, 1.0),
        ];
        let bvh = TriangleBvh::new(&positions, &[[0, 0, 1], [2, 3, 4]]);
        let hit = bvh.closest(Vec3::new(0.5, 0.2, 0.0)).unwrap();
        assert_eq!(hit.triangle, 0);
        assert!((hit.distance - 0.2).abs() < 1e-6, "{hit:?}");
        assert!(
            hit.point.distance(Vec3::new(0.5, 0.0, 0.0)) < 1e-6,
            "{hit:?}"
        );
    }
}
