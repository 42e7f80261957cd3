//! The binary buffer, buffer views and accessors of a glTF document, and the `.glb` container.
//! Both writers (static meshes, animated scenes) build on it.

use glam::Vec3;
use serde_json::{Value, json};

/// `bufferView.target` of vertex attributes.
pub const ARRAY_BUFFER: u32 = 34962;
/// `bufferView.target` of indices.
pub const ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// `componentType` FLOAT.
pub const FLOAT: u32 = 5126;
/// `componentType` UNSIGNED_INT.
pub const UNSIGNED_INT: u32 = 5125;
/// `componentType` UNSIGNED_BYTE.
pub const UNSIGNED_BYTE: u32 = 5121;

/// Accumulates binary data and its views and accessors.
#[derive(Debug, Default)]
pub struct GltfBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl GltfBuilder {
    /// An empty document body.
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes of binary data so far.
    pub fn bin_len(&self) -> usize {
        self.bin.len()
    }

    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.views.push(v);
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// An accessor over `values` (little-endian f32), `kind` "SCALAR", "VEC2", "VEC3", "VEC4"
    /// or "MAT4"; `min`/`max` are given for POSITION data. Returns the accessor index.
    pub fn floats(
        &mut self,
        values: &[f32],
        kind: &str,
        target: Option<u32>,
        bounds: Option<(Vec<f32>, Vec<f32>)>,
    ) -> usize {
        let width = match kind {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            other => panic!("unknown accessor type {other}"),
        };
        let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let mut a = json!({"bufferView": view, "componentType": FLOAT,
            "count": values.len() / width, "type": kind});
        if let Some((lo, hi)) = bounds {
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// A VEC3 accessor of points with their bounds (as POSITION requires).
    pub fn positions(&mut self, points: &[Vec3]) -> usize {
        let (lo, hi) = points.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(l, h), p| (l.min(*p), h.max(*p)),
        );
        let flat: Vec<f32> = points.iter().flat_map(|p| p.to_array()).collect();
        self.floats(
            &flat,
            "VEC3",
            Some(ARRAY_BUFFER),
            Some((lo.to_array().to_vec(), hi.to_array().to_vec())),
        )
    }

    /// A VEC3 accessor of vectors without bounds (normals, normal deltas).
    pub fn vectors(&mut self, vectors: &[Vec3]) -> usize {
        let flat: Vec<f32> = vectors.iter().flat_map(|p| p.to_array()).collect();
        self.floats(&flat, "VEC3", Some(ARRAY_BUFFER), None)
    }

    /// A SCALAR accessor of triangle indices.
    pub fn indices(&mut self, triangles: &[[u32; 3]]) -> usize {
        let bytes: Vec<u8> = triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let view = self.view(&bytes, Some(ELEMENT_ARRAY_BUFFER));
        self.accessors
            .push(json!({"bufferView": view, "componentType": UNSIGNED_INT,
            "count": triangles.len() * 3, "type": "SCALAR"}));
        self.accessors.len() - 1
    }

    /// A VEC4 accessor of unsigned bytes (JOINTS_0).
    pub fn joints(&mut self, joints: &[[u8; 4]]) -> usize {
        let bytes: Vec<u8> = joints.iter().flatten().copied().collect();
        let view = self.view(&bytes, Some(ARRAY_BUFFER));
        self.accessors
            .push(json!({"bufferView": view, "componentType": UNSIGNED_BYTE,
            "count": joints.len(), "type": "VEC4"}));
        self.accessors.len() - 1
    }

    /// The `.glb` of `doc` (whose `accessors`, `bufferViews` and `buffers` this fills in).
    pub fn finish(mut self, mut doc: Value) -> Vec<u8> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        doc["accessors"] = Value::Array(self.accessors);
        doc["bufferViews"] = Value::Array(self.views);
        doc["buffers"] = json!([{"byteLength": self.bin.len()}]);
        let mut js = serde_json::to_vec(&doc).expect("JSON of plain values");
        while !js.len().is_multiple_of(4) {
            js.push(b' ');
        }
        let total = 12 + 8 + js.len() + 8 + self.bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(js.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&js);
        out.extend_from_slice(&(self.bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&self.bin);
        out
    }
}
