//! The training of TAP and TIP that `sim run` does when no predictor is named, so that its main
//! command shows both beside log, blind and cv: to convergence by default (the paper's 20
//! epochs on 50,000 cases, with early stopping on the validation loss).

use std::path::Path;

use predictor::{Backbone, LearnedPredictor, TrainConfig};

use super::model::{Objective, TrainProgress, Watch, train_model_for};
use super::sets::training_sets;
use crate::Result;
use crate::engine::agents::Agents;
use crate::engine::evaluate::EvalSettings;
use crate::engine::recording::Recorder;

/// Training cases of the run's TAP/TIP training by default (at least 50,000: issue 13).
pub const RUN_TRAIN_CASES: u64 = 50_000;
/// Validation cases of that training by default.
pub const RUN_VALIDATION_CASES: u64 = 5_000;
/// Epochs of that training at most by default (the paper's 20; early stopping may end it
/// sooner, [`predictor::DEFAULT_PATIENCE`]).
pub const RUN_EPOCHS: usize = 20;

/// How much a run trains TAP and TIP when no predictor is named.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunTraining {
    /// Synthetic training cases (generator seed 2024).
    pub train_cases: u64,
    /// Synthetic validation cases (generator seed 2025).
    pub validation_cases: u64,
    /// Epochs at most.
    pub epochs: usize,
}

impl Default for RunTraining {
    /// [`RUN_TRAIN_CASES`], [`RUN_VALIDATION_CASES`] and [`RUN_EPOCHS`].
    fn default() -> Self {
        Self {
            train_cases: RUN_TRAIN_CASES,
            validation_cases: RUN_VALIDATION_CASES,
            epochs: RUN_EPOCHS,
        }
    }
}

/// Trains TAP (alpha 0) and TIP (the paper's alpha 20) of `backbone` as `training` says on the
/// default training set, saving them into `dir` as `{tap,tip}-TASK-REACTOR.safetensors` (the
/// paper's backbone) or `{tap,tip}-vector-TASK-REACTOR.safetensors`, so that a run without
/// named predictors shows both beside log, blind and cv. Their epochs go to `recorder`
/// when there is one. For [`Objective::Pdm`] the sets carry the closed loop's maps and the
/// files are `{tap,tip}[-vector]-pdm-OTHERS-TASK-REACTOR.safetensors`.
#[allow(
    clippy::too_many_arguments,
    reason = "the run's settings, each used once"
)]
pub fn train_for_run(
    objective: Objective,
    settings: &EvalSettings,
    agents: &Agents,
    training: RunTraining,
    backbone: Backbone,
    dir: &Path,
    mut recorder: Option<&mut Recorder>,
    progress: &mut dyn TrainProgress,
) -> Result<Vec<LearnedPredictor>> {
    let sets = training_sets(
        &[],
        training.train_cases,
        training.validation_cases,
        settings.seed,
        agents,
    )?
    .for_backbone(backbone)?;
    let (sets, objective_tag) = match objective {
        Objective::ThreePlans => (sets, String::new()),
        Objective::Pdm(rollout) => {
            let budget = rollout.map_budget();
            let sets = super::sets::TrainingSets {
                train: sets.train.with_maps(&budget)?,
                validation: sets.validation.with_maps(&budget)?,
            };
            (sets, format!("pdm-{}-", rollout.others().name()))
        }
    };
    let tag = match backbone {
        Backbone::Paper => objective_tag,
        Backbone::Vector => format!("{backbone}-{objective_tag}"),
    };
    let mut models = Vec::new();
    for (name, alpha) in [("tap", 0.0), ("tip", TrainConfig::default().alpha)] {
        let path = dir.join(format!(
            "{name}-{tag}{}-{}.safetensors",
            settings.task, settings.reactor
        ));
        progress.note(&format!(
            "training {name} ({backbone} backbone, {} cases, up to {} epochs, early stopping) into {}",
            training.train_cases,
            training.epochs,
            path.display()
        ));
        let config = TrainConfig {
            task: settings.task,
            alpha,
            epochs: training.epochs,
            seed: settings.seed,
            backbone,
            ..TrainConfig::default()
        };
        let watch = Watch {
            progress: &mut *progress,
            recorder: recorder.as_deref_mut(),
        };
        models.push(train_model_for(
            objective, &sets, settings, config, &path, false, watch,
        )?);
    }
    Ok(models)
}
