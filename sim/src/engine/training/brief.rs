//! The brief training of TAP and TIP that `sim run` does when no predictor is named, so that
//! its main command shows both beside log and cv.

use std::path::Path;

use predictor::{Backbone, LearnedPredictor, TrainConfig};

use super::model::{TrainProgress, Watch, train_model};
use super::sets::training_sets;
use crate::Result;
use crate::engine::agents::Agents;
use crate::engine::evaluate::EvalSettings;
use crate::engine::recording::Recorder;

/// Training cases of the brief TAP/TIP training that `sim run` does when no predictor is named.
pub const BRIEF_TRAIN_CASES: u64 = 8_000;
/// Validation cases of that training.
pub const BRIEF_VALIDATION_CASES: u64 = 2_000;
/// Epochs of that training (the paper trains 20; `sim train` does by default).
pub const BRIEF_EPOCHS: usize = 8;

/// Trains TAP (alpha 0) and TIP (the paper's alpha 20) of `backbone` briefly on the default
/// training set, saving them into `dir` as `{tap,tip}-TASK-REACTOR.safetensors` (the paper's
/// backbone) or `{tap,tip}-vector-TASK-REACTOR.safetensors`, so that a run without named
/// predictors shows both beside log and cv. Their epochs go to `recorder` when there is one.
pub fn train_brief(
    settings: &EvalSettings,
    agents: &Agents,
    backbone: Backbone,
    dir: &Path,
    mut recorder: Option<&mut Recorder>,
    progress: &mut dyn TrainProgress,
) -> Result<Vec<LearnedPredictor>> {
    let sets = training_sets(
        &[],
        BRIEF_TRAIN_CASES,
        BRIEF_VALIDATION_CASES,
        settings.seed,
        agents,
    )?
    .for_backbone(backbone)?;
    let tag = match backbone {
        Backbone::Paper => String::new(),
        Backbone::Vector => format!("{backbone}-"),
    };
    let mut models = Vec::new();
    for (name, alpha) in [("tap", 0.0), ("tip", TrainConfig::default().alpha)] {
        let path = dir.join(format!(
            "{name}-{tag}{}-{}.safetensors",
            settings.task, settings.reactor
        ));
        progress.note(&format!(
            "training {name} ({backbone} backbone) briefly ({BRIEF_TRAIN_CASES} cases, {BRIEF_EPOCHS} epochs) into {}",
            path.display()
        ));
        let config = TrainConfig {
            task: settings.task,
            alpha,
            epochs: BRIEF_EPOCHS,
            seed: settings.seed,
            backbone,
            ..TrainConfig::default()
        };
        let watch = Watch {
            progress: &mut *progress,
            recorder: recorder.as_deref_mut(),
        };
        models.push(train_model(&sets, settings, config, &path, false, watch)?);
    }
    Ok(models)
}
