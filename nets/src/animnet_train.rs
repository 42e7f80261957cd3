//! Training AnimNet on a generated dataset: batches of (sequence, frame) entries drawn in a
//! seeded order a resume reproduces (epoch `e` shuffled by `seed` and `e`), each sample
//! rendered from the stored frame as it is read (in parallel over the batch), the paper's L1
//! inside the mask, and a fixed validation subset rendered once, measured beside the skinned
//! baseline of the same samples. The loop itself is [`train_loop`](crate::train_loop)'s.
//!
//! A run folder: `run.json`, `metrics.jsonl`, `checkpoints/`, and at the end `model.bpk`.

use crate::animnet::{AnimNet, AnimNetConfig, SHIFT_CHANNELS, animnet_loss};
use crate::batch::stack_channels;
use crate::error::{NetError, Result};
use crate::train_loop::{
    CosineSchedule, RunPacing, StepReport, TrainState, TrainTask, load_weights, open_run, run_steps,
};
use crate::warm_start::WarmStart;
use burn::prelude::*;
use deepcloth::dataset::{AnimDataset, AnimInput, AnimSample, SHIFT_SCALE_M, masked_residual};
use deepcloth::dataset::{Sequence, Split};
use deepcloth::garment::GarmentKind;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How AnimNet is trained.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AnimNetTrainConfig {
    /// Optimiser steps in all.
    pub steps: u64,
    /// Samples a step: frames, or sequences when batches are by sequence
    /// ([`Self::by_sequence`]: a whole sequence, or a part of each, a step).
    pub batch: usize,
    /// Peak learning rate (Adam), reached after `warmup` steps.
    pub lr: f64,
    /// Learning rate at the last step (cosine decay).
    pub lr_min: f64,
    /// Linear warm-up steps.
    pub warmup: u64,
    /// Seed of the initialisation, the batch order and the validation subset.
    pub seed: u64,
    /// Steps between validations.
    pub val_every: u64,
    /// Validation samples (a seeded subset of the validation split's frames).
    pub val_samples: usize,
    /// Minutes between checkpoints (at most).
    pub checkpoint_minutes: f64,
    /// Decoupled weight decay (AdamW): each step multiplies the weights by 1 − lr · this; 0
    /// for plain Adam (runs made before it was a setting load as 0).
    #[serde(default)]
    pub weight_decay: f64,
    /// Weight the loss by the garment's vertices (each texel by the bilinear weights with which
    /// vertices read it) instead of by texels, as the per-vertex error counts; runs made before
    /// it was a setting load as off.
    #[serde(default)]
    pub vertex_weights: bool,
    /// Frames of each part of a sequence a step trains on: `batch` sequences are played part
    /// by part over consecutive steps, a recurrent network's each part from the state the
    /// one before left (without its gradient: truncated backpropagation through time); 0 (and
    /// runs made before it was a setting) for loose frames, or a recurrent network's whole
    /// sequences a step.
    #[serde(default)]
    pub chunk_frames: usize,
}

impl AnimNetTrainConfig {
    /// Whether batches are whole sequences or parts of them (a recurrent network, or parts
    /// asked for: a feed-forward network on the same batches is the recurrent one's control),
    /// rather than loose frames.
    pub fn by_sequence(&self, net: &AnimNetConfig) -> bool {
        net.recurrent > 0 || self.chunk_frames > 0
    }
}

impl RunPacing for AnimNetTrainConfig {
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

impl Default for AnimNetTrainConfig {
    fn default() -> Self {
        AnimNetTrainConfig {
            steps: 4000,
            batch: 16,
            lr: 1e-3,
            lr_min: 1e-5,
            warmup: 100,
            seed: 1,
            val_every: 250,
            val_samples: 256,
            checkpoint_minutes: 5.0,
            weight_decay: 0.0,
            vertex_weights: false,
            chunk_frames: 0,
        }
    }
}

/// The data a run trains on.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AnimDataRecipe {
    /// The dataset folders (parts generated with different seeds train together). Runs
    /// written before there could be several name one, as `dir`.
    #[serde(alias = "dir", deserialize_with = "one_or_many")]
    pub dirs: Vec<PathBuf>,
    /// sha256 of each one's `manifest.json`: a resume on other data is refused.
    #[serde(alias = "manifest_sha256", deserialize_with = "one_or_many")]
    pub manifest_sha256s: Vec<String>,
    /// Garment kind (`upper`, `lower`, `jumpsuit`, `skirt`), or `all` body-UV kinds.
    pub kind: String,
    /// Mask encoding of the rest maps and its saturation.
    pub encoding: String,
    /// Saturation of the bounded encodings, texels.
    pub tau: f32,
}

impl AnimDataRecipe {
    /// The kind it selects (`None`: all body-UV kinds, `all`).
    pub fn garment_kind(&self) -> Result<Option<GarmentKind>> {
        match self.kind.as_str() {
            "all" => Ok(None),
            k => Ok(Some(GarmentKind::parse(k)?)),
        }
    }

    /// Rest-map channels of its garments: 4 for skirts (on the cylinder), else 2.
    pub fn garment_channels(&self) -> Result<usize> {
        Ok(self
            .garment_kind()?
            .map_or(2, GarmentKind::rest_map_channels))
    }
}

/// A value or a list of them, as a list.
fn one_or_many<'de, D, T>(d: D) -> std::result::Result<Vec<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: serde::Deserialize<'de>,
{
    #[derive(serde::Deserialize)]
    #[serde(untagged)]
    enum OneOrMany<T> {
        One(T),
        Many(Vec<T>),
    }
    Ok(
        match <OneOrMany<T> as serde::Deserialize>::deserialize(d)? {
            OneOrMany::One(x) => vec![x],
            OneOrMany::Many(v) => v,
        },
    )
}

/// Everything that defines a run (`run.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AnimNetRun {
    /// The network.
    pub net: AnimNetConfig,
    /// The training.
    pub train: AnimNetTrainConfig,
    /// The data.
    pub data: AnimDataRecipe,
    /// The trained AnimNet whose weights the run starts from (`None`: fresh weights).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init_from: Option<WarmStart>,
}

/// `net` with the weights of `warm`, refused unless it is the file the run began from and the
/// same network on maps of the same encoding. Its kinds may differ: a model of every body-UV
/// kind may start one of a single kind.
fn warm_start(warm: &WarmStart, run: &AnimNetRun, net: AnimNet) -> Result<AnimNet> {
    let (from, path): (AnimNetRun, _) =
        warm.open("give --init-from a finished `deepcloth train animnet` run folder")?;
    if from.net != run.net {
        return Err(NetError::run(
            &warm.model,
            format!(
                "another network ({:?}) than the run's ({:?}): give the run the same network \
                 flags",
                from.net, run.net
            ),
        ));
    }
    if (from.data.encoding.as_str(), from.data.tau) != (run.data.encoding.as_str(), run.data.tau) {
        return Err(NetError::run(
            &warm.model,
            format!(
                "trained on {} rest maps (tau {}), the run reads {} (tau {})",
                from.data.encoding, from.data.tau, run.data.encoding, run.data.tau
            ),
        ));
    }
    load_weights(net, &path)
}

/// One `metrics.jsonl` line.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct AnimMetricsLine {
    /// Steps done.
    pub step: u64,
    /// Training wall time so far, seconds.
    pub wall_s: f64,
    /// Learning rate of the last step.
    pub lr: f64,
    /// Mean training loss since the last line (shift-map units).
    pub train_loss: f32,
    /// The same, millimetres (mean per channel).
    pub train_mm: f32,
    /// Validation loss.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_loss: Option<f32>,
    /// Validation loss, millimetres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_mm: Option<f32>,
    /// The skinned baseline's loss on the same validation samples, millimetres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_skinned_mm: Option<f32>,
}

impl AnimMetricsLine {
    /// The line of a shift-map run (AnimNet's or the PointNet baseline's, same units): training
    /// terms `train` (the loss first), validation terms `val` (the loss, then the skinned
    /// baseline's), as JSON.
    pub fn json(
        step: u64,
        wall_s: f64,
        lr: f64,
        train: &[f64],
        val: Option<&[f64]>,
    ) -> Result<String> {
        let mm = |x: f64| (x * SHIFT_SCALE_M as f64 * 1e3) as f32;
        let line = AnimMetricsLine {
            step,
            wall_s,
            lr,
            train_loss: train[0] as f32,
            train_mm: mm(train[0]),
            val_loss: val.map(|v| v[0] as f32),
            val_mm: val.map(|v| mm(v[0])),
            val_skinned_mm: val.map(|v| mm(v[1])),
        };
        serde_json::to_string(&line).map_err(|e| NetError::Input(e.to_string()))
    }
}

/// A batch of samples as tensors: (rest maps, body inputs, skinned shifts, targets, loss
/// weights).
pub type AnimBatch = (Tensor<4>, Tensor<4>, Tensor<4>, Tensor<4>, Tensor<4>);

/// Stacks samples into a batch on `device`.
pub fn stack_samples(samples: &[AnimSample], res: usize, device: &Device) -> Result<AnimBatch> {
    let inputs: Vec<AnimInput<'_>> = samples.iter().map(AnimSample::input).collect();
    let (rest, body, skinned) = stack_inputs(&inputs, res, device)?;
    let target: Vec<&[f32]> = samples.iter().map(|s| s.target.as_slice()).collect();
    let weights: Vec<&[f32]> = samples.iter().map(|s| s.loss_weights.as_slice()).collect();
    Ok((
        rest,
        body,
        skinned,
        stack_channels(&target, 3, res, device)?,
        stack_channels(&weights, 1, res, device)?,
    ))
}

/// Stacks the network's inputs (rest maps, body inputs, skinned shifts), which is all the
/// runtime has (no target). Channel counts are read from the first input's sizes.
pub fn stack_inputs<'a>(
    inputs: &[AnimInput<'a>],
    res: usize,
    device: &Device,
) -> Result<(Tensor<4>, Tensor<4>, Tensor<4>)> {
    let pick = |f: fn(AnimInput<'a>) -> &'a [f32]| {
        let images: Vec<&[f32]> = inputs.iter().map(|i| f(*i)).collect();
        let channels = images.first().map_or(1, |i| (i.len() / (res * res)).max(1));
        stack_channels(&images, channels, res, device)
    };
    Ok((pick(|s| s.rest)?, pick(|s| s.body)?, pick(|s| s.skinned)?))
}

/// A training frame: (dataset, sequence, frame).
pub type Entry = (usize, usize, usize);

/// Training and validation entries of one or more datasets, and the sequences read so far.
pub struct AnimEntries<'d, 'm> {
    /// The datasets.
    pub data: &'d mut [AnimDataset<'m>],
    /// Every training frame.
    pub train: Vec<Entry>,
    /// The validation subset.
    pub val: Vec<Entry>,
    cache: HashMap<(usize, usize), Arc<Sequence>>,
}

impl<'d, 'm> AnimEntries<'d, 'm> {
    /// The entries of `kind` in `data`, with `val_samples` seeded validation frames drawn
    /// over all of them.
    pub fn new(
        data: &'d mut [AnimDataset<'m>],
        kind: Option<GarmentKind>,
        val_samples: usize,
        seed: u64,
    ) -> Result<Self> {
        Self::with_unit(data, kind, val_samples, seed, false)
    }

    /// The same, or with `sequences` for batches by sequence: one training entry a sequence
    /// (its frame 0; [`sequence_part`] gives the rest), and a validation subset of whole
    /// sequences, about `val_samples` frames. Every dataset must then have sequences of one
    /// length.
    pub fn with_unit(
        data: &'d mut [AnimDataset<'m>],
        kind: Option<GarmentKind>,
        val_samples: usize,
        seed: u64,
        sequences: bool,
    ) -> Result<Self> {
        let lengths: Vec<usize> = data.iter().map(|d| d.frames()).collect();
        if sequences && lengths.windows(2).any(|w| w[0] != w[1]) {
            let dirs: Vec<String> = data.iter().map(|d| d.dir.display().to_string()).collect();
            return Err(NetError::Input(format!(
                "{}: sequences of {lengths:?} frames; batches by sequence need datasets of one \
                 sequence length",
                dirs.join(", ")
            )));
        }
        let frames = lengths.first().copied().unwrap_or(1).max(1);
        let unit = if sequences { frames } else { 1 };
        // Frames, or each sequence's frame 0 when whole sequences are the unit.
        let expand = |split: Split| -> Vec<Entry> {
            data.iter()
                .enumerate()
                .flat_map(|(d, set)| {
                    let frames = if sequences { 1 } else { set.frames() };
                    set.sequences(Some(split), kind)
                        .into_iter()
                        .flat_map(move |s| (0..frames).map(move |f| (d, s, f)))
                })
                .collect()
        };
        let train = expand(Split::Train);
        let mut val = expand(Split::Val);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x7A1D_5EED);
        val.shuffle(&mut rng);
        val.truncate(val_samples.div_ceil(unit));
        val.sort_unstable();
        if sequences {
            val = sequence_frames(&val, frames);
        }
        if train.is_empty() {
            let dirs: Vec<String> = data.iter().map(|d| d.dir.display().to_string()).collect();
            return Err(NetError::Input(format!(
                "{}: no training sequence of kind {kind:?}",
                dirs.join(", ")
            )));
        }
        Ok(AnimEntries {
            data,
            train,
            val,
            cache: HashMap::new(),
        })
    }

    /// The samples of `entries`, rendered in parallel.
    pub fn samples(&mut self, entries: &[Entry]) -> Result<Vec<AnimSample>> {
        self.frames(entries, |d, q, f, _| d.sample(q, f))
    }

    /// What `make` renders of each of `entries` (its dataset, sequence, frame and place in
    /// `entries`), in parallel, the sequences read (and their garments prepared) first.
    pub fn frames<T: Send>(
        &mut self,
        entries: &[Entry],
        make: impl Fn(&AnimDataset<'m>, &Sequence, usize, usize) -> deepcloth::Result<T> + Sync,
    ) -> Result<Vec<T>> {
        // Sequences are a few hundred kB each; keep a bounded number read.
        if self.cache.len() > 512 {
            self.cache.clear();
        }
        let mut seqs = Vec::with_capacity(entries.len());
        for &(d, s, _) in entries {
            let seq = match self.cache.get(&(d, s)) {
                Some(q) => q.clone(),
                None => {
                    let q = Arc::new(self.data[d].read(s)?);
                    self.cache.insert((d, s), q.clone());
                    q
                }
            };
            self.data[d].garment(seq.garment, &seq.shape)?;
            seqs.push(seq);
        }
        use rayon::prelude::*;
        let data = &*self.data;
        seqs.par_iter()
            .zip(entries)
            .enumerate()
            .map(|(i, (q, &(d, _, f)))| make(&data[d], q, f, i).map_err(NetError::from))
            .collect()
    }
}

/// Every frame of the sequences whose frame-0 entries are `starts`, sequence by sequence, in
/// order: the sequence-major batch [`AnimNet::forward_sequences`] reads.
pub fn sequence_frames(starts: &[Entry], frames: usize) -> Vec<Entry> {
    sequence_part(starts, 0, frames)
}

/// Frames `from..from + len` of each of the sequences whose frame-0 entries are `starts`,
/// sequence-major.
pub fn sequence_part(starts: &[Entry], from: usize, len: usize) -> Vec<Entry> {
    starts
        .iter()
        .flat_map(|&(d, s, _)| (from..from + len).map(move |f| (d, s, f)))
        .collect()
}

/// The seed of batch `step`'s random draws (point subsets, scan views): distinct per step so
/// a resumed run draws what an uninterrupted one would.
pub(crate) fn step_seed(cfg: &AnimNetTrainConfig, step: u64) -> u64 {
    cfg.seed ^ step.wrapping_mul(0xD1B5_4A32_D192_ED03)
}

/// The entries of batch `step`: epoch `step / per_epoch` shuffled by the seed.
pub(crate) fn batch_entries<T: Copy>(train: &[T], cfg: &AnimNetTrainConfig, step: u64) -> Vec<T> {
    let per_epoch = (train.len() / cfg.batch).max(1) as u64;
    let (epoch, pos) = (step / per_epoch, (step % per_epoch) as usize);
    let mut order: Vec<usize> = (0..train.len()).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
        cfg.seed ^ (epoch + 1).wrapping_mul(0xA076_1D64_78BD_642F),
    );
    order.shuffle(&mut rng);
    order
        .iter()
        .cycle()
        .skip(pos * cfg.batch)
        .take(cfg.batch)
        .map(|&i| train[i])
        .collect()
}

/// Mean loss of `net` and of the skinned baseline over `samples`, without gradients. A
/// recurrent network reads them as whole sequences of `steps` frames, sequence-major.
pub fn evaluate(
    net: &AnimNet,
    samples: &[AnimSample],
    steps: usize,
    res: usize,
    device: &Device,
) -> Result<(f32, f32)> {
    let (mut net_sum, mut skin_sum, mut n) = (0f64, 0f64, 0usize);
    let (chunk_len, steps) = if net.is_recurrent() {
        (steps.max(1), steps.max(1))
    } else {
        (32, 1)
    };
    for chunk in samples.chunks(chunk_len) {
        let (rest, body, skinned, target, region) = stack_samples(chunk, res, device)?;
        let out = net.forward_sequences(rest, body, skinned.clone(), steps);
        let w = chunk.len() as f64;
        net_sum +=
            animnet_loss(out, target.clone(), region.clone()).into_scalar::<f32>() as f64 * w;
        skin_sum += animnet_loss(skinned, target, region).into_scalar::<f32>() as f64 * w;
        n += chunk.len();
    }
    let m = |s: f64| (s / n.max(1) as f64) as f32;
    Ok((m(net_sum), m(skin_sum)))
}

struct AnimNetTask<'a, 'd, 'm> {
    run: &'a AnimNetRun,
    entries: AnimEntries<'d, 'm>,
    val: Vec<AnimSample>,
    /// Frames a sequence: the steps of a batch by sequence.
    frames: usize,
    /// The recurrent state the last step's part left (on the training device, without its
    /// gradient), with that step: the next part of the same sequences starts from it.
    carry: Option<(u64, Tensor<4>)>,
    device: Device,
}

impl AnimNetTask<'_, '_, '_> {
    /// Frames of each sequence a step by sequence trains on: a part, or the whole.
    fn part_frames(&self) -> usize {
        match self.run.train.chunk_frames {
            0 => self.frames,
            c => c.min(self.frames),
        }
    }

    /// Steps that play one group of sequences part by part (1 for whole sequences).
    fn parts(&self) -> u64 {
        (self.frames / self.part_frames()).max(1) as u64
    }

    /// The entries of step `step` by sequence, their frames a sequence, and the state a
    /// recurrent network starts from: the state the part before left, carried from the last
    /// step (a run stops and checkpoints only between groups, so a resume never needs it).
    fn sequence_batch(&mut self, step: u64) -> Result<(Vec<Entry>, usize, Option<Tensor<4>>)> {
        let len = self.part_frames();
        let parts = self.parts();
        let starts = batch_entries(&self.entries.train, &self.run.train, step / parts);
        let from = (step % parts) as usize * len;
        let carried = self.carry.take();
        let state = match carried {
            _ if from == 0 || self.run.net.recurrent == 0 => None,
            Some((s, state)) if s + 1 == step => Some(state),
            _ => {
                return Err(NetError::Input(format!(
                    "AnimNet step {step} continues sequences whose recurrent state was not kept"
                )));
            }
        };
        Ok((sequence_part(&starts, from, len), len, state))
    }

    /// An autoregressive network's inputs as it meets them at run time: each sample's residual
    /// of the frame before is replaced by the network's own prediction of that frame (itself
    /// from the simulation's residual two frames before), without gradients: the "pushforward"
    /// of Brandstetter et al. (2022), so the network learns to correct its own drift rather
    /// than trust a perfect history. A sequence's first frame keeps its zeros.
    fn push_forward(
        &mut self,
        net: &AnimNet,
        idx: &[Entry],
        samples: &mut [AnimSample],
    ) -> Result<()> {
        let before: Vec<(usize, Entry)> = idx
            .iter()
            .enumerate()
            .filter_map(|(i, &(d, s, f))| f.checked_sub(1).map(|b| (i, (d, s, b))))
            .collect();
        if before.is_empty() {
            return Ok(());
        }
        let entries: Vec<Entry> = before.iter().map(|&(_, e)| e).collect();
        let earlier = self.entries.samples(&entries)?;
        let res = self.run.net.res;
        let (rest, body, skinned) = stack_inputs(
            &earlier.iter().map(AnimSample::input).collect::<Vec<_>>(),
            res,
            &self.device,
        )?;
        let pred: Vec<f32> = net
            .forward(rest, body, skinned)
            .into_data()
            .try_into_vec()
            .map_err(|e| NetError::Input(format!("{e:?}")))?;
        let n = SHIFT_CHANNELS * res * res;
        for ((&(i, _), e), p) in before.iter().zip(&earlier).zip(pred.chunks(n)) {
            let residual = masked_residual(p, &e.skinned, &e.region);
            let body = &mut samples[i].body;
            let at = body.len() - n;
            body[at..].copy_from_slice(&residual);
        }
        Ok(())
    }
}

impl TrainTask for AnimNetTask<'_, '_, '_> {
    type Net = AnimNet;

    fn pacing(&self) -> &dyn RunPacing {
        &self.run.train
    }

    fn batch_loss(
        &mut self,
        net: &AnimNet,
        step: u64,
        device: &Device,
    ) -> Result<(Tensor<1>, Vec<f64>, usize)> {
        let (idx, steps, state) = if self.run.train.by_sequence(&self.run.net) {
            self.sequence_batch(step)?
        } else {
            (
                batch_entries(&self.entries.train, &self.run.train, step),
                1,
                None,
            )
        };
        let samples = if self.run.net.previous {
            // The previous frame's part is the network's own, put in by the pushforward.
            let mut samples = self
                .entries
                .frames(&idx, |d, q, f, _| d.sample_without_previous(q, f))?;
            self.push_forward(&net.valid(), &idx, &mut samples)?;
            samples
        } else {
            self.entries.samples(&idx)?
        };
        let (rest, body, skinned, target, region) =
            stack_samples(&samples, self.run.net.res, device)?;
        let (pred, last) = net.forward_sequences_from(rest, body, skinned, steps, state);
        if steps < self.frames {
            self.carry = last.map(|s| (step, s.detach()));
        }
        let loss = animnet_loss(pred, target, region);
        let total = loss.clone().into_scalar::<f32>() as f64;
        Ok((loss, vec![total], idx.len()))
    }

    fn may_stop_before(&self, step: u64) -> bool {
        // A part's state lives in memory only: stop between groups of sequences.
        !self.run.train.by_sequence(&self.run.net) || step.is_multiple_of(self.parts())
    }

    fn validate(&mut self, net: &AnimNet) -> Result<Option<Vec<f64>>> {
        if self.val.is_empty() {
            return Ok(None);
        }
        let (l, skinned) = evaluate(net, &self.val, self.frames, self.run.net.res, &self.device)?;
        Ok(Some(vec![l as f64, skinned as f64]))
    }

    fn metrics_line(
        &self,
        step: u64,
        wall_s: f64,
        lr: f64,
        train: &[f64],
        val: Option<&[f64]>,
    ) -> Result<String> {
        AnimMetricsLine::json(step, wall_s, lr, train, val)
    }
}

/// sha256 of a dataset's manifest.
pub fn manifest_sha256(dir: &Path) -> Result<String> {
    use sha2::Digest;
    let path = dir.join("manifest.json");
    let bytes = std::fs::read(&path).map_err(|e| deepcloth::Error::io(&path, e))?;
    Ok(sha2::Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// Refuses datasets that are not the run's `recipe` (other folders, changed manifests), or
/// opened with other body inputs (motion or position maps) than the AnimNet `net` reads (none
/// for the other networks).
pub(crate) fn check_data(
    dir: &Path,
    recipe: &AnimDataRecipe,
    net: Option<&AnimNetConfig>,
    data: &[AnimDataset<'_>],
) -> Result<()> {
    let dirs: Vec<&Path> = data.iter().map(|d| d.dir.as_path()).collect();
    if dirs != recipe.dirs.iter().map(PathBuf::as_path).collect::<Vec<_>>() {
        return Err(NetError::run(dir, "the datasets given are not the run's"));
    }
    for (set, sha) in data.iter().zip(&recipe.manifest_sha256s) {
        if manifest_sha256(&set.dir)? != *sha {
            return Err(NetError::run(
                dir,
                format!(
                    "{} is not the run's dataset (its manifest changed)",
                    set.dir.display()
                ),
            ));
        }
        let plain = AnimNetConfig::new(2);
        if let Some(why) = net.unwrap_or(&plain).body_inputs_mismatch(set) {
            return Err(NetError::run(dir, why));
        }
    }
    Ok(())
}

/// Trains (or resumes, with `resume`) the run in `dir` on `data` (the run's datasets, opened at
/// its resolution and encoding, with motion maps when its network reads them). `device` is the
/// plain device. Returns the final state and the
/// model file, or `None` when `stop` turned true (after a checkpoint).
pub fn train(
    dir: &Path,
    run: &AnimNetRun,
    data: &mut [AnimDataset<'_>],
    device: &Device,
    resume: bool,
    on_step: &mut dyn FnMut(&StepReport),
    stop: &dyn Fn() -> bool,
) -> Result<Option<(TrainState, PathBuf)>> {
    run.net.validate().map_err(|e| NetError::run(dir, e))?;
    check_data(dir, &run.data, Some(&run.net), data)?;
    if let Some(set) = data
        .iter()
        .find(|d| d.vertex_weights() != run.train.vertex_weights)
    {
        return Err(NetError::run(
            dir,
            format!(
                "{} is opened with vertex weights {}, the run's loss has them {}",
                set.dir.display(),
                if set.vertex_weights() { "on" } else { "off" },
                if run.train.vertex_weights {
                    "on"
                } else {
                    "off"
                },
            ),
        ));
    }
    let kind = run.data.garment_kind()?;
    let frames = data.first().map_or(1, |d| d.frames());
    let chunk = run.train.chunk_frames;
    if chunk > 0 && !frames.is_multiple_of(chunk) {
        return Err(NetError::run(
            dir,
            format!("parts of {chunk} frames do not divide sequences of {frames}"),
        ));
    }
    let entries = AnimEntries::with_unit(
        data,
        kind,
        run.train.val_samples,
        run.train.seed,
        run.train.by_sequence(&run.net),
    )?;
    let ad = device.clone().autodiff();
    ad.seed(run.train.seed);
    let mut init = run.net.init(&ad);
    if let Some(warm) = crate::warm_start::to_load(run.init_from.as_ref(), dir, resume)? {
        init = warm_start(warm, run, init)?;
    }
    let (net, optim, state) = open_run(dir, run, init, resume, run.train.weight_decay)?;
    let mut task = AnimNetTask {
        run,
        val: Vec::new(),
        entries,
        frames,
        carry: None,
        device: device.clone(),
    };
    let val_idx = task.entries.val.clone();
    task.val = task.entries.samples(&val_idx)?;
    let Some((valid, state)) = run_steps(dir, &mut task, net, optim, state, &ad, on_step, stop)?
    else {
        return Ok(None);
    };
    Ok(Some((state, crate::train_loop::save_model(valid, dir)?)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_part_of_each_sequence_is_laid_out_sequence_major() {
        let starts = [(0, 4, 0), (1, 2, 0)];
        assert_eq!(
            sequence_part(&starts, 3, 2),
            vec![(0, 4, 3), (0, 4, 4), (1, 2, 3), (1, 2, 4)]
        );
        assert_eq!(sequence_frames(&starts, 1), vec![(0, 4, 0), (1, 2, 0)]);
    }

    #[test]
    fn batches_are_seeded_cover_an_epoch_and_wrap() {
        let train: Vec<Entry> = (0..10).map(|i| (0, i, 0)).collect();
        let cfg = AnimNetTrainConfig {
            batch: 4,
            ..Default::default()
        };
        let a = batch_entries(&train, &cfg, 0);
        assert_eq!(a, batch_entries(&train, &cfg, 0));
        assert_eq!(a.len(), 4);
        let epoch: Vec<_> = (0..2)
            .flat_map(|s| batch_entries(&train, &cfg, s))
            .collect();
        let mut seen = epoch.clone();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(
            seen.len(),
            8,
            "two batches of an epoch do not repeat an entry"
        );
        assert_ne!(
            batch_entries(&train, &cfg, 2),
            a,
            "the next epoch is reshuffled"
        );
    }
}
