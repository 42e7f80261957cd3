//! Training ParamNet on a style-map set: Adam with a cosine learning rate, batches drawn in a
//! seeded order that a resume reproduces exactly (epoch `e` is shuffled by `seed` and `e`),
//! validation at a fixed interval, `metrics.jsonl` (one JSON object a line), and checkpoints
//! at least every `checkpoint_minutes` and at the end. When the last step is done, the final
//! weights, the PCA of the training latents and the run's figures are written.
//!
//! A run folder: `run.json` (configs and data recipe), `metrics.jsonl`, `checkpoints/`, and at
//! the end `model.bpk` and `pca.json`.

use crate::batch::{rows, stack, stack_planes};
use crate::error::{NetError, Result};
use crate::paramnet::{ParamNet, ParamNetConfig, mask_band_loss, paramnet_loss};
use crate::pca::Pca;
use crate::train_loop::load_weights;
use crate::train_loop::{CosineSchedule, RunPacing, TrainTask, open_run, run_steps};
pub use crate::train_loop::{StepReport, TrainState};
use burn::prelude::*;
use deepcloth::dataset::Split;
use deepcloth::dataset::style_maps::{StyleMapRecipe, StyleMapSet};
use deepcloth::garment::DISTANCE_SCALE_M;
use deepcloth::uv::MaskEncoding;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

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
    /// A second mask term on the band around the boundary, where the mask's sign is decided
    /// (none: the paper's loss alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mask_band: Option<MaskBand>,
}

/// The boundary-band mask term: L1 of T clamped to ±`tau` texels, over `tau`, times `weight`.
/// Under the bi-distance encoding a one-texel error at the boundary costs 1/res in the paper's
/// term, the same as one far inside; the band term weighs it res/tau times more, so the decoder
/// spends its capacity where the mask's sign, and so the topology, is decided.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MaskBand {
    /// Weight against the map term.
    pub weight: f32,
    /// Half-width of the band, texels.
    pub tau: f32,
}

/// A decoder fine-tune: the encoder of a finished model is kept, frozen, so every latent, the
/// PCA and the InferNets trained on those latents stay valid; only the decoder learns.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DecoderFinetune {
    /// The finished ParamNet model folder (`run.json`, `model.bpk`, `pca.json`).
    pub model: PathBuf,
    /// sha256 of its `model.bpk`: a resume against another encoder is refused.
    pub model_sha256: String,
    /// sha256 of the `model.bpk` that trained the encoder, where `model` is itself a decoder
    /// fine-tune (left out of `run.json` otherwise: then it is `model_sha256`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub encoder_sha256: Option<String>,
}

impl DecoderFinetune {
    /// sha256 of the `model.bpk` that trained the encoder this fine-tune keeps.
    pub fn encoder_origin(&self) -> &str {
        self.encoder_sha256.as_deref().unwrap_or(&self.model_sha256)
    }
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
            mask_band: None,
        }
    }
}

impl ParamNetTrainConfig {
    /// The mask encoding.
    pub fn mask_encoding(&self) -> Result<MaskEncoding> {
        Ok(MaskEncoding::parse(&self.encoding, self.tau)?)
    }
}

impl RunPacing for ParamNetTrainConfig {
    fn schedule(&self) -> CosineSchedule {
        CosineSchedule {
            steps: self.steps,
            lr: self.lr,
            lr_min: self.lr_min,
            warmup: self.warmup,
        }
    }

    fn val_every(&self) -> u64 {
        self.val_every
    }

    fn checkpoint_minutes(&self) -> f64 {
        self.checkpoint_minutes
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
    /// A decoder fine-tune of a finished model (none: a run from scratch).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decoder_of: Option<DecoderFinetune>,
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
        deepcloth::garment::POSITION_SCALE_M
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
    for i in set.indices(Split::Train) {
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
            set.indices(Split::Train).len(),
            cfg.batch
        )));
    }
    let (epoch, pos) = (step / per_epoch as u64, (step % per_epoch as u64) as usize);
    let order = epoch_order(set, cfg, epoch);
    Ok(order[pos * cfg.batch..(pos + 1) * cfg.batch].to_vec())
}

/// A map's loss region at `res`: its mask and the rasterizer's dilation rings past it.
pub(crate) fn loss_region(m: &deepcloth::garment::MapTensor, res: usize) -> Vec<f32> {
    m.loss_region(rings(res))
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

/// The run's loss of decoded maps `out` against `target`: the paper's terms, plus the band term
/// in the total when the run has one.
fn run_loss(
    cfg: &ParamNetTrainConfig,
    out: Tensor<4>,
    target: Tensor<4>,
    region: Tensor<4>,
) -> crate::paramnet::ParamNetLoss {
    let [_, c, res, _] = target.dims();
    let band = cfg.mask_band.map(|b| {
        mask_band_loss(
            out.clone().narrow(1, c - 1, 1),
            target.clone().narrow(1, c - 1, 1),
            b.tau / res as f32,
        ) * b.weight
    });
    let mut loss = paramnet_loss(out, target, region, cfg.mask_weight);
    if let Some(band) = band {
        loss.total = loss.total + band;
    }
    loss
}

/// The run's loss of each sample alone (what [`run_loss`]'s total is for a batch of one), for
/// the latent fit, which moves each garment's latent on its own.
///
/// # Shapes
/// - out, target: `[batch, channels, res, res]`; region: `[batch, 1, res, res]`; output: `[batch]`
pub(crate) fn per_sample_loss(
    cfg: &ParamNetTrainConfig,
    out: Tensor<4>,
    target: &Tensor<4>,
    region: &Tensor<4>,
) -> Tensor<1> {
    let [batch, c, res, _] = target.dims();
    let per = |t: Tensor<4>| t.flatten::<2>(1, 3).sum_dim(1).reshape([batch]);
    let texels = (res * res) as f32;
    let band = cfg.mask_band.map(|b| {
        let half = b.tau / res as f32;
        let clamp = |t: Tensor<4>| t.narrow(1, c - 1, 1).clamp(-half, half);
        per((clamp(out.clone()) - clamp(target.clone())).abs()) * (b.weight / (half * texels))
    });
    let diff = (out - target.clone()).abs();
    let covered = (per(region.clone()) * (c - 1) as f32).clamp_min(1.0);
    let map = per(diff.clone().narrow(1, 0, c - 1) * region.clone()) / covered;
    let total = map + per(diff.narrow(1, c - 1, 1)) * (cfg.mask_weight / texels);
    match band {
        Some(band) => total + band,
        None => total,
    }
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
        let l = run_loss(cfg, out, x, region);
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

/// The frozen encoder's latent of every training entry (a decoder fine-tune's inputs), after
/// checking that the source model is the one the run names, with the same network and data.
fn frozen_latents(
    dir: &Path,
    run: &ParamNetRun,
    f: &DecoderFinetune,
    set: &StyleMapSet,
    device: &Device,
) -> Result<HashMap<usize, Vec<f32>>> {
    let weights = f.model.join("model.bpk");
    if crate::warm_start::file_sha256(&weights)? != f.model_sha256 {
        return Err(NetError::run(
            dir,
            format!(
                "{} is not the model this fine-tune started from",
                weights.display()
            ),
        ));
    }
    let (source, _): (ParamNetRun, _) =
        crate::train_loop::load_run(&f.model, "a decoder fine-tune needs a finished model")?;
    if source.net != run.net
        || source.data != run.data
        || source.train.encoding != run.train.encoding
    {
        return Err(NetError::run(
            dir,
            format!(
                "{}: another network, data set or encoding",
                f.model.display()
            ),
        ));
    }
    let encoder = load_weights(run.net.init(device), &weights)?;
    let idx = set.indices(Split::Train);
    let z = latents(&encoder, set, &idx, run.train.mask_encoding()?, device)?;
    Ok(idx.into_iter().zip(z).collect())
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

/// ParamNet's [`TrainTask`]: batches of style maps, the paper's loss.
struct ParamNetTask<'a> {
    run: &'a ParamNetRun,
    set: &'a StyleMapSet,
    encoding: MaskEncoding,
    val_idx: Vec<usize>,
    device: Device,
    /// A decoder fine-tune's latents of every training entry, from the frozen encoder in
    /// inference mode (what the decoder will be given at run time).
    frozen_latents: Option<HashMap<usize, Vec<f32>>>,
}

impl TrainTask for ParamNetTask<'_> {
    type Net = ParamNet;

    fn pacing(&self) -> &dyn RunPacing {
        &self.run.train
    }

    fn batch_loss(
        &mut self,
        net: &ParamNet,
        step: u64,
        device: &Device,
    ) -> Result<(Tensor<1>, Vec<f64>, usize)> {
        let cfg = &self.run.train;
        let idx = batch_entries(self.set, cfg, step)?;
        let (x, region) = inputs(self.set, &idx, self.encoding, device)?;
        let out = match &self.frozen_latents {
            Some(z) => {
                let rows: Vec<Vec<f32>> = idx.iter().map(|i| z[i].clone()).collect();
                net.decode(crate::batch::matrix(&rows, device)?)
            }
            None => net.forward(x.clone()).1,
        };
        let loss = run_loss(cfg, out, x, region);
        let terms = vec![
            loss.total.clone().into_scalar::<f32>() as f64,
            loss.map.into_scalar::<f32>() as f64,
            loss.mask.into_scalar::<f32>() as f64,
        ];
        Ok((loss.total, terms, idx.len()))
    }

    fn validate(&mut self, net: &ParamNet) -> Result<Option<Vec<f64>>> {
        if self.val_idx.is_empty() {
            return Ok(None);
        }
        let (t, m, k) = evaluate_loss(net, self.set, &self.val_idx, &self.run.train, &self.device)?;
        Ok(Some(vec![t as f64, m as f64, k as f64]))
    }

    fn metrics_line(
        &self,
        step: u64,
        wall_s: f64,
        lr: f64,
        train: &[f64],
        val: Option<&[f64]>,
    ) -> Result<String> {
        let channels = self.run.net.channels;
        let line = MetricsLine {
            step,
            wall_s,
            lr,
            train_loss: train[0] as f32,
            train_map_mm: map_mm(train[1] as f32, channels),
            train_mask: train[2] as f32,
            val_loss: val.map(|v| v[0] as f32),
            val_map_mm: val.map(|v| map_mm(v[1] as f32, channels)),
            val_mask: val.map(|v| v[2] as f32),
        };
        serde_json::to_string(&line).map_err(|e| NetError::Input(e.to_string()))
    }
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
    let encoding = run.train.mask_encoding()?;
    if set.recipe != run.data {
        return Err(NetError::run(dir, "the data set is not the run's recipe"));
    }
    if run.train.mask_band.is_some() && encoding != MaskEncoding::BiDistance {
        return Err(NetError::run(
            dir,
            "the mask band term is for the bi-distance encoding",
        ));
    }
    let ad = device.clone().autodiff();
    ad.seed(run.train.seed);
    let (init, frozen_latents) = match &run.decoder_of {
        None => (run.net.init(&ad), None),
        Some(f) => {
            let z = frozen_latents(dir, run, f, set, device)?;
            let init = load_weights(run.net.init(&ad), &f.model.join("model.bpk"))?;
            (init, Some(z))
        }
    };
    let (net, optim, state) = open_run(dir, run, init, resume, 0.0)?;
    let mut task = ParamNetTask {
        run,
        set,
        encoding,
        val_idx: set.indices(Split::Val),
        device: device.clone(),
        frozen_latents,
    };
    let Some((valid, state)) = run_steps(dir, &mut task, net, optim, state, &ad, on_step, stop)?
    else {
        return Ok(None);
    };
    let model = crate::train_loop::save_model(valid.clone(), dir)?;
    let pca = match &run.decoder_of {
        // The latents are the frozen encoder's: its PCA, unchanged, keeps every style
        // parameter (and each InferNet trained on them) meaning what it meant.
        Some(f) => crate::style_model::read_json(&f.model.join("pca.json"))?,
        None => {
            let z = latents(&valid, set, &set.indices(Split::Train), encoding, device)?;
            Pca::fit(&z, run.train.pca_share, device)?
        }
    };
    let pca_json =
        serde_json::to_vec_pretty(&pca).map_err(|e| NetError::run(dir, e.to_string()))?;
    deepcloth::io::write_atomic(&dir.join("pca.json"), &pca_json)?;
    Ok(Some(TrainOutcome { state, model, pca }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random-looking but fixed values in [-1, 1).
    fn values(n: usize, seed: u32) -> Vec<f32> {
        (0..n as u32)
            .map(|i| ((i.wrapping_mul(2_654_435_761) ^ seed) % 2000) as f32 / 1000.0 - 1.0)
            .collect()
    }

    #[test]
    fn each_samples_loss_is_the_runs_loss_of_it_alone() {
        let device = Device::flex();
        let (c, r) = (2, 8);
        let tensor = |v: Vec<f32>, n: usize, ch: usize| {
            Tensor::<4>::from_data(TensorData::new(v, [n, ch, r, r]), &device)
        };
        let out = values(2 * c * r * r, 7);
        let target = values(2 * c * r * r, 11);
        let region: Vec<f32> = (0..2 * r * r).map(|i| (i % 3 != 0) as u8 as f32).collect();
        for band in [
            None,
            Some(MaskBand {
                weight: 4.0,
                tau: 2.0,
            }),
        ] {
            let cfg = ParamNetTrainConfig {
                mask_weight: 0.5,
                mask_band: band,
                ..Default::default()
            };
            let both = per_sample_loss(
                &cfg,
                tensor(out.clone(), 2, c),
                &tensor(target.clone(), 2, c),
                &tensor(region.clone(), 2, 1),
            )
            .into_data()
            .try_into_vec::<f32>()
            .unwrap();
            for (k, &b) in both.iter().enumerate() {
                let one = |v: &Vec<f32>, ch: usize| {
                    let n = ch * r * r;
                    tensor(v[k * n..(k + 1) * n].to_vec(), 1, ch)
                };
                let alone = run_loss(&cfg, one(&out, c), one(&target, c), one(&region, 1))
                    .total
                    .into_scalar::<f32>();
                assert!((b - alone).abs() < 1e-5, "sample {k}: {b} against {alone}");
            }
        }
    }
}
