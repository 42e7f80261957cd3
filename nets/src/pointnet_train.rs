//! Training the PointNet baseline on AnimNet's data: the same (dataset, sequence, frame)
//! entries in the same seeded batch order and the same validation subset, each frame as point
//! sets ([`point_samples`](deepcloth::dataset::point_samples)). A training sample takes a
//! seeded subset of its garment's vertices (their count bounds a step's cost); validation and
//! evaluation take every vertex.
//!
//! A run folder holds what an AnimNet run's does: `run.json`, `metrics.jsonl`, `checkpoints/`,
//! and at the end `model.bpk`.

use crate::animnet_train::{
    AnimDataRecipe, AnimEntries, AnimMetricsLine, AnimNetTrainConfig, Entry, batch_entries,
    check_data, step_seed,
};
use crate::error::{NetError, Result};
use crate::pointnet::{PointNet, PointNetConfig, pointnet_loss};
use crate::train_loop::{
    RunPacing, StepReport, TrainState, TrainTask, load_run, load_weights, open_run, run_steps,
};
use burn::prelude::*;
use deepcloth::dataset::AnimDataset;
use deepcloth::dataset::{BODY_POINT_FEATURES, BODY_POINTS, GARMENT_POINT_FEATURES, PointSample};
use rand::SeedableRng;
use std::path::{Path, PathBuf};

/// Everything that defines a baseline run (`run.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PointNetRun {
    /// The network.
    pub net: PointNetConfig,
    /// The training (AnimNet's fields).
    pub train: AnimNetTrainConfig,
    /// Garment points a training sample (a seeded subset of its vertices).
    pub points: usize,
    /// The data (AnimNet's recipe; its encoding is unused).
    pub data: AnimDataRecipe,
}

/// A batch of point samples: (garment points, body points, targets, mask of real points).
pub type PointBatch = (Tensor<3>, Tensor<3>, Tensor<3>, Tensor<3>);

/// Stacks point samples on `device`, padding each garment to the batch's largest by repeating
/// its points (max pooling ignores repeats; the mask leaves them out of the loss). Samples
/// without a target get a zero one.
pub fn stack_points(samples: &[PointSample], device: &Device) -> Result<PointBatch> {
    let n = samples.iter().map(PointSample::points).max().unwrap_or(0);
    if n == 0 {
        return Err(NetError::Input("a batch of garments without points".into()));
    }
    let b = samples.len();
    let mut garment = Vec::with_capacity(b * n * GARMENT_POINT_FEATURES);
    let mut body = Vec::with_capacity(b * BODY_POINTS * BODY_POINT_FEATURES);
    let mut target = Vec::with_capacity(b * n * 3);
    let mut mask = Vec::with_capacity(b * n);
    for s in samples {
        let m = s.points();
        if m == 0
            || s.garment.len() != m * GARMENT_POINT_FEATURES
            || s.body.len() != BODY_POINTS * BODY_POINT_FEATURES
            || !(s.target.is_empty() || s.target.len() == 3 * m)
        {
            return Err(NetError::Input(format!(
                "a point sample of {m} points with {} garment, {} body and {} target values",
                s.garment.len(),
                s.body.len(),
                s.target.len()
            )));
        }
        if let Some(i) = s.garment.iter().chain(&s.body).position(|x| !x.is_finite()) {
            return Err(NetError::Input(format!("point value {i} is not finite")));
        }
        for i in 0..n {
            let k = i % m;
            let row = &s.garment[k * GARMENT_POINT_FEATURES..(k + 1) * GARMENT_POINT_FEATURES];
            garment.extend_from_slice(row);
            if s.target.is_empty() {
                target.extend([0.0; 3]);
            } else {
                target.extend_from_slice(&s.target[3 * k..3 * k + 3]);
            }
            mask.push((i < m) as u8 as f32);
        }
        body.extend_from_slice(&s.body);
    }
    let t =
        |data: Vec<f32>, shape: [usize; 3]| Tensor::from_data(TensorData::new(data, shape), device);
    Ok((
        t(garment, [b, n, GARMENT_POINT_FEATURES]),
        t(body, [b, BODY_POINTS, BODY_POINT_FEATURES]),
        t(target, [b, n, 3]),
        t(mask, [b, n, 1]),
    ))
}

/// The baseline with the run that made it.
#[derive(Debug)]
pub struct PointModel {
    /// The run's configuration.
    pub run: PointNetRun,
    /// The network (no autodiff).
    pub net: PointNet,
    /// The device it runs on.
    pub device: Device,
}

impl PointModel {
    /// Loads the model in `dir` (`run.json`, `model.bpk`) onto `device`.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        let (run, path): (PointNetRun, _) = load_run(
            dir,
            "train one with `deepcloth train pointnet --data DIR --out RUN`",
        )?;
        run.net.validate().map_err(|e| NetError::run(dir, e))?;
        let net = load_weights(run.net.init(device), &path)?;
        Ok(PointModel {
            run,
            net,
            device: device.clone(),
        })
    }

    /// Per-point corrections (`[N, 3]` each, shift units) for `samples`, a few at a time.
    pub fn predict(&self, samples: &[PointSample]) -> Result<Vec<Vec<f32>>> {
        let mut out = Vec::with_capacity(samples.len());
        for chunk in samples.chunks(8) {
            let (g, b, _, _) = stack_points(chunk, &self.device)?;
            let n = g.dims()[1];
            let data: Vec<f32> = self
                .net
                .forward(g, b)
                .into_data()
                .try_into_vec()
                .map_err(|e| NetError::Input(format!("{e:?}")))?;
            for (s, rows) in chunk.iter().zip(data.chunks(3 * n)) {
                out.push(rows[..3 * s.points()].to_vec());
            }
        }
        Ok(out)
    }
}

/// A seeded subset of `points` of a garment's `n` vertices (all of them when fewer), sorted.
fn vertex_subset(n: usize, points: usize, seed: u64) -> Vec<u32> {
    if n <= points {
        return (0..n as u32).collect();
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut v: Vec<u32> = rand::seq::index::sample(&mut rng, n, points)
        .into_iter()
        .map(|i| i as u32)
        .collect();
    v.sort_unstable();
    v
}

fn point_frames(
    entries: &mut AnimEntries<'_, '_>,
    idx: &[Entry],
    points: Option<usize>,
    seed: u64,
) -> Result<Vec<PointSample>> {
    entries.frames(idx, |d, q, f, i| {
        let subset = points.map(|p| {
            let n = d.prepared(q.garment).map_or(0, |g| g.prep.rest.len());
            vertex_subset(n, p, seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
        });
        d.point_sample(q, f, subset.as_deref())
    })
}

struct PointNetTask<'a, 'd, 'm> {
    run: &'a PointNetRun,
    entries: AnimEntries<'d, 'm>,
    val: Vec<PointSample>,
    device: Device,
}

/// Mean loss of `net` over `samples` and that of the skinned garment (a zero correction).
fn evaluate(net: &PointNet, samples: &[PointSample], device: &Device) -> Result<(f32, f32)> {
    let (mut net_sum, mut skin_sum, mut n) = (0f64, 0f64, 0usize);
    for chunk in samples.chunks(8) {
        let (g, b, target, mask) = stack_points(chunk, device)?;
        // The skinned offsets are the garment features' last three columns.
        let skinned = g.clone().slice([
            0..chunk.len(),
            0..g.dims()[1],
            GARMENT_POINT_FEATURES - 3..GARMENT_POINT_FEATURES,
        ]);
        let pred = skinned.clone() + net.forward(g, b);
        let w = chunk.len() as f64;
        net_sum +=
            pointnet_loss(pred, target.clone(), mask.clone()).into_scalar::<f32>() as f64 * w;
        skin_sum += pointnet_loss(skinned, target, mask).into_scalar::<f32>() as f64 * w;
        n += chunk.len();
    }
    let m = |s: f64| (s / n.max(1) as f64) as f32;
    Ok((m(net_sum), m(skin_sum)))
}

impl TrainTask for PointNetTask<'_, '_, '_> {
    type Net = PointNet;

    fn pacing(&self) -> &dyn RunPacing {
        &self.run.train
    }

    fn batch_loss(
        &mut self,
        net: &PointNet,
        step: u64,
        device: &Device,
    ) -> Result<(Tensor<1>, Vec<f64>, usize)> {
        let idx = batch_entries(&self.entries.train, &self.run.train, step);
        let seed = step_seed(&self.run.train, step);
        let samples = point_frames(&mut self.entries, &idx, Some(self.run.points), seed)?;
        let (g, b, target, mask) = stack_points(&samples, device)?;
        let skinned = g.clone().slice([
            0..samples.len(),
            0..g.dims()[1],
            GARMENT_POINT_FEATURES - 3..GARMENT_POINT_FEATURES,
        ]);
        let loss = pointnet_loss(skinned + net.forward(g, b), target, mask);
        let total = loss.clone().into_scalar::<f32>() as f64;
        Ok((loss, vec![total], idx.len()))
    }

    fn validate(&mut self, net: &PointNet) -> Result<Option<Vec<f64>>> {
        if self.val.is_empty() {
            return Ok(None);
        }
        let (l, skinned) = evaluate(net, &self.val, &self.device)?;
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

/// Trains (or resumes) the baseline run in `dir` on `data` (the run's datasets, opened without
/// motion maps). As [`crate::animnet_train::train`].
pub fn train(
    dir: &Path,
    run: &PointNetRun,
    data: &mut [AnimDataset<'_>],
    device: &Device,
    resume: bool,
    on_step: &mut dyn FnMut(&StepReport),
    stop: &dyn Fn() -> bool,
) -> Result<Option<(TrainState, PathBuf)>> {
    run.net.validate().map_err(|e| NetError::run(dir, e))?;
    if run.points == 0 {
        return Err(NetError::run(
            dir,
            "a training sample needs at least one point",
        ));
    }
    check_data(dir, &run.data, None, data)?;
    let kind = run.data.garment_kind()?;
    let entries = AnimEntries::new(data, kind, run.train.val_samples, run.train.seed)?;
    let ad = device.clone().autodiff();
    ad.seed(run.train.seed);
    let (net, optim, state) =
        open_run(dir, run, run.net.init(&ad), resume, run.train.weight_decay)?;
    let mut task = PointNetTask {
        run,
        val: Vec::new(),
        entries,
        device: device.clone(),
    };
    let val_idx = task.entries.val.clone();
    task.val = point_frames(&mut task.entries, &val_idx, None, 0)?;
    let Some((valid, state)) = run_steps(dir, &mut task, net, optim, state, &ad, on_step, stop)?
    else {
        return Ok(None);
    };
    Ok(Some((state, crate::train_loop::save_model(valid, dir)?)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(points: usize, value: f32) -> PointSample {
        PointSample {
            garment: vec![value; points * GARMENT_POINT_FEATURES],
            body: vec![0.0; BODY_POINTS * BODY_POINT_FEATURES],
            target: vec![value; points * 3],
            vertices: (0..points as u32).collect(),
        }
    }

    #[test]
    fn stacking_pads_by_repeating_and_masks_the_padding() {
        let device = Device::flex();
        let (g, _, t, m) = stack_points(&[sample(2, 1.0), sample(3, 2.0)], &device).unwrap();
        assert_eq!(g.dims(), [2, 3, GARMENT_POINT_FEATURES]);
        let mask: Vec<f32> = m.into_data().try_into_vec().unwrap();
        assert_eq!(mask, vec![1.0, 1.0, 0.0, 1.0, 1.0, 1.0]);
        let target: Vec<f32> = t.into_data().try_into_vec().unwrap();
        assert_eq!(
            target[6..9],
            [1.0; 3],
            "the padding repeats the first point"
        );
        let mut bad = sample(2, 1.0);
        bad.garment[0] = f32::NAN;
        assert!(stack_points(&[bad], &device).is_err());
        assert!(stack_points(&[], &device).is_err());
    }

    #[test]
    fn vertex_subsets_are_seeded_sorted_and_bounded() {
        let a = vertex_subset(100, 10, 7);
        assert_eq!(a, vertex_subset(100, 10, 7));
        assert_eq!(a.len(), 10);
        assert!(a.windows(2).all(|w| w[0] < w[1]) && a.iter().all(|&v| v < 100));
        assert_ne!(a, vertex_subset(100, 10, 8));
        assert_eq!(vertex_subset(5, 10, 1), vec![0, 1, 2, 3, 4]);
    }
}
