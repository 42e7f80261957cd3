//! The arguments the training commands share: [`RunArgs`] for all four, [`AnimRunArgs`] for
//! those on a generated dataset (`train animnet`, `train pointnet`, `train infernet`).

use crate::cli::train::{Progress, check_schedule};
use clap::Args;
use deepcloth::Result;
use deepcloth_nets::animnet_train::{AnimNetTrainConfig, manifest_sha256};
use std::path::PathBuf;

/// Data, run folder, schedule, checkpoints and backend of a training run.
#[derive(Debug, Args)]
pub struct AnimRunArgs {
    /// The dataset folders (made by `deepcloth dataset`), comma-separated: parts generated with
    /// different seeds train together.
    #[arg(long, value_delimiter = ',', required = true)]
    pub data: Vec<PathBuf>,
    /// Run folder, resume, backend and pacing.
    #[command(flatten)]
    pub run: RunArgs,
    /// Optimiser steps in all.
    #[arg(long, default_value_t = 4000)]
    pub steps: u64,
    /// Samples a step.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Seed of the initialisation, the batch order and the validation subset.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Validation samples (a seeded subset of the validation split's frames).
    #[arg(long, default_value_t = 256)]
    pub val_samples: usize,
    /// Decoupled weight decay (AdamW); 0 trains with plain Adam.
    #[arg(long, default_value_t = 0.0)]
    pub weight_decay: f64,
}

/// What every training command shares: where the run lives, whether it goes on, the backend,
/// and how it is paced (flattened into `train paramnet` and into [`AnimRunArgs`]).
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Run folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Go on from the run's last checkpoint (the other arguments must be the run's own).
    #[arg(long)]
    pub resume: bool,
    /// Backend: flex (CPU) or wgpu (GPU; needs the `wgpu` feature).
    #[arg(long, default_value = "flex")]
    pub device: String,
    /// Minutes between checkpoints.
    #[arg(long, default_value_t = 5.0)]
    pub checkpoint_minutes: f64,
    /// End this part of the run after this many minutes (with a checkpoint).
    #[arg(long)]
    pub minutes: Option<f64>,
}

impl AnimRunArgs {
    /// Refuses a schedule that cannot run.
    pub fn check(&self) -> Result<()> {
        check_schedule(
            self.batch,
            self.steps,
            self.lr,
            self.run.minutes,
            self.run.checkpoint_minutes,
        )?;
        if !(self.weight_decay >= 0.0 && self.weight_decay.is_finite()) {
            return Err(deepcloth::Error::InvalidArgument(format!(
                "--weight-decay must be zero or positive, not {}",
                self.weight_decay
            )));
        }
        Ok(())
    }

    /// The training configuration these arguments give (the rest at its defaults).
    pub fn train_config(&self) -> AnimNetTrainConfig {
        AnimNetTrainConfig {
            steps: self.steps,
            batch: self.batch,
            lr: self.lr,
            seed: self.seed,
            val_samples: self.val_samples,
            checkpoint_minutes: self.run.checkpoint_minutes,
            weight_decay: self.weight_decay,
            ..Default::default()
        }
    }

    /// sha256 of each dataset's manifest, in order.
    pub fn manifest_sha256s(&self) -> Result<Vec<String>> {
        Ok(self
            .data
            .iter()
            .map(|d| manifest_sha256(d))
            .collect::<std::result::Result<_, _>>()?)
    }

    /// The progress bar of the run.
    pub fn progress(&self) -> Progress {
        Progress::new(self.steps, self.run.minutes)
    }
}
