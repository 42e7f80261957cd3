//! `deepcloth body`: a shaped body in a BVH frame, written as OBJ.

use crate::cli::common::BodyFrameArgs;
use clap::Args;
use deepcloth::Result;
use deepcloth::body::MeshId;
use deepcloth::io::{ObjMesh, write_obj};
use std::path::PathBuf;

/// Arguments of `body`.
#[derive(Debug, Args)]
pub struct BodyArgs {
    #[command(flatten)]
    pub body: BodyFrameArgs,
    /// Output OBJ.
    #[arg(long, default_value = "body.obj")]
    pub out: PathBuf,
    /// Dual-quaternion instead of linear blend skinning.
    #[arg(long)]
    pub dual_quaternion: bool,
    /// Also write the helper meshes (tights, skirt) as their own objects.
    #[arg(long)]
    pub helpers: bool,
}

/// Runs `body`.
pub fn run(a: BodyArgs) -> Result<()> {
    let (model, bvh, posed) = a.body.posed(a.dual_quaternion)?;
    let ids: &[MeshId] = if a.helpers {
        &MeshId::ALL
    } else {
        &[MeshId::Body]
    };
    let mut objects = Vec::new();
    for &id in ids {
        let m = model.mesh(id);
        objects.push(ObjMesh {
            name: id.name(),
            positions: posed.mesh_positions(&model, id),
            normals: (id == MeshId::Body).then_some(&posed.body_normals[..]),
            triangles: &m.triangles,
            uvs: Some((&m.uvs, &m.triangle_uvs)),
        });
    }
    write_obj(&a.out, &objects)?;
    say!(
        "wrote {} ({} frame {})",
        a.out.display(),
        bvh.path.display(),
        a.body.frame
    );
    Ok(())
}
