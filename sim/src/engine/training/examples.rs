//! Training examples: the cases of a set with their truths (plans, the reactor's answers, the
//! optimal plan or the warning label), as the predictor's trainer takes them.

use std::path::Path;

use predictor::{
    Backbone, PlanExample, Scene, SceneCounts, SceneFlags, VectorConfig, WarningExample,
};
use rayon::prelude::*;

use crate::engine::dataset::CaseSet;
use crate::engine::evaluate::{EvalSettings, Truth, case_truth};
use crate::{Error, Result};

/// Examples of one task.
pub enum Examples {
    /// Planning or altruistic task.
    Plan(Vec<PlanExample>),
    /// Warning task.
    Warning(Vec<WarningExample>),
}

impl Examples {
    /// Number of examples.
    pub fn len(&self) -> usize {
        match self {
            Examples::Plan(e) => e.len(),
            Examples::Warning(e) => e.len(),
        }
    }

    /// True without examples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// What the vector backbone masked of the examples' inputs (`None` without scenes: the
    /// paper backbone).
    pub fn masked_inputs(&self) -> Option<SceneCounts> {
        let flags: Vec<SceneFlags> = match self {
            Examples::Plan(e) => e
                .iter()
                .filter_map(|e| e.scene.as_ref())
                .map(|s| s.flags)
                .collect(),
            Examples::Warning(e) => e
                .iter()
                .filter_map(|e| e.scene.as_ref())
                .map(|s| s.flags)
                .collect(),
        };
        (!flags.is_empty()).then(|| {
            let mut counts = SceneCounts::default();
            flags.iter().for_each(|f| counts.add(f));
            counts
        })
    }
}

/// The examples of a case set under the run's task and reactor (parked egos dropped, as in
/// evaluation) for the model of `backbone` trained into `model` (which errors name); the
/// vector backbone's examples carry their scenes (the set must have its maps). Built in
/// parallel, in case order.
pub fn build_examples(
    set: &CaseSet,
    settings: &EvalSettings,
    backbone: Backbone,
    model: &Path,
) -> Result<Examples> {
    let reactor = settings.reactor.reactor();
    let utility = settings.task.plan_utility();
    let truths: Vec<Option<Truth>> = set
        .cases
        .par_iter()
        .map(|case| case_truth(case, settings, utility.as_deref(), reactor.as_ref()))
        .collect::<Result<_, _>>()?;
    let pairs = set
        .cases
        .iter()
        .zip(truths)
        .filter_map(|(c, t)| t.map(|t| (c, t)));
    // The scene of a case for the vector backbone (its agents, up to the default's; the model's
    // own sizes apply when batches are built), none for the paper's.
    let scene = |case| -> Result<Option<Scene>, predictor::PredictorError> {
        match backbone {
            Backbone::Paper => Ok(None),
            Backbone::Vector => Scene::of_case(case, &VectorConfig::default()).map(Some),
        }
    };
    let with_scene = |case, example: Result<PlanExample, _>| {
        let example = example?;
        Ok(match scene(case)? {
            Some(s) => example.with_scene(s),
            None => example,
        })
    };
    if settings.task.is_planning() {
        let examples = pairs
            .filter_map(|(case, truth)| match truth {
                Truth::Plans {
                    plans,
                    truths,
                    optimal,
                    ..
                } => Some(with_scene(
                    case,
                    PlanExample::new(case, &plans, truths, optimal.kind as usize),
                )),
                Truth::Warning { .. } => None,
            })
            .collect::<Result<_, _>>()
            .map_err(Error::training(model))?;
        Ok(Examples::Plan(examples))
    } else {
        let examples = pairs
            .filter_map(|(case, truth)| match truth {
                Truth::Warning {
                    ego,
                    object,
                    others,
                    label,
                } => Some(
                    WarningExample::new(case, ego, object, others, label).and_then(|e| {
                        Ok(match scene(case)? {
                            Some(s) => e.with_scene(s),
                            None => e,
                        })
                    }),
                ),
                Truth::Plans { .. } => None,
            })
            .collect::<Result<_, _>>()
            .map_err(Error::training(model))?;
        Ok(Examples::Warning(examples))
    }
}
