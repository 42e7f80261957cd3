//! `deepcloth uvmap`: a strip a person can look at, one row a garment: the distance map (or a
//! skirt's position map), the mask, T(mask), and the body normal map.

use crate::cli::common::shaped_body;
use clap::Args;
use deepcloth::Result;
use deepcloth::garment::BodySurface;
use deepcloth::garment::CylinderMapPlan;
use deepcloth::garment::GarmentMapPlan;
use deepcloth::garment::{GarmentMapping, prepare};
use deepcloth::io::write_png_rgb;
use deepcloth::rig::Pose;
use deepcloth::uv::{BodyUvRaster, MapResolution, normal_map_rgb};
use std::path::PathBuf;

/// Arguments of `uvmap`.
#[derive(Debug, Args)]
pub struct UvMapArgs {
    /// Garment name, outfit, or path (as for `roundtrip`).
    #[arg(long)]
    pub garment: String,
    /// Resolution: 64, 128 or 256.
    #[arg(long, default_value_t = 128)]
    pub res: usize,
    /// Output PNG.
    #[arg(long, default_value = "maps.png")]
    pub out: PathBuf,
}

/// Diverging colours: blue below zero, red above, white at zero.
fn diverging(x: f32, scale: f32) -> [u8; 3] {
    let t = (x / scale).clamp(-1.0, 1.0);
    let f = |v: f32| (255.0 * v.clamp(0.0, 1.0)) as u8;
    if t >= 0.0 {
        [255, f(1.0 - t), f(1.0 - t)]
    } else {
        [f(1.0 + t), f(1.0 + t), 255]
    }
}

/// Runs `uvmap`.
pub fn run(a: UvMapArgs) -> Result<()> {
    let res = MapResolution::from_texels(a.res)?;
    let (model, body) = shaped_body("")?;
    let surface = BodySurface::new(&model, &body);
    let prepared = prepare(&a.garment, &model, &body, &surface)?;
    let r = res.texels();
    let rest_body = body.pose(&Pose::rest(body.skeleton.len()), Default::default())?;
    let normals = normal_map_rgb(&BodyUvRaster::new(&model, res).render_new(&model, &rest_body));
    let (w, h) = (4 * r, r * prepared.len());
    let mut rgb = vec![0u8; w * h * 3];
    for (row, prep) in prepared.iter().enumerate() {
        let (first, mask, t) = match prep.mapping {
            GarmentMapping::Body => {
                let plan = GarmentMapPlan::new(
                    &surface,
                    &prep.rest,
                    &prep.garment.triangles,
                    &prep.correspondences,
                    res,
                );
                let m = plan.rest_map(&prep.correspondences);
                let first: Vec<[u8; 3]> = (0..r * r)
                    .map(|i| {
                        if m.mask[i] {
                            diverging(m.distance[i], 0.03)
                        } else {
                            [0, 0, 0]
                        }
                    })
                    .collect();
                (first, m.mask, m.t_mask)
            }
            GarmentMapping::Cylinder(frame) => {
                let plan = CylinderMapPlan::new(&frame, &prep.rest, &prep.garment.triangles, res);
                let m = plan.map(&prep.rest);
                let first: Vec<[u8; 3]> = (0..r * r)
                    .map(|i| {
                        let p = m.positions[i] * 0.8 + glam::Vec3::splat(0.5);
                        if m.mask[i] {
                            [p.x, p.y, p.z].map(|c| (c.clamp(0.0, 1.0) * 255.0) as u8)
                        } else {
                            [0, 0, 0]
                        }
                    })
                    .collect();
                (first, m.mask, m.t_mask)
            }
        };
        // Scale by the inside extent so the garment is visible; the outside saturates to blue.
        let scale = t.iter().fold(1f32, |m, x| m.max(*x)) * 1.5;
        for i in 0..r * r {
            let (x, y) = (i % r, i / r);
            let panels = [
                first[i],
                if mask[i] { [255; 3] } else { [0; 3] },
                diverging(t[i], scale),
                [normals[i * 3], normals[i * 3 + 1], normals[i * 3 + 2]],
            ];
            for (k, c) in panels.iter().enumerate() {
                let o = ((row * r + y) * w + k * r + x) * 3;
                rgb[o..o + 3].copy_from_slice(c);
            }
        }
    }
    write_png_rgb(&a.out, w as u32, h as u32, &rgb)?;
    say!(
        "wrote {} ({} garment rows: distance or positions, mask, T(mask), body normals)",
        a.out.display(),
        prepared.len()
    );
    Ok(())
}
