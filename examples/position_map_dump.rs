//! Writes what `docs/position_map_bound.py` needs to bound the position map's read-back error: the chart's vertices, triangles and the rasterized map of one posed frame, as text.
//!
//! `cargo run --release --example position_map_dump -- --out DIR [--frame 900 --res 256]`
//! writes `DIR/vertices.txt` (the vertices with one UV off the chart border: vertex, square
//! UV, root-frame position, the bilinear read-back error), `DIR/triangles.txt` (the chart's
//! triangles: three square UVs, three root-frame positions) and `DIR/map.txt` (each texel's
//! coverage and position). The same frame, clip and vertex filter as the read-back test in
//! `tests/body_maps.rs`.

use clap::Parser;
use deepcloth::body::{BodyModel, MacroParams, MeshId, SkinningMethod};
use deepcloth::motion::{Bvh, JointMap, Retargeter};
use deepcloth::uv::{BodyUvRaster, MapResolution, sample_bilinear};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Frame of CMU 01_01.
    #[arg(long, default_value_t = 900)]
    frame: usize,
    /// Map resolution: 64, 128 or 256.
    #[arg(long, default_value_t = 256)]
    res: usize,
}

fn main() -> deepcloth::Result<()> {
    let a = Args::parse();
    let res = MapResolution::from_texels(a.res)?;
    let model = BodyModel::load_default()?;
    let body = model.shape(&MacroParams::default())?;
    let bvh = Bvh::read(&deepcloth::assets::pose_clip_path("01_01"))?;
    let rt = Retargeter::new(&bvh, JointMap::detect(&bvh), &body.skeleton)?;
    let posed = body.pose(&rt.pose(&bvh, a.frame)?, SkinningMethod::Linear)?;
    let raster = BodyUvRaster::new(&model, res);
    let maps = raster.render_new(&model, &posed);
    let rf = posed.root;
    let mesh = model.mesh(MeshId::Body);
    let p = posed.mesh_positions(&model, MeshId::Body);

    // The read-back test's vertices: one UV on the chart, off its border.
    let mut text = String::new();
    for (v, uv) in raster.chart.interior_vertices(mesh) {
        let s = raster.chart.to_square(mesh.uvs[uv as usize]);
        let q = rf.point_to_root(p[v as usize]);
        let err = sample_bilinear(&maps.positions, res.texels(), s).distance(q);
        let _ = writeln!(text, "{v} {} {} {} {} {} {err}", s.x, s.y, q.x, q.y, q.z);
    }
    write(&a.out, "vertices.txt", &text)?;

    text.clear();
    for &t in &raster.chart.triangles {
        let (tri, tuv) = (mesh.triangles[t as usize], mesh.triangle_uvs[t as usize]);
        for &u in &tuv {
            let s = raster.chart.to_square(mesh.uvs[u as usize]);
            let _ = write!(text, "{} {} ", s.x, s.y);
        }
        for &i in &tri {
            let q = rf.point_to_root(p[i as usize]);
            let _ = write!(text, "{} {} {} ", q.x, q.y, q.z);
        }
        text.push('\n');
    }
    write(&a.out, "triangles.txt", &text)?;

    text.clear();
    for (c, q) in maps.coverage.iter().zip(&maps.positions) {
        let _ = writeln!(text, "{c} {} {} {}", q.x, q.y, q.z);
    }
    write(&a.out, "map.txt", &text)?;
    println!("wrote {}/{{vertices,triangles,map}}.txt", a.out.display());
    Ok(())
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> deepcloth::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| deepcloth::Error::io(dir, e))?;
    deepcloth::io::write_atomic(&dir.join(name), text.as_bytes())
}
