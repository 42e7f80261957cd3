//! `deepcloth train pointnet`: the PointNet baseline on AnimNet's data, with the same progress
//! bar, metrics, loss curve, checkpoints, `--resume` and `--minutes` (give it AnimNet's wall
//! time for a comparison at equal budget).

use crate::cli::common::shaped_body;
use crate::cli::train::{Progress, check_schedule, device, finish_anim_run};
use clap::Args;
use deepcloth::Result;
use deepcloth::dataset::anim_samples::AnimDataset;
use deepcloth::uv::{MapResolution, MaskEncoding};
use deepcloth_nets::animnet_train::{AnimDataRecipe, AnimNetTrainConfig, manifest_sha256};
use deepcloth_nets::pointnet::PointNetConfig;
use deepcloth_nets::pointnet_train::{PointNetRun, train};
use std::path::PathBuf;

/// Arguments of `train pointnet`.
#[derive(Debug, Args)]
pub struct PointNetArgs {
    /// The dataset folders (made by `deepcloth dataset`), comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub data: Vec<PathBuf>,
    /// Garment kind: upper, lower, jumpsuit, or all body-UV kinds.
    #[arg(long, default_value = "all")]
    pub kind: String,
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
    /// Garment points a training sample (a seeded subset of its vertices).
    #[arg(long, default_value_t = 1024)]
    pub points: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Seed of the initialisation, the batch order and the validation subset.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Validation frames (a seeded subset of the validation split, AnimNet's for one seed).
    #[arg(long, default_value_t = 256)]
    pub val_samples: usize,
    /// Minutes between checkpoints.
    #[arg(long, default_value_t = 5.0)]
    pub checkpoint_minutes: f64,
    /// End this part of the run after this many minutes (with a checkpoint).
    #[arg(long)]
    pub minutes: Option<f64>,
}

/// Runs `train pointnet`.
pub fn run(a: PointNetArgs) -> Result<()> {
    check_schedule(a.batch, a.steps, a.lr, a.minutes, a.checkpoint_minutes)?;
    if a.points == 0 {
        return Err(deepcloth::Error::InvalidArgument(
            "--points 0: a training sample needs at least one point".into(),
        ));
    }
    let device = device(&a.device)?;
    let data = AnimDataRecipe {
        dirs: a.data.clone(),
        manifest_sha256s: a
            .data
            .iter()
            .map(|d| manifest_sha256(d))
            .collect::<std::result::Result<_, _>>()?,
        kind: a.kind.clone(),
        encoding: "bidistance".into(),
        tau: 8.0,
    };
    let kind = data.garment_kind()?;
    if kind.is_some_and(|k| k.uses_cylinder()) {
        return Err(deepcloth::Error::InvalidArgument(
            "--kind skirt: the PointNet baseline takes the body-UV kinds (upper, lower, \
             jumpsuit, all)"
                .into(),
        ));
    }
    let run = PointNetRun {
        net: PointNetConfig::new(),
        train: AnimNetTrainConfig {
            steps: a.steps,
            batch: a.batch,
            lr: a.lr,
            seed: a.seed,
            val_samples: a.val_samples,
            checkpoint_minutes: a.checkpoint_minutes,
            ..Default::default()
        },
        points: a.points,
        data,
    };
    run.net
        .validate()
        .map_err(deepcloth::Error::InvalidArgument)?;
    let (model, _) = shaped_body("")?;
    // Samples are point sets; the maps' resolution only sets what opening prepares.
    let res = MapResolution::from_texels(64)?;
    let mut sets = Vec::with_capacity(a.data.len());
    for dir in &a.data {
        sets.push(AnimDataset::open(
            dir,
            &model,
            res,
            MaskEncoding::BiDistance,
        )?);
    }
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
        "PointNet baseline: {:.3} GFLOP a forward pass at 2,500 garment points ({:.3} at the \
         {} a training sample), {} steps of {}",
        run.net.flops(2500) / 1e9,
        run.net.flops(a.points) / 1e9,
        a.points,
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
