//! `deepcloth eval paramnet`: reconstruction figures of ParamNet (encode, decode, rebuild) for
//! any garment, beside the lossless round trip of the same garment at the same resolution, one
//! JSON line a garment and one summary line a kind.

use crate::cli::style::{ModelArgs, StyleContext};
use clap::{Args, Subcommand};
use deepcloth::Result;
use deepcloth::dataset::style_maps::HELD_OUT_OUTFITS;
use deepcloth::garment::GarmentKind;
use deepcloth::garment::style_space::{StyleSplit, parse_style_index, styles};
use deepcloth::garment::{MapTensor, PreparedGarment};
use deepcloth::uv::MaskEncoding;
use deepcloth_nets::StyleModel;

/// Networks to evaluate.
#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// ParamNet's reconstructions.
    Paramnet(EvalParamNetArgs),
    /// AnimNet against the simulation on a dataset.
    Animnet(crate::cli::eval_animnet::EvalAnimNetArgs),
    /// InferNet's rest-pose garments from scans against the true ones, beside ParamNet's own.
    Infernet(crate::cli::infernet::EvalInferNetArgs),
}

/// Arguments of `eval paramnet`.
#[derive(Debug, Args)]
pub struct EvalParamNetArgs {
    /// A garment, outfit, style or path; `test` (the held-out styles), `val` (the model's
    /// validation styles: drawn like its training styles, never trained on) or `real`.
    #[arg(long)]
    pub garment: String,
    /// With `test` or `val`: the kinds (comma-separated; default every kind with a model).
    #[arg(long, value_delimiter = ',')]
    pub kind: Vec<String>,
    /// With `test` or `val`: styles a kind (at most).
    #[arg(long, default_value_t = 200)]
    pub count: usize,
    /// Print JSON lines (the default output; kept for symmetry with other commands).
    #[arg(long)]
    pub json: bool,
    /// The model.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// Runs `eval`.
pub fn run(c: EvalCommand) -> Result<()> {
    match c {
        EvalCommand::Paramnet(a) => paramnet(a),
        EvalCommand::Animnet(a) => crate::cli::eval_animnet::run(a),
        EvalCommand::Infernet(a) => crate::cli::infernet::run_eval(a),
    }
}

/// Whether `g` was among the training garments of `net`.
fn in_training(g: &PreparedGarment, net: &StyleModel) -> bool {
    let name = &g.garment.name;
    if name.starts_with("style/") {
        return parse_style_index(name)
            .is_ok_and(|(_, split, i)| split == StyleSplit::Train && i < net.run.data.train);
    }
    net.run.data.real
        && g.spec.is_none()
        && !HELD_OUT_OUTFITS
            .iter()
            .any(|o| name.starts_with(&format!("{o}/")))
}

fn paramnet(a: EvalParamNetArgs) -> Result<()> {
    if a.count == 0 || a.count > 100_000 {
        return Err(deepcloth::Error::InvalidArgument(
            "--count: 1 to 100000".into(),
        ));
    }
    let test = a.garment == "test";
    let val = a.garment == "val";
    // The kinds to evaluate: an explicit model's own; for `test` the asked kinds, or those with
    // a shipped model; otherwise the kinds of the garments named.
    let kinds: Vec<GarmentKind> = if let Some(dir) = &a.model.model {
        let device = crate::cli::train::device(&a.model.device)?;
        vec![StyleModel::load(dir, &device)?.kind()?]
    } else if !a.kind.is_empty() {
        a.kind
            .iter()
            .map(|k| GarmentKind::parse(k))
            .collect::<Result<_>>()?
    } else if test || val {
        GarmentKind::ALL
            .into_iter()
            .filter(|k| {
                StyleModel::folder_in(&a.model.models, *k)
                    .join("model.bpk")
                    .exists()
            })
            .collect()
    } else {
        let mut ks: Vec<GarmentKind> = StyleContext::new(64)?
            .prepare(&a.garment)?
            .iter()
            .map(|g| g.garment.kind)
            .collect();
        ks.dedup();
        GarmentKind::ALL
            .into_iter()
            .filter(|k| ks.contains(k))
            .collect()
    };
    let mut any = false;
    for kind in kinds {
        let net = a.model.load(kind)?;
        let ctx = StyleContext::new(net.res())?;
        let garments: Vec<PreparedGarment> = if test || val {
            let (split, range) = if test {
                (StyleSplit::Test, 0..a.count)
            } else {
                let d = &net.run.data;
                (StyleSplit::Train, d.train..d.train + d.val.min(a.count))
            };
            let names: Vec<String> = styles(kind, split, range)
                .into_iter()
                .map(|(n, _)| n)
                .collect();
            ctx.prepare(&names.join(","))?
        } else {
            ctx.prepare(&a.garment)?
                .into_iter()
                .filter(|g| g.garment.kind == kind)
                .collect()
        };
        if garments.is_empty() {
            continue;
        }
        any = true;
        let mut sums = [0f64; 6];
        let owns: Vec<_> = garments
            .iter()
            .map(|g| ctx.tensor(g))
            .collect::<Result<_>>()?;
        let refs: Vec<&MapTensor> = owns.iter().collect();
        let fitted = a.model.latents(&net, &refs)?;
        let fit_steps = a.model.fit(kind).steps;
        for ((g, own), fit) in garments.iter().zip(&owns).zip(fitted) {
            let decoded = net.decode(&[fit.z])?.remove(0);
            let r = ctx
                .mapper
                .reconstruction(g, &decoded, MaskEncoding::BiDistance)?;
            let lossless = ctx
                .mapper
                .reconstruction(g, own, MaskEncoding::BiDistance)?;
            for (s, x) in sums.iter_mut().zip([
                r.v2v_mean_mm,
                r.v2v_p95_mm,
                r.chamfer_mm,
                r.mask_iou,
                lossless.v2v_mean_mm,
                lossless.chamfer_mm,
            ]) {
                *s += x as f64;
            }
            say!(
                "{}",
                serde_json::json!({
                    "garment": g.garment.name,
                    "kind": kind.name(),
                    "in_training": in_training(g, &net),
                    "v2v_mean_mm": r.v2v_mean_mm,
                    "v2v_p95_mm": r.v2v_p95_mm,
                    "chamfer_mm": r.chamfer_mm,
                    "mask_iou": r.mask_iou,
                    "lossless_v2v_mean_mm": lossless.v2v_mean_mm,
                    "lossless_chamfer_mm": lossless.chamfer_mm,
                    "fit_steps": fit_steps,
                    "loss_encoded": fit.loss_encoded,
                    "loss_fitted": fit.loss_fitted,
                })
            );
        }
        let n = garments.len() as f64;
        let m = |i: usize| (sums[i] / n) as f32;
        say!(
            "{}",
            serde_json::json!({
                "summary": kind.name(),
                "garments": garments.len(),
                "fit_steps": fit_steps,
                "v2v_mean_mm": m(0),
                "v2v_p95_mm": m(1),
                "chamfer_mm": m(2),
                "mask_iou": m(3),
                "lossless_v2v_mean_mm": m(4),
                "lossless_chamfer_mm": m(5),
                "v2v_over_lossless_mm": m(0) - m(4),
                "chamfer_over_lossless_mm": m(2) - m(5),
            })
        );
    }
    if !any {
        return Err(deepcloth::Error::InvalidArgument(format!(
            "no garment of `{}` has a ParamNet model (pass --model DIR, or train one)",
            a.garment
        )));
    }
    Ok(())
}
