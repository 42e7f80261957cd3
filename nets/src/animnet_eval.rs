//! A trained AnimNet loaded from its run folder, and its evaluation on a dataset's sequences
//! against the simulation: vertex error (v2v, root frame), the same for the garment skinned
//! through its binding, the map's own ceiling (the simulated shift map read back), temporal
//! noise (how far per-vertex acceleration departs from the simulation's), and the share of
//! vertices inside the body before and after the collision resolve.
//!
//! Vertices come from the network's map as the runtime takes them
//! ([`predicted_offsets`](deepcloth::dataset::predicted_offsets)).

use crate::animnet::AnimNet;
use crate::animnet_cpu::AnimNetCpu;
use crate::animnet_train::{AnimNetRun, stack_inputs};
use crate::error::{NetError, Result};
use crate::pointnet_train::PointModel;
use crate::residual_smoothing::smooth_residual;
use burn::prelude::*;
use deepcloth::body::MeshId;
use deepcloth::dataset::{
    AnimDataset, AnimInput, AnimLayout, AnimSample, FrameInputs, RenderedFrame, masked_residual,
    predicted_offsets,
};
use deepcloth::dataset::{PointSample, point_features, point_offsets};
use deepcloth::dataset::{Sequence, static_and_dynamic};
use deepcloth::sim::MeshCollider;
use deepcloth::sim::{DEFAULT_EPSILON_M, resolve_body_collisions};
use glam::Vec3;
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

/// Figures of one sequence (sums over its vertices and frames, to be pooled).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SequenceFigures {
    /// Per-vertex errors of the network, metres (every vertex of every frame).
    pub errors: Vec<f32>,
    /// Sum of the skinned garment's per-vertex errors, metres, and of the map ceiling's.
    pub skinned_sum: f64,
    /// Sum of the simulated map read back's errors (what a perfect network would leave).
    pub ceiling_sum: f64,
    /// Sums of |a − a_sim| per vertex and inner frame, metres per frame², network and skinned,
    /// each after the collision resolve, as the runtime shows them.
    pub noise_sum: (f64, f64),
    /// The same sums before the collision resolve (the deformers' own output).
    pub noise_raw_sum: (f64, f64),
    /// Vertex-frames the noise sums count.
    pub noise_count: usize,
    /// Vertices inside the body before and after the resolve (counts).
    pub inside: (usize, usize),
    /// Sum of the PointNet baseline's per-vertex errors, metres, and the vertices it counts
    /// (none when no baseline was given).
    pub pointnet: (f64, usize),
    /// By frame of the sequence: sums of the network's and the skinned garment's per-vertex
    /// errors (metres), and the vertices counted. Shows whether the error is set by where a
    /// frame sits in its sequence (the start-up from the rest pose, a drift) or by its pose.
    pub per_frame: Vec<(f64, f64, usize)>,
    /// The error split over each sequence (network, skinned; sums over vertex-frames, metres):
    /// the part every frame shares (the length of a vertex's mean error over the sequence) and
    /// the part that changes from frame to frame (its distance from that mean). A feed-forward
    /// network that misses the cloth's drape leaves the first; one that misses its swing, the
    /// second.
    pub static_sum: (f64, f64),
    /// See [`static_sum`](Self::static_sum).
    pub dynamic_sum: (f64, f64),
}

impl SequenceFigures {
    /// Pools `other` into `self`.
    pub fn add(&mut self, other: SequenceFigures) {
        self.errors.extend(other.errors);
        self.skinned_sum += other.skinned_sum;
        self.ceiling_sum += other.ceiling_sum;
        self.noise_sum.0 += other.noise_sum.0;
        self.noise_sum.1 += other.noise_sum.1;
        self.noise_raw_sum.0 += other.noise_raw_sum.0;
        self.noise_raw_sum.1 += other.noise_raw_sum.1;
        self.noise_count += other.noise_count;
        self.inside.0 += other.inside.0;
        self.inside.1 += other.inside.1;
        self.pointnet.0 += other.pointnet.0;
        self.pointnet.1 += other.pointnet.1;
        self.static_sum.0 += other.static_sum.0;
        self.static_sum.1 += other.static_sum.1;
        self.dynamic_sum.0 += other.dynamic_sum.0;
        self.dynamic_sum.1 += other.dynamic_sum.1;
        if self.per_frame.len() < other.per_frame.len() {
            self.per_frame.resize(other.per_frame.len(), (0.0, 0.0, 0));
        }
        for (a, b) in self.per_frame.iter_mut().zip(other.per_frame) {
            a.0 += b.0;
            a.1 += b.1;
            a.2 += b.2;
        }
    }

    /// Mean errors by frame of the sequence, mm: (frame, network, skinned, vertices).
    pub fn by_frame(&self) -> Vec<(usize, f64, f64, usize)> {
        self.per_frame
            .iter()
            .enumerate()
            .map(|(f, &(net, skin, n))| {
                let n1 = n.max(1) as f64;
                (f, net / n1 * 1e3, skin / n1 * 1e3, n)
            })
            .collect()
    }

    /// The pooled figures as the eval command prints them.
    pub fn summary(&self) -> serde_json::Value {
        let n = self.errors.len().max(1) as f64;
        let mut e = self.errors.clone();
        e.sort_by(f32::total_cmp);
        let p95 = e.get(e.len() * 95 / 100).copied().unwrap_or(0.0);
        let mean = e.iter().map(|&x| x as f64).sum::<f64>() / n;
        let nc = self.noise_count.max(1) as f64;
        serde_json::json!({
            "animnet_mean_mm": mean * 1e3,
            "animnet_p95_mm": p95 as f64 * 1e3,
            "skinned_mean_mm": self.skinned_sum / n * 1e3,
            "map_ceiling_mm": self.ceiling_sum / n * 1e3,
            "temporal_noise_mm": self.noise_sum.0 / nc * 1e3,
            "skinned_temporal_noise_mm": self.noise_sum.1 / nc * 1e3,
            "temporal_noise_raw_mm": self.noise_raw_sum.0 / nc * 1e3,
            "skinned_temporal_noise_raw_mm": self.noise_raw_sum.1 / nc * 1e3,
            "penetration_before": self.inside.0 as f64 / n,
            "penetration_after": self.inside.1 as f64 / n,
            "animnet_static_mm": self.static_sum.0 / n * 1e3,
            "animnet_dynamic_mm": self.dynamic_sum.0 / n * 1e3,
            "skinned_static_mm": self.static_sum.1 / n * 1e3,
            "skinned_dynamic_mm": self.dynamic_sum.1 / n * 1e3,
            "pointnet_mean_mm": (self.pointnet.1 > 0)
                .then(|| self.pointnet.0 / self.pointnet.1 as f64 * 1e3),
        })
    }
}

/// Mean over vertices and inner frames of |a − a_sim|, a the second difference of positions.
fn acceleration_gap(a: &[Vec<Vec3>], sim: &[Vec<Vec3>]) -> (f64, usize) {
    let (mut sum, mut n) = (0f64, 0usize);
    for t in 1..a.len().saturating_sub(1) {
        for v in 0..a[t].len() {
            let acc = a[t + 1][v] - 2.0 * a[t][v] + a[t - 1][v];
            let acc_sim = sim[t + 1][v] - 2.0 * sim[t][v] + sim[t - 1][v];
            sum += acc.distance(acc_sim) as f64;
            n += 1;
        }
    }
    (sum, n)
}

/// An autoregressive model's shift maps over a sequence's frames `samples`, one frame after
/// another as the runtime meets them: each frame's previous-frame channels (the last three of
/// its body input, the simulation's in the data) become the network's own raw residual of the
/// frame before, before any smoothing; the first frame keeps its own.
fn roll_out<'a>(
    model: &AnimModel,
    samples: impl IntoIterator<Item = &'a mut AnimSample>,
) -> Result<Vec<Vec<f32>>> {
    let mut pred = Vec::new();
    let mut last: Option<Vec<f32>> = None;
    for s in samples {
        if let Some(residual) = &last {
            let at = s.body.len() - residual.len();
            s.body[at..].copy_from_slice(residual);
        }
        let p = model.predict(&[s.input()])?.pop().expect("one map a frame");
        last = Some(masked_residual(&p, &s.skinned, &s.region));
        pred.push(p);
    }
    Ok(pred)
}

/// Evaluates `model` on sequence `seq` of `data` (its garment prepared on first use), and the
/// PointNet baseline `pointnet` beside it when given.
///
/// `keep` smooths the network's residual over the sequence's frames ([`smooth_residual`]; 0:
/// none), as the runtime does.
pub fn evaluate_sequence(
    model: &AnimModel,
    pointnet: Option<&PointModel>,
    data: &mut AnimDataset<'_>,
    seq: &Sequence,
    keep: f32,
) -> Result<SequenceFigures> {
    if let Some(why) = model.run.net.body_inputs_mismatch(data) {
        return Err(NetError::Input(why));
    }
    data.garment(seq.garment, &seq.shape)?;
    let frames = seq.poses.len();
    let mut rendered = {
        use rayon::prelude::*;
        let d = &*data;
        (0..frames)
            .into_par_iter()
            .map(|f| d.render_frame(seq, f).map_err(NetError::from))
            .collect::<Result<Vec<_>>>()?
    };
    let mut pred = if model.run.net.previous {
        roll_out(model, rendered.iter_mut().map(|r| &mut r.sample))?
    } else {
        let inputs: Vec<AnimInput<'_>> = rendered.iter().map(|r| r.sample.input()).collect();
        model.predict_sequence(&inputs)?
    };
    let mut previous: Option<Vec<f32>> = None;
    for (p, r) in pred.iter_mut().zip(&rendered) {
        previous = Some(smooth_residual(
            p,
            &r.sample.skinned,
            previous.as_deref(),
            keep,
        ));
    }
    let garment = data.prepared(seq.garment).expect("prepared above");
    let prep = &garment.prep;
    let layout = garment.maps.layout();
    let body_model = data.body_model();
    let tris = &body_model.mesh(MeshId::Body).triangles;
    let mut fig = SequenceFigures::default();
    if let Some(pn) = pointnet.filter(|_| matches!(layout, AnimLayout::Body(_))) {
        let all: Vec<u32> = (0..prep.rest.len() as u32).collect();
        let points: Vec<PointSample> = rendered
            .iter()
            .map(|r| point_features(body_model, &r.posed, prep, &r.skinned, &all))
            .collect();
        for (f, corr) in pn.predict(&points)?.iter().enumerate() {
            let offsets = point_offsets(&rendered[f].skinned, corr);
            for (o, t) in offsets.iter().zip(&seq.offsets[f]) {
                fig.pointnet.0 += o.distance(*t) as f64;
                fig.pointnet.1 += 1;
            }
        }
    }
    let (mut net_world, mut skin_world, mut sim_world) = (Vec::new(), Vec::new(), Vec::new());
    // The same before the collision resolve.
    let (mut net_raw, mut skin_raw_world) = (Vec::new(), Vec::new());
    let (mut net_errors, mut skin_errors) = (Vec::new(), Vec::new());
    for (f, frame) in rendered.into_iter().enumerate() {
        let RenderedFrame {
            sample,
            posed,
            skinned,
        } = frame;
        let inputs = FrameInputs {
            body: Vec::new(),
            skinned_map: sample.skinned,
            skinned,
        };
        let offsets = predicted_offsets(prep, layout, &pred[f], &inputs, model.run.net.residual);
        let truth = &seq.offsets[f];
        let ceiling = layout.read(prep, &sample.target);
        let mut this_frame = (0f64, 0f64, truth.len());
        for v in 0..truth.len() {
            let net = offsets[v].distance(truth[v]);
            fig.errors.push(net);
            this_frame.0 += net as f64;
            this_frame.1 += inputs.skinned[v].distance(truth[v]) as f64;
            fig.ceiling_sum += ceiling[v].distance(truth[v]) as f64;
        }
        fig.skinned_sum += this_frame.1;
        net_errors.push(offsets.iter().zip(truth).map(|(o, t)| *o - *t).collect());
        skin_errors.push(
            inputs
                .skinned
                .iter()
                .zip(truth)
                .map(|(o, t)| *o - *t)
                .collect::<Vec<_>>(),
        );
        fig.per_frame.push(this_frame);
        let raw = layout.world(body_model, &posed, prep, &offsets);
        let collider = MeshCollider::new(posed.mesh_positions(body_model, MeshId::Body), tris);
        let mut mine = raw.clone();
        let report = resolve_body_collisions(&mut mine, &collider, DEFAULT_EPSILON_M);
        let n = mine.len() as f32;
        fig.inside.0 += (report.inside_before * n).round() as usize;
        fig.inside.1 += (report.inside_after * n).round() as usize;
        // The skinned baseline goes through the same resolve, as the runtime's skinned
        // deformer does, so that both noises measure the pipeline's output.
        let skin_raw = layout.world(body_model, &posed, prep, &inputs.skinned);
        let mut skin = skin_raw.clone();
        resolve_body_collisions(&mut skin, &collider, DEFAULT_EPSILON_M);
        net_world.push(mine);
        net_raw.push(raw);
        skin_world.push(skin);
        skin_raw_world.push(skin_raw);
        sim_world.push(layout.world(body_model, &posed, prep, truth));
    }
    let (net_static, net_dynamic) = static_and_dynamic(&net_errors);
    let (skin_static, skin_dynamic) = static_and_dynamic(&skin_errors);
    fig.static_sum = (net_static, skin_static);
    fig.dynamic_sum = (net_dynamic, skin_dynamic);
    let (a, n) = acceleration_gap(&net_world, &sim_world);
    let (b, _) = acceleration_gap(&skin_world, &sim_world);
    fig.noise_sum = (a, b);
    fig.noise_raw_sum = (
        acceleration_gap(&net_raw, &sim_world).0,
        acceleration_gap(&skin_raw_world, &sim_world).0,
    );
    fig.noise_count = n;
    Ok(fig)
}

#[cfg(test)]
mod tests {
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

    /// The run of a plain AnimNet at 16² with two levels, for tests on made-up samples.
    fn tiny_plain_run() -> AnimNetRun {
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
    const TINY_TEXELS: usize = 16 * 16;

    /// `run`'s network, freshly initialised, on flex.
    fn fresh_model(run: &AnimNetRun) -> AnimModel {
        let device = Device::flex();
        AnimModel::from_parts(run.clone(), run.net.init(&device), &device)
    }

    /// Made-up values in [-1, 1) for `channels` maps of [`tiny_plain_run`]'s size, distinct
    /// for each `offset`.
    fn made_up_maps(channels: usize, offset: usize) -> Vec<f32> {
        (0..channels * TINY_TEXELS)
            .map(|i| (((i + offset) * 7919) % 101) as f32 / 50.0 - 1.0)
            .collect()
    }

    /// `count` made-up (rest, body, skinned) maps for `run`'s network, distinct for each.
    fn made_up_samples(run: &AnimNetRun, count: usize) -> Vec<[Vec<f32>; 3]> {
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
    fn inputs_of(samples: &[[Vec<f32>; 3]]) -> Vec<AnimInput<'_>> {
        samples
            .iter()
            .map(|[rest, body, skinned]| AnimInput {
                rest,
                body,
                skinned,
            })
            .collect()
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
    fn pooled_figures_add_up_frame_by_frame() {
        let mut a = SequenceFigures {
            per_frame: vec![(0.002, 0.004, 2)],
            ..Default::default()
        };
        a.add(SequenceFigures {
            per_frame: vec![(0.004, 0.002, 2), (0.003, 0.006, 1)],
            ..Default::default()
        });
        let rows = a.by_frame();
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].0, rows[0].3, rows[1].3), (0, 4, 1));
        assert!((rows[0].1 - 1.5).abs() < 1e-9 && (rows[0].2 - 1.5).abs() < 1e-9);
        assert!((rows[1].1 - 3.0).abs() < 1e-9 && (rows[1].2 - 6.0).abs() < 1e-9);
    }

    #[test]
    fn acceleration_gap_is_zero_for_a_copy_and_counts_inner_frames() {
        let a: Vec<Vec<Vec3>> = (0..4)
            .map(|t| vec![Vec3::splat((t * t) as f32); 2])
            .collect();
        assert_eq!(acceleration_gap(&a, &a), (0.0, 4));
        let mut b = a.clone();
        b[2][0].x += 1.0; // a bump: second differences change by 1 at t = 1 and -2 at t = 2
        let (sum, n) = acceleration_gap(&b, &a);
        assert_eq!(n, 4);
        assert!((sum - 3.0).abs() < 1e-9);
    }

    #[test]
    fn a_rollout_feeds_each_frame_the_networks_own_residual_of_the_frame_before() {
        let mut run = tiny_plain_run();
        run.net.previous = true;
        let model = fresh_model(&run);
        let texels = TINY_TEXELS;
        let fill = made_up_maps;
        // The left half of each map is the garment's region; the data's previous-frame
        // channels hold 9, which no rollout writes.
        let region: Vec<f32> = (0..texels).map(|t| ((t % 16) < 8) as u8 as f32).collect();
        let mut samples: Vec<AnimSample> = (0..4)
            .map(|k| {
                let mut body = fill(run.net.body_channels() - 3, 3 * k);
                body.extend(std::iter::repeat_n(9.0, 3 * texels));
                AnimSample {
                    rest: fill(2, k),
                    body,
                    skinned: fill(3, 5 * k),
                    target: vec![0.0; 3 * texels],
                    region: region.clone(),
                    loss_weights: region.clone(),
                }
            })
            .collect();
        let pred = roll_out(&model, samples.iter_mut()).unwrap();
        let tail = |s: &AnimSample| s.body[s.body.len() - 3 * texels..].to_vec();
        assert!(
            tail(&samples[0]).iter().all(|&v| v == 9.0),
            "the first frame keeps its own"
        );
        for f in 1..samples.len() {
            let fed = tail(&samples[f]);
            let before = &samples[f - 1];
            assert_eq!(
                fed,
                masked_residual(&pred[f - 1], &before.skinned, &before.region)
            );
            assert!(fed.iter().any(|&v| v != 0.0) && fed[8..16].iter().all(|&v| v == 0.0));
            // And the frame's map is the network's on exactly that input.
            assert_eq!(pred[f], model.predict(&[samples[f].input()]).unwrap()[0]);
        }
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
