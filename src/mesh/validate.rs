//! Mesh validity: no degenerate triangles, every edge shared by at most two triangles, every
//! vertex used. A failure is a typed error naming the mesh.

use crate::{Error, Result};
use glam::Vec3;
use std::collections::HashMap;

/// What a valid mesh looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MeshReport {
    /// Vertices.
    pub vertices: usize,
    /// Triangles.
    pub triangles: usize,
    /// Edges on the boundary (one triangle).
    pub boundary_edges: usize,
}

/// Checks `positions`/`triangles`; `name` names the mesh in the error.
pub fn validate_mesh(name: &str, positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<MeshReport> {
    let bad = |m: String| Err(Error::InvalidArgument(format!("mesh {name}: {m}")));
    if triangles.is_empty() {
        return bad("has no triangles".into());
    }
    let mut used = vec![false; positions.len()];
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for (i, t) in triangles.iter().enumerate() {
        if t.iter().any(|&v| v as usize >= positions.len()) {
            return bad(format!(
                "triangle {i} points past the {} vertices",
                positions.len()
            ));
        }
        let [a, b, c] = t.map(|v| positions[v as usize]);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || (b - a).cross(c - a).length() < 1e-12 {
            return bad(format!("triangle {i} is degenerate"));
        }
        for k in 0..3 {
            used[t[k] as usize] = true;
            let (x, y) = (t[k], t[(k + 1) % 3]);
            *edges.entry((x.min(y), x.max(y))).or_default() += 1;
        }
    }
    if let Some(v) = used.iter().position(|u| !u) {
        return bad(format!("vertex {v} is used by no triangle"));
    }
    if let Some(((a, b), n)) = edges.iter().find(|(_, n)| **n > 2) {
        return bad(format!(
            "edge {a}-{b} is shared by {n} triangles (non-manifold)"
        ));
    }
    Ok(MeshReport {
        vertices: positions.len(),
        triangles: triangles.len(),
        boundary_edges: edges.values().filter(|&&n| n == 1).count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_each_defect() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE];
        assert!(validate_mesh("ok", &p[..4], &[[0, 1, 2], [0, 2, 3]]).is_ok());
        assert!(validate_mesh("unused", &p, &[[0, 1, 2], [0, 2, 3]]).is_err());
        assert!(validate_mesh("degenerate", &p[..3], &[[0, 1, 1]]).is_err());
        let fan = [[0, 1, 2], [0, 1, 3], [0, 1, 4]];
        assert!(validate_mesh("non-manifold", &p, &fan).is_err());
        assert!(validate_mesh("past", &p[..3], &[[0, 1, 7]]).is_err());
    }
}
