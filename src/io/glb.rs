//! glTF 2.0 binary (`.glb`) export of triangle meshes, one node a mesh. The output passes the
//! Khronos glTF validator (CI runs it on the files the tests write).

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

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// Builds the GLB bytes.
pub fn glb_bytes(meshes: &[GlbMesh<'_>]) -> Result<Vec<u8>> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut gltf_meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut materials = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: u32| -> usize {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len(), "target": target}));
        bin.extend_from_slice(bytes);
        views.len() - 1
    };
    for (mi, m) in meshes.iter().enumerate() {
        let n = m.positions.len();
        if n == 0 || m.triangles.is_empty() {
            return Err(Error::InvalidArgument(format!(
                "mesh `{}` is empty",
                m.name
            )));
        }
        if m.triangles.iter().flatten().any(|&i| i as usize >= n) {
            return Err(Error::InvalidArgument(format!(
                "mesh `{}` has an index past its vertices",
                m.name
            )));
        }
        if m.positions.iter().any(|p| !p.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "mesh `{}` has a non-finite position",
                m.name
            )));
        }
        let (lo, hi) = m.positions.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(l, h), p| (l.min(*p), h.max(*p)),
        );
        let f32s = |v: &mut Vec<u8>, xs: &[f32]| {
            xs.iter()
                .for_each(|x| v.extend_from_slice(&x.to_le_bytes()))
        };
        let mut bytes = Vec::with_capacity(n * 12);
        m.positions
            .iter()
            .for_each(|p| f32s(&mut bytes, &p.to_array()));
        let pv = push_view(&mut bin, &bytes, ARRAY_BUFFER);
        accessors.push(
            json!({"bufferView": pv, "componentType": FLOAT, "count": n, "type": "VEC3",
            "min": lo.to_array(), "max": hi.to_array()}),
        );
        let mut attributes = serde_json::Map::new();
        attributes.insert("POSITION".into(), json!(accessors.len() - 1));
        if let Some(normals) = m.normals {
            let mut bytes = Vec::with_capacity(n * 12);
            normals
                .iter()
                .for_each(|v| f32s(&mut bytes, &v.try_normalize().unwrap_or(Vec3::Y).to_array()));
            let nv = push_view(&mut bin, &bytes, ARRAY_BUFFER);
            accessors.push(
                json!({"bufferView": nv, "componentType": FLOAT, "count": n, "type": "VEC3"}),
            );
            attributes.insert("NORMAL".into(), json!(accessors.len() - 1));
        }
        if let Some(uvs) = m.uvs {
            let mut bytes = Vec::with_capacity(n * 8);
            uvs.iter().for_each(|t| f32s(&mut bytes, &[t.x, 1.0 - t.y]));
            let tv = push_view(&mut bin, &bytes, ARRAY_BUFFER);
            accessors.push(
                json!({"bufferView": tv, "componentType": FLOAT, "count": n, "type": "VEC2"}),
            );
            attributes.insert("TEXCOORD_0".into(), json!(accessors.len() - 1));
        }
        let mut bytes = Vec::with_capacity(m.triangles.len() * 12);
        m.triangles
            .iter()
            .flatten()
            .for_each(|i| bytes.extend_from_slice(&i.to_le_bytes()));
        let iv = push_view(&mut bin, &bytes, ELEMENT_ARRAY_BUFFER);
        accessors.push(json!({"bufferView": iv, "componentType": UNSIGNED_INT, "count": m.triangles.len() * 3, "type": "SCALAR"}));
        materials.push(json!({"name": m.name, "pbrMetallicRoughness": {"baseColorFactor": [m.colour[0], m.colour[1], m.colour[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.9}, "doubleSided": true}));
        gltf_meshes.push(json!({"name": m.name, "primitives": [{"attributes": Value::Object(attributes), "indices": accessors.len() - 1, "material": mi, "mode": 4}]}));
        nodes.push(json!({"name": m.name, "mesh": mi}));
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "deepcloth"},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": gltf_meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let mut js = serde_json::to_vec(&doc).expect("JSON of plain values");
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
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
