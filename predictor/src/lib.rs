//! Motion predictors for the evaluation loop: the [`Predictor`] interface every model plugs into,
//! the non-learned constant-velocity baseline, and the learned TIP/TAP model (paper, Sec. IV
//! "Approach" and Sec. V "Model details") with its losses, training loop and checkpoints.
//!
//! A predictor turns an observed case into a forecast: K weighted samples of the object's future
//! conditioned on an ego plan (planning tasks), or K joint samples of ego and object without a
//! plan (warning). It reads only the observed steps (up to `case.current`) and the plan.
//!
//! The crate is built in floors; a file imports only from its own floor or those below, and
//! nothing in [`nn`] from above it:
//! 1. [`nn`], the floor under the model: candle building blocks with hand-written gradients
//!    (fused linear layers and seeded dropout, the LSTM, the distance reductions, single-threaded
//!    products into caller-owned buffers), Adam, seeded initialisation and random streams.
//! 2. The model and what it reads: [`model`] ([`TipModel`], the encoder-decoder of the paper,
//!    shaped by [`ModelConfig`]: its [`Backbone`], the paper's or the vector backbone, and its
//!    [`Head`]: the object under a plan, or N agents jointly); [`soft_utility`] (the
//!    differentiable task utilities); [`scene`] (what the vector backbone reads of a case: its
//!    agents and map, in the object's frame, and what was masked); [`example`]
//!    ([`PlanExample`] / [`WarningExample`], built from a [`Case`] plus the plans and the
//!    reactor's truths, with the case's [`Scene`] for the vector backbone).
//! 3. [`batch`] (a slice of examples as tensors, the model's input; [`TrainExample`] is what a
//!    trainer can batch) and, on it, [`loss`] (L = L_acc + alpha L_task of an output against a
//!    batch).
//! 4. Training and its records: [`train_config`] ([`TrainConfig`]), [`validation`]
//!    ([`ValidationMetrics`]) and [`metrics`] ([`EpochMetrics`]), which [`checkpoint`] writes
//!    beside the weights; [`learned`]
//!    ([`LearnedPredictor`], a checkpoint behind the [`Predictor`] interface); [`train`]
//!    ([`Trainer`]: Adam, seeded shuffling and dropout, a per-epoch hook, checkpoints after
//!    every epoch, [`Trainer::resume`]).
//!
//! Beside them: the [`Predictor`] trait and the crate's one error, [`PredictorError`], which
//! every floor above [`nn`] returns; [`constant_velocity`], the non-learned baseline; [`toy`],
//! toy crossing examples for tests and benchmarks.
//!
//! Everything is f32 on the CPU. Every random choice (weight initialisation, shuffling, dropout
//! masks) comes from a `ChaCha8Rng` seeded from [`TrainConfig::seed`], never from candle's
//! unseedable CPU generator, so one seed gives the same weights on every run.
//!
//! [`Case`]: scenarios::case::Case

mod error;
mod predictor;

pub mod batch;
pub mod checkpoint;
pub mod constant_velocity;
pub mod example;
pub mod learned;
pub mod loss;
pub mod metrics;
pub mod model;
pub mod nn;
pub mod pdm_score;
pub mod proposal;
pub mod scene;
pub mod soft_utility;
pub mod toy;
pub mod train;
pub mod train_config;
pub mod validation;

pub use batch::{Batch, PlanBatch, ProposalBatch, TrainExample, WarningBatch};
pub use checkpoint::{CheckpointMeta, sidecar_path};
pub use constant_velocity::ConstantVelocity;
pub use error::PredictorError;
pub use example::{Observed, PlanExample, WarningExample};
pub use learned::{LearnedPredictor, Pass};
pub use loss::{AccNorm, LossConfig, LossTerms, LossValues};
pub use metrics::EpochMetrics;
pub use model::{
    Backbone, BackboneConfig, Head, ModelConfig, ModelInput, ModelOutput, SceneInput, TipModel,
    VectorConfig,
};
pub use pdm_score::{PDM_SIGMOID_WIDTH_M, ProposalGeometry};
pub use predictor::{Predictor, forecasts_for, forecasts_for_three};
pub use proposal::ProposalExample;
pub use scene::{Scene, SceneCounts, SceneFlags};
pub use train::{Hook, Trainer};
pub use train_config::{DEFAULT_PATIENCE, TrainConfig};
pub use validation::ValidationMetrics;
