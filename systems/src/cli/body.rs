//! `deepcloth body`: a shaped body in a BVH frame, written as OBJ.

use crate::cli::common::{clip_pose, pose_body, read_clip, shaped_body};
use clap::Args;
use deepcloth::Result;
use deepcloth::body::MeshId;
use deepcloth::io::{ObjMesh, write_obj};
use std::path::PathBuf;

/// Arguments of `body`.
#[derive(Debug, Args)]
pub struct BodyArgs {
    /// Shape, e.g. `gender=0.2,weight=0.7` (MakeHuman macro parameters in [0, 1]).
    #[arg(long, default_value = "")]
    pub shape: String,
    /// BVH clip: a name in assets/poses (01_01, 01_03, Boxing_Toes) or a path.
    #[arg(long, default_value = "01_01")]
    pub bvh: String,
    /// Frame, 0-based.
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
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
    let (model, body) = shaped_body(&a.shape)?;
    let bvh = read_clip(&a.bvh)?;
    let (_, pose) = clip_pose(&bvh, &body, a.frame)?;
    let posed = pose_body(&body, &pose, a.dual_quaternion)?;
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
        a.frame
    );
    Ok(())
}
