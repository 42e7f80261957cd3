//! The training loop the networks share: a run folder (`run.json`, `metrics.jsonl`,
//! `checkpoints/`), resume from the last checkpoint with the same `run.json` only, Adam steps
//! on a task's batch loss, a metrics line every 20 steps and at each validation, checkpoints
//! at least every few minutes and at the end, and a stop flag polled between steps. What a
//! task trains on, and how its loss and metrics read, is the task's ([`TrainTask`]).

use crate::checkpoint;
use crate::error::{NetError, Result};
use burn::module::Module;
use burn::optim::{AdamConfig, AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use serde::{Serialize, de::DeserializeOwned};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// Steps between metrics lines (validation steps write one too).
pub const METRICS_EVERY: u64 = 20;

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
    /// Sums of the task's loss terms since the last metrics line, and their steps: kept so
    /// that a resumed run logs exactly what an uninterrupted one does.
    #[serde(default)]
    pub pending: (Vec<f64>, u32),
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

/// The cosine learning rate with a linear warm-up both networks use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CosineSchedule {
    /// Steps in all.
    pub steps: u64,
    /// Peak rate, reached after `warmup` steps.
    pub lr: f64,
    /// Rate at the last step.
    pub lr_min: f64,
    /// Linear warm-up steps.
    pub warmup: u64,
}

impl CosineSchedule {
    /// The learning rate at `step` (0-based).
    pub fn at(&self, step: u64) -> f64 {
        if step < self.warmup {
            return self.lr * (step + 1) as f64 / self.warmup as f64;
        }
        let span = self.steps.saturating_sub(self.warmup).max(1) as f64;
        let t = ((step - self.warmup) as f64 / span).min(1.0);
        self.lr_min + 0.5 * (self.lr - self.lr_min) * (1.0 + (std::f64::consts::PI * t).cos())
    }
}

/// One network's training: its batches, loss and metrics.
pub trait TrainTask {
    /// The network.
    type Net: Module;
    /// How the run is paced (its training configuration).
    fn pacing(&self) -> &dyn RunPacing;
    /// The loss of batch `step` on the autodiff device `device`: the total to back-propagate,
    /// the terms to log (the total first), and the batch's samples.
    fn batch_loss(
        &mut self,
        net: &Self::Net,
        step: u64,
        device: &Device,
    ) -> Result<(Tensor<1>, Vec<f64>, usize)>;
    /// Whether the run may stop (and checkpoint) before step `step`: a task whose steps carry
    /// state from one to the next in memory says no inside such a run of steps.
    fn may_stop_before(&self, _step: u64) -> bool {
        true
    }
    /// Validation terms (the total first) of the plain network, or none without a validation
    /// set.
    fn validate(&mut self, net: &Self::Net) -> Result<Option<Vec<f64>>>;
    /// A metrics line (one JSON object): steps done, wall time, learning rate, the mean
    /// training terms since the last line, and the validation terms on validation steps.
    fn metrics_line(
        &self,
        step: u64,
        wall_s: f64,
        lr: f64,
        train: &[f64],
        val: Option<&[f64]>,
    ) -> Result<String>;
}

/// How a run is paced: what every network's training configuration says beside its own
/// settings.
pub trait RunPacing {
    /// The schedule (its `steps` is the run's length).
    fn schedule(&self) -> CosineSchedule;
    /// Steps between validations.
    fn val_every(&self) -> u64;
    /// Minutes between checkpoints, at most.
    fn checkpoint_minutes(&self) -> f64;
}

/// The optimiser of a run: Adam, or AdamW (decoupled weight decay, Loshchilov and Hutter
/// 2019) when `weight_decay` is above zero, so runs without it step exactly as before.
pub fn optimizer(weight_decay: f64) -> ModuleOptimizer {
    if weight_decay > 0.0 {
        AdamWConfig::new()
            .with_weight_decay(weight_decay as f32)
            .init()
    } else {
        AdamConfig::new().init()
    }
}

/// Opens the run folder `dir` for `run`: a new run writes `run.json`; `resume` loads the last
/// checkpoint into `net` (refusing a different `run.json`) and drops the metrics lines after it.
/// The optimiser is [`optimizer`]`(weight_decay)`.
pub fn open_run<R, M>(
    dir: &Path,
    run: &R,
    net: M,
    resume: bool,
    weight_decay: f64,
) -> Result<(M, ModuleOptimizer, TrainState)>
where
    R: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug,
    M: Module,
{
    let run_path = dir.join("run.json");
    let optim = optimizer(weight_decay);
    match (resume, checkpoint::latest(dir)?) {
        (true, Some(ckpt)) => {
            let bytes = std::fs::read(&run_path).map_err(|e| deepcloth::Error::io(&run_path, e))?;
            let stored: R = serde_json::from_slice(&bytes)
                .map_err(|e| NetError::run(&run_path, format!("run.json: {e}")))?;
            if &stored != run {
                return Err(NetError::run(
                    &run_path,
                    format!("the run was started as {stored:?}; resume it with the same arguments"),
                ));
            }
            let (net, optim, state): (M, ModuleOptimizer, TrainState) =
                checkpoint::load(&ckpt, net, optim)?;
            truncate_metrics(&dir.join("metrics.jsonl"), state.step)?;
            Ok((net, optim, state))
        }
        (false, Some(_)) => Err(NetError::run(
            dir,
            "holds a run already: pass --resume to go on, or choose another folder",
        )),
        (_, None) => {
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
            Ok((net, optim, TrainState::default()))
        }
    }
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
            serde_json::from_str::<serde_json::Value>(l)
                .ok()
                .and_then(|v| v["step"].as_u64())
                .is_some_and(|s| s <= step)
        })
        .map(|l| format!("{l}\n"))
        .collect();
    deepcloth::io::write_atomic(path, kept.as_bytes())?;
    Ok(())
}

/// Runs `task` from `state` to its last step on the autodiff device `ad`, writing metrics and
/// checkpoints into `dir`. Returns the trained network (plain) and the final state, or `None`
/// when `stop` turned true (the run is checkpointed first).
#[allow(clippy::too_many_arguments)]
pub fn run_steps<T: TrainTask>(
    dir: &Path,
    task: &mut T,
    mut net: T::Net,
    mut optim: ModuleOptimizer,
    mut state: TrainState,
    ad: &Device,
    on_step: &mut dyn FnMut(&StepReport),
    stop: &dyn Fn() -> bool,
) -> Result<Option<(T::Net, TrainState)>> {
    let pacing = task.pacing();
    let (schedule, val_every, checkpoint_minutes) = (
        pacing.schedule(),
        pacing.val_every(),
        pacing.checkpoint_minutes(),
    );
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
    while state.step < schedule.steps {
        if stop() && task.may_stop_before(state.step) {
            state.wall_s = wall_before + part_start.elapsed().as_secs_f64();
            checkpoint::save(dir, state.step, &net, &optim, &state)?;
            return Ok(None);
        }
        let (loss, terms, samples) = task.batch_loss(&net, state.step, ad)?;
        let total = terms.first().copied().unwrap_or(f64::NAN);
        if !total.is_finite() {
            return Err(NetError::run(
                dir,
                format!("the loss is not finite at step {}; lower --lr", state.step),
            ));
        }
        let acc = &mut state.pending;
        if acc.0.len() != terms.len() {
            acc.0 = vec![0.0; terms.len()];
        }
        for (a, t) in acc.0.iter_mut().zip(&terms) {
            *a += t;
        }
        acc.1 += 1;
        let lr = schedule.at(state.step);
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(lr, net, grads);
        state.step += 1;
        state.samples += samples as u64;
        part_samples += samples as u64;
        state.wall_s = wall_before + part_start.elapsed().as_secs_f64();
        let validate = state.step.is_multiple_of(val_every) || state.step == schedule.steps;
        let mut val = None;
        if validate || state.step.is_multiple_of(METRICS_EVERY) {
            let acc = std::mem::take(&mut state.pending);
            let n = acc.1.max(1) as f64;
            let means: Vec<f64> = acc.0.iter().map(|s| s / n).collect();
            let val_terms = if validate {
                task.validate(&net.valid())?
            } else {
                None
            };
            if let Some(v) = &val_terms {
                let t = v[0] as f32;
                state.best_val = Some(state.best_val.map_or(t, |b| b.min(t)));
                val = Some(t);
            }
            let line =
                task.metrics_line(state.step, state.wall_s, lr, &means, val_terms.as_deref())?;
            writeln!(metrics, "{line}").map_err(|e| deepcloth::Error::io(&metrics_path, e))?;
        }
        on_step(&StepReport {
            step: state.step,
            steps: schedule.steps,
            loss: total as f32,
            samples_per_s: part_samples as f64 / part_start.elapsed().as_secs_f64().max(1e-9),
            val,
        });
        if last_ckpt.elapsed().as_secs_f64() >= checkpoint_minutes * 60.0
            && task.may_stop_before(state.step)
        {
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
    Ok(Some((net.valid(), state)))
}

/// The lines of a run folder's `metrics.jsonl`, as `T` (each task's own line type).
pub fn read_metrics<T: DeserializeOwned>(run: &Path) -> Result<Vec<T>> {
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

/// A trained model's `run.json` (as `R`) and the path of its `model.bpk`, which must exist
/// (`hint` says how to make one).
pub fn load_run<R: DeserializeOwned>(dir: &Path, hint: &str) -> Result<(R, std::path::PathBuf)> {
    let path = dir.join("model.bpk");
    if !path.exists() {
        return Err(deepcloth::Error::MissingAsset {
            path,
            hint: hint.into(),
        }
        .into());
    }
    let run_path = dir.join("run.json");
    let bytes = std::fs::read(&run_path).map_err(|e| deepcloth::Error::io(&run_path, e))?;
    let run =
        serde_json::from_slice(&bytes).map_err(|e| NetError::run(&run_path, e.to_string()))?;
    Ok((run, path))
}

/// Saves a trained network as the run's `model.bpk`; returns its path.
pub fn save_model<M: Module>(net: M, dir: &Path) -> Result<std::path::PathBuf> {
    let model = dir.join("model.bpk");
    net.save_file(&model)
        .map_err(|e| NetError::record(&model, format!("{e:?}")))?;
    Ok(model)
}

/// `net` with the weights of the record at `path`.
pub fn load_weights<M: Module>(net: M, path: &Path) -> Result<M> {
    net.try_load_file(path)
        .map_err(|e| NetError::record(path, format!("{e:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_schedule_warms_up_and_decays() {
        let c = CosineSchedule {
            steps: 1100,
            lr: 1e-3,
            lr_min: 1e-5,
            warmup: 100,
        };
        assert!((c.at(0) - 1e-5).abs() < 1e-12);
        assert!((c.at(99) - 1e-3).abs() < 1e-12);
        assert!((c.at(100) - 1e-3).abs() < 1e-12);
        assert!((c.at(600) - 0.5 * (1e-3 + 1e-5)).abs() < 1e-9);
        assert!((c.at(1100) - 1e-5).abs() < 1e-12);
    }

    #[test]
    fn weight_decay_shrinks_weights_by_the_rate_times_the_decay_and_adam_alone_does_not() {
        use burn::nn::{Linear, LinearConfig};
        let ad = Device::flex().autodiff();
        let step = |weight_decay: f64| -> (Vec<f32>, Vec<f32>) {
            let net: Linear = LinearConfig::new(3, 2).init(&ad);
            let before: Vec<f32> = net.weight.val().into_data().try_to_vec::<f32>().unwrap();
            // A loss whose gradient is zero: only the decay can move the weights.
            let x = Tensor::<2>::ones([1, 3], &ad);
            let loss = net.forward(x).sum() * 0.0;
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            let net = optimizer(weight_decay).step(0.1, net, grads);
            (
                before,
                net.weight.val().into_data().try_to_vec::<f32>().unwrap(),
            )
        };
        let (before, after) = step(0.5);
        for (b, a) in before.iter().zip(&after) {
            assert!((a - b * (1.0 - 0.1 * 0.5)).abs() < 1e-6, "{b} -> {a}");
        }
        let (before, after) = step(0.0);
        assert_eq!(before, after);
    }
}
