//! glTF 2.0 binary (`.glb`) export of triangle meshes, one node a mesh. The output passes the
//! Khronos glTF validator (CI runs it on the files the tests write).

use crate::io::gltf_builder::{ARRAY_BUFFER, GltfBuilder};
use crate::{Error, Result};
use glam::{Vec2, Vec3};
use serde_json::{Value, json};
use std::path::Path;

/// One mesh to export (single-indexed: every attribute has one entry a vertex).
pub struct GlbMesh<'a> {
    /// Node and mesh name.
    pub name: &'a str,
    /// Positions, metres.
    pub positions: &'a [Vec3],
    /// Normals (normalised on export), if any.
    pub normals: Option<&'a [Vec3]>,
    /// Texture coordinates, if any (OBJ convention, v up; flipped to glTF's v down).
    pub uvs: Option<&'a [Vec2]>,
    /// Triangles.
    pub triangles: &'a [[u32; 3]],
    /// Base colour, linear RGB.
    pub colour: [f32; 3],
}

/// Checks a mesh before export: not empty, indices in range, finite positions.
pub(crate) fn check_mesh(name: &str, positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<()> {
    let n = positions.len();
    if n == 0 || triangles.is_empty() {
        return Err(Error::InvalidArgument(format!("mesh `{name}` is empty")));
    }
    if triangles.iter().flatten().any(|&i| i as usize >= n) {
        return Err(Error::InvalidArgument(format!(
            "mesh `{name}` has an index past its vertices"
        )));
    }
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "mesh `{name}` has a non-finite position"
        )));
    }
    Ok(())
}

/// A glTF material: one base colour, rough, double-sided (garments have two visible sides).
pub(crate) fn material(name: &str, colour: [f32; 3]) -> Value {
    json!({"name": name, "pbrMetallicRoughness": {"baseColorFactor": [colour[0], colour[1], colour[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.9}, "doubleSided": true})
}

/// Builds the GLB bytes.
pub fn glb_bytes(meshes: &[GlbMesh<'_>]) -> Result<Vec<u8>> {
    let mut b = GltfBuilder::new();
    let mut gltf_meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut materials = Vec::new();
    for (mi, m) in meshes.iter().enumerate() {
        check_mesh(m.name, m.positions, m.triangles)?;
        let mut attributes = serde_json::Map::new();
        attributes.insert("POSITION".into(), json!(b.positions(m.positions)));
        if let Some(normals) = m.normals {
            let unit: Vec<Vec3> = normals
                .iter()
                .map(|v| v.try_normalize().unwrap_or(Vec3::Y))
                .collect();
            attributes.insert("NORMAL".into(), json!(b.vectors(&unit)));
        }
        if let Some(uvs) = m.uvs {
            let flat: Vec<f32> = uvs.iter().flat_map(|t| [t.x, 1.0 - t.y]).collect();
            let a = b.floats(&flat, "VEC2", Some(ARRAY_BUFFER), None);
            attributes.insert("TEXCOORD_0".into(), json!(a));
        }
        let indices = b.indices(m.triangles);
        materials.push(material(m.name, m.colour));
        gltf_meshes.push(json!({"name": m.name, "primitives": [{"attributes": Value::Object(attributes), "indices": indices, "material": mi, "mode": 4}]}));
        nodes.push(json!({"name": m.name, "mesh": mi}));
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "deepcloth"},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": gltf_meshes,
        "materials": materials,
    });
    Ok(b.finish(doc))
}

/// Writes a `.glb` atomically.
pub fn write_glb(path: &Path, meshes: &[GlbMesh<'_>]) -> Result<()> {
    crate::io::write_atomic(path, &glb_bytes(meshes)?)
}

/// Splits a mesh with per-corner UV indices into a single-indexed one (a vertex per distinct
/// position/UV pair), as glTF requires. Returns positions, UVs, triangles and each new
/// vertex's source position index.
pub fn split_by_uv(
    positions: &[Vec3],
    uvs: &[Vec2],
    triangles: &[[u32; 3]],
    triangle_uvs: &[[u32; 3]],
) -> (Vec<Vec3>, Vec<Vec2>, Vec<[u32; 3]>, Vec<u32>) {
    let mut map = std::collections::HashMap::new();
    let (mut p, mut t, mut tris, mut src) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (tri, tuv) in triangles.iter().zip(triangle_uvs) {
        let mut out = [0u32; 3];
        for k in 0..3 {
            out[k] = *map.entry((tri[k], tuv[k])).or_insert_with(|| {
                p.push(positions[tri[k] as usize]);
                t.push(uvs[tuv[k] as usize]);
                src.push(tri[k]);
                p.len() as u32 - 1
            });
        }
        tris.push(out);
    }
    (p, t, tris, src)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_chunks_are_well_formed() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let bytes = glb_bytes(&[GlbMesh {
            name: "t",
            positions: &p,
            normals: Some(&[Vec3::Z; 3]),
            uvs: None,
            triangles: &[[0, 1, 2]],
            colour: [1.0, 0.5, 0.2],
        }])
        .unwrap();
        assert_eq!(&bytes[..4], b"glTF");
        assert_eq!(
            u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
            bytes.len()
        );
        let js_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        assert_eq!(js_len % 4, 0);
        let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + js_len]).unwrap();
        assert_eq!(doc["accessors"][0]["max"][0], 1.0);
        assert!(
            glb_bytes(&[GlbMesh {
                name: "bad",
                positions: &p,
                normals: None,
                uvs: None,
                triangles: &[[0, 1, 5]],
                colour: [1.0; 3]
            }])
            .is_err()
        );
    }

    #[test]
    fn uv_split_duplicates_seam_vertices() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::ONE];
        let uv = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE, Vec2::splat(0.5)];
        let (pp, tt, tris, src) =
            split_by_uv(&p, &uv, &[[0, 1, 2], [1, 3, 2]], &[[0, 1, 2], [4, 3, 2]]);
        assert_eq!(pp.len(), 5, "vertex 1 has two UVs");
        assert_eq!(tt.len(), 5);
        assert_eq!(src, vec![0, 1, 2, 1, 3]);
        assert_eq!(tris[1], [3, 4, 2]);
    }
}
