//! `deepcloth style encode|edit|interpolate`: a garment's style parameters in ParamNet's PCA
//! space, edits along one component and interpolations between two garments, decoded and
//! rebuilt as meshes of their own (regenerate mode, so the topology may change from step to
//! step), rendered side by side and optionally written as OBJ.

use crate::cli::common::shaped_body;
use crate::cli::train::device;
use clap::{Args, Subcommand};
use deepcloth::body::{BodyModel, MeshId, ShapedBody};
use deepcloth::garment::RegeneratedMesh;
use deepcloth::garment::RestMapper;
use deepcloth::garment::chamfer_mm;
use deepcloth::garment::{GarmentKind, MapTensor};
use deepcloth::garment::{PreparedGarment, prepare};
use deepcloth::io::{ObjMesh, write_obj, write_png_rgb};
use deepcloth::render::{Canvas, OrthoView, SHEET_BACKGROUND};
use deepcloth::uv::{MapResolution, MaskEncoding};
use deepcloth::{Error, Result};
use deepcloth_nets::StyleModel;
use deepcloth_nets::latent_fit::{FittedLatent, LatentFit, fit_latents};
use deepcloth_nets::paramnet_train::MaskBand;
use std::path::{Path, PathBuf};

/// Style-space commands.
#[derive(Debug, Subcommand)]
pub enum StyleCommand {
    /// Print a garment's style parameters.
    Encode(EncodeArgs),
    /// Decode a garment with one style component moved by some sigmas.
    Edit(EditArgs),
    /// Decode the latents between two garments.
    Interpolate(InterpolateArgs),
}

/// Where the models are and which device runs them.
#[derive(Debug, Args, Clone)]
pub struct ModelArgs {
    /// A model folder (run.json, model.bpk, pca.json); default: the garment kind's model in
    /// `--models`.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Folder of the shipped models (`paramnet_KIND/`).
    #[arg(long, default_value = "assets/models")]
    pub models: PathBuf,
    /// Backend: flex or wgpu.
    #[arg(long, default_value = "flex")]
    pub device: String,
    /// Refine each garment's latent with this many Adam steps on ParamNet's loss against its
    /// own map, the decoder frozen (encoding by optimisation; 0: the encoder's latent alone).
    /// Default: 100 for body-UV garments, 0 for skirts.
    #[arg(long)]
    pub fit_steps: Option<usize>,
    /// The latent fit's learning rate (default 0.05).
    #[arg(long)]
    pub fit_lr: Option<f64>,
    /// The latent fit's boundary-band mask term, `weight,tau` (tau in texels; default `4,2`
    /// for body-UV garments, the model's own loss for skirts).
    #[arg(long, value_parser = parse_band)]
    pub fit_band: Option<MaskBand>,
}

fn parse_band(s: &str) -> std::result::Result<MaskBand, String> {
    let (w, t) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}`: give weight,tau"))?;
    let num = |x: &str| x.trim().parse::<f32>().map_err(|e| format!("`{x}`: {e}"));
    let (weight, tau) = (num(w)?, num(t)?);
    if !(weight.is_finite() && weight >= 0.0 && tau.is_finite() && tau > 0.0) {
        return Err(format!(
            "`{s}`: the weight must be 0 or more and tau positive"
        ));
    }
    Ok(MaskBand { weight, tau })
}

impl ModelArgs {
    /// The latent fit for garments of `kind`: the kind's chosen one, with what was given over it.
    pub fn fit(&self, kind: GarmentKind) -> LatentFit {
        let chosen = LatentFit::chosen(kind);
        LatentFit {
            steps: self.fit_steps.unwrap_or(chosen.steps),
            lr: self.fit_lr.unwrap_or(chosen.lr),
            band: self.fit_band.or(chosen.band),
        }
    }

    /// The latents of garments' lossless `maps`, encoded and fitted as [`Self::fit`] says for
    /// `net`'s kind, with each one's loss before and after the fit.
    pub fn latents(&self, net: &StyleModel, maps: &[&MapTensor]) -> Result<Vec<FittedLatent>> {
        Ok(fit_latents(net, maps, self.fit(net.kind()?))?)
    }

    /// The model for garments of `kind`.
    pub fn load(&self, kind: GarmentKind) -> Result<StyleModel> {
        let dir = self
            .model
            .clone()
            .unwrap_or_else(|| StyleModel::folder_in(&self.models, kind));
        let model = StyleModel::load(&dir, &device(&self.device)?)?;
        let trained = model.kind()?;
        if trained != kind {
            return Err(Error::InvalidArgument(format!(
                "{} is a model of {} garments, not {}",
                dir.display(),
                trained.name(),
                kind.name()
            )));
        }
        Ok(model)
    }
}

/// Arguments of `style encode`.
#[derive(Debug, Args)]
pub struct EncodeArgs {
    /// Garment name, outfit, style or path (as for `roundtrip`).
    #[arg(long)]
    pub garment: String,
    /// The model.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// Arguments of `style edit`.
#[derive(Debug, Args)]
pub struct EditArgs {
    /// The garment to edit (one garment).
    #[arg(long)]
    pub garment: String,
    /// The style component to move (0-based).
    #[arg(long, default_value_t = 0)]
    pub component: usize,
    /// Offsets in sigmas, comma-separated (`--sigma -2,-1,0`: a list may start with a minus).
    #[arg(
        long,
        default_value = "-2,-1,0,1,2",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub sigma: Vec<f32>,
    /// The strip.
    #[arg(long, default_value = "style_edit.png")]
    pub png: PathBuf,
    /// Also write each step as OBJ here.
    #[arg(long)]
    pub obj_dir: Option<PathBuf>,
    /// The model.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// Arguments of `style interpolate`.
#[derive(Debug, Args)]
pub struct InterpolateArgs {
    /// The first garment.
    #[arg(long)]
    pub from: String,
    /// The last garment (of the same kind).
    #[arg(long)]
    pub to: String,
    /// Steps, ends included.
    #[arg(long, default_value_t = 9)]
    pub steps: usize,
    /// The strip.
    #[arg(long, default_value = "style_interpolate.png")]
    pub png: PathBuf,
    /// Also write each step as OBJ here.
    #[arg(long)]
    pub obj_dir: Option<PathBuf>,
    /// The model.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// The default body, one garment prepared on it, and the mapper at the model's resolution.
pub struct StyleContext {
    /// The body model.
    pub model: BodyModel,
    /// The default body shape.
    pub body: ShapedBody,
    /// Its rest maps at the model's resolution.
    pub mapper: RestMapper,
}

impl StyleContext {
    /// The context for maps of `res` texels.
    pub fn new(res: usize) -> Result<Self> {
        let (model, body) = shaped_body("")?;
        let mapper = RestMapper::new(&model, &body, MapResolution::from_texels(res)?)?;
        Ok(StyleContext {
            model,
            body,
            mapper,
        })
    }

    /// The garments `spec` names, prepared.
    pub fn prepare(&self, spec: &str) -> Result<Vec<PreparedGarment>> {
        prepare(spec, &self.model, &self.body, &self.mapper.surface)
    }

    /// The one garment `spec` names.
    pub fn prepare_one(&self, spec: &str) -> Result<PreparedGarment> {
        let mut all = self.prepare(spec)?;
        if all.len() != 1 {
            return Err(Error::InvalidArgument(format!(
                "`{spec}` names {} garments; name one (e.g. outfit/upper or suit.mhclo/upper)",
                all.len()
            )));
        }
        Ok(all.remove(0))
    }

    /// A garment's lossless map tensor.
    pub fn tensor(&self, g: &PreparedGarment) -> Result<MapTensor> {
        self.mapper.tensor(g, MaskEncoding::BiDistance)
    }
}

/// Runs `style`.
pub fn run(c: StyleCommand) -> Result<()> {
    match c {
        StyleCommand::Encode(a) => encode(a),
        StyleCommand::Edit(a) => edit(a),
        StyleCommand::Interpolate(a) => interpolate(a),
    }
}

fn kind_of(spec: &str) -> Result<GarmentKind> {
    // Preparing on the default body is cheap (tens of ms) and tells the kind.
    let ctx = StyleContext::new(64)?;
    Ok(ctx.prepare_one(spec)?.garment.kind)
}

fn encode(a: EncodeArgs) -> Result<()> {
    let kind = kind_of(&a.garment)?;
    let net = a.model.load(kind)?;
    let ctx = StyleContext::new(net.res())?;
    let g = ctx.prepare_one(&a.garment)?;
    let fitted = a.model.latents(&net, &[&ctx.tensor(&g)?])?.remove(0);
    let z = &fitted.z;
    let line = serde_json::json!({
        "garment": g.garment.name,
        "kind": kind.name(),
        "style": net.style(z),
        "explained": net.pca.explained,
        "spec": g.spec,
        "fit_steps": a.model.fit(kind).steps,
        "loss_encoded": fitted.loss_encoded,
        "loss_fitted": fitted.loss_fitted,
    });
    say!("{line}");
    Ok(())
}

fn edit(a: EditArgs) -> Result<()> {
    let kind = kind_of(&a.garment)?;
    let net = a.model.load(kind)?;
    if a.component >= net.pca.components.len() {
        return Err(Error::InvalidArgument(format!(
            "--component {}: the model keeps {} components",
            a.component,
            net.pca.components.len()
        )));
    }
    if a.sigma.is_empty() || a.sigma.iter().any(|s| !s.is_finite() || s.abs() > 10.0) {
        return Err(Error::InvalidArgument(
            "--sigma: give finite offsets within ±10".into(),
        ));
    }
    let ctx = StyleContext::new(net.res())?;
    let g = ctx.prepare_one(&a.garment)?;
    // Edited from the garment's own latent: at 0 sigmas the strip shows the garment itself,
    // not its truncation to the kept components.
    let z = a.model.latents(&net, &[&ctx.tensor(&g)?])?.remove(0).z;
    let latents: Vec<Vec<f32>> = a
        .sigma
        .iter()
        .map(|&d| net.edited(&z, a.component, d))
        .collect::<std::result::Result<_, _>>()?;
    let meshes = decode_meshes(&net, &ctx, &latents)?;
    write_strip(&ctx, &meshes, &a.png)?;
    write_objs(a.obj_dir.as_deref(), "edit", &meshes)?;
    say!(
        "{}",
        serde_json::json!({
            "garment": g.garment.name,
            "component": a.component,
            "sigma": a.sigma,
            "vertices": meshes.iter().map(|m| m.positions.len()).collect::<Vec<_>>(),
            "png": a.png,
        })
    );
    Ok(())
}

fn interpolate(a: InterpolateArgs) -> Result<()> {
    if !(2..=64).contains(&a.steps) {
        return Err(Error::InvalidArgument("--steps: 2 to 64".into()));
    }
    let kind = kind_of(&a.from)?;
    let net = a.model.load(kind)?;
    let ctx = StyleContext::new(net.res())?;
    let (ga, gb) = (ctx.prepare_one(&a.from)?, ctx.prepare_one(&a.to)?);
    if gb.garment.kind != kind {
        return Err(Error::InvalidArgument(format!(
            "`{}` is {} and `{}` is {}: interpolate garments of one kind",
            a.from,
            kind.name(),
            a.to,
            gb.garment.kind.name()
        )));
    }
    let z: Vec<Vec<f32>> = a
        .model
        .latents(&net, &[&ctx.tensor(&ga)?, &ctx.tensor(&gb)?])?
        .into_iter()
        .map(|f| f.z)
        .collect();
    let latents = interpolated(&z[0], &z[1], a.steps);
    let meshes = decode_meshes(&net, &ctx, &latents)?;
    let steps = step_chamfers(&meshes);
    write_strip(&ctx, &meshes, &a.png)?;
    write_objs(a.obj_dir.as_deref(), "interpolate", &meshes)?;
    say!(
        "{}",
        serde_json::json!({
            "from": ga.garment.name,
            "to": gb.garment.name,
            "steps": a.steps,
            "step_chamfer_mm": steps,
            "max_over_mean_step": max_over_mean(&steps),
            "png": a.png,
        })
    );
    Ok(())
}

/// `steps` latents from `a` to `b`, ends included.
pub fn interpolated(a: &[f32], b: &[f32], steps: usize) -> Vec<Vec<f32>> {
    (0..steps)
        .map(|k| {
            let t = k as f32 / (steps - 1).max(1) as f32;
            a.iter().zip(b).map(|(x, y)| x + (y - x) * t).collect()
        })
        .collect()
}

/// Decodes latents and regenerates a mesh from each.
pub fn decode_meshes(
    net: &StyleModel,
    ctx: &StyleContext,
    latents: &[Vec<f32>],
) -> Result<Vec<RegeneratedMesh>> {
    net.decode(latents)?
        .iter()
        .map(|t| ctx.mapper.regenerate(t, MaskEncoding::BiDistance))
        .collect()
}

/// Chamfer between consecutive meshes, mm.
pub fn step_chamfers(meshes: &[RegeneratedMesh]) -> Vec<f32> {
    meshes
        .windows(2)
        .map(|w| chamfer_mm(&w[0].positions, &w[0].triangles, &w[1]))
        .collect()
}

/// The largest step over the mean step (1 for evenly spaced steps).
pub fn max_over_mean(steps: &[f32]) -> f32 {
    let mean = steps.iter().sum::<f32>() / steps.len().max(1) as f32;
    steps.iter().copied().fold(0.0, f32::max) / mean.max(1e-9)
}

/// The meshes side by side on the rest body, front view.
pub fn write_strip(ctx: &StyleContext, meshes: &[RegeneratedMesh], path: &Path) -> Result<()> {
    let (tw, th) = (200usize, 340usize);
    let body = ctx.body.mesh_rest(MeshId::Body);
    let tris = &ctx.model.mesh(MeshId::Body).triangles;
    let top = body.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    let bottom = body.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    let view = OrthoView {
        centre: glam::Vec3::new(0.0, 0.5 * (top + bottom), 0.0),
        scale: th as f32 / (top - bottom) / 1.08,
    };
    let tiles: Vec<Canvas> = meshes
        .iter()
        .map(|m| {
            let mut tile = Canvas::new(tw, th, SHEET_BACKGROUND);
            tile.draw_mesh(&view, body, tris, [200, 190, 175]);
            tile.draw_mesh(&view, &m.positions, &m.triangles, [70, 120, 200]);
            tile
        })
        .collect();
    let sheet = Canvas::sheet(&tiles, tiles.len());
    write_png_rgb(path, sheet.width as u32, sheet.height as u32, &sheet.rgb)
}

fn write_objs(dir: Option<&Path>, stem: &str, meshes: &[RegeneratedMesh]) -> Result<()> {
    let Some(dir) = dir else { return Ok(()) };
    for (k, m) in meshes.iter().enumerate() {
        let name = format!("{stem}_{k:02}");
        write_obj(
            &dir.join(format!("{name}.obj")),
            &[ObjMesh {
                name: &name,
                positions: &m.positions,
                normals: Some(&m.normals),
                triangles: &m.triangles,
                uvs: None,
            }],
        )?;
    }
    Ok(())
}
