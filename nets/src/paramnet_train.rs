//! Training ParamNet on a style-map set: Adam with a cosine learning rate, batches drawn in a
//! seeded order that a resume reproduces exactly (epoch `e` is shuffled by `seed` and `e`),
//! validation at a fixed interval, `metrics.jsonl` (one JSON object a line), and checkpoints
//! at least every `checkpoint_minutes` and at the end. When the last step is done, the final
//! weights, the PCA of the training latents and the run's figures are written.
//!
//! A run folder: `run.json` (configs and data recipe), `metrics.jsonl`, `checkpoints/`, and at
//! the end `model.bpk` and `pca.json`.

use crate::batch::{rows, stack, stack_planes};
use crate::checkpoint;
use crate::error::{NetError, Result};
use crate::paramnet::{ParamNet, ParamNetConfig, paramnet_loss};
use crate::pca::Pca;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use deepcloth::dataset::style_maps::{MapSplit, StyleMapRecipe, StyleMapSet};
use deepcloth::garment::map_tensor::DISTANCE_SCALE_M;
use deepcloth::uv::MaskEncoding;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How ParamNet is trained.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParamNetTrainConfig {
    /// Optimiser steps in all.
    pub steps: u64,
    /// Samples a step.
    pub batch: usize,
    /// Peak learning rate (Adam), reached after `warmup` steps.
    pub lr: f64,
    /// Learning rate at the last step (cosine decay from `lr`).
    pub lr_min: f64,
    /// Linear warm-up steps.
    pub warmup: u64,
    /// Weight of the mask term against the map term.
    pub mask_weight: f32,
    /// Mask encoding: `bidistance`, `truncated`, `cosine` or `binary`.
    pub encoding: String,
    /// Saturation of the bounded encodings, texels.
    pub tau: f32,
    /// Seed of the initialisation and of the batch order.
    pub seed: u64,
    /// Real garments appear this many times an epoch (there are few of them).
    pub real_repeat: usize,
    /// Steps between validations.
    pub val_every: u64,
    /// Minutes between checkpoints (at most).
    pub checkpoint_minutes: f64,
    /// Share of the latents' variance the PCA keeps.
    pub pca_share: f32,
}

impl Default for ParamNetTrainConfig {
    fn default() -> Self {
        ParamNetTrainConfig {
            steps: 6000,
            batch: 32,
            lr: 1e-3,
            lr_min: 1e-5,
            warmup: 100,
            mask_weight: 1.0,
            encoding: "bidistance".into(),
            tau: 8.0,
            seed: 1,
            real_repeat: 8,
            val_every: 250,
            checkpoint_minutes: 5.0,
            pca_share: 0.95,
        }
    }
}

impl ParamNetTrainConfig {
    /// The mask encoding.
    pub fn mask_encoding(&self) -> Result<MaskEncoding> {
        Ok(MaskEncoding::parse(&self.encoding, self.tau)?)
    }

    /// The learning rate at `step` (0-based).
    pub fn lr_at(&self, step: u64) -> f64 {
        if step < self.warmup {
            return self.lr * (step + 1) as f64 / self.warmup as f64;
        }
        let span = self.steps.saturating_sub(self.warmup).max(1) as f64;
        let t = ((step - self.warmup) as f64 / span).min(1.0);
        self.lr_min + 0.5 * (self.lr - self.lr_min) * (1.0 + (std::f64::consts::PI * t).cos())
    }
}

/// Everything that defines a run (`run.json`); a resume must find the same.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParamNetRun {
    /// The network.
    pub net: ParamNetConfig,
    /// The training.
    pub train: ParamNetTrainConfig,
    /// The data.
    pub data: StyleMapRecipe,
}

/// Where a run stands (a checkpoint's `state.json`).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainState {
    /// Steps done.
    pub step: u64,
    /// Samples seen.
    pub samples: u64,
    /// Training wall time so far, seconds (over all resumed parts).
    pub wall_s: f64,
    /// Best validation loss so far.
    pub best_val: Option<f32>,
    /// Sums of the loss terms (total, map, mask) since the last metrics line, and their steps:
    /// kept so that a resumed run logs exactly what an uninterrupted one does.
    #[serde(default)]
    pub pending: ([f64; 3], u32),
}

/// What the caller is told after each step.
#[derive(Debug, Clone)]
pub struct StepReport {
    /// Steps done.
    pub step: u64,
    /// Steps in all.
    pub steps: u64,
    /// This step's loss.
    pub loss: f32,
    /// Samples a second over this part of the run.
    pub samples_per_s: f64,
    /// Validation loss, when this step validated.
    pub val: Option<f32>,
}

/// One `metrics.jsonl` line.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct MetricsLine {
    /// Steps done.
    pub step: u64,
    /// Training wall time so far, seconds.
    pub wall_s: f64,
    /// Learning rate of the last step.
    pub lr: f64,
    /// Mean training loss over the steps since the last line.
    pub train_loss: f32,
    /// Its map term, and that term in millimetres (body-UV garments: distance units).
    pub train_map_mm: f32,
    /// Its mask term.
    pub train_mask: f32,
    /// Validation loss (on validation lines).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_loss: Option<f32>,
    /// Validation map term in millimetres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_map_mm: Option<f32>,
    /// Validation mask term.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_mask: Option<f32>,
}

/// Map L1 in the tensor's units to millimetres (the distance channel's scale; skirts use the
/// position scale, 10× larger, so their figure is in the same units times ten).
fn map_mm(x: f32, channels: usize) -> f32 {
    let scale = if channels == 4 {
        deepcloth::garment::map_tensor::POSITION_SCALE_M
    } else {
        DISTANCE_SCALE_M
    };
    x * scale * 1e3
}

/// The rings of the loss region past the mask: the rasterizer's dilation at the resolution.
fn rings(res: usize) -> f32 {
    deepcloth::uv::MapResolution::from_texels(res)
        .map(|r| r.dilation() as f32)
        .unwrap_or(2.0)
}

/// The batch order of epoch `epoch`: the training entries (real ones repeated), shuffled.
fn epoch_order(set: &StyleMapSet, cfg: &ParamNetTrainConfig, epoch: u64) -> Vec<usize> {
    let mut order = Vec::new();
    for i in set.indices(MapSplit::Train) {
        let times = if set.entries[i].real {
            cfg.real_repeat.max(1)
        } else {
            1
        };
        order.extend(std::iter::repeat_n(i, times));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
        cfg.seed ^ (epoch + 1).wrapping_mul(0xA076_1D64_78BD_642F),
    );
    order.shuffle(&mut rng);
    order
}

/// The entries of batch `step`.
fn batch_entries(set: &StyleMapSet, cfg: &ParamNetTrainConfig, step: u64) -> Result<Vec<usize>> {
    let per_epoch = epoch_order(set, cfg, 0).len() / cfg.batch;
    if per_epoch == 0 {
        return Err(NetError::Input(format!(
            "{} training maps for batches of {}",
            set.indices(MapSplit::Train).len(),
            cfg.batch
        )));
    }
    let (epoch, pos) = (step / per_epoch as u64, (step % per_epoch as u64) as usize);
    let order = epoch_order(set, cfg, epoch);
    Ok(order[pos * cfg.batch..(pos + 1) * cfg.batch].to_vec())
}

/// Inputs of entries `idx`: maps and loss regions on `device`.
fn inputs(
    set: &StyleMapSet,
    idx: &[usize],
    encoding: MaskEncoding,
    device: &Device,
) -> Result<(Tensor<4>, Tensor<4>)> {
    let maps: Vec<_> = idx.iter().map(|&i| set.encoded(i, encoding)).collect();
    let refs: Vec<_> = maps.iter().collect();
    let res = set.recipe.res;
    let regions: Vec<Vec<f32>> = idx.iter().map(|&i| set.region(i, rings(res))).collect();
    Ok((stack(&refs, device)?, stack_planes(&regions, res, device)?))
}

/// Mean loss terms (total, map, mask) of `net` over entries `idx`, without gradients.
pub fn evaluate_loss(
    net: &ParamNet,
    set: &StyleMapSet,
    idx: &[usize],
    cfg: &ParamNetTrainConfig,
    device: &Device,
) -> Result<(f32, f32, f32)> {
    let encoding = cfg.mask_encoding()?;
    let (mut sums, mut n) = ([0f64; 3], 0usize);
    for chunk in idx.chunks(64) {
        let (x, region) = inputs(set, chunk, encoding, device)?;
        let (_, out) = net.forward(x.clone());
        let l = paramnet_loss(out, x, region, cfg.mask_weight);
        let w = chunk.len() as f64;
        sums[0] += l.total.into_scalar::<f32>() as f64 * w;
        sums[1] += l.map.into_scalar::<f32>() as f64 * w;
        sums[2] += l.mask.into_scalar::<f32>() as f64 * w;
        n += chunk.len();
    }
    let m = |s: f64| (s / n.max(1) as f64) as f32;
    Ok((m(sums[0]), m(sums[1]), m(sums[2])))
}

/// The latents of entries `idx`.
pub fn latents(
    net: &ParamNet,
    set: &StyleMapSet,
    idx: &[usize],
    encoding: MaskEncoding,
    device: &Device,
) -> Result<Vec<Vec<f32>>> {
    let mut out = Vec::with_capacity(idx.len());
    for chunk in idx.chunks(64) {
        let (x, _) = inputs(set, chunk, encoding, device)?;
        out.extend(rows(net.encode(x))?);
    }
    Ok(out)
}

fn read_run(path: &Path) -> Result<ParamNetRun> {
    let bytes = std::fs::read(path).map_err(|e| deepcloth::Error::io(path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| NetError::run(path, format!("run.json: {e}")))
}

/// Keeps the metrics lines up to `step` (a resumed run rewrites what came after its
/// checkpoint).
fn truncate_metrics(path: &Path, step: u64) -> Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let kept: String = text
        .lines()
        .filter(|l| {
            serde_json::from_str::<MetricsLine>(l)
                .map(|m| m.step <= step)
                .unwrap_or(false)
        })
        .map(|l| format!("{l}\n"))
        .collect();
    deepcloth::io::write_atomic(path, kept.as_bytes())?;
    Ok(())
}

/// The metrics of a run folder.
pub fn read_metrics(run: &Path) -> Result<Vec<MetricsLine>> {
    let path = run.join("metrics.jsonl");
    let text = std::fs::read_to_string(&path).map_err(|e| deepcloth::Error::io(&path, e))?;
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l)
                .map_err(|e| NetError::run(&path, format!("line {}: {e}", i + 1)))
        })
        .collect()
}

/// The files a finished run leaves.
#[derive(Debug, Clone)]
pub struct TrainOutcome {
    /// The final state.
    pub state: TrainState,
    /// Final weights.
    pub model: PathBuf,
    /// The PCA of the training latents.
    pub pca: Pca,
}

/// Trains (or resumes, with `resume`) the run in `dir` on `set`. `device` is the plain device;
/// training runs on its autodiff twin. `stop` is polled between steps: when it turns true the
/// run checkpoints and returns `Ok(None)`.
pub fn train(
    dir: &Path,
    run: &ParamNetRun,
    set: &StyleMapSet,
    device: &Device,
    resume: bool,
    on_step: &mut dyn FnMut(&StepReport),
    stop: &dyn Fn() -> bool,
) -> Result<Option<TrainOutcome>> {
    run.net.validate().map_err(|e| NetError::run(dir, e))?;
    let cfg = &run.train;
    let encoding = cfg.mask_encoding()?;
    if set.recipe != run.data {
        return Err(NetError::run(dir, "the data set is not the run's recipe"));
    }
    let run_path = dir.join("run.json");
    let ad = device.clone().autodiff();
    ad.seed(cfg.seed);
    let mut net = run.net.init(&ad);
    let mut optim: ModuleOptimizer = AdamConfig::new().init();
    let mut state = TrainState::default();
    match (resume, checkpoint::latest(dir)?) {
        (true, Some(ckpt)) => {
            let stored = read_run(&run_path)?;
            if &stored != run {
                return Err(NetError::run(
                    &run_path,
                    format!("the run was started as {stored:?}; resume it with the same arguments"),
                ));
            }
            let (n, o, s) = checkpoint::load(&ckpt, net, optim)?;
            (net, optim, state) = (n, o, s);
            truncate_metrics(&dir.join("metrics.jsonl"), state.step)?;
        }
        (true, None) | (false, None) => {
            if !resume && run_path.exists() {
                return Err(NetError::run(
                    dir,
                    "holds a run already: pass --resume to go on, or choose another folder",
                ));
            }
            std::fs::create_dir_all(dir).map_err(|e| deepcloth::Error::io(dir, e))?;
            let json = serde_json::to_vec_pretty(run)
                .map_err(|e| NetError::run(&run_path, e.to_string()))?;
            deepcloth::io::write_atomic(&run_path, &json)?;
            let _ = std::fs::remove_file(dir.join("metrics.jsonl"));
        }
        (false, Some(_)) => {
            return Err(NetError::run(
                dir,
                "holds a run already: pass --resume to go on, or choose another folder",
            ));
        }
    }
    let val_idx = set.indices(MapSplit::Val);
    let channels = run.net.channels;
    let metrics_path = dir.join("metrics.jsonl");
    let mut metrics = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&metrics_path)
        .map_err(|e| deepcloth::Error::io(&metrics_path, e))?;
    let part_start = Instant::now();
    let wall_before = state.wall_s;
    let mut last_ckpt = Instant::now();
    let mut part_samples = 0u64;
    while state.step < cfg.steps {
        if stop() {
            state.wall_s = wall_before + part_start.elapsed().as_secs_f64();
            checkpoint::save(dir, state.step, &net, &optim, &state)?;
            return Ok(None);
        }
        let idx = batch_entries(set, cfg, state.step)?;
        let (x, region) = inputs(set, &idx, encoding, &ad)?;
        let (_, out) = net.forward(x.clone());
        let loss = paramnet_loss(out, x, region, cfg.mask_weight);
        let total: f32 = loss.total.clone().into_scalar();
        if !total.is_finite() {
            return Err(NetError::run(
                dir,
                format!("the loss is not finite at step {}; lower --lr", state.step),
            ));
        }
        let acc = &mut state.pending;
        acc.0[0] += total as f64;
        acc.0[1] += loss.map.clone().into_scalar::<f32>() as f64;
        acc.0[2] += loss.mask.clone().into_scalar::<f32>() as f64;
        acc.1 += 1;
        let lr = cfg.lr_at(state.step);
        let grads = GradientsParams::from_grads(loss.total.backward(), &net);
        net = optim.step(lr, net, grads);
        state.step += 1;
        state.samples += idx.len() as u64;
        part_samples += idx.len() as u64;
        state.wall_s = wall_before + part_start.elapsed().as_secs_f64();
        let validate = state.step % cfg.val_every == 0 || state.step == cfg.steps;
        let mut val = None;
        if validate || state.step % 20 == 0 {
            let acc = std::mem::take(&mut state.pending);
            let n = acc.1.max(1) as f64;
            let mut line = MetricsLine {
                step: state.step,
                wall_s: state.wall_s,
                lr,
                train_loss: (acc.0[0] / n) as f32,
                train_map_mm: map_mm((acc.0[1] / n) as f32, channels),
                train_mask: (acc.0[2] / n) as f32,
                val_loss: None,
                val_map_mm: None,
                val_mask: None,
            };
            if validate && !val_idx.is_empty() {
                let valid = net.valid();
                let (t, m, k) = evaluate_loss(&valid, set, &val_idx, cfg, device)?;
                line.val_loss = Some(t);
                line.val_map_mm = Some(map_mm(m, channels));
                line.val_mask = Some(k);
                state.best_val = Some(state.best_val.map_or(t, |b| b.min(t)));
                val = Some(t);
            }
            let json = serde_json::to_string(&line)
                .map_err(|e| NetError::run(&metrics_path, e.to_string()))?;
            writeln!(metrics, "{json}").map_err(|e| deepcloth::Error::io(&metrics_path, e))?;
        }
        on_step(&StepReport {
            step: state.step,
            steps: cfg.steps,
            loss: total,
            samples_per_s: part_samples as f64 / part_start.elapsed().as_secs_f64().max(1e-9),
            val,
        });
        if last_ckpt.elapsed().as_secs_f64() >= cfg.checkpoint_minutes * 60.0 {
            metrics
                .flush()
                .map_err(|e| deepcloth::Error::io(&metrics_path, e))?;
            checkpoint::save(dir, state.step, &net, &optim, &state)?;
            last_ckpt = Instant::now();
        }
    }
    metrics
        .flush()
        .map_err(|e| deepcloth::Error::io(&metrics_path, e))?;
    checkpoint::save(dir, state.step, &net, &optim, &state)?;
    let valid = net.valid();
    let model = dir.join("model.bpk");
    valid
        .clone()
        .save_file(&model)
        .map_err(|e| NetError::record(&model, format!("{e:?}")))?;
    let z = latents(&valid, set, &set.indices(MapSplit::Train), encoding, device)?;
    let pca = Pca::fit(&z, cfg.pca_share, device)?;
    let pca_json =
        serde_json::to_vec_pretty(&pca).map_err(|e| NetError::run(dir, e.to_string()))?;
    deepcloth::io::write_atomic(&dir.join("pca.json"), &pca_json)?;
    Ok(Some(TrainOutcome { state, model, pca }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_schedule_warms_up_and_decays() {
        let c = ParamNetTrainConfig {
            steps: 1100,
            warmup: 100,
            ..Default::default()
        };
        assert!((c.lr_at(0) - 1e-5).abs() < 1e-12);
        assert!((c.lr_at(99) - 1e-3).abs() < 1e-12);
        assert!((c.lr_at(100) - 1e-3).abs() < 1e-12);
        assert!((c.lr_at(600) - 0.5 * (1e-3 + 1e-5)).abs() < 1e-9);
        assert!((c.lr_at(1100) - 1e-5).abs() < 1e-12);
    }
}
