//! `deepcloth roundtrip`: garment → maps → files → rebuilt garment, with the errors.

use crate::cli::common::{clip_pose, read_clip, shaped_body};
use clap::Args;
use deepcloth::Result;
use deepcloth::garment::BodySurface;
use deepcloth::garment::prepare;
use deepcloth::garment::round_trip;
use deepcloth::io::{GlbMesh, ObjMesh, write_glb, write_obj};
use deepcloth::uv::MapResolution;
use std::path::PathBuf;

/// Arguments of `roundtrip`.
#[derive(Debug, Args)]
pub struct RoundTripArgs {
    /// A garment name from `deepcloth garments` (`male_worksuit01/jumpsuit`,
    /// `procedural/skirt_004`), an outfit name, or an outfit's .obj/.mhclo path.
    #[arg(long)]
    pub garment: String,
    /// Map resolution: 64, 128 or 256.
    #[arg(long, default_value_t = 128)]
    pub res: usize,
    /// Measure the posed map (the body posed by `--bvh`/`--frame`, the garment skinned).
    #[arg(long)]
    pub posed: bool,
    /// BVH clip for `--posed`.
    #[arg(long, default_value = "01_01")]
    pub bvh: String,
    /// Frame for `--posed`, 0-based.
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Write the maps and the source, resampled and regenerated meshes (OBJ) here.
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Body shape.
    #[arg(long, default_value = "")]
    pub shape: String,
    /// One JSON line per garment (the default prints the same as text).
    #[arg(long)]
    pub json: bool,
}

/// Runs `roundtrip`.
pub fn run(a: RoundTripArgs) -> Result<()> {
    let res = MapResolution::from_texels(a.res)?;
    let (model, body) = shaped_body(&a.shape)?;
    let surface = BodySurface::new(&model, &body);
    let prepared = prepare(&a.garment, &model, &body, &surface)?;
    let posed = if a.posed {
        let bvh = read_clip(&a.bvh)?;
        let (_, pose) = clip_pose(&bvh, &body, a.frame)?;
        Some(body.pose(&pose, Default::default())?)
    } else {
        None
    };
    let dir = a.save.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("deepcloth-roundtrip-{}", std::process::id()))
    });
    for prep in &prepared {
        let (report, meshes) =
            round_trip(prep, &model, &body, &surface, res, posed.as_ref(), &dir)?;
        if a.json {
            say!("{}", serde_json::to_string(&report).expect("plain struct"));
        } else {
            say!(
                "{} at {}²{}: resample mean {:.2} mm, p95 {:.2} mm, max {:.2} mm (every vertex: mean {:.2} mm, p95 {:.2} mm); regenerate chamfer {:.2} mm; {} single-layer, {} multi-layer ({} beyond the two layers); {} projected, {} closest-point, {} off-chart, {} pushed out",
                report.garment,
                report.res,
                if report.posed { " posed" } else { "" },
                report.mean_mm,
                report.p95_mm,
                report.max_mm,
                report.all_mean_mm,
                report.all_p95_mm,
                report.chamfer_mm,
                report.single_layer_vertices,
                report.multi_layer_vertices,
                report.beyond_layers_vertices,
                report.projected_vertices,
                report.closest_point_vertices,
                report.off_chart_vertices,
                report.pushed_out_vertices
            );
        }
        if a.save.is_some() {
            let stem = prep.garment.name.replace('/', "_");
            let tris = &prep.garment.triangles;
            write_obj(
                &dir.join(format!("{stem}_source.obj")),
                &[ObjMesh {
                    name: "source",
                    positions: &meshes.source,
                    normals: None,
                    triangles: tris,
                    uvs: None,
                }],
            )?;
            write_obj(
                &dir.join(format!("{stem}_resampled.obj")),
                &[ObjMesh {
                    name: "resampled",
                    positions: &meshes.resampled,
                    normals: None,
                    triangles: tris,
                    uvs: None,
                }],
            )?;
            let r = &meshes.regenerated;
            let src_n = deepcloth::mesh::vertex_normals(&meshes.source, tris);
            let res_n = deepcloth::mesh::vertex_normals(&meshes.resampled, tris);
            write_glb(
                &dir.join(format!("{stem}.glb")),
                &[
                    GlbMesh {
                        name: "source",
                        positions: &meshes.source,
                        normals: Some(&src_n),
                        uvs: None,
                        triangles: tris,
                        colour: [0.8, 0.8, 0.8],
                    },
                    GlbMesh {
                        name: "resampled",
                        positions: &meshes.resampled,
                        normals: Some(&res_n),
                        uvs: None,
                        triangles: tris,
                        colour: [0.2, 0.4, 0.9],
                    },
                    GlbMesh {
                        name: "regenerated",
                        positions: &r.positions,
                        normals: Some(&r.normals),
                        uvs: None,
                        triangles: &r.triangles,
                        colour: [0.9, 0.5, 0.2],
                    },
                ],
            )?;
            write_obj(
                &dir.join(format!("{stem}_regenerated.obj")),
                &[ObjMesh {
                    name: "regenerated",
                    positions: &r.positions,
                    normals: Some(&r.normals),
                    triangles: &r.triangles,
                    uvs: None,
                }],
            )?;
        }
    }
    if a.save.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    } else if !a.json {
        say!("wrote maps and meshes into {}", dir.display());
    }
    Ok(())
}
