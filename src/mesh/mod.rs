//! Triangle-mesh helpers shared by the body and the garments.

mod validate;

pub use validate::{MeshReport, validate_mesh};

use glam::Vec3;

/// Unit normal of a triangle (zero for a degenerate one).
pub fn face_normal(a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    (b - a).cross(c - a).normalize_or_zero()
}

/// Area-weighted vertex normals of a triangle mesh, written into `out` (resized to fit).
///
/// Summing unnormalised cross products weights each face by twice its area, which is the
/// usual choice for smooth bodies and costs one pass.
pub fn vertex_normals_into(positions: &[Vec3], triangles: &[[u32; 3]], out: &mut Vec<Vec3>) {
    out.clear();
    out.resize(positions.len(), Vec3::ZERO);
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        let n = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        out[a] += n;
        out[b] += n;
        out[c] += n;
    }
    for n in out.iter_mut() {
        *n = n.normalize_or_zero();
    }
}

/// Area-weighted vertex normals of a triangle mesh.
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut out = Vec::new();
    vertex_normals_into(positions, triangles, &mut out);
    out
}

/// The triangles none of whose corners is in `hidden` (the skin left visible by an outfit's
/// `delete_verts`).
pub fn triangles_without(triangles: &[[u32; 3]], hidden: &[u32]) -> Vec<[u32; 3]> {
    let hidden: std::collections::HashSet<u32> = hidden.iter().copied().collect();
    triangles
        .iter()
        .filter(|t| !t.iter().any(|v| hidden.contains(v)))
        .copied()
        .collect()
}

/// The edges of `triangles`, each once as (lower, higher) vertex, sorted: the cloth's stretch
/// constraints, in their order.
pub fn unique_edges(triangles: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let mut edges: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges
}

/// How many of `triangles` use each edge, keyed (lower, higher) vertex: 1 on a boundary, 2
/// inside, more where the mesh is not manifold.
pub fn edge_uses<'a>(
    triangles: impl IntoIterator<Item = &'a [u32; 3]>,
) -> std::collections::HashMap<(u32, u32), u32> {
    let mut edges = std::collections::HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    edges
}

/// Splits quads and polygons into a triangle fan.
pub fn triangulate_polygon(corners: &[u32]) -> impl Iterator<Item = [u32; 3]> + '_ {
    (1..corners.len().saturating_sub(1)).map(move |i| [corners[0], corners[i], corners[i + 1]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_of_a_tetrahedron_point_outwards() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        // Outward-facing winding.
        let t = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let n = vertex_normals(&p, &t);
        let centre = Vec3::splat(0.25);
        for (i, ni) in n.iter().enumerate() {
            assert!((ni.length() - 1.0).abs() < 1e-6);
            assert!(
                ni.dot(p[i] - centre) > 0.0,
                "vertex {i} normal points inwards"
            );
        }
        // Vertex 3 = (0,0,1): the mean of faces (0,1,3), (0,3,2) and (1,2,3) normals.
        let expect =
            (Vec3::new(0.0, -1.0, 0.0) + Vec3::new(-1.0, 0.0, 0.0) + Vec3::ONE).normalize();
        assert!(n[3].dot(expect) > 0.999);
    }

    #[test]
    fn fan_triangulation() {
        let tris: Vec<_> = triangulate_polygon(&[5, 6, 7, 8]).collect();
        assert_eq!(tris, vec![[5, 6, 7], [5, 7, 8]]);
    }

    #[test]
    fn a_quads_two_triangles_have_five_edges() {
        let edges = unique_edges(&[[0, 1, 2], [0, 2, 3]]);
        assert_eq!(edges, vec![(0, 1), (0, 2), (0, 3), (1, 2), (2, 3)]);
    }
}
