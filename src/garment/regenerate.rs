//! Mesh rebuild, regenerate mode: a garment from a map and T(mask) alone (an edited or
//! interpolated garment has no artist mesh). Texels with T > 0 become vertices placed from the
//! body maps at the same UV; each 2x2 block of them gives two triangles (one if a corner is
//! missing); boundary vertices closer than half an edge across a UV seam are welded; the
//! boundary is smoothed; normals are recomputed.

use crate::mesh::{edge_uses, vertex_normals};
use glam::Vec3;
use std::collections::HashMap;

/// A regenerated garment mesh.
#[derive(Debug, Clone, Default)]
pub struct RegeneratedMesh {
    /// Vertices (the body maps' frame).
    pub positions: Vec<Vec3>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Vertex normals.
    pub normals: Vec<Vec3>,
    /// Vertices merged by the seam weld.
    pub welded: usize,
}

/// Regenerates from per-texel garment points (`None` where T ≤ 0 or the body is absent).
/// `outward(texel)` gives the direction the surface should face, to orient the triangles (the
/// body normal map for body-UV garments, the radial direction for skirts).
pub fn regenerate(
    points: &[Option<Vec3>],
    res: usize,
    outward: &dyn Fn(usize) -> Vec3,
) -> RegeneratedMesh {
    let mut index = vec![u32::MAX; res * res];
    let mut positions = Vec::new();
    for (i, p) in points.iter().enumerate() {
        if let Some(p) = p {
            index[i] = positions.len() as u32;
            positions.push(*p);
        }
    }
    let mut triangles = Vec::new();
    for y in 0..res.saturating_sub(1) {
        for x in 0..res - 1 {
            let q = [
                y * res + x,
                y * res + x + 1,
                (y + 1) * res + x,
                (y + 1) * res + x + 1,
            ]
            .map(|i| index[i]);
            let present = q.iter().filter(|&&v| v != u32::MAX).count();
            let [a, b, c, d] = q;
            if present == 4 {
                triangles.push([a, c, b]);
                triangles.push([b, c, d]);
            } else if present == 3 {
                let t: Vec<u32> = [a, c, d, b]
                    .into_iter()
                    .filter(|&v| v != u32::MAX)
                    .collect();
                triangles.push([t[0], t[1], t[2]]);
            }
        }
    }
    // Orient outwards: compare face normals with the body normal under their first corner.
    let texel_of: Vec<usize> = (0..res * res).filter(|&i| index[i] != u32::MAX).collect();
    let mut vote = 0f32;
    for t in &triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        vote += (b - a).cross(c - a).dot(outward(texel_of[t[0] as usize]));
    }
    if vote < 0.0 {
        triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    // Boundary: edges used once.
    let edge_count = edge_uses(&triangles);
    let mut neighbours: HashMap<u32, Vec<u32>> = HashMap::new();
    let mut edge_len = Vec::new();
    for (&(a, b), &n) in &edge_count {
        edge_len.push(positions[a as usize].distance(positions[b as usize]));
        if n == 1 {
            neighbours.entry(a).or_default().push(b);
            neighbours.entry(b).or_default().push(a);
        }
    }
    edge_len.sort_by(f32::total_cmp);
    let h = edge_len.get(edge_len.len() / 2).copied().unwrap_or(0.0);
    // Weld boundary vertices that lie within half an edge of a boundary vertex that is not a
    // neighbour in the texel grid (they face each other across a UV seam).
    // In index order: which of two facing vertices welds onto the other must not depend on the
    // map's hashing, or the mesh changes from run to run.
    let mut boundary: Vec<u32> = neighbours.keys().copied().collect();
    boundary.sort_unstable();
    let mut remap: Vec<u32> = (0..positions.len() as u32).collect();
    let cell = (h * 0.5).max(1e-6);
    let mut grid: HashMap<(i32, i32, i32), Vec<u32>> = HashMap::new();
    let key = |p: Vec3| {
        (
            (p.x / cell).floor() as i32,
            (p.y / cell).floor() as i32,
            (p.z / cell).floor() as i32,
        )
    };
    for &v in &boundary {
        grid.entry(key(positions[v as usize])).or_default().push(v);
    }
    // Each vertex receives at most one other: two welded onto one (where three charts meet)
    // would give an edge three triangles.
    let mut received = vec![false; positions.len()];
    for &v in &boundary {
        if remap[v as usize] != v || received[v as usize] {
            continue;
        }
        let (kx, ky, kz) = key(positions[v as usize]);
        'found: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &u in grid.get(&(kx + dx, ky + dy, kz + dz)).into_iter().flatten() {
                        let (tu, tv) = (texel_of[u as usize], texel_of[v as usize]);
                        let grid_dist = ((tu % res) as i64 - (tv % res) as i64)
                            .abs()
                            .max(((tu / res) as i64 - (tv / res) as i64).abs());
                        if u > v
                            && remap[u as usize] == u
                            && !received[u as usize]
                            && grid_dist > 2
                            && positions[u as usize].distance(positions[v as usize]) < cell
                        {
                            remap[u as usize] = v;
                            received[v as usize] = true;
                            break 'found;
                        }
                    }
                }
            }
        }
    }
    undo_nonmanifold_welds(&triangles, &mut remap);
    let welded = remap
        .iter()
        .enumerate()
        .filter(|&(i, &r)| r as usize != i)
        .count();
    for t in triangles.iter_mut() {
        *t = t.map(|v| remap[v as usize]);
    }
    triangles.retain(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    // Smooth the remaining boundary (staircase from the texel grid): two Laplacian passes.
    for _ in 0..2 {
        let snapshot = positions.clone();
        for (&v, ns) in &neighbours {
            if remap[v as usize] != v || ns.len() != 2 {
                continue;
            }
            let avg = (snapshot[ns[0] as usize] + snapshot[ns[1] as usize]) * 0.5;
            positions[v as usize] = snapshot[v as usize] * 0.5 + avg * 0.5;
        }
    }
    // Drop the welded-away vertices.
    let mut new_index = vec![u32::MAX; positions.len()];
    let mut compact = Vec::new();
    for t in triangles.iter_mut() {
        for v in t.iter_mut() {
            if new_index[*v as usize] == u32::MAX {
                new_index[*v as usize] = compact.len() as u32;
                compact.push(positions[*v as usize]);
            }
            *v = new_index[*v as usize];
        }
    }
    let normals = vertex_normals(&compact, &triangles);
    RegeneratedMesh {
        positions: compact,
        triangles,
        normals,
        welded,
    }
}

/// Undoes the welds (`remap`, a vertex to the one it is welded onto) that leave an edge shared
/// by more than two triangles: the weld pairs vertices by distance alone, and where the two
/// sides of a seam do not face each other one to one it can fold a strip onto itself. The
/// texel grid alone is manifold, so undoing every weld always ends it.
fn undo_nonmanifold_welds(triangles: &[[u32; 3]], remap: &mut [u32]) {
    for round in 0..8 {
        let welded: Vec<[u32; 3]> = triangles
            .iter()
            .map(|t| t.map(|v| remap[v as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        let edges = edge_uses(&welded);
        let bad: std::collections::HashSet<u32> = edges
            .iter()
            .filter(|&(_, &n)| n > 2)
            .flat_map(|(&(a, b), _)| [a, b])
            .collect();
        if bad.is_empty() {
            return;
        }
        for (u, r) in remap.iter_mut().enumerate() {
            if *r as usize != u && (round == 7 || bad.contains(r)) {
                *r = u as u32;
            }
        }
    }
}

/// Regenerates a posed garment (world frame) from its posed vertices, as the runtime's mesh
/// rebuild does in regenerate mode: the vertices' root-frame shifts from their body
/// sub-vertices are rasterized through the garment's map `plan` into the posed shift map, and
/// the mesh is regenerated over the covered texels from the body's root-frame `maps`.
pub fn regenerate_posed(
    plan: &crate::garment::GarmentMapPlan,
    posed_garment: &[Vec3],
    corrs: &[crate::garment::Correspondence],
    posed_body: &[Vec3],
    body_triangles: &[[u32; 3]],
    root: &crate::rig::RootFrame,
    maps: &crate::uv::BodyMaps,
) -> RegeneratedMesh {
    let shifts =
        crate::garment::posed_shifts(posed_garment, corrs, posed_body, body_triangles, root);
    let map = plan.posed_map(&shifts);
    let r = plan.res;
    let points: Vec<Option<Vec3>> = (0..r * r)
        .map(|i| (map.mask[i] && maps.coverage[i] != 0).then(|| maps.positions[i] + map.shift[i]))
        .collect();
    let mut mesh = regenerate(&points, r, &|i| maps.normals[i]);
    mesh.positions
        .iter_mut()
        .for_each(|p| *p = root.point_to_world(*p));
    mesh.normals.iter_mut().for_each(|n| *n = root.heading * *n);
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_weld_that_folds_three_strips_onto_one_edge_is_undone_and_a_clean_one_kept() {
        // Three separate triangles; the first two welds pair 3-4 and 6-7 onto 0-1, so edge 0-1
        // would carry three triangles. The weld 9 -> 2 of a fourth triangle is harmless.
        let tris = [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11]];
        let mut remap: Vec<u32> = (0..12).collect();
        for (u, v) in [(3, 0), (4, 1), (6, 0), (7, 1), (9, 2)] {
            remap[u] = v;
        }
        undo_nonmanifold_welds(&tris, &mut remap);
        let welded: Vec<[u32; 3]> = tris.iter().map(|t| t.map(|v| remap[v as usize])).collect();
        assert!(edge_uses(&welded).values().all(|&n| n <= 2), "{welded:?}");
        assert_eq!(remap[9], 2, "a weld that leaves the mesh manifold stays");
    }

    #[test]
    fn a_regenerated_mesh_is_manifold_where_three_charts_meet_at_one_place() {
        // A 12×12 map whose three blocks of texels all lie on the same strip of points in
        // space (as charts do where they meet at a seam): the weld must not stack them.
        let res = 12;
        let points: Vec<Option<Vec3>> = (0..res * res)
            .map(|i| {
                let (x, y) = (i % res, i / res);
                let block = x / 4;
                (x % 4 != 3).then(|| {
                    Vec3::new(
                        (x % 4) as f32 * 0.01 * (block as f32 + 1.0),
                        y as f32 * 0.01,
                        0.0,
                    )
                })
            })
            .collect();
        let mesh = regenerate(&points, res, &|_| Vec3::Z);
        assert!(edge_uses(&mesh.triangles).values().all(|&n| n <= 2));
        crate::mesh::validate_mesh("regenerated", &mesh.positions, &mesh.triangles).unwrap();
    }
}
