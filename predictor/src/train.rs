//! Training (paper, Sec. V-A "Model details"): Adam at lr 1e-3, batch 32, 20 epochs, K = 6,
//! alpha = 20 (alpha = 0 trains TAP), with a checkpoint after every epoch and exact resumption.
//!
//! Determinism: the initial weights, each epoch's shuffle and each batch's dropout masks come
//! from their own seeded streams ([`crate::nn::seed`]), so epoch e always sees the same order and
//! masks whether the run started at epoch 0 or resumed at e. Together with Adam's moments in
//! the checkpoint, training 2 epochs, stopping and resuming for 2 more gives the weights of 4
//! epochs in one go.
//!
//! Threads: candle's operations on these small tensors are fastest on one thread (its own
//! thread pools only add contention on a busy machine, measured about 1.8x slower on 2 cores),
//! so every trainer runs its steps on a private rayon pool of [`TrainConfig::threads`] threads
//! (default 1) and parallelises over the shards of a batch ([`TrainConfig::shard`]): each
//! shard is its own graph on one thread, and the shards' gradients are summed in shard order,
//! so the thread count never changes the result. Run several trainers (seeds, alphas) side by
//! side for more parallelism. The hook runs on the caller's thread.
//!
//! Early stopping ([`TrainConfig::patience`]): [`Trainer::fit`] stops once that many epochs in
//! a row brought no validation loss below the best so far. Whether to stop is read from the
//! history alone ([`Trainer::stops_early`]), which the checkpoint keeps, so a resumed training
//! stops where an uninterrupted one would.
//!
//! The per-epoch [`Hook`] runs after each epoch's training and before its checkpoint: the caller
//! validates there (with [`Trainer::evaluate_loss`], or with [`Trainer::predictor`] and the
//! planner's AUC) and returns the [`ValidationMetrics`] that go into the epoch's
//! [`EpochMetrics`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use candle_core::Tensor;
use candle_core::backprop::GradStore;
use candle_nn::{VarBuilder, VarMap};
use planner::Task;
use rand::seq::SliceRandom;
use rayon::prelude::*;

use crate::batch::{Batch, TrainExample};
use crate::checkpoint::{self, CheckpointMeta, FORMAT};
use crate::error::PredictorError;
use crate::learned::LearnedPredictor;
use crate::loss::{LossConfig, LossValues, loss};
use crate::metrics::EpochMetrics;
use crate::model::{Backbone, Head, ModelConfig, TipModel};
use crate::nn::adam::{Adam, AdamConfig};
use crate::nn::host::with_host;
use crate::nn::init::{SeededInit, sorted_vars};
use crate::nn::seed::{self, Stream};
use crate::train_config::TrainConfig;
use crate::validation::ValidationMetrics;

/// The per-epoch callback: sees the trainer after the epoch's training and the epoch's
/// metrics, returns what it measured on the validation set (or `None`) to record. An error
/// stops training after the epoch's checkpoint is written ([`PredictorError::Hook`]).
pub type Hook<'a> = dyn FnMut(
        &Trainer,
        &EpochMetrics,
    ) -> Result<Option<ValidationMetrics>, Box<dyn std::error::Error + Send + Sync>>
    + 'a;

/// A model in training: its variables, the optimizer, and the history so far.
pub struct Trainer {
    config: TrainConfig,
    model_config: ModelConfig,
    varmap: VarMap,
    model: TipModel,
    adam: Adam,
    epochs_done: usize,
    history: Vec<EpochMetrics>,
    checkpoint: Option<PathBuf>,
    pool: Arc<rayon::ThreadPool>,
}

impl Trainer {
    /// A fresh model (weights from the seed) for `config` with the shape `model`. Errors when a
    /// configuration is out of range or they disagree (K, or joint vs the task).
    pub fn new(config: TrainConfig, model: ModelConfig) -> Result<Self, PredictorError> {
        config.validate()?;
        model.validate()?;
        if model.k != config.k
            || !model.head.serves(config.task)
            || model.backbone.kind() != config.backbone
        {
            return Err(PredictorError::Config {
                reason: format!(
                    "model (k {}, {} head, {} backbone) does not fit training (k {}, task {}, {} backbone)",
                    model.k,
                    model.head.name(),
                    model.backbone.kind(),
                    config.k,
                    config.task,
                    config.backbone
                ),
            });
        }
        let varmap = VarMap::new();
        let vb = SeededInit::var_builder(&varmap, seed::rng(config.seed, Stream::Init));
        let tip = TipModel::new(&model, vb)?;
        let adam = Adam::new(
            sorted_vars(&varmap)?,
            AdamConfig {
                lr: config.lr,
                ..AdamConfig::default()
            },
        )?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(config.threads)
            .thread_name(|_| "tip-train".into())
            .build()?;
        Ok(Self {
            config,
            model_config: model,
            varmap,
            model: tip,
            adam,
            epochs_done: 0,
            history: Vec::new(),
            checkpoint: None,
            pool: Arc::new(pool),
        })
    }

    /// A fresh model of the configured backbone ([`ModelConfig::of_backbone`]) sized for
    /// `examples` (their T_p, T_f and, for a joint model, agent count). Errors when there are
    /// no examples or they are of the wrong kind for the task.
    pub fn for_examples<E: TrainExample>(
        config: TrainConfig,
        examples: &[E],
    ) -> Result<Self, PredictorError> {
        let first = check_kind(&config, examples)?;
        let mut model = ModelConfig::of_backbone(
            config.backbone,
            config.task,
            config.k,
            first.observed_steps(),
            first.future_steps(),
        );
        if let Head::Joint { agents } = &mut model.head {
            *agents = first.agents();
        }
        Self::new(config, model)
    }

    /// Writes a checkpoint to `path` (and its sidecar) after every epoch of [`Trainer::fit`].
    pub fn with_checkpoint(mut self, path: impl Into<PathBuf>) -> Self {
        self.checkpoint = Some(path.into());
        self
    }

    /// The trainer saved at `path`, ready to go on from its last epoch (and to keep writing
    /// checkpoints there). Errors naming the file when a file is missing or malformed, the two
    /// disagree, or the weights do not fit the recorded model.
    pub fn resume(path: impl AsRef<Path>) -> Result<Self, PredictorError> {
        let path = path.as_ref();
        let (meta, tensors) = checkpoint::read(path)?;
        let ckpt_err = |reason: String| PredictorError::Checkpoint {
            path: path.to_path_buf(),
            reason,
        };
        let mut trainer = Self::new(meta.train.clone(), meta.model.clone())
            .map_err(|e| ckpt_err(e.to_string()))?;
        let vars = sorted_vars(&trainer.varmap)?;
        let names: Vec<&String> = vars.iter().map(|v| &v.0).collect();
        if names
            .iter()
            .map(|n| n.as_str())
            .ne(meta.weights.iter().map(String::as_str))
        {
            return Err(ckpt_err(format!(
                "variables {:?} do not match the model's {names:?}",
                meta.weights
            )));
        }
        for (name, var) in &vars {
            let t = tensors
                .get(name)
                .ok_or_else(|| ckpt_err(format!("no tensor {name}")))?;
            var.set(t)
                .map_err(|e| ckpt_err(format!("tensor {name}: {e}")))?;
        }
        trainer
            .adam
            .restore(meta.adam_step, |n| tensors.get(n).cloned())
            .map_err(|e| ckpt_err(e.to_string()))?;
        trainer.epochs_done = meta.epochs_done;
        trainer.history = meta.history;
        trainer.checkpoint = Some(path.to_path_buf());
        Ok(trainer)
    }

    /// [`Trainer::resume`] of a checkpoint that must be of `backbone`: one of the other backbone
    /// is refused, naming both and the file.
    pub fn resume_as(path: impl AsRef<Path>, backbone: Backbone) -> Result<Self, PredictorError> {
        let path = path.as_ref();
        let meta = checkpoint::read_meta(path)?;
        let stored = meta.model.backbone.kind();
        if stored != backbone {
            return Err(PredictorError::Checkpoint {
                path: path.to_path_buf(),
                reason: format!(
                    "a model of the {stored} backbone cannot go on as the {backbone} backbone"
                ),
            });
        }
        Self::resume(path)
    }

    /// The training configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// The model's shape.
    pub fn model_config(&self) -> &ModelConfig {
        &self.model_config
    }

    /// The model (its weights are the trainer's, updated in place by every step).
    pub fn model(&self) -> &TipModel {
        &self.model
    }

    /// Epochs completed.
    pub fn epochs_done(&self) -> usize {
        self.epochs_done
    }

    /// Metrics of every completed epoch.
    pub fn history(&self) -> &[EpochMetrics] {
        &self.history
    }

    /// Changes the number of epochs [`Trainer::fit`] trains to (e.g. to extend a resumed run).
    /// Errors when it is 0.
    pub fn set_epochs(&mut self, epochs: usize) -> Result<(), PredictorError> {
        let config = TrainConfig {
            epochs,
            ..self.config.clone()
        };
        config.validate()?;
        self.config = config;
        Ok(())
    }

    /// Whether early stopping has ended the training: [`TrainConfig::patience`] epochs in a row
    /// (of those the hook validated) without a validation loss below the best so far. Never
    /// without a patience.
    pub fn stops_early(&self) -> bool {
        let Some(patience) = self.config.patience else {
            return false;
        };
        let (mut best, mut since) = (f64::INFINITY, 0);
        for loss in self
            .history
            .iter()
            .filter_map(|m| m.validation.map(|v| v.loss))
        {
            if loss < best {
                (best, since) = (loss, 0);
            } else {
                since += 1;
            }
        }
        since >= patience
    }

    /// Trains from the current epoch up to `config.epochs`, or until early stopping ends it
    /// ([`Trainer::stops_early`]); after each epoch runs `hook`, then writes the checkpoint
    /// (when one is set). Errors when the examples do not fit the model, the loss stops being
    /// finite, a checkpoint cannot be written, or the hook fails.
    pub fn fit<E: TrainExample>(
        &mut self,
        examples: &[E],
        hook: &mut Hook,
    ) -> Result<(), PredictorError> {
        self.check_examples(examples)?;
        while self.epochs_done < self.config.epochs && !self.stops_early() {
            let metrics = self.train_epoch(examples)?;
            let outcome = hook(self, &metrics);
            if let (Ok(validation), Some(last)) = (&outcome, self.history.last_mut()) {
                last.validation = *validation;
            }
            if let Some(path) = self.checkpoint.clone() {
                self.save(&path)?;
            }
            outcome.map_err(PredictorError::Hook)?;
        }
        Ok(())
    }

    /// Trains one epoch: the examples in this epoch's seeded order, in batches of
    /// `config.batch`, one Adam step each (on the trainer's own thread). Records and returns
    /// the epoch's metrics.
    pub fn train_epoch<E: TrainExample>(
        &mut self,
        examples: &[E],
    ) -> Result<EpochMetrics, PredictorError> {
        let pool = Arc::clone(&self.pool);
        pool.install(|| self.train_epoch_here(examples))
    }

    fn train_epoch_here<E: TrainExample>(
        &mut self,
        examples: &[E],
    ) -> Result<EpochMetrics, PredictorError> {
        self.check_examples(examples)?;
        let epoch = self.epochs_done as u64;
        let mut order: Vec<usize> = (0..examples.len()).collect();
        order.shuffle(&mut seed::rng(self.config.seed, Stream::Shuffle { epoch }));
        let loss_cfg = self.config.loss_config();
        let mut sum = LossValues::default();
        let mut batches = 0;
        for (i, chunk) in order.chunks(self.config.batch).enumerate() {
            let shards = self.shard_gradients(examples, chunk, &loss_cfg, epoch, i as u64)?;
            let mut grads: Option<GradStore> = None;
            for (values, shard_grads, len) in shards {
                if !values.total.is_finite() {
                    return Err(PredictorError::Diverged {
                        epoch: self.epochs_done + 1,
                        batch: i,
                    });
                }
                accumulate(&mut sum, &values, len);
                grads = Some(match grads {
                    None => shard_grads,
                    Some(total) => add_gradients(total, &shard_grads, &self.varmap)?,
                });
            }
            if let Some(grads) = grads {
                self.adam.step(&grads)?;
            }
            batches += 1;
        }
        self.epochs_done += 1;
        let metrics = EpochMetrics {
            epoch: self.epochs_done,
            examples: examples.len(),
            batches,
            train: mean(&sum, examples.len()),
            validation: None,
        };
        self.history.push(metrics.clone());
        Ok(metrics)
    }

    /// Each shard's loss values (its means), gradients and size for the batch of examples
    /// `chunk` (indices into `examples`), batch `batch` of epoch `epoch`, in shard order. A
    /// shard's loss is scaled by its share of the batch, so the gradients sum to those of the
    /// batch mean. Shards run in parallel on the trainer's pool when it has several threads.
    fn shard_gradients<E: TrainExample>(
        &self,
        examples: &[E],
        chunk: &[usize],
        loss_cfg: &LossConfig,
        epoch: u64,
        batch: u64,
    ) -> Result<Vec<(LossValues, GradStore, usize)>, PredictorError> {
        let shards: Vec<&[usize]> = chunk.chunks(self.config.shard).collect();
        let share = |len: usize| (shards.len() > 1).then(|| len as f64 / chunk.len() as f64);
        let run = |(s, indices): (usize, &&[usize])| {
            let refs: Vec<&E> = indices.iter().map(|&j| &examples[j]).collect();
            let stream = Stream::Dropout {
                epoch,
                batch,
                shard: s as u64,
            };
            let mut rng = seed::rng(self.config.seed, stream);
            let mut noise = seed::rng(
                self.config.seed,
                Stream::UtilityNoise {
                    epoch,
                    batch,
                    shard: s as u64,
                },
            );
            let batch = E::batch(&refs, &self.model_config)?;
            let out = self
                .model
                .forward_t(&batch.input()?, true, Some(&mut rng))?;
            let terms = loss(loss_cfg, &out, &batch, Some(&mut noise))?;
            let values = terms.values()?;
            let total = match share(refs.len()) {
                Some(share) => (terms.total * share)?,
                None => terms.total,
            };
            Ok((values, total.backward()?, refs.len()))
        };
        if self.config.threads > 1 && shards.len() > 1 {
            shards.par_iter().enumerate().map(run).collect()
        } else {
            shards.iter().enumerate().map(run).collect()
        }
    }

    /// The loss terms on `examples` without dropout and without training, the mean over
    /// examples (batches of `config.batch`, in the given order).
    pub fn evaluate_loss<E: TrainExample>(
        &self,
        examples: &[E],
    ) -> Result<LossValues, PredictorError> {
        self.pool.install(|| self.evaluate_loss_here(examples))
    }

    fn evaluate_loss_here<E: TrainExample>(
        &self,
        examples: &[E],
    ) -> Result<LossValues, PredictorError> {
        self.check_examples(examples)?;
        let loss_cfg = self.config.loss_config();
        let refs: Vec<&E> = examples.iter().collect();
        let mut sum = LossValues::default();
        for chunk in refs.chunks(self.config.batch) {
            let batch: Batch = E::batch(chunk, &self.model_config)?;
            let out = self.model.forward(&batch.input()?)?;
            let values = loss(&loss_cfg, &out, &batch, None)?.values()?;
            accumulate(&mut sum, &values, chunk.len());
        }
        Ok(mean(&sum, examples.len()))
    }

    /// The model's variables by name (copies, so later training does not change them).
    pub fn weights(&self) -> Result<HashMap<String, Tensor>, PredictorError> {
        sorted_vars(&self.varmap)?
            .into_iter()
            .map(|(name, var)| Ok((name, var.as_tensor().copy()?)))
            .collect()
    }

    /// The current model as a [`Predictor`](crate::Predictor) named `name` (a snapshot of the
    /// weights), e.g. to score validation cases in the epoch hook.
    pub fn predictor(&self, name: impl Into<String>) -> Result<LearnedPredictor, PredictorError> {
        let vb = VarBuilder::from_tensors(
            self.weights()?,
            candle_core::DType::F32,
            &candle_core::Device::Cpu,
        );
        LearnedPredictor::from_model(
            name.into(),
            self.config.task,
            TipModel::new(&self.model_config, vb)?,
        )
    }

    /// Writes the checkpoint (weights, optimizer state, sidecar) to `path`, atomically.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), PredictorError> {
        let vars = sorted_vars(&self.varmap)?;
        let meta = CheckpointMeta {
            format: FORMAT.to_owned(),
            train: self.config.clone(),
            model: self.model_config.clone(),
            epochs_done: self.epochs_done,
            adam_step: self.adam.step_count(),
            weights: vars.iter().map(|v| v.0.clone()).collect(),
            history: self.history.clone(),
        };
        let mut tensors: HashMap<String, Tensor> = vars
            .into_iter()
            .map(|(name, var)| (name, var.as_tensor().clone()))
            .collect();
        tensors.extend(self.adam.state());
        checkpoint::write(path.as_ref(), &meta, tensors)
    }

    /// Checks that `examples` are of the task's kind, fit the model's T_p and T_f, and carry
    /// the scene the vector backbone reads.
    fn check_examples<E: TrainExample>(&self, examples: &[E]) -> Result<(), PredictorError> {
        check_kind(&self.config, examples)?;
        if self.model_config.backbone.kind().needs_map()
            && let Some(e) = examples.iter().find(|e| !e.has_scene())
        {
            return Err(PredictorError::Input {
                case: e.case_id().to_owned(),
                reason: "the example has no scene, and the vector backbone reads one".into(),
            });
        }
        if let Some(e) = examples.iter().find(|e| {
            e.observed_steps() != self.model_config.observed_steps
                || e.future_steps() != self.model_config.future_steps
        }) {
            return Err(PredictorError::Input {
                case: e.case_id().to_owned(),
                reason: format!(
                    "{} observed and {} future steps, the model takes {} and {}",
                    e.observed_steps(),
                    e.future_steps(),
                    self.model_config.observed_steps,
                    self.model_config.future_steps
                ),
            });
        }
        Ok(())
    }
}

/// The first example, after checking there is one and the kind fits the task.
fn check_kind<'a, E: TrainExample>(
    config: &TrainConfig,
    examples: &'a [E],
) -> Result<&'a E, PredictorError> {
    if E::JOINT != (config.task == Task::Warning) {
        return Err(PredictorError::Config {
            reason: format!(
                "the {} task takes {} examples",
                config.task,
                if config.task == Task::Warning {
                    "warning"
                } else {
                    "planning"
                }
            ),
        });
    }
    examples.first().ok_or_else(|| PredictorError::Config {
        reason: "no training examples".into(),
    })
}

fn accumulate(sum: &mut LossValues, v: &LossValues, n: usize) {
    let n = n as f64;
    sum.total += v.total * n;
    sum.acc += v.acc * n;
    sum.task += v.task * n;
}

fn mean(sum: &LossValues, n: usize) -> LossValues {
    let n = n.max(1) as f64;
    LossValues {
        total: sum.total / n,
        acc: sum.acc / n,
        task: sum.task / n,
    }
}

/// `total` plus the gradients of `more`, variable by variable (the variables of `varmap`).
/// The sums are taken on the host: candle's addition hands a tensor of 64k elements or more
/// (the vector backbone's output layer) to its own thread pool, whose barrier costs more than
/// the sum on a busy machine; the result is the same element by element.
fn add_gradients(
    mut total: GradStore,
    more: &GradStore,
    varmap: &VarMap,
) -> Result<GradStore, PredictorError> {
    for (_, var) in sorted_vars(varmap)? {
        let Some(g) = more.get(var.as_tensor()) else {
            continue;
        };
        let sum = match total.get(var.as_tensor()) {
            Some(t) => {
                let v = with_host(t, |a| {
                    with_host(g, |b| Ok(a.iter().zip(b).map(|(a, b)| a + b).collect()))
                })?;
                Tensor::from_vec(v, t.shape(), t.device())?
            }
            None => g.clone(),
        };
        total.insert(var.as_tensor(), sum);
    }
    Ok(total)
}
