//! `deepcloth retarget-check`: joint error and foot sliding of a retargeted clip, and a
//! contact sheet of the retargeted body with the source (red) and target (green) joints.

use crate::cli::common::{read_clip, shaped_body};
use clap::Args;
use deepcloth::Result;
use deepcloth::body::{MeshId, SkinningMethod};
use deepcloth::io::write_png_rgb;
use deepcloth::motion::{JointMap, Retargeter};
use deepcloth::render::{Canvas, OrthoView, SHEET_BACKGROUND};
use std::path::PathBuf;

/// Arguments of `retarget-check`.
#[derive(Debug, Args)]
pub struct RetargetCheckArgs {
    /// BVH clip: a name in assets/poses or a path.
    #[arg(long, default_value = "01_01")]
    pub bvh: String,
    /// Contact sheet PNG to write.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Frames shown on the sheet.
    #[arg(long, default_value_t = 12)]
    pub tiles: usize,
    /// Shape of the target body.
    #[arg(long, default_value = "")]
    pub shape: String,
    /// Print one JSON line instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `retarget-check`.
pub fn run(a: RetargetCheckArgs) -> Result<()> {
    let (model, body) = shaped_body(&a.shape)?;
    let bvh = read_clip(&a.bvh)?;
    let map = JointMap::detect(&bvh);
    let rt = Retargeter::new(&bvh, map.clone(), &body.skeleton)?;
    let check = rt.check(&bvh, 0..bvh.frames())?;
    if a.json {
        let mut v = serde_json::to_value(check).expect("plain struct");
        v["bvh"] = bvh.path.display().to_string().into();
        v["source"] = format!("{:?}", map.kind).into();
        v["rest_frame"] = rt.rest_frame.into();
        say!("{v}");
    } else {
        say!(
            "{} ({:?} source, {} frames at {:.1} fps)",
            bvh.path.display(),
            map.kind,
            bvh.frames(),
            1.0 / bvh.frame_time
        );
        match rt.rest_frame {
            Some(f) => say!("  source rest: frame {f} ({:?})", map.rest),
            None => say!("  source rest: every channel zero"),
        }
        say!("  scale: {:.5} m per source unit", check.scale_m_per_unit);
        say!(
            "  joint position error: mean {:.1} mm, max {:.1} mm",
            check.mean_joint_error_mm,
            check.max_joint_error_mm
        );
        say!(
            "  limb direction error: mean {:.2} deg, max {:.2} deg",
            check.mean_bone_direction_error_deg,
            check.max_bone_direction_error_deg
        );
        say!(
            "  other bones' motion angle error: mean {:.2} deg, max {:.2} deg",
            check.mean_motion_angle_error_deg,
            check.max_motion_angle_error_deg
        );
        say!(
            "  foot sliding: {:.2} mm/frame retargeted, {:.2} mm/frame in the scaled source",
            check.foot_sliding_mm_per_frame,
            check.source_foot_sliding_mm_per_frame
        );
        say!("  licence: {}", map.licence);
    }
    if let Some(png) = &a.png {
        let tiles = a.tiles.max(1);
        let (tw, th) = (220usize, 360usize);
        let bodymesh = model.mesh(MeshId::Body);
        // A batch tool: tiles render in parallel (rayon), each on its own canvas.
        use rayon::prelude::*;
        let rendered: Vec<Canvas> = (0..tiles)
            .into_par_iter()
            .map(|k| -> deepcloth::Result<Canvas> {
                let f = k * (bvh.frames() - 1) / (tiles - 1).max(1);
                let pose = rt.pose(&bvh, f)?;
                let posed = body.pose(&pose, SkinningMethod::Linear)?;
                let sk = &posed.skeleton;
                let rf = posed.root;
                let pts: Vec<_> = posed
                    .mesh_positions(&model, MeshId::Body)
                    .iter()
                    .map(|p| rf.point_to_root(*p))
                    .collect();
                let view = OrthoView {
                    centre: glam::Vec3::new(0.0, 0.1, 0.0),
                    scale: th as f32 / 2.0,
                };
                let mut tile = Canvas::new(tw, th, SHEET_BACKGROUND);
                tile.draw_mesh(&view, &pts, &bodymesh.triangles, [200, 190, 175]);
                let (_, src) = bvh.world_transforms(Some(f));
                for b in 0..body.skeleton.len() {
                    if let Some(j) = rt.source_joint[b] {
                        tile.draw_dot(
                            &view,
                            rf.point_to_root(rt.source_point(src[j])),
                            3.0,
                            [230, 40, 40],
                        );
                    }
                    tile.draw_dot(&view, rf.point_to_root(sk.heads[b]), 2.0, [40, 220, 60]);
                }
                Ok(tile)
            })
            .collect::<deepcloth::Result<_>>()?;
        let sheet = Canvas::sheet(&rendered, 6);
        write_png_rgb(png, sheet.width as u32, sheet.height as u32, &sheet.rgb)?;
        say!("wrote {}", png.display());
    }
    Ok(())
}
