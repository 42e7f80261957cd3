//! File formats: OBJ in and out, PNG out, atomic writes, and archive/directory sources.

mod atomic;
mod bytes;
mod glb;
mod glb_scene;
pub mod gltf_builder;
mod obj_read;
mod obj_write;
mod png;
mod source;

pub use atomic::{write_atomic, write_atomic_with};
pub use bytes::ByteReader;
pub use glb::{GlbMesh, glb_bytes, split_by_uv, write_glb};
pub use glb_scene::{
    AnimatedMesh, AnimatedScene, SkinnedBody, animated_mesh_bytes, animated_scene_glb,
    skinned_body_bytes,
};
pub use obj_read::{ObjData, ObjFace, read_obj, read_obj_str};
pub use obj_write::{ObjMesh, write_obj};
pub use png::write_png_rgb;
pub use source::{DirSource, FileSource, ZipSource, open_source};
