//! `deepcloth train animnet`: train AnimNet on a generated dataset (`deepcloth dataset`), with
//! the same progress bar, `metrics.jsonl`, loss curve, checkpoints, `--resume` and `--minutes`
//! as ParamNet's.

use crate::cli::common::shaped_body;
use crate::cli::train::{Progress, check_schedule, device, finish_anim_run};
use clap::Args;
use deepcloth::Result;
use deepcloth::dataset::anim_samples::AnimDataset;
use deepcloth::uv::{MapResolution, MaskEncoding};
use deepcloth_nets::AnimNetConfig;
use deepcloth_nets::animnet_train::{
    AnimDataRecipe, AnimNetRun, AnimNetTrainConfig, manifest_sha256, train,
};
use std::path::PathBuf;

/// Arguments of `train animnet`.
#[derive(Debug, Args)]
pub struct AnimNetArgs {
    /// The dataset folders (made by `deepcloth dataset`), comma-separated: parts generated with
    /// different seeds train together.
    #[arg(long, value_delimiter = ',', required = true)]
    pub data: Vec<PathBuf>,
    /// Garment kind: upper, lower, jumpsuit, skirt (maps on the cylinder), or all (one model
    /// for every body-UV kind).
    #[arg(long, default_value = "all")]
    pub kind: String,
    /// Map resolution: 64 or 128.
    #[arg(long, default_value_t = 64)]
    pub res: usize,
    /// Run folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Go on from the run's last checkpoint (the other arguments must be the run's own).
    #[arg(long)]
    pub resume: bool,
    /// Backend: flex (CPU) or wgpu (GPU; needs the `wgpu` feature).
    #[arg(long, default_value = "flex")]
    pub device: String,
    /// Optimiser steps in all.
    #[arg(long, default_value_t = 4000)]
    pub steps: u64,
    /// Samples a step.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Seed of the initialisation, the batch order and the validation subset.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Predict the shift map itself, as the paper does, not the residual over skinning.
    #[arg(long)]
    pub plain: bool,
    /// Give the network the body's motion maps (its surface velocity over the last 1/30 s and
    /// 4/30 s) beside its normals, for dynamics.
    #[arg(long)]
    pub motion: bool,
    /// Width of the network's stem.
    #[arg(long, default_value_t = 8)]
    pub stem: usize,
    /// Encoder widths, one a level, comma-separated (the decoder mirrors them).
    #[arg(long, value_delimiter = ',', default_value = "16,32,64,96")]
    pub widths: Vec<usize>,
    /// Stride of the network's stem: 2 runs it, and the decoder's last stage, at half the
    /// map's resolution (about 3.5 times as fast on a CPU at the same widths).
    #[arg(long, default_value_t = 1)]
    pub stem_stride: usize,
    /// Mask encoding of the rest maps: bidistance, truncated, cosine or binary.
    #[arg(long, default_value = "bidistance")]
    pub encoding: String,
    /// Saturation of the truncated and cosine encodings, texels.
    #[arg(long, default_value_t = 8.0)]
    pub tau: f32,
    /// Validation frames (a seeded subset of the validation split).
    #[arg(long, default_value_t = 256)]
    pub val_samples: usize,
    /// Minutes between checkpoints.
    #[arg(long, default_value_t = 5.0)]
    pub checkpoint_minutes: f64,
    /// End this part of the run after this many minutes (with a checkpoint).
    #[arg(long)]
    pub minutes: Option<f64>,
}

/// Runs `train animnet`.
pub fn run(a: AnimNetArgs) -> Result<()> {
    check_schedule(a.batch, a.steps, a.lr, a.minutes, a.checkpoint_minutes)?;
    let device = device(&a.device)?;
    let res = MapResolution::from_texels(a.res)?;
    let encoding = MaskEncoding::parse(&a.encoding, a.tau)?;
    let data = AnimDataRecipe {
        dirs: a.data.clone(),
        manifest_sha256s: a
            .data
            .iter()
            .map(|d| manifest_sha256(d))
            .collect::<std::result::Result<_, _>>()?,
        kind: a.kind.clone(),
        encoding: a.encoding.clone(),
        tau: a.tau,
    };
    data.garment_kind()?;
    let run = AnimNetRun {
        net: AnimNetConfig::new(data.garment_channels()?)
            .with_res(a.res)
            .with_residual(!a.plain)
            .with_motion(a.motion)
            .with_stem_stride(a.stem_stride)
            .with_stem(a.stem)
            .with_widths(a.widths.clone()),
        train: AnimNetTrainConfig {
            steps: a.steps,
            batch: a.batch,
            lr: a.lr,
            seed: a.seed,
            val_samples: a.val_samples,
            checkpoint_minutes: a.checkpoint_minutes,
            ..Default::default()
        },
        data,
    };
    run.net
        .validate()
        .map_err(deepcloth::Error::InvalidArgument)?;
    let (model, _) = shaped_body("")?;
    let mut sets = Vec::with_capacity(a.data.len());
    for dir in &a.data {
        sets.push(AnimDataset::open(dir, &model, res, encoding)?.with_motion(a.motion));
    }
    let kind = run.data.garment_kind()?;
    for set in &sets {
        say!(
            "data: {} ({} training and {} validation sequences of {} frames)",
            set.dir.display(),
            set.sequences(Some(deepcloth::dataset::Split::Train), kind)
                .len(),
            set.sequences(Some(deepcloth::dataset::Split::Val), kind)
                .len(),
            set.frames()
        );
    }
    say!(
        "AnimNet ({}): {:.3} GFLOP a forward pass, {} steps of {}",
        match (a.plain, a.motion) {
            (true, false) => "plain",
            (true, true) => "plain, with motion maps",
            (false, false) => "residual over skinning",
            (false, true) => "residual over skinning, with motion maps",
        },
        run.net.flops() / 1e9,
        a.steps,
        a.batch
    );
    let progress = Progress::new(a.steps, a.minutes);
    let outcome = train(
        &a.out,
        &run,
        &mut sets,
        &device,
        a.resume,
        &mut |r| progress.step(r),
        &|| progress.past_deadline(),
    )?;
    progress.finish();
    finish_anim_run(&a.out, &outcome)?;
    Ok(())
}
