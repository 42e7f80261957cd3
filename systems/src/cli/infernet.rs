//! `deepcloth train infernet` and `deepcloth eval infernet`: InferNet on synthetic scans of a
//! dataset's simulated frames, against ParamNet's latents of the true garments, with the same
//! bar, metrics, loss curve, checkpoints and resume as the other networks; and its figures:
//! the rest-pose garment rebuilt from the inferred latent against the true one (v2v at the true
//! UVs, chamfer of the regenerated mesh) at fixed occlusions, beside ParamNet's own
//! reconstruction of the same garments and, for body-UV garments, the direct alternative: the
//! scan projected onto the body's UV chart, nothing learned.

use crate::cli::anim_run_args::AnimRunArgs;
use crate::cli::common::shaped_body;
use crate::cli::train::{device, say_outcome, write_curves};
use clap::Args;
use deepcloth::Result;
use deepcloth::dataset::AnimDataset;
use deepcloth::dataset::ScanSpec;
use deepcloth::dataset::project_scan_tensor;
use deepcloth::garment::RestMapper;
use deepcloth::uv::MapResolution;
use deepcloth_nets::StyleModel;
use deepcloth_nets::animnet_train::AnimDataRecipe;
use deepcloth_nets::infernet::{InferNetConfig, ScanFeatures};
use deepcloth_nets::infernet_train::{
    InferMetricsLine, InferModel, InferNetRun, InferTarget, ScanRecipe, TargetBody, train,
};
use deepcloth_nets::train_loop::read_metrics;
use deepcloth_nets::warm_start::{WarmStart, file_sha256};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `train infernet`.
#[derive(Debug, Args)]
pub struct TrainInferNetArgs {
    /// Data, run folder, schedule, checkpoints, backend.
    #[command(flatten)]
    pub training: AnimRunArgs,
    /// Garment kind (ParamNet's model of that kind gives the targets).
    #[arg(long)]
    pub kind: String,
    /// ParamNet's model folder (default: `assets/models/paramnet_KIND`).
    #[arg(long)]
    pub style_model: Option<PathBuf>,
    /// Points drawn on a scanned garment before its holes are cut.
    #[arg(long, default_value_t = 2048)]
    pub points: usize,
    /// Share of the training scans made of the garment skinned through its binding rather
    /// than of the simulated frame, 0 to 1.
    #[arg(long, default_value_t = 0.0)]
    pub skinned_share: f32,
    /// What the network sees of each point: `position` (the paper's) or `body-anchored`
    /// (beside it, where the point sits on the body, carried to the rest pose).
    #[arg(long, default_value = "body-anchored", value_parser = parse_features)]
    pub features: ScanFeatures,
    /// What it predicts: `latent` (ParamNet's z, the paper's) or `style` (the PCA parameters).
    #[arg(long, default_value = "latent", value_parser = parse_target)]
    pub target: InferTarget,
    /// Whose latent a scan's target is: `worn` (the garment on the scan's body) or `default`
    /// (the same style made for the default body; for skirts, whose ParamNet space is of that
    /// body).
    #[arg(long, default_value = "worn", value_parser = parse_target_body)]
    pub target_body: TargetBody,
    /// Start from this finished InferNet run's weights (the same network and targets) instead
    /// of fresh ones: a longer schedule or new scans without repeating the first run.
    #[arg(long)]
    pub init_from: Option<PathBuf>,
}

fn parse_target(s: &str) -> std::result::Result<InferTarget, String> {
    match s {
        "latent" => Ok(InferTarget::Latent),
        "style" => Ok(InferTarget::Style),
        _ => Err(format!("`{s}`: give latent or style")),
    }
}

fn parse_target_body(s: &str) -> std::result::Result<TargetBody, String> {
    match s {
        "worn" => Ok(TargetBody::Worn),
        "default" => Ok(TargetBody::Default),
        _ => Err(format!("`{s}`: worn or default")),
    }
}

fn parse_features(s: &str) -> std::result::Result<ScanFeatures, String> {
    match s {
        "position" => Ok(ScanFeatures::Position),
        "body-anchored" => Ok(ScanFeatures::BodyAnchored),
        _ => Err(format!("`{s}`: give position or body-anchored")),
    }
}

fn style_dir(kind: &str, given: &Option<PathBuf>) -> Result<PathBuf> {
    Ok(match given {
        Some(dir) => dir.clone(),
        None => StyleModel::folder_in(
            std::path::Path::new("assets/models"),
            deepcloth::garment::GarmentKind::parse(kind)?,
        ),
    })
}

fn open_sets<'m>(
    dirs: &[PathBuf],
    model: &'m deepcloth::body::BodyModel,
    style: &StyleModel,
) -> Result<Vec<AnimDataset<'m>>> {
    let res = MapResolution::from_texels(style.res())?;
    dirs.iter()
        .map(|d| AnimDataset::open(d, model, res, style.encoding))
        .collect()
}

/// Runs `train infernet`.
pub fn run_train(a: TrainInferNetArgs) -> Result<()> {
    a.training.check()?;
    if !(0.0..=1.0).contains(&a.skinned_share) {
        return Err(deepcloth::Error::InvalidArgument(format!(
            "--skinned-share {}: use a share from 0 to 1",
            a.skinned_share
        )));
    }
    let device = device(&a.training.run.device)?;
    let style_model = style_dir(&a.kind, &a.style_model)?;
    let style = StyleModel::load(&style_model, &device)?;
    let data = AnimDataRecipe {
        dirs: a.training.data.clone(),
        manifest_sha256s: a.training.manifest_sha256s()?,
        kind: a.kind.clone(),
        encoding: style.run.train.encoding.clone(),
        tau: style.run.train.tau,
    };
    let kind = data.garment_kind()?;
    let latent = match a.target {
        InferTarget::Latent => style.run.net.latent,
        InferTarget::Style => style.pca.components.len(),
    };
    let run = InferNetRun {
        net: InferNetConfig::new(latent).with_features(Some(a.features)),
        target: Some(a.target),
        target_body: (a.target_body != TargetBody::Worn).then_some(a.target_body),
        train: a.training.train_config(),
        scans: ScanRecipe {
            points: a.points,
            skinned_share: a.skinned_share,
            ..Default::default()
        },
        data,
        style_model_sha256: file_sha256(&style_model.join("model.bpk"))?,
        style_model,
        init_from: a
            .init_from
            .as_deref()
            .map(|dir| WarmStart::for_run(dir, &a.training.run.out, a.training.run.resume))
            .transpose()?,
    };
    run.net
        .validate()
        .map_err(deepcloth::Error::InvalidArgument)?;
    let (model, _) = shaped_body("")?;
    let mut sets = open_sets(&a.training.data, &model, &style)?;
    crate::cli::common::training_sets(&mut sets, kind)?;
    say!(
        "InferNet: {:.3} GFLOP a scan of {} points, latent {latent}, {} steps of {}",
        run.net.flops(a.points, deepcloth::dataset::BODY_POINTS) / 1e9,
        a.points,
        a.training.steps,
        a.training.batch
    );
    let progress = a.training.progress();
    let outcome = train(
        &a.training.run.out,
        &run,
        &style,
        &mut sets,
        &device,
        a.training.run.resume,
        &mut |r| progress.step(r),
        &|| progress.past_deadline(),
    )?;
    progress.finish();
    let m: Vec<InferMetricsLine> = read_metrics(&a.training.run.out)?;
    write_curves(
        &a.training.run.out,
        m.iter()
            .map(|l| (l.step as f64, l.train_loss as f64))
            .collect(),
        m.iter()
            .filter_map(|l| l.val_loss.map(|v| (l.step as f64, v as f64)))
            .collect(),
    )?;
    let validation = m
        .iter()
        .rev()
        .find_map(|l| l.val_loss)
        .map_or("-".into(), |v| format!("L1 {v:.4} (latent units)"));
    say_outcome(&a.training.run.out, &outcome, &validation);
    Ok(())
}

/// Arguments of `eval infernet`.
#[derive(Debug, Args)]
pub struct EvalInferNetArgs {
    /// The dataset folders, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub data: Vec<PathBuf>,
    /// Split: test, val, train or all.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// The InferNet run folder.
    #[arg(long)]
    pub model: PathBuf,
    /// Occlusions to scan at, comma-separated shares.
    #[arg(long, value_delimiter = ',', default_value = "0,0.15,0.3")]
    pub occlusion: Vec<f32>,
    /// Noise of the scans, metres.
    #[arg(long, default_value_t = 0.001)]
    pub noise: f32,
    /// Frames scanned a sequence (spread over it).
    #[arg(long, default_value_t = 2)]
    pub frames: usize,
    /// At most this many sequences (spread over the split).
    #[arg(long)]
    pub max_sequences: Option<usize>,
    /// Backend: flex or wgpu.
    #[arg(long, default_value = "flex")]
    pub device: String,
    /// Also write one JSON line a scan here (garment, frame, occlusion, InferNet's and
    /// ParamNet's figures), to see which garments the averages hide.
    #[arg(long)]
    pub per_scan: Option<PathBuf>,
    /// Scan the garments skinned through their bindings instead of the simulated frames.
    #[arg(long)]
    pub skinned: bool,
    /// Decode with this ParamNet instead of the run's: the run's own model or a decoder
    /// fine-tune of it (the same encoder, so the same latents).
    #[arg(long)]
    pub style_model: Option<PathBuf>,
}

/// Runs `eval infernet`: one JSON line an occlusion for InferNet and for the direct projection
/// (body-UV kinds), then the mean-latent baseline's, ParamNet's own, ParamNet's own through
/// the kept PCA components (the bound of predicting the style parameters instead of the latent)
/// and, for body-UV kinds, ParamNet's own with its latent fitted as `style encode` fits it.
pub fn run_eval(a: EvalInferNetArgs) -> Result<()> {
    let device = device(&a.device)?;
    let infer = InferModel::load(&a.model, &device)?;
    let run = &infer.run;
    let style_dir = a.style_model.as_ref().unwrap_or(&run.style_model);
    let style = StyleModel::load(style_dir, &device)?;
    deepcloth_nets::infernet_train::check_style_model(&a.model, run, style_dir, &style)?;
    let (model, _) = shaped_body("")?;
    let mut sets = open_sets(&a.data, &model, &style)?;
    let kind = run.data.garment_kind()?;
    let split = deepcloth::dataset::Split::parse_or_all(&a.split)?;
    let seqs = crate::cli::common::evaluation_sequences(&mut sets, split, kind, a.max_sequences)?;
    if seqs.is_empty() {
        return Err(deepcloth::Error::InvalidArgument(format!(
            "no {} sequence of kind {} in the data",
            a.split, run.data.kind
        )));
    }
    // What a scan is measured against: the garment as worn, or its style on the default body
    // (the run's targets). The worn one is prepared either way: the scans are made of it.
    let target_body = run.target_body();
    let reference = |set: &mut AnimDataset, i: usize| {
        // The manifest's record names the garment and shape: no need to read the frames.
        let rec = set.manifest.sequences[i].clone();
        let worn = set.garment(rec.garment, &rec.shape)?;
        match target_body {
            TargetBody::Worn => Ok::<_, deepcloth::Error>(worn.clone()),
            TargetBody::Default => set.garment_on(rec.garment, &Default::default()),
        }
    };
    // The baseline a scan must beat: one latent for every scan, the mean of the evaluated
    // garments' own (which favours the baseline: it has seen them).
    let mut references = Vec::with_capacity(seqs.len());
    let mut mean = vec![0f32; style.run.net.latent];
    for &(d, i) in &seqs {
        let garment = reference(&mut sets[d], i)?;
        let z = style.encode(&[&garment.rest])?.remove(0);
        references.push(garment);
        for (m, v) in mean.iter_mut().zip(z) {
            *m += v / seqs.len() as f32;
        }
    }
    let mean_tensor = style.decode(&[mean])?.remove(0);
    // Sums of (v2v mean, v2v p95, chamfer) and counts, by occlusion (and the two references).
    let mut sums: BTreeMap<String, ([f64; 3], usize)> = BTreeMap::new();
    let mut per_scan: Vec<serde_json::Value> = Vec::new();
    let bar = indicatif::ProgressBar::new(seqs.len() as u64);
    for (k, &(d, i)) in seqs.iter().enumerate() {
        let seq = sets[d].read(i)?;
        let garment = &references[k];
        let body = sets[d].bodies[garment.body].1.clone();
        let mapper = RestMapper::new(&model, &body, MapResolution::from_texels(style.res())?)?;
        let mut add = |key: String,
                       tensor: &deepcloth::garment::MapTensor|
         -> Result<deepcloth::garment::Reconstruction> {
            let r = mapper.reconstruction(&garment.prep, tensor, style.encoding)?;
            let e = sums.entry(key).or_default();
            e.0[0] += r.v2v_mean_mm as f64;
            e.0[1] += r.v2v_p95_mm as f64;
            e.0[2] += r.chamfer_mm as f64;
            e.1 += 1;
            Ok(r)
        };
        let own = style.encode(&[&garment.rest])?;
        let own_figures = add("paramnet".into(), &style.decode(&own)?[0])?;
        // ParamNet's own as `style encode` gives it: the latent fitted to the garment's map.
        let fit = deepcloth_nets::latent_fit::LatentFit::chosen(style.kind()?);
        if fit.steps > 0 {
            let fitted = deepcloth_nets::latent_fit::fit_latents(&style, &[&garment.rest], fit)?;
            let z: Vec<Vec<f32>> = fitted.into_iter().map(|f| f.z).collect();
            add("paramnet_fitted".into(), &style.decode(&z)?[0])?;
        }
        // The best any predictor of the style parameters alone could do: the true latent
        // through the kept PCA components and back.
        let truncated = style.latent(&style.style(&own[0]))?;
        add("paramnet_pca".into(), &style.decode(&[truncated])?[0])?;
        add("mean_latent".into(), &mean_tensor)?;
        // A skirt scan's points, carried to the rest pose about the root joint, are placed
        // about the reference body's root (the worn body's, or the default one's).
        let scan_root = body.skeleton.heads[body.skeleton.root()];
        let frames = seq.poses.len();
        for j in 0..a.frames.max(1) {
            let f = (j * frames / a.frames.max(1)).min(frames - 1);
            for &occ in &a.occlusion {
                let spec = ScanSpec {
                    points: run.scans.points,
                    occlusion: occ,
                    noise_m: a.noise,
                    seed: (k * 1000 + j) as u64,
                    skinned: a.skinned,
                };
                let scan = sets[d].scan_sample(&seq, f, &spec)?;
                let off_body = deepcloth::dataset::median_body_distance(&scan.anchors);
                let direct = project_scan_tensor(
                    &mapper,
                    &garment.prep.mapping,
                    scan_root,
                    &scan.anchors,
                    style.encoding,
                );
                add(format!("direct_projection/{occ}"), &direct)?;
                let z = infer.latents(&[scan], &style)?;
                let r = add(format!("infernet/{occ}"), &style.decode(&z)?[0])?;
                per_scan.push(serde_json::json!({
                    "garment": garment.prep.garment.name,
                    "data": a.data[d],
                    "sequence": i,
                    "frame": f,
                    "occlusion": occ,
                    "median_body_distance_m": off_body,
                    "v2v_mean_mm": r.v2v_mean_mm,
                    "chamfer_mm": r.chamfer_mm,
                    "paramnet_v2v_mean_mm": own_figures.v2v_mean_mm,
                    "paramnet_chamfer_mm": own_figures.chamfer_mm,
                }));
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(path) = &a.per_scan {
        let text: String = per_scan.iter().map(|l| format!("{l}\n")).collect();
        deepcloth::io::write_atomic(path, text.as_bytes())?;
    }
    for (key, (s, n)) in &sums {
        let m = |i: usize| s[i] / (*n).max(1) as f64;
        let mut line = serde_json::json!({
            "kind": run.data.kind,
            "split": a.split,
            "scans": n,
            "v2v_mean_mm": m(0),
            "v2v_p95_mm": m(1),
            "chamfer_mm": m(2),
        });
        if target_body == TargetBody::Default {
            line["reference"] = "default_body".into();
        }
        match key.split_once('/') {
            Some((source, occ)) => {
                line["source"] = source.into();
                line["occlusion"] = occ.parse::<f64>().unwrap_or(0.0).into();
                line["noise_m"] = (a.noise as f64).into();
            }
            None if key == "paramnet" => line["source"] = "paramnet_own".into(),
            None if key == "paramnet_pca" => line["source"] = "paramnet_own_pca_truncated".into(),
            None if key == "paramnet_fitted" => line["source"] = "paramnet_own_fitted".into(),
            None => line["source"] = key.as_str().into(),
        }
        say!("{line}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_style_model_defaults_to_the_kinds_shipped_one() {
        assert_eq!(
            super::style_dir("lower", &None).unwrap(),
            std::path::PathBuf::from("assets/models/paramnet_lower")
        );
    }
}
