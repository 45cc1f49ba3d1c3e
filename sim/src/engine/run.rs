//! Running a [`RunPlan`]: the case set, the predictors (TAP and TIP trained briefly when none
//! is named), the open-loop scoring or the closed-loop rollouts, and the recording of the cases
//! asked for, kept in the same pass.

use std::path::Path;

use predictor::LearnedPredictor;

use super::agents::Agents;
use super::dataset::{CaseSet, DEFAULT_SET_SEED, load_case_set};
use super::evaluate::{Scorer, evaluate_detailed};
use super::plan::{Mode, Predictors, RecordRequest, RunData, RunPlan};
use super::predictors::PredictorSpec;
use super::recording::{Layout, Recorder};
use super::results::RunResults;
use super::rollout::{ClosedLoopResults, Forecaster, run_closed_loop_detailed};
use super::training::{TrainProgress, train_brief};
use crate::Result;

/// What a run measured, and how many cases its recording holds.
#[derive(Debug)]
pub enum RunOutcome {
    /// One-shot scores.
    OpenLoop {
        /// The results.
        results: RunResults,
        /// Cases recorded (0 without a recording).
        recorded: usize,
    },
    /// Closed-loop rollouts.
    ClosedLoop {
        /// The results.
        results: ClosedLoopResults,
        /// Cases whose rollouts were recorded (0 without a recording).
        recorded: usize,
    },
}

impl RunOutcome {
    /// The printed summary.
    pub fn table(&self) -> String {
        match self {
            RunOutcome::OpenLoop { results, .. } => results.table(),
            RunOutcome::ClosedLoop { results, .. } => results.table(),
        }
    }

    /// What the recording holds, in words: `N cases` or `N rollouts`.
    pub fn recorded(&self) -> String {
        match self {
            RunOutcome::OpenLoop { recorded, .. } => format!("{recorded} cases"),
            RunOutcome::ClosedLoop { recorded, .. } => format!("{recorded} rollouts"),
        }
    }

    /// Writes `results.json` atomically.
    pub fn write_json(&self, path: &Path) -> std::io::Result<()> {
        match self {
            RunOutcome::OpenLoop { results, .. } => results.write_json(path),
            RunOutcome::ClosedLoop { results, .. } => results.write_json(path),
        }
    }
}

/// Indices of the cases to record: the first `count` of the set whose id contains `filter`.
fn recorded_cases(set: &CaseSet, record: Option<&RecordRequest>) -> Vec<usize> {
    let Some(record) = record else {
        return Vec::new();
    };
    set.cases
        .iter()
        .enumerate()
        .filter(|(_, c)| record.filter.as_deref().is_none_or(|f| c.id.contains(f)))
        .map(|(i, _)| i)
        .take(record.cases)
        .collect()
}

/// The folder of the results file, where a run's brief trainings save their models.
fn results_dir(out: &Path) -> &Path {
    out.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// The cases of `plan`, prepared for its agents, with the maps its closed loop reads
/// ([`super::rollout::RolloutSettings::map_budget`]).
fn case_set(plan: &RunPlan) -> Result<CaseSet> {
    let seed = plan.settings.seed;
    let set = match &plan.data {
        RunData::DefaultSet { cases } => {
            plan.agents.synthetic_set(DEFAULT_SET_SEED, *cases, seed)?
        }
        RunData::Files(paths) => plan.agents.prepare(load_case_set(paths, seed)?),
    };
    match &plan.mode {
        Mode::ClosedLoop(r) => set.with_maps(&r.map_budget()),
        Mode::OpenLoop => Ok(set),
    }
}

/// Without named predictors, TAP and TIP trained briefly for `plan` on cases of `agents`, their
/// epochs recorded to `recorder` when there is one; with named ones, none.
fn brief_models(
    plan: &RunPlan,
    agents: &Agents,
    recorder: Option<&mut Recorder>,
    progress: &mut dyn TrainProgress,
) -> Result<Vec<LearnedPredictor>> {
    match plan.predictors {
        Predictors::Named(_) => Ok(Vec::new()),
        Predictors::BuiltInAndBrief => train_brief(
            &plan.settings,
            agents,
            results_dir(&plan.out),
            recorder,
            progress,
        ),
    }
}

/// Runs `plan`: builds its cases, its predictors (without named ones TAP and TIP are trained
/// briefly first, reported to `progress`), scores them in the open or the closed loop, and
/// records the cases asked for. Writes no results file ([`RunOutcome::write_json`]).
pub fn run(plan: &RunPlan, progress: &mut dyn TrainProgress) -> Result<RunOutcome> {
    let set = case_set(plan)?;
    let mut recorder = plan
        .record
        .as_ref()
        .map(|r| Recorder::create(&r.path, Layout::Run))
        .transpose()?;
    let recorded = recorded_cases(&set, plan.record.as_ref());
    let named = match &plan.predictors {
        Predictors::Named(specs) => specs.as_slice(),
        Predictors::BuiltInAndBrief => &PredictorSpec::BUILT_IN,
    };
    let outcome = match &plan.mode {
        Mode::OpenLoop => {
            let mut predictors = named
                .iter()
                .map(|spec| spec.scorer(&plan.settings))
                .collect::<Result<Vec<_>>>()?;
            for model in brief_models(plan, &plan.agents, recorder.as_mut(), progress)? {
                predictors.push(Scorer::Predictor(Box::new(model)));
            }
            let (results, details) =
                evaluate_detailed(&set, &plan.settings, &predictors, &recorded)?;
            if let Some(recorder) = recorder.as_mut() {
                recorder.record_run(&set, &results, &details)?;
            }
            RunOutcome::OpenLoop {
                results,
                recorded: details.len(),
            }
        }
        Mode::ClosedLoop(rollout) => {
            let mut forecasters = named
                .iter()
                .map(|spec| Forecaster::from_spec(spec, rollout))
                .collect::<Result<Vec<_>>>()?;
            // The closed loop's brief models are trained on the pair, and not recorded.
            let pair = Agents::pair(plan.settings.task);
            for model in brief_models(plan, &pair, None, progress)? {
                forecasters.push(Forecaster::Model(Box::new(model)));
            }
            let (results, details) =
                run_closed_loop_detailed(&set, rollout, &forecasters, &recorded)?;
            if let Some(recorder) = recorder.as_mut() {
                recorder.record_rollouts(&set, &details)?;
            }
            RunOutcome::ClosedLoop {
                results,
                recorded: details.len(),
            }
        }
    };
    if let Some(recorder) = recorder {
        recorder.finish()?;
    }
    Ok(outcome)
}
