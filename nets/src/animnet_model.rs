//! A trained AnimNet loaded from its run folder, as evaluation and the runtime use it: one
//! model or an ensemble, run on AnimNet's own CPU kernels on flex or on burn elsewhere, a batch
//! split over threads; and the reference convolution its speed is measured against.

use crate::animnet::AnimNet;
use crate::animnet_cpu::AnimNetCpu;
use crate::animnet_train::{AnimNetRun, stack_inputs};
use crate::error::{NetError, Result};
use burn::prelude::*;
use deepcloth::dataset::AnimInput;
use std::path::Path;

/// A `run.json`, with the network fields added since it was written at their defaults (burn's
/// configs do not default missing fields themselves).
pub fn read_run(bytes: &[u8]) -> std::result::Result<AnimNetRun, String> {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
    let channels = v["net"]["garment_channels"]
        .as_u64()
        .ok_or("no net.garment_channels")? as usize;
    let defaults =
        serde_json::to_value(crate::AnimNetConfig::new(channels)).map_err(|e| e.to_string())?;
    if let (Some(net), Some(defaults)) = (v["net"].as_object_mut(), defaults.as_object()) {
        for (k, d) in defaults {
            net.entry(k.clone()).or_insert_with(|| d.clone());
        }
    }
    serde_json::from_value(v).map_err(|e| e.to_string())
}

/// AnimNet with the run that made it.
#[derive(Debug)]
pub struct AnimModel {
    /// The run's configuration.
    pub run: AnimNetRun,
    /// The network (no autodiff).
    pub net: AnimNet,
    /// The device it runs on.
    pub device: Device,
    /// How many parts of a batch burn runs at once on the CPU, each on one thread of its own
    /// (1: one forward pass that burn spreads over the threads itself). The CPU kernels split
    /// a batch over rayon's threads instead.
    pub shards: usize,
    /// One single-thread pool a shard, made on first use.
    pools: std::sync::OnceLock<Vec<rayon::ThreadPool>>,
    /// The network on the CPU kernels, used on the flex device (see [`Self::with_burn_cpu`]).
    cpu: Option<AnimNetCpu>,
    /// Further models whose shift maps are averaged with this one's: an ensemble (see
    /// [`Self::load_ensemble`]); empty for one model.
    members: Vec<AnimModel>,
}

impl AnimModel {
    /// Loads the model in `dir` (`run.json`, `model.bpk`) onto `device`.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        let path = dir.join("model.bpk");
        if !path.exists() {
            return Err(deepcloth::Error::MissingAsset {
                path,
                hint: "train one with `deepcloth train animnet --data DIR --out RUN`".into(),
            }
            .into());
        }
        let run_path = dir.join("run.json");
        let bytes = std::fs::read(&run_path).map_err(|e| deepcloth::Error::io(&run_path, e))?;
        let run = read_run(&bytes).map_err(|e| NetError::run(&run_path, e))?;
        run.net.validate().map_err(|e| NetError::run(dir, e))?;
        let net = crate::train_loop::load_weights(run.net.init(device), &path)?;
        Ok(Self::from_parts(run, net, device))
    }

    /// The models in `dirs` as one ensemble that predicts the mean of their shift maps (the
    /// first one's run describes its inputs). Every member must read the same inputs
    /// (resolution, mask encoding, kind, rest-map and body channels, residual or not); none
    /// may read its own previous frame when there are several, since each would need its own
    /// rollout.
    ///
    /// Why: two networks trained alike from other seeds differ by a millimetre or two on
    /// unseen motion (BENCHMARKS.md); their mean says how much of the error is that spread.
    pub fn load_ensemble(dirs: &[std::path::PathBuf], device: &Device) -> Result<Self> {
        let Some((first, rest)) = dirs.split_first() else {
            return Err(NetError::Input(
                "an ensemble needs at least one model".into(),
            ));
        };
        let mut lead = Self::load(first, device)?;
        for dir in rest {
            let m = Self::load(dir, device)?;
            if let Some(why) = lead.inputs_differ(&m) {
                return Err(NetError::run(
                    dir,
                    format!("cannot join {} in an ensemble: {why}", first.display()),
                ));
            }
            lead.members.push(m);
        }
        Ok(lead)
    }

    /// How `other`'s inputs differ from this model's, if they do (see [`Self::load_ensemble`]).
    fn inputs_differ(&self, other: &AnimModel) -> Option<String> {
        let (a, b) = (&self.run, &other.run);
        if a.net.previous || b.net.previous {
            return Some("a model that reads its previous frame runs alone".into());
        }
        if a.net.recurrent > 0 || b.net.recurrent > 0 {
            return Some("a recurrent model runs alone".into());
        }
        // The kind fixes the rest-map channels, and these flags the body channels.
        let same = a.net.res == b.net.res
            && a.net.positions == b.net.positions
            && a.net.motion == b.net.motion
            && (!a.net.motion || a.net.motion_lag_frames == b.net.motion_lag_frames)
            && a.net.residual == b.net.residual
            && a.data.kind == b.data.kind
            && a.data.encoding == b.data.encoding
            && a.data.tau == b.data.tau;
        (!same).then(|| {
            format!(
                "it reads {}² maps, kind {}, {} encoding, {} body channels (motion lags {:?}), residual {}; the other {}², {}, {}, {} ({:?}), {}",
                b.net.res,
                b.data.kind,
                b.data.encoding,
                b.net.body_channels(),
                b.net.motion_lag_frames,
                b.net.residual,
                a.net.res,
                a.data.kind,
                a.data.encoding,
                a.net.body_channels(),
                a.net.motion_lag_frames,
                a.net.residual
            )
        })
    }

    /// Models in this one: 1, or the members of an ensemble.
    pub fn members(&self) -> usize {
        1 + self.members.len()
    }

    /// A model of `net`, made by `run`, on `device`.
    /// On the flex device it runs on the CPU kernels of [`AnimNetCpu`] when they take the
    /// network (they take every AnimNet this crate builds).
    pub fn from_parts(run: AnimNetRun, net: AnimNet, device: &Device) -> Self {
        let cpu = (*device == Device::flex())
            .then(|| AnimNetCpu::new(&net, &run.net).ok())
            .flatten();
        AnimModel {
            run,
            net,
            device: device.clone(),
            shards: 1,
            pools: std::sync::OnceLock::new(),
            cpu,
            members: Vec::new(),
        }
    }

    /// The model running burn's own forward pass on the CPU too, not the CPU kernels: for
    /// comparisons of the two.
    pub fn with_burn_cpu(mut self) -> Self {
        self.cpu = None;
        self.members = std::mem::take(&mut self.members)
            .into_iter()
            .map(AnimModel::with_burn_cpu)
            .collect();
        self
    }

    /// Whether the forward pass runs on the CPU kernels (every member's, in an ensemble).
    pub fn on_cpu_kernels(&self) -> bool {
        self.cpu.is_some() && self.members.iter().all(AnimModel::on_cpu_kernels)
    }

    /// The model running `shards` parts of a batch at once on the CPU (see [`Self::shards`]);
    /// on a GPU device the batch always runs whole.
    ///
    /// Why: AnimNet's layers are small, and flex spreads each over the cores with poor
    /// efficiency (BENCHMARKS.md); whole samples a thread waste less.
    pub fn with_shards(mut self, shards: usize) -> Self {
        self.shards = shards.max(1);
        self.pools = std::sync::OnceLock::new();
        self.members = std::mem::take(&mut self.members)
            .into_iter()
            .map(|m| m.with_shards(shards))
            .collect();
        self
    }

    /// The network's shift maps for `inputs` (`[3, R, R]` each); an ensemble's mean. A
    /// recurrent network is refused: it reads frames in order ([`Self::predict_sequence`]).
    pub fn predict(&self, inputs: &[AnimInput<'_>]) -> Result<Vec<Vec<f32>>> {
        if self.net.is_recurrent() {
            return Err(NetError::Input(
                "a recurrent AnimNet reads a sequence's frames in order, not a batch of frames"
                    .into(),
            ));
        }
        let mut out = self.predict_alone(inputs)?;
        if self.members.is_empty() {
            return Ok(out);
        }
        for m in &self.members {
            for (o, p) in out.iter_mut().zip(m.predict_alone(inputs)?) {
                o.iter_mut().zip(p).for_each(|(a, b)| *a += b);
            }
        }
        let k = 1.0 / self.members() as f32;
        out.iter_mut().flatten().for_each(|v| *v *= k);
        Ok(out)
    }

    /// The shift maps of one sequence's frames `inputs`, in order: a recurrent network's state
    /// carried from each frame to the next (from zero at the first), a feed-forward one's as
    /// [`Self::predict`] gives them.
    pub fn predict_sequence(&self, inputs: &[AnimInput<'_>]) -> Result<Vec<Vec<f32>>> {
        if !self.net.is_recurrent() {
            return self.predict(inputs);
        }
        if inputs.is_empty() {
            return Ok(Vec::new());
        }
        self.check_body(inputs)?;
        let res = self.run.net.res;
        let (rest, body, skinned) = stack_inputs(inputs, res, &self.device)?;
        let pred = self
            .net
            .forward_sequences(rest, body, skinned, inputs.len());
        let data: Vec<f32> = pred
            .into_data()
            .try_into_vec()
            .map_err(|e| NetError::Input(format!("{e:?}")))?;
        Ok(data.chunks(3 * res * res).map(<[f32]>::to_vec).collect())
    }

    /// Refuses inputs whose body maps are not the size the network reads.
    fn check_body(&self, inputs: &[AnimInput<'_>]) -> Result<()> {
        let res = self.run.net.res;
        let body = self.run.net.body_channels() * res * res;
        if let Some(bad) = inputs.iter().find(|i| i.body.len() != body) {
            return Err(NetError::Input(format!(
                "AnimNet reads {} body channels at {res}², not {} values",
                self.run.net.body_channels(),
                bad.body.len()
            )));
        }
        Ok(())
    }

    /// This network's own shift maps, without the ensemble's other members.
    fn predict_alone(&self, inputs: &[AnimInput<'_>]) -> Result<Vec<Vec<f32>>> {
        self.check_body(inputs)?;
        if self.cpu.is_some() && !inputs.is_empty() {
            // The kernels run on the calling thread: parts of the batch go to rayon's threads.
            use rayon::prelude::*;
            let parts = rayon::current_num_threads()
                .min(inputs.len().div_ceil(MIN_SHARD))
                .max(1);
            let parts: Vec<Result<Vec<Vec<f32>>>> = inputs
                .par_chunks(inputs.len().div_ceil(parts))
                .map(|part| self.predict_whole(part))
                .collect();
            let mut out = Vec::with_capacity(inputs.len());
            for part in parts {
                out.extend(part?);
            }
            return Ok(out);
        }
        let shards = if self.device == Device::flex() {
            self.shards.min(inputs.len() / MIN_SHARD).max(1)
        } else {
            1
        };
        if shards == 1 {
            return self.predict_whole(inputs);
        }
        let pools = self.pools.get_or_init(|| {
            (0..self.shards)
                .filter_map(|_| rayon::ThreadPoolBuilder::new().num_threads(1).build().ok())
                .collect()
        });
        if pools.len() < shards {
            return self.predict_whole(inputs);
        }
        let per = inputs.len().div_ceil(shards);
        let parts: Vec<Result<Vec<Vec<f32>>>> = std::thread::scope(|scope| {
            let handles: Vec<_> = inputs
                .chunks(per)
                .zip(pools)
                .map(|(part, pool)| scope.spawn(move || pool.install(|| self.predict_whole(part))))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                .collect()
        });
        let mut out = Vec::with_capacity(inputs.len());
        for part in parts {
            out.extend(part?);
        }
        Ok(out)
    }

    /// [`Self::predict`] in batches of up to 32 on the calling thread's pool (the CPU kernels:
    /// on the calling thread).
    fn predict_whole(&self, inputs: &[AnimInput<'_>]) -> Result<Vec<Vec<f32>>> {
        let res = self.run.net.res;
        let mut out = Vec::with_capacity(inputs.len());
        for chunk in inputs.chunks(32) {
            if let Some(cpu) = &self.cpu {
                out.extend(cpu.predict(chunk)?);
                continue;
            }
            let (rest, body, skinned) = stack_inputs(chunk, res, &self.device)?;
            let pred = self.net.forward(rest, body, skinned);
            let data: Vec<f32> = pred
                .into_data()
                .try_into_vec()
                .map_err(|e| NetError::Input(format!("{e:?}")))?;
            let n = 3 * res * res;
            out.extend(data.chunks(n).map(<[f32]>::to_vec));
        }
        Ok(out)
    }
}

/// The fewest samples a shard takes: below it, splitting a batch costs more than it saves.
const MIN_SHARD: usize = 4;

/// GFLOP/s of burn on `device` for one large convolution (3×3, 64 to 64 channels, 64², a
/// batch of 32: about 4.8 GFLOP), the best of a few runs after a warm-up: the ceiling
/// AnimNet's forward pass is measured against.
pub fn conv_reference_gflops(device: &Device) -> f64 {
    let conv = burn::nn::conv::Conv2dConfig::new([64, 64], [3, 3])
        .with_padding(burn::nn::PaddingConfig2d::Explicit(1, 1, 1, 1))
        .init(device);
    let x = Tensor::<4>::random(
        [32, 64, 64, 64],
        burn::tensor::Distribution::Default,
        device,
    );
    let flops = 2.0 * 32.0 * 64.0 * 64.0 * 64.0 * 64.0 * 9.0;
    let mut best = f64::MAX;
    for _ in 0..4 {
        let t = std::time::Instant::now();
        let y = conv.forward(x.clone());
        let _ = y.into_data().try_into_vec::<f32>();
        best = best.min(t.elapsed().as_secs_f64());
    }
    flops / best / 1e9
}

#[cfg(test)]
pub(crate) mod test_support {
    //! Tiny made-up models and samples for the tests of this module and of `animnet_eval`.
    use super::*;

    /// The run of a plain AnimNet at 16² with two levels, for tests on made-up samples.
    pub(crate) fn tiny_plain_run() -> AnimNetRun {
        read_run(
            br#"{"net": {"garment_channels": 2, "res": 16, "stem": 4, "widths": [8, 16],
            "residual": false, "norm": true},
            "train": {"steps": 1, "batch": 1, "lr": 0.001, "lr_min": 1e-05, "warmup": 1,
                "seed": 1, "val_every": 1, "val_samples": 1, "checkpoint_minutes": 5.0},
            "data": {"dir": "x", "manifest_sha256": "ab", "kind": "all",
                "encoding": "bidistance", "tau": 8.0}}"#,
        )
        .unwrap()
    }

    /// Texels of [`tiny_plain_run`]'s maps.
    pub(crate) const TINY_TEXELS: usize = 16 * 16;

    /// `run`'s network, freshly initialised, on flex.
    pub(crate) fn fresh_model(run: &AnimNetRun) -> AnimModel {
        let device = Device::flex();
        AnimModel::from_parts(run.clone(), run.net.init(&device), &device)
    }

    /// Made-up values in [-1, 1) for `channels` maps of [`tiny_plain_run`]'s size, distinct
    /// for each `offset`.
    pub(crate) fn made_up_maps(channels: usize, offset: usize) -> Vec<f32> {
        (0..channels * TINY_TEXELS)
            .map(|i| (((i + offset) * 7919) % 101) as f32 / 50.0 - 1.0)
            .collect()
    }

    /// `count` made-up (rest, body, skinned) maps for `run`'s network, distinct for each.
    pub(crate) fn made_up_samples(run: &AnimNetRun, count: usize) -> Vec<[Vec<f32>; 3]> {
        (0..count)
            .map(|k| {
                [
                    made_up_maps(2, k),
                    made_up_maps(run.net.body_channels(), 3 * k),
                    made_up_maps(3, 5 * k),
                ]
            })
            .collect()
    }

    /// The network inputs of `samples`.
    pub(crate) fn inputs_of(samples: &[[Vec<f32>; 3]]) -> Vec<AnimInput<'_>> {
        samples
            .iter()
            .map(|[rest, body, skinned]| AnimInput {
                rest,
                body,
                skinned,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::test_support::*;
    use super::*;

    #[test]
    fn a_run_json_from_before_the_newer_fields_reads_with_their_defaults() {
        let old = br#"{"net": {"garment_channels": 2, "res": 64, "stem": 8,
            "widths": [16, 32, 64, 96], "residual": true, "norm": true},
            "train": {"steps": 2000, "batch": 16, "lr": 0.001, "lr_min": 1e-05, "warmup": 100,
                "seed": 1, "val_every": 250, "val_samples": 256, "checkpoint_minutes": 5.0},
            "data": {"dir": "runs/anim_a", "manifest_sha256": "ab", "kind": "all",
                "encoding": "bidistance", "tau": 8.0}}"#;
        let run = read_run(old).unwrap();
        assert!(!run.net.motion);
        assert_eq!(run.net.stem_stride, 1);
        assert_eq!(run.data.dirs, vec![std::path::PathBuf::from("runs/anim_a")]);
        assert_eq!(run.data.manifest_sha256s, vec!["ab".to_string()]);
        assert!(read_run(br#"{"net": {}}"#).is_err());
    }

    #[test]
    fn a_recurrent_model_reads_a_sequence_in_order_and_refuses_loose_frames() {
        let mut run = tiny_plain_run();
        run.net.recurrent = 4;
        let device = Device::flex();
        let mut net = run.net.init(&device);
        // A state that reaches the output (a fresh one adds nothing to the features).
        net.gru.as_mut().unwrap().project =
            burn::nn::conv::Conv2dConfig::new([4, 16], [1, 1]).init(&device);
        let model = AnimModel::from_parts(run.clone(), net, &device);
        assert!(!model.on_cpu_kernels(), "the state runs on burn");
        let samples = made_up_samples(&run, 3);
        let inputs = inputs_of(&samples);
        assert!(model.predict(&inputs).is_err());
        let seq = model.predict_sequence(&inputs).unwrap();
        assert_eq!(seq.len(), 3);
        assert!(seq.iter().all(|m| m.len() == 3 * TINY_TEXELS));
        let alone = model.predict_sequence(&inputs[2..]).unwrap();
        assert_ne!(
            alone[0], seq[2],
            "the last frame reads the state the first two left"
        );
        assert_eq!(model.predict_sequence(&inputs[..1]).unwrap()[0], seq[0]);
        assert!(model.predict_sequence(&[]).unwrap().is_empty());
        let other = fresh_model(&tiny_plain_run());
        assert!(
            model.inputs_differ(&other).is_some(),
            "a recurrent model joins no ensemble"
        );
    }

    #[test]
    fn a_sharded_batch_predicts_what_the_whole_batch_does() {
        let mut run = tiny_plain_run();
        run.net.positions = true;
        let device = Device::flex();
        let model = fresh_model(&run);
        let texels = TINY_TEXELS;
        let samples = made_up_samples(&run, 9);
        let inputs = inputs_of(&samples);
        let whole = model.predict(&inputs).unwrap();
        let sharded = AnimModel::from_parts(run.clone(), model.net.clone(), &device)
            .with_shards(2)
            .predict(&inputs)
            .unwrap();
        assert_eq!(whole.len(), 9);
        assert_eq!(sharded.len(), 9);
        for (a, b) in whole.iter().zip(&sharded) {
            assert_eq!(a.len(), 3 * texels);
            let gap = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f32::max);
            assert!(gap < 1e-5, "a shard's sample differs by {gap}");
        }
        assert!(whole[0] != whole[1], "distinct samples give distinct maps");
    }

    #[test]
    fn an_ensemble_predicts_the_mean_of_its_members_and_refuses_other_inputs() {
        let run = tiny_plain_run();
        let (a, b) = (fresh_model(&run), fresh_model(&run));
        let samples = made_up_samples(&run, 3);
        let inputs = inputs_of(&samples);
        let (pa, pb) = (a.predict(&inputs).unwrap(), b.predict(&inputs).unwrap());
        // Two fresh initialisations differ, or the mean would prove nothing.
        assert_ne!(pa, pb);
        assert_eq!(a.inputs_differ(&b), None);
        let mut both = a;
        both.members.push(b);
        assert_eq!(both.members(), 2);
        let mean = both.predict(&inputs).unwrap();
        for ((m, x), y) in mean.iter().zip(&pa).zip(&pb) {
            for ((m, x), y) in m.iter().zip(x).zip(y) {
                assert!((m - 0.5 * (x + y)).abs() < 1e-6, "{m} against {x} and {y}");
            }
        }
        let mut other = run.clone();
        other.net.positions = true;
        assert!(both.inputs_differ(&fresh_model(&other)).is_some());
        let mut autoregressive = run;
        autoregressive.net.previous = true;
        assert!(both.inputs_differ(&fresh_model(&autoregressive)).is_some());
    }
}
