//! One model trained in the loop: the trainer runs on the examples, and after every epoch the
//! snapshot is scored on a separate validation set by the same evaluation as `sim run`; a
//! progress report and a recording can follow it epoch by epoch.

use std::path::Path;

use predictor::{
    EpochMetrics, LearnedPredictor, PredictorError, TrainConfig, TrainExample, Trainer,
    ValidationMetrics,
};

use super::examples::{Examples, build_examples};
use super::proposals::build_proposal_examples;
use super::sets::TrainingSets;
use crate::engine::dataset::CaseSet;
use crate::engine::evaluate::{EvalSettings, Scorer, evaluate};
use crate::engine::recording::Recorder;
use crate::engine::results::RunResults;
use crate::engine::rollout::RolloutSettings;
use crate::{Error, Result};

/// Name of a model in tables: `tip:PATH` when trained with a task loss, `tap:PATH` without.
pub fn model_name(alpha: f64, path: &Path) -> String {
    format!(
        "{}:{}",
        if alpha > 0.0 { "tip" } else { "tap" },
        path.display()
    )
}

/// What a caller hears of a training as it goes (the command line draws a progress bar and
/// prints a line per epoch); every method does nothing unless implemented.
pub trait TrainProgress {
    /// A note on what is about to happen (which model a run trains, and where).
    fn note(&mut self, _message: &str) {}
    /// The training of model `label` (`tip:PATH`) starts, to `epochs` epochs.
    fn start(&mut self, _label: &str, _epochs: usize) {}
    /// An epoch of model `label` ended, with its validation metrics.
    fn epoch(&mut self, _label: &str, _metrics: &EpochMetrics) {}
    /// The training ended.
    fn finish(&mut self) {}
}

/// A progress report that hears nothing.
pub struct Quiet;

impl TrainProgress for Quiet {}

/// Who follows a training epoch by epoch: a progress report, and the recording its epochs go
/// to, when there is one.
pub struct Watch<'a> {
    /// The progress report.
    pub progress: &'a mut dyn TrainProgress,
    /// The recording of the epochs' curves.
    pub recorder: Option<&'a mut Recorder>,
}

/// A snapshot's validation: its metrics, and the loop's results on the validation cases (with
/// the per-case scores that ROC curves need).
type Validated = (ValidationMetrics, RunResults);

/// Validation metrics of a snapshot: the loop's metrics on the validation cases, and the loss.
fn validate<E: TrainExample>(
    trainer: &Trainer,
    validation: &CaseSet,
    examples: &[E],
    settings: &EvalSettings,
) -> Result<Validated, Box<dyn std::error::Error + Send + Sync>> {
    let snapshot = Scorer::Predictor(Box::new(trainer.predictor("validation")?));
    let results = evaluate(validation, settings, &[snapshot])?;
    let m = &results.runs[0].metrics;
    let loss = trainer.evaluate_loss(examples)?;
    let metrics = ValidationMetrics {
        auc_roc: m.auc_roc.unwrap_or(f64::NAN),
        loss: loss.total,
        loss_acc: loss.acc,
        loss_task: loss.task,
        min_ade_m: m.min_ade_m.unwrap_or(f64::NAN),
        min_fde_m: m.min_fde_m.unwrap_or(f64::NAN),
    };
    Ok((metrics, results))
}

/// The validation side of a training: its cases (for the loop's metrics) and examples (for
/// the loss).
struct Validation<'a, E> {
    cases: &'a CaseSet,
    examples: &'a [E],
}

/// The model a training makes: its configuration, its checkpoint (continued with `resume`)
/// and its name in tables and reports.
struct Target<'a> {
    config: TrainConfig,
    out: &'a Path,
    resume: bool,
    label: &'a str,
}

fn fit<E: TrainExample>(
    train: &[E],
    validation: Validation<'_, E>,
    settings: &EvalSettings,
    target: Target,
    watch: &mut Watch,
) -> Result<Trainer, PredictorError> {
    let Target {
        config,
        out,
        resume,
        label,
    } = target;
    let epochs = config.epochs;
    let mut trainer = if resume {
        let mut t = Trainer::resume_as(out, config.backbone)?.with_checkpoint(out);
        t.set_epochs(epochs)?;
        t
    } else {
        Trainer::for_examples(config, train)?.with_checkpoint(out)
    };
    let mut hook = |t: &Trainer, m: &EpochMetrics| {
        let (metrics, results) = validate(t, validation.cases, validation.examples, settings)?;
        let shown = EpochMetrics {
            validation: Some(metrics),
            ..m.clone()
        };
        watch.progress.epoch(label, &shown);
        if let Some(recorder) = watch.recorder.as_deref_mut() {
            recorder.record_epoch(label, &shown, &results)?;
        }
        Ok(Some(metrics))
    };
    trainer.fit(train, &mut hook)?;
    Ok(trainer)
}

/// What a model is trained for: the examples it sees and its L_task.
#[derive(Debug, Clone, Copy)]
pub enum Objective<'a> {
    /// The open loop's three plans under the run's task utility (the paper's).
    ThreePlans,
    /// The `pdm` planner's proposals at each case's start in the closed loop of these
    /// settings, L_task the surrogate of its score ([`predictor::pdm_score`]).
    Pdm(&'a RolloutSettings),
}

/// Trains a model on `sets.train` (validated on `sets.validation` after every epoch),
/// checkpointing to `out` after every epoch; with `resume`, continues the checkpoint at `out`
/// up to `config.epochs`. `watch` hears of the training and records each epoch's metrics and
/// the validation run's ROC curves. Returns the trained predictor, named [`model_name`].
pub fn train_model(
    sets: &TrainingSets,
    settings: &EvalSettings,
    config: TrainConfig,
    out: &Path,
    resume: bool,
    watch: Watch,
) -> Result<LearnedPredictor> {
    train_model_for(
        Objective::ThreePlans,
        sets,
        settings,
        config,
        out,
        resume,
        watch,
    )
}

/// [`train_model`] for `objective`. The validation's loop metrics are the open loop's either
/// way (its AUC over the three plans); the validation loss, which early stopping reads, is the
/// objective's.
pub fn train_model_for(
    objective: Objective,
    sets: &TrainingSets,
    settings: &EvalSettings,
    config: TrainConfig,
    out: &Path,
    resume: bool,
    mut watch: Watch,
) -> Result<LearnedPredictor> {
    let name = model_name(config.alpha, out);
    let backbone = config.backbone;
    let validation = &sets.validation;
    watch.progress.start(&name, config.epochs);
    let target = Target {
        config,
        out,
        resume,
        label: &name,
    };
    let trainer = if let Objective::Pdm(rollout) = objective {
        let train = build_proposal_examples(&sets.train, rollout, backbone, out)?;
        let checked = build_proposal_examples(validation, rollout, backbone, out)?;
        watch.progress.note(&format!(
            "{name}: {} training and {} validation examples of the pdm proposals",
            train.len(),
            checked.len()
        ));
        fit(
            &train,
            Validation {
                cases: validation,
                examples: &checked,
            },
            settings,
            target,
            &mut watch,
        )
    } else {
        let (train, checked) = (
            build_examples(&sets.train, settings, backbone, out)?,
            build_examples(validation, settings, backbone, out)?,
        );
        if let (Some(t), Some(v)) = (train.masked_inputs(), checked.masked_inputs()) {
            watch
                .progress
                .note(&format!("{name}: training set {t}; validation set {v}"));
        }
        match (train, checked) {
            (Examples::Plan(t), Examples::Plan(v)) => fit(
                &t,
                Validation {
                    cases: validation,
                    examples: &v,
                },
                settings,
                target,
                &mut watch,
            ),
            (Examples::Warning(t), Examples::Warning(v)) => fit(
                &t,
                Validation {
                    cases: validation,
                    examples: &v,
                },
                settings,
                target,
                &mut watch,
            ),
            _ => unreachable!("both sets are built for the same task"),
        }
    }
    .map_err(Error::training(out))?;
    watch.progress.finish();
    trainer.predictor(name).map_err(Error::training(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_say_tip_or_tap() {
        assert_eq!(
            model_name(20.0, Path::new("m.safetensors")),
            "tip:m.safetensors"
        );
        assert_eq!(
            model_name(0.0, Path::new("m.safetensors")),
            "tap:m.safetensors"
        );
    }
}
