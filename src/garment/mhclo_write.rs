//! A mesh bound to one of hm08's meshes and written out as a MakeHuman outfit (`.obj` +
//! `.mhclo`): each vertex is tied to its closest triangle of the mesh by barycentric weights
//! plus an offset, as MakeHuman's own tools bind clothes. Procedural garments written this way
//! come back through the real-outfit path, which is how that path is tested on garments no
//! shared outfit has (skirts).

use crate::body::{BodyModel, MeshId, ShapedBody};
use crate::garment::{Binding, ScaleRef};
use crate::geometry::TriangleBvh;
use crate::io::{ObjMesh, write_atomic, write_obj};
use crate::{Error, Result};
use glam::{Vec2, Vec3};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// hm08 units (decimetres) a metre.
const HM08_UNITS_PER_M: f32 = 10.0;

/// The bindings of `positions` (on `body`, rest pose) to mesh `to` of hm08, and the three
/// reference distances their offsets are scaled by (each axis's extreme vertices of `to`).
pub fn bind_to_mesh(
    positions: &[Vec3],
    model: &BodyModel,
    body: &ShapedBody,
    to: MeshId,
) -> Result<(Vec<Binding>, [ScaleRef; 3])> {
    let mesh = model.mesh(to);
    let rest = body.mesh_rest(to);
    let number = |v: u32| model.bundle().source_index[(mesh.row_start + v) as usize];
    // Each axis's reference: the mesh's two extreme vertices along it, so the offsets scale
    // with the body's size; on this body the scale is exactly one hm08 unit a metre.
    let mut scales = [ScaleRef {
        a: 0,
        b: 0,
        length: 1.0,
    }; 3];
    for (k, s) in scales.iter_mut().enumerate() {
        let along = |a: &(usize, &Vec3), b: &(usize, &Vec3)| a.1[k].total_cmp(&b.1[k]);
        let (Some((lo, _)), Some((hi, _))) = (
            rest.iter().enumerate().min_by(along),
            rest.iter().enumerate().max_by(along),
        ) else {
            return Err(Error::InvalidArgument(format!(
                "mesh {} is empty",
                to.name()
            )));
        };
        *s = ScaleRef {
            a: number(lo as u32),
            b: number(hi as u32),
            length: (rest[hi][k] - rest[lo][k]).abs() * HM08_UNITS_PER_M,
        };
    }
    let tree = TriangleBvh::new(rest, &mesh.triangles);
    let mut bindings = Vec::with_capacity(positions.len());
    for (i, &p) in positions.iter().enumerate() {
        let hit = tree.closest(p).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "vertex {i} has no closest triangle on {}",
                to.name()
            ))
        })?;
        let t = mesh.triangles[hit.triangle as usize];
        bindings.push(Binding {
            verts: t.map(number),
            weights: hit.bary.to_array(),
            offset: (p - hit.point) * HM08_UNITS_PER_M,
        });
    }
    Ok((bindings, scales))
}

/// Writes `name.obj` (metres, one UV a vertex from `uvs`) and `name.mhclo` binding it, into
/// `dir`; returns the `.mhclo`'s path. Both are written atomically.
pub fn write_outfit(
    dir: &Path,
    name: &str,
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    uvs: &[Vec2],
    bindings: &[Binding],
    scales: &[ScaleRef; 3],
) -> Result<PathBuf> {
    if bindings.len() != positions.len() || uvs.len() != positions.len() {
        return Err(Error::InvalidArgument(format!(
            "outfit {name}: {} vertices, {} bindings, {} UVs",
            positions.len(),
            bindings.len(),
            uvs.len()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let obj = dir.join(format!("{name}.obj"));
    write_obj(
        &obj,
        &[ObjMesh {
            name,
            positions,
            normals: None,
            triangles,
            uvs: Some((uvs, triangles)),
        }],
    )?;
    let mut text =
        format!("# written by deepcloth\nbasemesh hm08\nname {name}\nobj_file {name}.obj\n");
    for (axis, s) in ["x", "y", "z"].iter().zip(scales) {
        let _ = writeln!(text, "{axis}_scale {} {} {:.6}", s.a, s.b, s.length);
    }
    text.push_str("verts 0\n");
    for b in bindings {
        let _ = writeln!(
            text,
            "{} {} {} {:.7} {:.7} {:.7} {:.6} {:.6} {:.6}",
            b.verts[0],
            b.verts[1],
            b.verts[2],
            b.weights[0],
            b.weights[1],
            b.weights[2],
            b.offset.x,
            b.offset.y,
            b.offset.z
        );
    }
    let mhclo = dir.join(format!("{name}.mhclo"));
    write_atomic(&mhclo, text.as_bytes())?;
    Ok(mhclo)
}
