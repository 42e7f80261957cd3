//! The main UV chart of the body: the connected piece of the UV layout with the largest area
//! (torso, arms and legs, as SMPL-UV's body part is in the paper), fitted into the unit square.

use crate::body::MeshPart;
use glam::Vec2;
use std::collections::{HashMap, HashSet};

/// A chart of a mesh's UV layout and its fit into [0, 1]².
#[derive(Debug, Clone, PartialEq)]
pub struct UvChart {
    /// Triangles of the mesh that belong to the chart.
    pub triangles: Vec<u32>,
    /// Lower corner of the chart's UV bounding box.
    pub min: Vec2,
    /// Upper corner of the chart's UV bounding box.
    pub max: Vec2,
    /// Uniform scale of the fit (square UV per mesh UV).
    pub scale: f32,
    /// Offset of the fit.
    pub offset: Vec2,
}

/// Fraction of the square left empty on each side, so dilation has room.
pub const CHART_MARGIN: f32 = 0.03;

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

impl UvChart {
    /// The largest-area chart of `mesh` (triangles sharing a UV index are connected).
    pub fn main_chart(mesh: &MeshPart) -> UvChart {
        let mut parent: Vec<u32> = (0..mesh.uvs.len() as u32).collect();
        for t in &mesh.triangle_uvs {
            for k in 1..3 {
                let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
                if a != b {
                    parent[a as usize] = b;
                }
            }
        }
        let mut area = HashMap::<u32, f32>::new();
        let roots: Vec<u32> = mesh
            .triangle_uvs
            .iter()
            .map(|t| find(&mut parent, t[0]))
            .collect();
        for (t, r) in mesh.triangle_uvs.iter().zip(&roots) {
            let [a, b, c] = t.map(|i| mesh.uvs[i as usize]);
            *area.entry(*r).or_default() += 0.5 * (b - a).perp_dot(c - a).abs();
        }
        let best = area
            .iter()
            .max_by(|x, y| x.1.total_cmp(y.1))
            .map(|(r, _)| *r)
            .unwrap_or(0);
        let triangles: Vec<u32> = (0..roots.len() as u32)
            .filter(|&t| roots[t as usize] == best)
            .collect();
        let (mut min, mut max) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for &t in &triangles {
            for i in mesh.triangle_uvs[t as usize] {
                min = min.min(mesh.uvs[i as usize]);
                max = max.max(mesh.uvs[i as usize]);
            }
        }
        let size = (max - min).max_element().max(1e-9);
        let scale = (1.0 - 2.0 * CHART_MARGIN) / size;
        // Centre the chart in the square.
        let offset = Vec2::splat(0.5) - (min + max) * 0.5 * scale;
        UvChart {
            triangles,
            min,
            max,
            scale,
            offset,
        }
    }

    /// A mesh UV in the unit square.
    pub fn to_square(&self, uv: Vec2) -> Vec2 {
        uv * self.scale + self.offset
    }

    /// The vertices of `mesh` (the mesh this chart was found on) with one UV on the chart, off
    /// its border (a border UV edge belongs to one chart triangle), with that UV: the
    /// vertices that are on no UV seam, which a map gives back by a read at their UV. Sorted
    /// by vertex.
    pub fn interior_vertices(&self, mesh: &MeshPart) -> Vec<(u32, u32)> {
        let mut uvs_of: HashMap<u32, Vec<u32>> = HashMap::new();
        let mut edge_count: HashMap<(u32, u32), u32> = HashMap::new();
        for &t in &self.triangles {
            let (tri, tuv) = (mesh.triangles[t as usize], mesh.triangle_uvs[t as usize]);
            for k in 0..3 {
                let uvs = uvs_of.entry(tri[k]).or_default();
                if !uvs.contains(&tuv[k]) {
                    uvs.push(tuv[k]);
                }
                let (a, b) = (tuv[k], tuv[(k + 1) % 3]);
                *edge_count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        let border: HashSet<u32> = edge_count
            .iter()
            .filter(|(_, n)| **n == 1)
            .flat_map(|((a, b), _)| [*a, *b])
            .collect();
        let mut out: Vec<(u32, u32)> = uvs_of
            .into_iter()
            .filter(|(_, uvs)| uvs.len() == 1 && !border.contains(&uvs[0]))
            .map(|(v, uvs)| (v, uvs[0]))
            .collect();
        out.sort_unstable();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_largest_piece_and_fits_it() {
        // Two UV islands: a big square (two triangles) and a small triangle.
        let uvs = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(0.5, 0.0),
            Vec2::new(0.5, 0.25),
            Vec2::new(0.0, 0.25),
            Vec2::new(0.8, 0.8),
            Vec2::new(0.9, 0.8),
            Vec2::new(0.8, 0.9),
        ];
        let mesh = MeshPart {
            name: "m".into(),
            row_start: 0,
            row_count: 7,
            triangles: vec![[0, 1, 2], [0, 2, 3], [4, 5, 6]],
            uvs,
            triangle_uvs: vec![[0, 1, 2], [0, 2, 3], [4, 5, 6]],
        };
        let c = UvChart::main_chart(&mesh);
        assert_eq!(c.triangles, vec![0, 1]);
        let a = c.to_square(Vec2::new(0.0, 0.0));
        let b = c.to_square(Vec2::new(0.5, 0.25));
        assert!((a.x - CHART_MARGIN).abs() < 1e-6 && (b.x - (1.0 - CHART_MARGIN)).abs() < 1e-6);
        assert!(((a.y + b.y) * 0.5 - 0.5).abs() < 1e-6, "centred vertically");
    }

    #[test]
    fn interior_vertices_are_off_the_border_and_off_seams() {
        // A square of four triangles around its centre (vertex 4) and a fifth triangle glued
        // to its right edge in 3D but cut from it in UV (vertices 1 and 2 get second UVs 5, 6):
        // a seam. Only the centre has one UV off the chart's border.
        let uvs = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(0.5, 0.5),
            Vec2::new(1.2, 0.0),
            Vec2::new(1.2, 1.0),
            Vec2::new(1.6, 0.5),
        ];
        let triangles = vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [1, 5, 2]];
        let mesh = MeshPart {
            name: "m".into(),
            row_start: 0,
            row_count: 6,
            triangles,
            uvs,
            triangle_uvs: vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [5, 7, 6]],
        };
        let mut c = UvChart::main_chart(&mesh);
        assert_eq!(c.interior_vertices(&mesh), vec![(4, 4)]);
        // With the cut-off triangle on the chart too, 1 and 2 have two UVs: still only 4.
        c.triangles.push(4);
        assert_eq!(c.interior_vertices(&mesh), vec![(4, 4)]);
    }
}
