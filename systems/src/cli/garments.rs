//! `deepcloth garments`: the garments the project knows, as JSON lines, and a picture of how
//! every outfit splits into garments.

use crate::cli::common::shaped_body;
use clap::Args;
use deepcloth::Result;
use deepcloth::body::MeshId;
use deepcloth::garment::Outfit;
use deepcloth::io::write_png_rgb;
use deepcloth::render::{Canvas, OrthoView, SHEET_BACKGROUND};
use std::path::PathBuf;

/// Arguments of `garments`.
#[derive(Debug, Args)]
pub struct GarmentsArgs {
    /// One JSON object a line: name, type, source.
    #[arg(long)]
    pub json: bool,
    /// Render every outfit's split (upper blue, lower orange, jumpsuit green, skirt pink) to this PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Write this garment (a style, a procedural member, any name `roundtrip` takes) out as a
    /// MakeHuman outfit, `.obj` + `.mhclo` bound to hm08, into `--to`; any MakeHuman tool and
    /// `crowd --outfits` read it back.
    #[arg(long, requires = "to")]
    pub export: Option<String>,
    /// The folder `--export` writes into.
    #[arg(long)]
    pub to: Option<PathBuf>,
    /// The hm08 mesh `--export` binds to: tights (as real outfits bind, skirts included) or
    /// skirt (MakeHuman's `helper-skirt`).
    #[arg(long, default_value = "tights")]
    pub bind_to: String,
    /// List the first `--count` training and test styles of this kind (upper, lower, skirt,
    /// jumpsuit) with their parameters, one JSON line each: to pick the ends of a
    /// `style interpolate`.
    #[arg(long)]
    pub styles: Option<String>,
    /// Styles of each split `--styles` lists.
    #[arg(long, default_value_t = 20)]
    pub count: usize,
}

/// `garments --styles KIND`: the style space's first members on both sides of the held-out
/// regions, with the parameters each is built from.
fn list_styles(kind: &str, count: usize) -> Result<()> {
    use deepcloth::garment::style_space::{StyleSplit, styles};
    let kind = deepcloth::garment::GarmentKind::parse(kind)?;
    for split in [StyleSplit::Train, StyleSplit::Test] {
        for (name, spec) in styles(kind, split, 0..count) {
            let line = serde_json::json!({"name": name, "split": split, "spec": spec});
            say!("{line}");
        }
    }
    Ok(())
}

/// `garments --export`: the garment bound to hm08 and written as a MakeHuman outfit.
fn export(name: &str, dir: &std::path::Path, bind_to: &str) -> Result<()> {
    let to = match bind_to {
        "tights" => MeshId::Tights,
        "skirt" => MeshId::Skirt,
        other => {
            return Err(deepcloth::Error::InvalidArgument(format!(
                "--bind-to {other}: use tights or skirt"
            )));
        }
    };
    let (model, body) = shaped_body("")?;
    let surface = deepcloth::garment::BodySurface::new(&model, &body);
    for p in deepcloth::garment::prepare(name, &model, &body, &surface)? {
        // UVs: the body chart's for body-UV garments, the cylinder's for skirts.
        let uvs: Vec<glam::Vec2> = match &p.mapping {
            deepcloth::garment::GarmentMapping::Cylinder(frame) => {
                p.rest.iter().map(|q| frame.uv(*q)).collect()
            }
            deepcloth::garment::GarmentMapping::Body => {
                p.correspondences.iter().map(|c| c.uv).collect()
            }
        };
        let (bindings, scales) = deepcloth::garment::bind_to_mesh(&p.rest, &model, &body, to)?;
        let stem = p.garment.name.replace('/', "_");
        let mhclo = deepcloth::garment::write_outfit(
            dir,
            &stem,
            &p.rest,
            &p.garment.triangles,
            &uvs,
            &bindings,
            &scales,
        )?;
        say!("wrote {} ({} vertices)", mhclo.display(), p.rest.len());
    }
    Ok(())
}

/// Runs `garments`.
pub fn run(a: GarmentsArgs) -> Result<()> {
    if let (Some(name), Some(dir)) = (&a.export, &a.to) {
        return export(name, dir, &a.bind_to);
    }
    if let Some(kind) = &a.styles {
        return list_styles(kind, a.count);
    }
    let (model, body) = shaped_body("")?;
    let names = deepcloth::assets::outfit_names();
    let surface = deepcloth::garment::BodySurface::new(&model, &body);
    let mut tiles = Vec::new();
    for name in &names {
        let path = deepcloth::assets::outfit_path(name);
        let outfit = Outfit::load(&path, &model)?;
        // Split as `prepare_outfit` does, after the push-out, so the counts are those every
        // other command sees.
        let mut fitted = outfit.fit(&body);
        deepcloth::garment::push_out(
            &surface,
            &mut fitted,
            deepcloth::garment::DEFAULT_THICKNESS_M,
        );
        let garments = outfit.split_positions(&body, &fitted);
        for g in &garments {
            let line = serde_json::json!({
                "name": g.name,
                "type": g.kind,
                "vertices": g.vertices.len(),
                "triangles": g.triangles.len(),
                "source": {"kind": "real_outfit", "outfit": name, "mhclo": path.strip_prefix(deepcloth::assets::assets_dir()).unwrap_or(&path)},
            });
            if a.json || a.png.is_none() {
                say!("{line}");
            }
        }
        if a.png.is_some() {
            let (tw, th) = (240usize, 400usize);
            let mut tile = Canvas::new(tw, th, SHEET_BACKGROUND);
            let view = OrthoView {
                centre: glam::Vec3::new(0.0, 0.05, 0.0),
                scale: th as f32 / 1.9,
            };
            let skin = body.mesh_rest(MeshId::Body);
            // MakeHuman's delete_verts: the skin under the outfit is hidden.
            let visible = deepcloth::mesh::triangles_without(
                &model.mesh(MeshId::Body).triangles,
                &outfit.hidden_body_vertices(&model),
            );
            tile.draw_mesh(&view, skin, &visible, [200, 190, 175]);
            for g in &garments {
                let pts: Vec<_> = g
                    .vertices
                    .iter()
                    .map(|&v| fitted[v as usize] + glam::Vec3::Z * 0.002)
                    .collect();
                tile.draw_mesh(&view, &pts, &g.triangles, g.kind.colour());
            }
            tiles.push(tile);
        }
    }
    if a.json || a.png.is_none() {
        for (name, spec) in deepcloth::garment::procedural::family() {
            let line = serde_json::json!({
                "name": name,
                "type": spec.kind(),
                "source": {"kind": "procedural", "seed": deepcloth::garment::procedural::FAMILY_SEED, "parameters": spec},
            });
            say!("{line}");
        }
    }
    if a.png.is_some() {
        // A sample of the procedural family: two of each kind.
        let family = deepcloth::garment::procedural::family();
        for (_, spec) in family
            .iter()
            .filter(|(n, _)| n.ends_with("_000") || n.ends_with("_003"))
        {
            let g = deepcloth::garment::procedural::build(spec, &model, &body)?;
            let (tw, th) = (240usize, 400usize);
            let mut tile = Canvas::new(tw, th, SHEET_BACKGROUND);
            let view = OrthoView {
                centre: glam::Vec3::new(0.0, 0.05, 0.0),
                scale: th as f32 / 1.9,
            };
            tile.draw_mesh(
                &view,
                body.mesh_rest(MeshId::Body),
                &model.mesh(MeshId::Body).triangles,
                [200, 190, 175],
            );
            tile.draw_mesh(&view, &g.positions, &g.triangles, spec.kind().colour());
            tiles.push(tile);
        }
    }
    if let Some(png) = &a.png {
        let sheet = Canvas::sheet(&tiles, 5);
        write_png_rgb(png, sheet.width as u32, sheet.height as u32, &sheet.rgb)?;
        say!(
            "wrote {} ({} outfits: upper blue, lower orange, jumpsuit green)",
            png.display(),
            names.len()
        );
    }
    Ok(())
}
