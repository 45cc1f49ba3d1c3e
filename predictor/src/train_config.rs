//! What to train: [`TrainConfig`], the training settings (task, alpha, K, L_acc's norm, epochs
//! and early stopping, batch, learning rate, seed, shards, threads and backbone) that a trainer
//! runs and a checkpoint records.

use planner::Task;
use serde::{Deserialize, Serialize};

use crate::error::PredictorError;
use crate::loss::{AccNorm, LossConfig};
use crate::model::Backbone;
use crate::soft_utility::UtilityParams;

/// The most threads a trainer takes ([`TrainConfig::threads`]).
pub const MAX_THREADS: usize = 256;

/// Epochs without a new best validation loss after which training stops
/// ([`TrainConfig::patience`]): 3, PyTorch Lightning's `EarlyStopping` default (`patience=3`,
/// `min_delta=0`).
pub const DEFAULT_PATIENCE: usize = 3;

/// Training settings; the [`Default`] is the paper's (planning task).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// The task whose utility L_task uses (and whose examples the trainer takes).
    pub task: Task,
    /// Weight alpha of L_task (paper: 20; 0 gives TAP).
    pub alpha: f64,
    /// Number of samples K (paper: 6).
    pub k: usize,
    /// The norm of L_acc (paper: the whole trajectory's, [`AccNorm::Trajectory`]). Sidecars
    /// written before it was recorded read as [`AccNorm::Mean`], the norm they were trained
    /// with.
    #[serde(default = "AccNorm::legacy")]
    pub acc_norm: AccNorm,
    /// Epochs to train at most (paper: 20).
    pub epochs: usize,
    /// Early stopping: training stops after this many epochs in a row without a validation
    /// loss below the best so far (`None`: never; default [`DEFAULT_PATIENCE`]). Epochs
    /// without a validation loss neither improve nor count. The model kept is the last
    /// epoch's (as Lightning's `EarlyStopping` leaves it). Sidecars written before it was
    /// recorded read as `None`, as they were trained.
    #[serde(default)]
    pub patience: Option<usize>,
    /// Examples per batch (paper: 32); the last batch of an epoch may be smaller.
    pub batch: usize,
    /// Adam's learning rate (paper: 1e-3).
    pub lr: f64,
    /// The seed of every random choice.
    pub seed: u64,
    /// Softmax temperature of L_task (paper: 1; an extension, [`crate::loss`]).
    pub temperature: f64,
    /// Gaussian noise on the estimated utilities of L_task, as a fraction of their magnitude
    /// (the paper's robustness study: 0.25; 0: none). See [`crate::loss`].
    pub utility_noise: f64,
    /// Examples per gradient shard (default 16): each batch is split into shards of this size,
    /// whose gradients are computed separately (in parallel over `threads`) and summed in shard
    /// order before the Adam step. The result depends on the shard size (float sums in another
    /// order, and each shard's own dropout stream) but never on the thread count; a shard at
    /// least as large as the batch trains the batch as one graph. 16 was the fastest on one
    /// thread too (2.4-2.6 against 3.7-4.6 ms of CPU per step of 32 in one shard,
    /// `benches/results/speed.md`): a shard's graph stays in cache, and its largest tensor
    /// (16 x 3 plans x 960 offsets = 46k elements) below the 64k elements from which candle
    /// hands elementwise kernels to its own thread pool.
    pub shard: usize,
    /// Threads the shards of a batch run on (default 1; candle is fastest single-threaded on
    /// each of these small graphs, so parallelism comes from shards). Does not change results.
    pub threads: usize,
    /// The scene encoder (default: the paper's; `paper` in sidecars written before the field).
    pub backbone: Backbone,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            task: Task::Planning,
            alpha: 20.0,
            k: 6,
            acc_norm: AccNorm::Trajectory,
            epochs: 20,
            patience: Some(DEFAULT_PATIENCE),
            batch: 32,
            lr: 1e-3,
            seed: 0,
            temperature: 1.0,
            utility_noise: 0.0,
            shard: 16,
            threads: 1,
            backbone: Backbone::Paper,
        }
    }
}

impl TrainConfig {
    /// Checks the ranges: alpha finite and >= 0, k, epochs and batch >= 1, lr and temperature
    /// finite and > 0.
    pub fn validate(&self) -> Result<(), PredictorError> {
        let bad = |reason: String| Err(PredictorError::Config { reason });
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return bad(format!("alpha {} is not finite and >= 0", self.alpha));
        }
        if self.patience == Some(0) {
            return bad("patience 0 would stop before any epoch; leave it out for none".into());
        }
        if self.k == 0 || self.epochs == 0 || self.batch == 0 || self.shard == 0 {
            return bad(format!(
                "k {}, epochs {}, batch {} and shard {} must be >= 1",
                self.k, self.epochs, self.batch, self.shard
            ));
        }
        if !(1..=MAX_THREADS).contains(&self.threads) {
            return bad(format!(
                "threads {} is not in 1..={MAX_THREADS}",
                self.threads
            ));
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad(format!("learning rate {} is not finite and > 0", self.lr));
        }
        if !(self.utility_noise.is_finite() && self.utility_noise >= 0.0) {
            return bad(format!(
                "utility noise {} is not finite and >= 0",
                self.utility_noise
            ));
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return bad(format!(
                "temperature {} is not finite and > 0",
                self.temperature
            ));
        }
        Ok(())
    }

    /// The loss of this configuration, with the paper's utility parameters.
    pub fn loss_config(&self) -> LossConfig {
        LossConfig {
            task: self.task,
            acc_norm: self.acc_norm,
            alpha: self.alpha,
            temperature: self.temperature,
            params: UtilityParams::default(),
            utility_noise: self.utility_noise,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_sidecars_read_as_trained_with_the_mean_and_no_early_stopping() {
        // A training configuration as sidecars wrote it before the norm and patience existed.
        let old: TrainConfig = serde_json::from_str(r#"{"task":"planning","alpha":20.0,"k":6,"epochs":8,"batch":32,"lr":0.001,"seed":0,"temperature":1.0,"utility_noise":0.0,"shard":16,"threads":1}"#).unwrap();
        assert_eq!(old.acc_norm, AccNorm::Mean);
        assert_eq!(old.patience, None);
        // A new one round-trips, and the default is the paper's norm with early stopping.
        let new = TrainConfig::default();
        assert_eq!(new.acc_norm, AccNorm::Trajectory);
        assert_eq!(new.patience, Some(DEFAULT_PATIENCE));
        let text = serde_json::to_string(&new).unwrap();
        assert!(text.contains(r#""acc_norm":"trajectory""#), "{text}");
        assert_eq!(serde_json::from_str::<TrainConfig>(&text).unwrap(), new);
        let zero = TrainConfig {
            patience: Some(0),
            ..TrainConfig::default()
        };
        assert!(zero.validate().is_err());
    }
}
