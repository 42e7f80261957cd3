//! `deepcloth train animnet`: train AnimNet on a generated dataset (`deepcloth dataset`), with
//! the same progress bar, `metrics.jsonl`, loss curve, checkpoints, `--resume` and `--minutes`
//! as ParamNet's.

use crate::cli::anim_run_args::AnimRunArgs;
use crate::cli::common::shaped_body;
use crate::cli::train::{device, finish_anim_run};
use clap::Args;
use deepcloth::Result;
use deepcloth::dataset::AnimDataset;
use deepcloth::uv::{MapResolution, MaskEncoding};
use deepcloth_nets::AnimNetConfig;
use deepcloth_nets::animnet_train::{AnimDataRecipe, AnimNetRun, AnimNetTrainConfig, train};
use deepcloth_nets::warm_start::WarmStart;
use std::path::PathBuf;

/// Arguments of `train animnet`.
#[derive(Debug, Args)]
pub struct AnimNetArgs {
    /// Data, run folder, schedule, checkpoints, backend.
    #[command(flatten)]
    pub training: AnimRunArgs,
    /// Garment kind: upper, lower, jumpsuit, skirt (maps on the cylinder), or all (one model
    /// for every body-UV kind).
    #[arg(long, default_value = "all")]
    pub kind: String,
    /// Map resolution: 64 or 128.
    #[arg(long, default_value_t = 64)]
    pub res: usize,
    /// Predict the shift map itself, as the paper does, not the residual over skinning.
    #[arg(long)]
    pub plain: bool,
    /// Give the network the body's motion maps (its surface velocity over the last 1/30 s and
    /// 4/30 s) beside its normals, for dynamics.
    #[arg(long)]
    pub motion: bool,
    /// With `--motion`: the lags of the motion maps, frames at 30 fps, comma-separated
    /// (`1,4,12` adds the body's velocity over the last 0.4 s).
    #[arg(long, value_delimiter = ',', default_value = "1,4")]
    pub motion_lags: Vec<usize>,
    /// Give the network the posed body's position map (root frame, about the rest root
    /// joint) beside its normals.
    #[arg(long)]
    pub positions: bool,
    /// Give the network the garment's residual one frame before (an autoregressive network:
    /// trained on its own prediction of the frame before from the simulation's, run on its
    /// own last output).
    #[arg(long)]
    pub previous: bool,
    /// Channels of a recurrent state at the network's bottleneck (a convolutional GRU carried
    /// through each sequence from its first frame); 0 for none. A recurrent network trains on
    /// whole sequences: `--batch` then counts sequences a step, every frame of each.
    #[arg(long, default_value_t = 0)]
    pub recurrent: usize,
    /// Train on parts of this many frames of each sequence a step: the `--batch` sequences
    /// are played part by part over consecutive steps, with `--recurrent` each part from the
    /// state the one before left (truncated backpropagation through time); 0 for loose
    /// frames, or with `--recurrent` whole sequences. It must divide the sequences' length.
    #[arg(long, default_value_t = 0)]
    pub chunk_frames: usize,
    /// Weight the loss by the garment's vertices (the bilinear weights with which they read
    /// each texel) instead of by texels, as the per-vertex error counts.
    #[arg(long)]
    pub vertex_weights: bool,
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
    /// Start from this finished AnimNet run's weights (the same network flags) instead of
    /// fresh ones: a longer schedule, new data, or one kind of a model of every kind.
    #[arg(long)]
    pub init_from: Option<PathBuf>,
}

/// Runs `train animnet`.
pub fn run(a: AnimNetArgs) -> Result<()> {
    a.training.check()?;
    let device = device(&a.training.run.device)?;
    let res = MapResolution::from_texels(a.res)?;
    let encoding = MaskEncoding::parse(&a.encoding, a.tau)?;
    let data = AnimDataRecipe {
        dirs: a.training.data.clone(),
        manifest_sha256s: a.training.manifest_sha256s()?,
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
            .with_motion_lag_frames(a.motion_lags.clone())
            .with_positions(a.positions)
            .with_previous(a.previous)
            .with_recurrent(a.recurrent)
            .with_stem_stride(a.stem_stride)
            .with_stem(a.stem)
            .with_widths(a.widths.clone()),
        train: AnimNetTrainConfig {
            vertex_weights: a.vertex_weights,
            chunk_frames: a.chunk_frames,
            ..a.training.train_config()
        },
        data,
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
    let mut sets = Vec::with_capacity(a.training.data.len());
    for dir in &a.training.data {
        sets.push(
            run.net
                .body_inputs_of(AnimDataset::open(dir, &model, res, encoding)?)
                .with_vertex_weights(run.train.vertex_weights),
        );
    }
    let kind = run.data.garment_kind()?;
    crate::cli::common::training_sets(&mut sets, kind)?;
    say!(
        "AnimNet ({}{}{}{}{}{}): {:.3} GFLOP a forward pass, {} steps of {}{}",
        if a.plain {
            "plain"
        } else {
            "residual over skinning"
        },
        if a.positions { ", position maps" } else { "" },
        if a.motion { ", motion maps" } else { "" },
        if a.previous {
            ", the previous frame"
        } else {
            ""
        },
        if a.vertex_weights {
            ", loss by vertices"
        } else {
            ""
        },
        if a.recurrent > 0 {
            format!(", a {}-channel recurrent state", a.recurrent)
        } else {
            String::new()
        },
        run.net.flops() / 1e9,
        a.training.steps,
        a.training.batch,
        if a.recurrent > 0 || a.chunk_frames > 0 {
            " sequences"
        } else {
            ""
        }
    );
    if let Some(w) = &run.init_from {
        say!(
            "starting from {} (model.bpk sha256 {})",
            w.model.display(),
            &w.model_sha256[..16]
        );
    }
    let progress = a.training.progress();
    let outcome = train(
        &a.training.run.out,
        &run,
        &mut sets,
        &device,
        a.training.run.resume,
        &mut |r| progress.step(r),
        &|| progress.past_deadline(),
    )?;
    progress.finish();
    finish_anim_run(&a.training.run.out, &outcome)?;
    Ok(())
}
