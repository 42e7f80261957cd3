//! `deepcloth train paramnet`: train ParamNet on the style maps of one garment kind, with a
//! progress bar, `metrics.jsonl`, a loss-curve PNG and checkpoints; `--resume` goes on from the
//! last checkpoint (after any interruption, `kill -9` included), `--minutes` ends this part of
//! a run early with a checkpoint, so a long run can be done as a series of resumed parts.

use crate::cli::common::shaped_body;
use crate::cli::plot::{LossSeries, loss_plot};
use clap::{Args, Subcommand};
use deepcloth::Result;
use deepcloth::dataset::Split;
use deepcloth::dataset::style_maps::{StyleMapRecipe, StyleMapSet};
use deepcloth::garment::GarmentKind;
use deepcloth_nets::ParamNetConfig;
use deepcloth_nets::paramnet_train::{
    DecoderFinetune, MaskBand, MetricsLine, ParamNetRun, ParamNetTrainConfig, train,
};
use deepcloth_nets::train_loop::read_metrics;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Networks to train.
#[derive(Debug, Subcommand)]
pub enum TrainCommand {
    /// ParamNet: rest-pose maps of one garment kind to a latent and back.
    Paramnet(ParamNetArgs),
    /// AnimNet: a garment's rest map and the posed body's normal map to its posed shift map,
    /// on a generated dataset.
    Animnet(crate::cli::train_animnet::AnimNetArgs),
    /// The PointNet baseline of AnimNet's comparison: per-vertex offsets from the garment's
    /// and the posed body's points, on AnimNet's data.
    Pointnet(crate::cli::train_pointnet::PointNetArgs),
    /// InferNet: a garment's ParamNet latent from a posed, partial scan and its body, on
    /// synthetic scans of a dataset's simulated frames.
    Infernet(crate::cli::infernet::TrainInferNetArgs),
}

/// Arguments of `train paramnet`.
#[derive(Debug, Args)]
pub struct ParamNetArgs {
    /// Garment kind: upper, lower, jumpsuit or skirt.
    #[arg(long)]
    pub kind: String,
    /// Map resolution: 64 or 128.
    #[arg(long, default_value_t = 64)]
    pub res: usize,
    /// Run folder, resume, backend and pacing.
    #[command(flatten)]
    pub run: crate::cli::anim_run_args::RunArgs,
    /// Optimiser steps in all.
    #[arg(long, default_value_t = 6000)]
    pub steps: u64,
    /// Samples a step.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Seed of the initialisation and the batch order.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Mask encoding: bidistance, truncated, cosine or binary.
    #[arg(long, default_value = "bidistance")]
    pub encoding: String,
    /// Weight of the mask term against the map term.
    #[arg(long, default_value_t = 1.0)]
    pub mask_weight: f32,
    /// Saturation of the truncated and cosine encodings, texels.
    #[arg(long, default_value_t = 8.0)]
    pub tau: f32,
    /// Latent size.
    #[arg(long, default_value_t = 64)]
    pub latent: usize,
    /// Add texel coordinates as input channels.
    #[arg(long)]
    pub coords: bool,
    /// Training styles.
    #[arg(long, default_value_t = 3000)]
    pub train: usize,
    /// Validation styles.
    #[arg(long, default_value_t = 200)]
    pub val: usize,
    /// Test styles (held-out regions).
    #[arg(long, default_value_t = 200)]
    pub test: usize,
    /// Leave the real garments out.
    #[arg(long)]
    pub no_real: bool,
    /// The style-map set's cache file (built there when missing).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Fine-tune the decoder of this finished model: its encoder, latents and PCA are kept
    /// (so InferNets trained on it stay valid); network, data and encoding come from it.
    #[arg(long)]
    pub decoder_of: Option<PathBuf>,
    /// Weight of the boundary-band mask term (0: the paper's loss alone).
    #[arg(long, default_value_t = 0.0)]
    pub mask_band: f32,
    /// Half-width of the boundary band, texels.
    #[arg(long, default_value_t = 4.0)]
    pub band_tau: f32,
}

/// The device a command line names.
pub fn device(name: &str) -> Result<burn::tensor::Device> {
    match name {
        "flex" => Ok(burn::tensor::Device::flex()),
        #[cfg(feature = "wgpu")]
        "wgpu" => Ok(burn::tensor::Device::wgpu(
            burn::tensor::DeviceKind::DefaultDevice,
        )),
        #[cfg(not(feature = "wgpu"))]
        "wgpu" => Err(deepcloth::Error::InvalidArgument(
            "--device wgpu: this build has no wgpu backend; build with `--features wgpu`".into(),
        )),
        other => Err(deepcloth::Error::InvalidArgument(format!(
            "--device {other}: use flex or wgpu"
        ))),
    }
}

/// Runs `train`.
pub fn run(c: TrainCommand) -> Result<()> {
    match c {
        TrainCommand::Paramnet(a) => paramnet(a),
        TrainCommand::Animnet(a) => crate::cli::train_animnet::run(a),
        TrainCommand::Pointnet(a) => crate::cli::train_pointnet::run(a),
        TrainCommand::Infernet(a) => crate::cli::infernet::run_train(a),
    }
}

fn paramnet(a: ParamNetArgs) -> Result<()> {
    let kind = GarmentKind::parse(&a.kind)?;
    check_schedule(
        a.batch,
        a.steps,
        a.lr,
        a.run.minutes,
        a.run.checkpoint_minutes,
    )?;
    if !(a.mask_weight >= 0.0 && a.mask_weight.is_finite()) {
        return Err(deepcloth::Error::InvalidArgument(
            "--mask-weight must be finite and not negative".into(),
        ));
    }
    if !(a.mask_band >= 0.0
        && a.mask_band.is_finite()
        && a.band_tau > 0.0
        && a.band_tau.is_finite())
    {
        return Err(deepcloth::Error::InvalidArgument(
            "--mask-band must be finite and not negative, --band-tau finite and positive".into(),
        ));
    }
    let device = device(&a.run.device)?;
    let data = StyleMapRecipe {
        kind: kind.name().into(),
        res: a.res,
        train: a.train,
        val: a.val,
        test: a.test,
        real: !a.no_real,
    };
    let channels = kind.rest_map_channels();
    let mut run = ParamNetRun {
        net: ParamNetConfig::new(channels)
            .with_res(a.res)
            .with_latent(a.latent)
            .with_coords(a.coords),
        train: ParamNetTrainConfig {
            steps: a.steps,
            batch: a.batch,
            lr: a.lr,
            encoding: a.encoding.clone(),
            mask_weight: a.mask_weight,
            tau: a.tau,
            seed: a.seed,
            checkpoint_minutes: a.run.checkpoint_minutes,
            mask_band: (a.mask_band > 0.0).then_some(MaskBand {
                weight: a.mask_band,
                tau: a.band_tau,
            }),
            ..Default::default()
        },
        data: data.clone(),
        decoder_of: None,
    };
    if let Some(source) = &a.decoder_of {
        run = decoder_finetune(run, source, kind)?;
    }
    let data = run.data.clone();
    run.train.mask_encoding()?;
    run.net
        .validate()
        .map_err(deepcloth::Error::InvalidArgument)?;
    let cache = a.data.clone().unwrap_or_else(|| {
        PathBuf::from("runs/data").join(format!(
            "styles_{}_{}_{}_{}_{}{}.dcstyles",
            data.kind,
            data.res,
            data.train,
            data.val,
            data.test,
            if data.real { "" } else { "_noreal" }
        ))
    });
    let (model, body) = shaped_body("")?;
    let t0 = Instant::now();
    let set = StyleMapSet::load_or_build(&cache, &data, &model, &body)?;
    say!(
        "data: {} ({} train, {} val, {} test maps at {}², {:.1} s)",
        cache.display(),
        set.indices(Split::Train).len(),
        set.indices(Split::Val).len(),
        set.indices(Split::Test).len(),
        data.res,
        t0.elapsed().as_secs_f64()
    );
    say!(
        "ParamNet: {:.3} GFLOP a forward pass, {} steps of {}",
        run.net.flops() / 1e9,
        a.steps,
        a.batch
    );
    let progress = Progress::new(a.steps, a.run.minutes);
    let outcome = train(
        &a.run.out,
        &run,
        &set,
        &device,
        a.run.resume,
        &mut |r| progress.step(r),
        &|| progress.past_deadline(),
    )?;
    progress.finish();
    write_loss_plot(&a.run.out)?;
    match outcome {
        None => say!(
            "stopped after --minutes with a checkpoint in {}; go on with the same command and --resume",
            a.run.out.display()
        ),
        Some(o) => say!(
            "{}: {} steps, {} samples, {:.1} min; PCA keeps {} components ({:.1} % of the variance); wrote model.bpk, pca.json, loss.png",
            a.run.out.display(),
            o.state.step,
            o.state.samples,
            o.state.wall_s / 60.0,
            o.pca.components.len(),
            o.pca.explained_total() * 100.0
        ),
    }
    Ok(())
}

/// `run` turned into a decoder fine-tune of the finished model in `source`: its network, data
/// recipe and encoding, which the fine-tune must share.
fn decoder_finetune(mut run: ParamNetRun, source: &Path, kind: GarmentKind) -> Result<ParamNetRun> {
    let (from, weights): (ParamNetRun, _) = deepcloth_nets::train_loop::load_run(
        source,
        "--decoder-of takes a finished ParamNet model folder",
    )?;
    if from.data.kind != kind.name() {
        return Err(deepcloth::Error::InvalidArgument(format!(
            "--decoder-of {}: a {} model, not {}",
            source.display(),
            from.data.kind,
            kind.name()
        )));
    }
    let encoder_sha256 = from
        .decoder_of
        .as_ref()
        .map(|f| f.encoder_origin().to_owned());
    run.net = from.net;
    run.data = from.data;
    run.train.encoding = from.train.encoding;
    run.train.tau = from.train.tau;
    run.train.real_repeat = from.train.real_repeat;
    run.train.pca_share = from.train.pca_share;
    run.decoder_of = Some(DecoderFinetune {
        model: source.to_path_buf(),
        model_sha256: deepcloth_nets::warm_start::file_sha256(&weights)?,
        encoder_sha256,
    });
    Ok(run)
}

/// A training command's progress bar (loss, validation loss, samples/s, ETA) and its
/// `--minutes` deadline.
pub struct Progress {
    bar: indicatif::ProgressBar,
    deadline: Option<Instant>,
    last_val: std::cell::Cell<Option<f32>>,
}

impl Progress {
    /// A bar over `steps`, ending this part of the run after `minutes`.
    pub fn new(steps: u64, minutes: Option<f64>) -> Self {
        let bar = indicatif::ProgressBar::new(steps);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} steps {msg} [{elapsed}, eta {eta}]",
            )
            .expect("static template"),
        );
        Progress {
            bar,
            deadline: minutes
                .map(|m| Instant::now() + std::time::Duration::from_secs_f64(m * 60.0)),
            last_val: Default::default(),
        }
    }

    /// Shows a step.
    pub fn step(&self, r: &deepcloth_nets::train_loop::StepReport) {
        self.bar.set_position(r.step);
        if r.val.is_some() {
            self.last_val.set(r.val);
        }
        self.bar.set_message(format!(
            "loss {:.4} val {} {:.0} samples/s",
            r.loss,
            self.last_val
                .get()
                .map_or("-".into(), |v| format!("{v:.4}")),
            r.samples_per_s
        ));
    }

    /// Whether `--minutes` have passed.
    pub fn past_deadline(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Checks the arguments every training command shares.
pub fn check_schedule(
    batch: usize,
    steps: u64,
    lr: f64,
    minutes: Option<f64>,
    checkpoint_minutes: f64,
) -> Result<()> {
    if batch == 0 || steps == 0 || !(lr > 0.0 && lr.is_finite()) {
        return Err(deepcloth::Error::InvalidArgument(
            "--batch, --steps and --lr must be positive".into(),
        ));
    }
    let positive = |m: f64| m > 0.0 && m.is_finite();
    if minutes.is_some_and(|m| !positive(m)) || !positive(checkpoint_minutes) {
        return Err(deepcloth::Error::InvalidArgument(
            "--minutes and --checkpoint-minutes must be positive".into(),
        ));
    }
    Ok(())
}

/// `loss.png` of a ParamNet run: training loss (blue) and validation loss (orange).
fn write_loss_plot(run: &Path) -> Result<()> {
    let m: Vec<MetricsLine> = read_metrics(run)?;
    let train: Vec<(f64, f64)> = m
        .iter()
        .map(|l| (l.step as f64, l.train_loss as f64))
        .collect();
    let val: Vec<(f64, f64)> = m
        .iter()
        .filter_map(|l| l.val_loss.map(|v| (l.step as f64, v as f64)))
        .collect();
    write_curves(run, train, val)
}

/// What a run ended with, said: where its checkpoint is when `--minutes` stopped it, or its
/// steps, samples, time and `validation` (a phrase) when it finished.
pub fn say_outcome(
    out: &Path,
    outcome: &Option<(deepcloth_nets::train_loop::TrainState, PathBuf)>,
    validation: &str,
) {
    match outcome {
        None => say!(
            "stopped after --minutes with a checkpoint in {}; go on with the same command and --resume",
            out.display()
        ),
        Some((state, path)) => say!(
            "{}: {} steps, {} samples, {:.1} min; validation {validation}; wrote {}, loss.png",
            out.display(),
            state.step,
            state.samples,
            state.wall_s / 60.0,
            path.display()
        ),
    }
}

/// The loss curve (mm) and outcome of a run whose metrics are AnimNet's lines (AnimNet's and
/// the PointNet baseline's).
pub fn finish_anim_run(
    out: &Path,
    outcome: &Option<(deepcloth_nets::train_loop::TrainState, PathBuf)>,
) -> Result<()> {
    let m: Vec<deepcloth_nets::animnet_train::AnimMetricsLine> = read_metrics(out)?;
    write_curves(
        out,
        m.iter()
            .map(|l| (l.step as f64, l.train_mm as f64))
            .collect(),
        m.iter()
            .filter_map(|l| l.val_mm.map(|v| (l.step as f64, v as f64)))
            .collect(),
    )?;
    let last = m.iter().rev().find_map(|l| l.val_mm.zip(l.val_skinned_mm));
    let validation = last.map_or("-".into(), |(v, s)| {
        format!("L1 {v:.2} mm (skinned {s:.2} mm)")
    });
    say_outcome(out, outcome, &validation);
    Ok(())
}

/// `loss.png` of a run from its training and validation curves.
pub fn write_curves(run: &Path, train: Vec<(f64, f64)>, val: Vec<(f64, f64)>) -> Result<()> {
    loss_plot(
        &run.join("loss.png"),
        &[
            LossSeries {
                colour: [30, 90, 200],
                points: train,
            },
            LossSeries {
                colour: [230, 130, 20],
                points: val,
            },
        ],
    )
}
