//! Building a binary triangle tree (median split on the longest axis, leaves of up to
//! [`LEAF`] triangles, optionally keeping groups of triangles in subtrees of their own), which
//! [`crate::geometry::TriangleBvh`] then collapses into its 4-wide tree.

use glam::Vec3;

/// Most triangles a leaf (one SIMD packet).
pub(crate) const LEAF: usize = 4;

/// A node of the binary tree.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BinaryNode {
    pub(crate) lo: Vec3,
    pub(crate) hi: Vec3,
    pub(crate) kind: BinaryKind,
}

/// An inner node's children, or a leaf's range of `BinaryTree::order`.
#[derive(Debug, Clone, Copy)]
pub(crate) enum BinaryKind {
    Inner { left: u32, right: u32 },
    Leaf { start: u32, end: u32 },
}

/// The tree: node 0 is the root; `order` lists the triangles leaf by leaf.
#[derive(Debug, Clone)]
pub(crate) struct BinaryTree {
    pub(crate) nodes: Vec<BinaryNode>,
    pub(crate) order: Vec<u32>,
}

struct Builder<'a> {
    positions: &'a [Vec3],
    triangles: &'a [[u32; 3]],
    centroids: Vec<Vec3>,
    groups: Option<&'a [u32]>,
    tree: BinaryTree,
}

/// Builds the tree over `triangles` (at least one). With `groups` (one a triangle, such as
/// the bone that moves a body triangle most), the levels that split groups come first and
/// each group gets subtrees of its own: a tree refitted as the groups move rigidly-ish then
/// keeps tight boxes, where a plain median split would mix an arm's and the torso's triangles.
pub(crate) fn build_binary(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    groups: Option<&[u32]>,
) -> BinaryTree {
    let centroids = triangles
        .iter()
        .map(|t| t.map(|v| positions[v as usize]).iter().sum::<Vec3>() / 3.0)
        .collect();
    let mut b = Builder {
        positions,
        triangles,
        centroids,
        groups: groups.filter(|g| g.len() == triangles.len()),
        tree: BinaryTree {
            nodes: Vec::with_capacity(2 * triangles.len() / LEAF + 1),
            order: (0..triangles.len() as u32).collect(),
        },
    };
    b.build(0, triangles.len());
    b.tree
}

impl Builder<'_> {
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

    /// Builds the node over `order[start..end]`, returning its index.
    fn build(&mut self, start: usize, end: usize) -> u32 {
        let (lo, hi) = self.bounds(&self.tree.order[start..end]);
        let node = self.tree.nodes.len();
        self.tree.nodes.push(BinaryNode {
            lo,
            hi,
            kind: BinaryKind::Leaf {
                start: start as u32,
                end: end as u32,
            },
        });
        if end - start <= LEAF {
            return node as u32;
        }
        let mid = match self.groups.and_then(|g| self.split_groups(start, end, g)) {
            Some(mid) => mid,
            None => {
                let ext = hi - lo;
                let axis = if ext.x >= ext.y && ext.x >= ext.z {
                    0
                } else if ext.y >= ext.z {
                    1
                } else {
                    2
                };
                let mid = (start + end) / 2;
                let c = &self.centroids;
                self.tree.order[start..end].select_nth_unstable_by(mid - start, |a, b| {
                    c[*a as usize][axis].total_cmp(&c[*b as usize][axis])
                });
                mid
            }
        };
        let left = self.build(start, mid);
        let right = self.build(mid, end);
        self.tree.nodes[node].kind = BinaryKind::Inner { left, right };
        node as u32
    }

    /// Splits `order[start..end]`, which holds several groups, between two sets of whole
    /// groups (ordered by their centroids along the axis they spread most on, cut near half
    /// the triangles). `None` if the range holds a single group.
    fn split_groups(&mut self, start: usize, end: usize, groups: &[u32]) -> Option<usize> {
        let mut sums: std::collections::BTreeMap<u32, (Vec3, usize)> = Default::default();
        for &t in &self.tree.order[start..end] {
            let e = sums.entry(groups[t as usize]).or_insert((Vec3::ZERO, 0));
            e.0 += self.centroids[t as usize];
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
        let first: std::collections::BTreeSet<u32> = gs[..cut].iter().map(|g| g.0).collect();
        // A stable partition (the first set's triangles first), each triangle's side looked
        // up once: a sort keyed on the set would look it up at every comparison.
        let range = &mut self.tree.order[start..end];
        let (mut front, back): (Vec<u32>, Vec<u32>) = range
            .iter()
            .partition(|&&t| first.contains(&groups[t as usize]));
        let mid = start + front.len();
        front.extend(back);
        range.copy_from_slice(&front);
        Some(mid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaves_cover_every_triangle_once_and_groups_stay_apart() {
        // A strip of 40 triangles along x, in two groups that interleave along it.
        let positions: Vec<Vec3> = (0..42)
            .map(|i| Vec3::new(i as f32 * 0.5, (i % 2) as f32, 0.0))
            .collect();
        let triangles: Vec<[u32; 3]> = (0..40).map(|i| [i, i + 1, i + 2]).collect();
        let groups: Vec<u32> = (0..40).map(|i| (i / 5) % 2).collect();
        let tree = build_binary(&positions, &triangles, Some(&groups));
        let mut seen = [0; 40];
        for n in &tree.nodes {
            if let BinaryKind::Leaf { start, end } = n.kind {
                assert!((1..=LEAF as u32).contains(&(end - start)));
                let leaf = &tree.order[start as usize..end as usize];
                assert!(
                    leaf.iter()
                        .all(|&t| groups[t as usize] == groups[leaf[0] as usize])
                );
                for &t in leaf {
                    seen[t as usize] += 1;
                    for v in triangles[t as usize] {
                        let p = positions[v as usize];
                        assert!(p.cmpge(n.lo).all() && p.cmple(n.hi).all());
                    }
                }
            }
        }
        assert!(seen.iter().all(|&k| k == 1));
    }
}
