//! Training InferNet on synthetic scans of a dataset's simulated frames: each entry (dataset,
//! sequence, frame) of a garment kind is scanned afresh at every use (points, holes and noise
//! drawn from the step's seed, so a resume repeats them), its target the latent ParamNet gives
//! the garment's own rest map (computed once a garment). The validation scans are fixed. The
//! loop is [`train_loop`](crate::train_loop)'s; a run folder holds `run.json`,
//! `metrics.jsonl`, `checkpoints/` and at the end `model.bpk`.

use crate::animnet_train::{
    AnimDataRecipe, AnimEntries, AnimNetTrainConfig, Entry, batch_entries, step_seed,
};
use crate::error::{NetError, Result};
use crate::infernet::{InferNet, InferNetConfig, ScanFeatures, infernet_loss};
use crate::paramnet_train::DecoderFinetune;
use crate::style_model::StyleModel;
use crate::train_loop::{
    RunPacing, StepReport, TrainState, TrainTask, load_run, load_weights, open_run, run_steps,
};
use crate::warm_start::{WarmStart, file_sha256};
use burn::prelude::*;
use deepcloth::dataset::AnimDataset;
use deepcloth::dataset::{ScanSample, ScanSpec};
use rand::{Rng, SeedableRng};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// How training scans are drawn.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScanRecipe {
    /// Points drawn on the surface before holes are cut.
    pub points: usize,
    /// Occlusion drawn uniformly in [0, this].
    pub max_occlusion: f32,
    /// Noise deviation drawn uniformly in [0, this], metres.
    pub max_noise_m: f32,
    /// Share of the scans made of the garment skinned through its binding rather than of the
    /// simulated frame (0: none, the runs before it; left out of `run.json` when 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub skinned_share: f32,
}

fn is_zero(x: &f32) -> bool {
    *x == 0.0
}

impl Default for ScanRecipe {
    fn default() -> Self {
        ScanRecipe {
            points: 2048,
            max_occlusion: 0.3,
            max_noise_m: 0.003,
            skinned_share: 0.0,
        }
    }
}

impl ScanRecipe {
    /// The scan spec of draw `seed`.
    pub fn spec(&self, seed: u64) -> ScanSpec {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (occlusion, noise_m, seed) = (
            rng.random::<f32>() * self.max_occlusion,
            rng.random::<f32>() * self.max_noise_m,
            rng.random(),
        );
        // Drawn last, and only when asked for, so the draws of earlier runs stay as they were.
        let skinned = self.skinned_share > 0.0 && rng.random::<f32>() < self.skinned_share;
        ScanSpec {
            points: self.points,
            occlusion,
            noise_m,
            seed,
            skinned,
        }
    }
}

/// What InferNet predicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InferTarget {
    /// ParamNet's latent z (the paper's).
    Latent,
    /// The style parameters: z through the style model's kept PCA components, in units of
    /// each component's deviation (the network's output size is the number kept).
    Style,
}

/// Which garment's latent is a scan's target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetBody {
    /// The garment as worn in the scan, on its wearer's shape (body-UV kinds: their maps are
    /// offsets from the body, so the latent is nearly the same on every shape).
    Worn,
    /// The same style made for the default body: a skirt's map holds positions, and ParamNet's
    /// skirt space is of the default body, so a skirt worn on another shape has no latent of
    /// its own there.
    Default,
}

impl InferNetRun {
    /// What the network predicts.
    pub fn target(&self) -> InferTarget {
        self.target.unwrap_or(InferTarget::Latent)
    }

    /// Whose latent a scan's target is.
    pub fn target_body(&self) -> TargetBody {
        self.target_body.unwrap_or(TargetBody::Worn)
    }
}

/// Everything that defines an InferNet run (`run.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InferNetRun {
    /// The network.
    pub net: InferNetConfig,
    /// The training (AnimNet's fields).
    pub train: AnimNetTrainConfig,
    /// The scans.
    pub scans: ScanRecipe,
    /// The data (one garment kind, the style model's).
    pub data: AnimDataRecipe,
    /// What the network predicts; `None` (runs made before this field) is the latent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<InferTarget>,
    /// The ParamNet model folder whose latents are the targets.
    pub style_model: PathBuf,
    /// sha256 of its `model.bpk`: a resume against other latents is refused.
    pub style_model_sha256: String,
    /// Whose latent a scan's target is; `None` (runs made before this field) is the worn one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_body: Option<TargetBody>,
    /// The trained InferNet whose weights the run starts from (`None`: fresh weights).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init_from: Option<WarmStart>,
}

/// Metres to the units the signed distance is fed in: garments sit centimetres off the body,
/// positions span a metre.
const DISTANCE_SCALE: f32 = 10.0;

/// Stacks scans into `[batch, N, F]` and `[batch, M, G]` (the features `features` says),
/// padding each to the batch's largest by repeating its points (max pooling ignores repeats).
pub fn stack_scans(
    samples: &[ScanSample],
    features: ScanFeatures,
    device: &Device,
) -> Result<(Tensor<3>, Tensor<3>)> {
    let pack = |sets: Vec<Vec<Vec<f32>>>, width: usize| -> Result<Tensor<3>> {
        let n = sets.iter().map(Vec::len).max().unwrap_or(0);
        if n == 0 || sets.iter().any(|s| s.is_empty()) {
            return Err(NetError::Input("a scan or body without points".into()));
        }
        let mut data = Vec::with_capacity(sets.len() * n * width);
        for s in &sets {
            if let Some(i) = s.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
                return Err(NetError::Input(format!("point {i} is not finite")));
            }
            for i in 0..n {
                data.extend_from_slice(&s[i % s.len()]);
            }
        }
        Ok(Tensor::from_data(
            TensorData::new(data, [sets.len(), n, width]),
            device,
        ))
    };
    let mut scans = Vec::with_capacity(samples.len());
    let mut bodies = Vec::with_capacity(samples.len());
    for s in samples {
        let anchored = features == ScanFeatures::BodyAnchored;
        if anchored && (s.anchors.len() != s.scan.len() || s.body_rest.len() != s.body.len()) {
            return Err(NetError::Input(format!(
                "a scan of {} points has {} anchors, a body of {} points {} rest positions",
                s.scan.len(),
                s.anchors.len(),
                s.body.len(),
                s.body_rest.len()
            )));
        }
        scans.push(
            (0..s.scan.len())
                .map(|i| {
                    let mut f = s.scan[i].to_array().to_vec();
                    if anchored {
                        let a = &s.anchors[i];
                        f.extend(a.rest.to_array());
                        f.extend(a.rest_point.to_array());
                        f.push(a.distance * DISTANCE_SCALE);
                    }
                    f
                })
                .collect(),
        );
        bodies.push(
            (0..s.body.len())
                .map(|i| {
                    let mut f = s.body[i].to_array().to_vec();
                    if anchored {
                        f.extend(s.body_rest[i].to_array());
                    }
                    f
                })
                .collect(),
        );
    }
    Ok((
        pack(scans, features.scan())?,
        pack(bodies, features.body())?,
    ))
}

/// A trained InferNet with the run that made it.
#[derive(Debug)]
pub struct InferModel {
    /// The run's configuration.
    pub run: InferNetRun,
    /// The network (no autodiff).
    pub net: InferNet,
    /// The device it runs on.
    pub device: Device,
}

impl InferModel {
    /// Loads the model in `dir` (`run.json`, `model.bpk`) onto `device`.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        let (run, path): (InferNetRun, _) = load_run(
            dir,
            "train one with `deepcloth train infernet --data DIR --kind K --out RUN`",
        )?;
        run.net.validate().map_err(|e| NetError::run(dir, e))?;
        let net = load_weights(run.net.init(device), &path)?;
        Ok(InferModel {
            run,
            net,
            device: device.clone(),
        })
    }

    /// ParamNet's latent of each scan (through `style`'s PCA when the network predicts the
    /// style parameters).
    pub fn latents(&self, scans: &[ScanSample], style: &StyleModel) -> Result<Vec<Vec<f32>>> {
        let out = self.infer(scans)?;
        match self.run.target() {
            InferTarget::Latent => Ok(out),
            InferTarget::Style => out.iter().map(|s| style.latent(s)).collect(),
        }
    }

    /// The network's output for each scan: the latent, or the style parameters.
    pub fn infer(&self, scans: &[ScanSample]) -> Result<Vec<Vec<f32>>> {
        let mut out = Vec::with_capacity(scans.len());
        for chunk in scans.chunks(16) {
            let (s, b) = stack_scans(chunk, self.run.net.point_features(), &self.device)?;
            let z: Vec<f32> = self
                .net
                .forward(s, b)
                .into_data()
                .try_into_vec()
                .map_err(|e| NetError::Input(format!("{e:?}")))?;
            out.extend(z.chunks(self.run.net.latent).map(<[f32]>::to_vec));
        }
        Ok(out)
    }
}

/// Refuses `style` (loaded from `style_dir`) as the ParamNet of the InferNet run in `dir` unless
/// it has the run's encoder: the run's own model, or a decoder fine-tune of it (which keeps the
/// latents, InferNet's targets).
pub fn check_style_model(
    dir: &Path,
    run: &InferNetRun,
    style_dir: &Path,
    style: &StyleModel,
) -> Result<()> {
    let file = file_sha256(&style_dir.join("model.bpk"))?;
    if !keeps_encoder_of(
        &file,
        style.run.decoder_of.as_ref(),
        &run.style_model_sha256,
    ) {
        return Err(NetError::run(
            dir,
            format!(
                "{} is not the run's style model or a decoder fine-tune of it (another encoder)",
                style_dir.display()
            ),
        ));
    }
    Ok(())
}

/// `net` with the weights of `warm`, refused unless it is the file the run began from, the
/// same network predicting the same thing, trained on latents of `style`'s encoder.
fn warm_start(
    warm: &WarmStart,
    run: &InferNetRun,
    style: &StyleModel,
    net: InferNet,
) -> Result<InferNet> {
    let (from, path): (InferNetRun, _) =
        warm.open("give --init-from a finished `deepcloth train infernet` run folder")?;
    if from.net != run.net
        || from.target() != run.target()
        || from.target_body() != run.target_body()
    {
        return Err(NetError::run(
            &warm.model,
            format!(
                "another network ({:?}, predicting {:?} of the {:?} garment) than the run's \
                 ({:?}, predicting {:?} of the {:?} garment)",
                from.net,
                from.target(),
                from.target_body(),
                run.net,
                run.target(),
                run.target_body()
            ),
        ));
    }
    check_style_model(&warm.model, &from, &run.style_model, style)?;
    load_weights(net, &path)
}

/// Whether the ParamNet whose `model.bpk` has sha256 `file` (a decoder fine-tune when
/// `decoder_of` is given) has the encoder of the one whose sha256 is `wanted`: it is that model,
/// or a fine-tune of it, or of a fine-tune of it.
fn keeps_encoder_of(file: &str, decoder_of: Option<&DecoderFinetune>, wanted: &str) -> bool {
    file == wanted
        || decoder_of.is_some_and(|f| f.model_sha256 == wanted || f.encoder_origin() == wanted)
}

/// The latent of every garment the entries use, keyed by (dataset, garment).
pub fn garment_latents(
    entries: &mut AnimEntries<'_, '_>,
    style: &StyleModel,
    body: TargetBody,
) -> Result<HashMap<(usize, usize), Vec<f32>>> {
    let mut out = HashMap::new();
    let all: Vec<Entry> = entries.train.iter().chain(&entries.val).copied().collect();
    for &(d, s, _) in &all {
        let g = entries.data[d].manifest.sequences[s].garment;
        if out.contains_key(&(d, g)) {
            continue;
        }
        let seq = entries.data[d].read(s)?;
        // The worn garment is prepared (and cached) either way: the scans are made of it.
        let worn = entries.data[d].garment(g, &seq.shape)?.rest.clone();
        let rest = match body {
            TargetBody::Worn => worn,
            TargetBody::Default => entries.data[d].garment_on(g, &Default::default())?.rest,
        };
        let z = style.encode(&[&rest])?.remove(0);
        out.insert((d, g), z);
    }
    Ok(out)
}

struct InferNetTask<'a, 'd, 'm> {
    run: &'a InferNetRun,
    entries: AnimEntries<'d, 'm>,
    latents: HashMap<(usize, usize), Vec<f32>>,
    val: (Vec<ScanSample>, Vec<Vec<f32>>),
    device: Device,
}

impl InferNetTask<'_, '_, '_> {
    fn scans(&mut self, idx: &[Entry], seed: u64) -> Result<(Vec<ScanSample>, Vec<Vec<f32>>)> {
        let recipe = self.run.scans;
        let scans = self.entries.frames(idx, |d, q, f, i| {
            let spec = recipe.spec(seed ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            d.scan_sample(q, f, &spec)
        })?;
        let targets = idx
            .iter()
            .map(|&(d, s, _)| {
                let g = self.entries.data[d].manifest.sequences[s].garment;
                self.latents[&(d, g)].clone()
            })
            .collect();
        Ok((scans, targets))
    }
}

fn stack_latents(z: &[Vec<f32>], device: &Device) -> Tensor<2> {
    let dim = z.first().map_or(0, Vec::len);
    Tensor::from_data(TensorData::new(z.concat(), [z.len(), dim]), device)
}

impl TrainTask for InferNetTask<'_, '_, '_> {
    type Net = InferNet;

    fn pacing(&self) -> &dyn RunPacing {
        &self.run.train
    }

    fn batch_loss(
        &mut self,
        net: &InferNet,
        step: u64,
        device: &Device,
    ) -> Result<(Tensor<1>, Vec<f64>, usize)> {
        let idx = batch_entries(&self.entries.train, &self.run.train, step);
        let seed = step_seed(&self.run.train, step);
        let (scans, z) = self.scans(&idx, seed)?;
        let (s, b) = stack_scans(&scans, self.run.net.point_features(), device)?;
        let loss = infernet_loss(net.forward(s, b), stack_latents(&z, device));
        let total = loss.clone().into_scalar::<f32>() as f64;
        Ok((loss, vec![total], idx.len()))
    }

    fn validate(&mut self, net: &InferNet) -> Result<Option<Vec<f64>>> {
        let (scans, z) = &self.val;
        if scans.is_empty() {
            return Ok(None);
        }
        let (mut sum, mut n) = (0f64, 0usize);
        for (chunk, zc) in scans.chunks(32).zip(z.chunks(32)) {
            let (s, b) = stack_scans(chunk, self.run.net.point_features(), &self.device)?;
            let l: f32 =
                infernet_loss(net.forward(s, b), stack_latents(zc, &self.device)).into_scalar();
            sum += l as f64 * chunk.len() as f64;
            n += chunk.len();
        }
        Ok(Some(vec![sum / n.max(1) as f64]))
    }

    fn metrics_line(
        &self,
        step: u64,
        wall_s: f64,
        lr: f64,
        train: &[f64],
        val: Option<&[f64]>,
    ) -> Result<String> {
        let line = InferMetricsLine {
            step,
            wall_s,
            lr,
            train_loss: train[0] as f32,
            val_loss: val.map(|v| v[0] as f32),
        };
        serde_json::to_string(&line).map_err(|e| NetError::Input(e.to_string()))
    }
}

/// One `metrics.jsonl` line of an InferNet run.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct InferMetricsLine {
    /// Steps done.
    pub step: u64,
    /// Training wall time so far, seconds.
    pub wall_s: f64,
    /// Learning rate of the last step.
    pub lr: f64,
    /// Mean training loss since the last line (L1 in latent units).
    pub train_loss: f32,
    /// Validation loss.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_loss: Option<f32>,
}

/// Trains (or resumes) the InferNet run in `dir` on `data` (opened at the style model's
/// resolution and mask encoding, without motion maps) against `style`'s latents.
#[allow(clippy::too_many_arguments)]
pub fn train(
    dir: &Path,
    run: &InferNetRun,
    style: &StyleModel,
    data: &mut [AnimDataset<'_>],
    device: &Device,
    resume: bool,
    on_step: &mut dyn FnMut(&StepReport),
    stop: &dyn Fn() -> bool,
) -> Result<Option<(TrainState, PathBuf)>> {
    run.net.validate().map_err(|e| NetError::run(dir, e))?;
    crate::animnet_train::check_data(dir, &run.data, None, data)?;
    check_style_model(dir, run, &run.style_model, style)?;
    let kind = run.data.garment_kind()?;
    if kind.is_none() || kind != Some(style.kind()?) {
        return Err(NetError::run(
            dir,
            format!(
                "the data's kind `{}` is not the style model's",
                run.data.kind
            ),
        ));
    }
    let mut entries = AnimEntries::new(data, kind, run.train.val_samples, run.train.seed)?;
    let mut latents = garment_latents(&mut entries, style, run.target_body())?;
    if run.target() == InferTarget::Style {
        for z in latents.values_mut() {
            *z = style.style(z);
        }
    }
    let outputs = latents.values().next().map_or(0, Vec::len);
    if outputs != 0 && outputs != run.net.latent {
        return Err(NetError::run(
            dir,
            format!(
                "the network gives {} values, its targets have {outputs}",
                run.net.latent
            ),
        ));
    }
    let ad = device.clone().autodiff();
    ad.seed(run.train.seed);
    let mut init = run.net.init(&ad);
    if let Some(warm) = crate::warm_start::to_load(run.init_from.as_ref(), dir, resume)? {
        init = warm_start(warm, run, style, init)?;
    }
    let (net, optim, state) = open_run(dir, run, init, resume, run.train.weight_decay)?;
    let mut task = InferNetTask {
        run,
        entries,
        latents,
        val: (Vec::new(), Vec::new()),
        device: device.clone(),
    };
    let val_idx = task.entries.val.clone();
    task.val = task.scans(&val_idx, run.train.seed ^ 0x5CA1_AB1E)?;
    let Some((valid, state)) = run_steps(dir, &mut task, net, optim, state, &ad, on_step, stop)?
    else {
        return Ok(None);
    };
    Ok(Some((state, crate::train_loop::save_model(valid, dir)?)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn a_fine_tune_of_a_fine_tune_keeps_the_first_encoder() {
        let tune = |model: &str, encoder: Option<&str>| DecoderFinetune {
            model: PathBuf::from("m"),
            model_sha256: model.into(),
            encoder_sha256: encoder.map(Into::into),
        };
        // `a` trained the encoder, `b` fine-tuned its decoder, `c` fine-tuned `b`'s.
        assert!(keeps_encoder_of("a", None, "a"));
        assert!(keeps_encoder_of("b", Some(&tune("a", None)), "a"));
        assert!(keeps_encoder_of("c", Some(&tune("b", Some("a"))), "a"));
        assert!(keeps_encoder_of("c", Some(&tune("b", Some("a"))), "b"));
        assert!(!keeps_encoder_of("x", None, "a"));
        assert!(!keeps_encoder_of("c", Some(&tune("b", Some("x"))), "a"));
    }

    #[test]
    fn skinned_scans_are_drawn_at_their_share_and_old_recipes_keep_their_draws() {
        let old = ScanRecipe::default();
        let json = serde_json::to_string(&old).unwrap();
        assert!(!json.contains("skinned"), "{json}");
        let back: ScanRecipe = serde_json::from_str(&json).unwrap();
        assert_eq!(back, old);
        let half = ScanRecipe {
            skinned_share: 0.5,
            ..old
        };
        let skinned = (0..400).filter(|&s| half.spec(s).skinned).count();
        assert!((150..250).contains(&skinned), "{skinned} of 400");
        for s in 0..50 {
            let (a, b) = (old.spec(s), half.spec(s));
            assert!(!a.skinned);
            // The rest of the draw is the one runs made before the share existed.
            assert_eq!(
                (a.occlusion, a.noise_m, a.seed),
                (b.occlusion, b.noise_m, b.seed)
            );
        }
    }

    fn sample(scan: Vec<Vec3>, body: Vec<Vec3>) -> ScanSample {
        let anchors = scan
            .iter()
            .map(|&p| deepcloth::dataset::BodyAnchor {
                triangle: 0,
                bary: Vec3::X,
                rest: p,
                distance: 0.01,
                rest_point: p + Vec3::Y * 0.01,
            })
            .collect();
        ScanSample {
            anchors,
            body_rest: body.clone(),
            scan,
            body,
        }
    }

    #[test]
    fn scans_stack_padded_by_repetition_and_bad_points_are_refused() {
        let device = Device::flex();
        let a = sample(vec![Vec3::ONE; 2], vec![Vec3::ZERO; 3]);
        let b = sample(vec![Vec3::X; 5], vec![Vec3::Y; 3]);
        for f in [ScanFeatures::Position, ScanFeatures::BodyAnchored] {
            let (s, body) = stack_scans(&[a.clone(), b.clone()], f, &device).unwrap();
            assert_eq!(s.dims(), [2, 5, f.scan()]);
            assert_eq!(body.dims(), [2, 3, f.body()]);
            let mut bad = a.clone();
            bad.scan[0].x = f32::NAN;
            assert!(stack_scans(&[bad], f, &device).is_err());
            let mut empty = a.clone();
            empty.scan.clear();
            empty.anchors.clear();
            assert!(stack_scans(&[empty], f, &device).is_err());
        }
        // The anchored features: position, rest anchor, rest point, scaled distance.
        let (s, _) = stack_scans(
            std::slice::from_ref(&b),
            ScanFeatures::BodyAnchored,
            &device,
        )
        .unwrap();
        let row: Vec<f32> = s.slice([0..1, 0..1]).into_data().try_to_vec().unwrap();
        let want = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.01, 0.0, 0.1];
        assert!(
            row.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-6),
            "{row:?}"
        );
        let mut short = b;
        short.anchors.pop();
        assert!(stack_scans(&[short.clone()], ScanFeatures::BodyAnchored, &device).is_err());
        assert!(stack_scans(&[short], ScanFeatures::Position, &device).is_ok());
    }

    #[test]
    fn scan_specs_are_seeded_and_within_the_recipe() {
        let r = ScanRecipe::default();
        assert_eq!(r.spec(3), r.spec(3));
        assert_ne!(r.spec(3), r.spec(4));
        for s in 0..50 {
            let spec = r.spec(s);
            assert!(spec.occlusion >= 0.0 && spec.occlusion <= 0.3);
            assert!(spec.noise_m >= 0.0 && spec.noise_m <= 0.003);
        }
    }
}
