//! Running a [`RunPlan`]: the case set, the predictors (TAP and TIP trained when none is
//! named), the open-loop scoring (and a stratified set's, `--stratify`) or the closed-loop
//! rollouts, and the recording of the cases asked for, kept in the same pass. The cases carry
//! their maps only when a predictor reads them (the vector backbone), so runs of the paper's
//! models are as fast as before.

use std::path::Path;

use predictor::LearnedPredictor;
use scenarios::case_map::MapBudget;

use super::agents::Agents;
use super::dataset::{CaseSet, DEFAULT_SET_SEED, load_case_set};
use super::evaluate::{Scorer, evaluate, evaluate_detailed};
use super::outcome::RunOutcome;
use super::plan::{Mode, Predictors, RecordRequest, RunData, RunPlan};
use super::predictors::PredictorSpec;
use super::recording::{Layout, Recorder};
use super::results::Stratified;
use super::rollout::{Forecaster, PlannerKind, run_closed_loop_detailed};
use super::shard::{Shard, ShardInput, roll_shard, score_shard, shard_input};
use super::stratify::draw;
use super::training::{Objective, TrainProgress, train_for_run};
use crate::Result;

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

/// The folder of the results file, where a run's own trainings save their models.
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

/// `shard`'s cases of `plan`, as [`case_set`] prepares them, made without the other shards'.
fn shard_case_set(plan: &RunPlan, shard: Shard) -> Result<ShardInput> {
    let input = shard_input(&plan.data, &plan.agents, plan.settings.seed, shard)?;
    Ok(match &plan.mode {
        Mode::ClosedLoop(r) => ShardInput {
            set: input.set.with_maps(&r.map_budget())?,
            ..input
        },
        Mode::OpenLoop => input,
    })
}

/// Without named predictors, TAP and TIP trained for `plan` on cases of `agents`, their epochs
/// recorded to `recorder` when there is one; with named ones, none. A closed loop of the `pdm`
/// planner trains them for its proposals ([`Objective::Pdm`]).
fn trained_models(
    plan: &RunPlan,
    agents: &Agents,
    recorder: Option<&mut Recorder>,
    progress: &mut dyn TrainProgress,
) -> Result<Vec<LearnedPredictor>> {
    let objective = match &plan.mode {
        Mode::ClosedLoop(r) if r.planner() == PlannerKind::Pdm => Objective::Pdm(r),
        _ => Objective::ThreePlans,
    };
    match plan.predictors {
        Predictors::Named(_) => Ok(Vec::new()),
        Predictors::BuiltInAndTrained(backbone) => train_for_run(
            objective,
            &plan.settings,
            agents,
            plan.training,
            backbone,
            results_dir(&plan.out),
            recorder,
            progress,
        ),
    }
}

/// Runs `plan`: builds its cases, its predictors (without named ones TAP and TIP are trained
/// first, reported to `progress`), scores them in the open or the closed loop (and on a
/// stratified set when asked), and records the cases asked for. Writes no results file
/// ([`RunOutcome::write_json`]).
pub fn run(plan: &RunPlan, progress: &mut dyn TrainProgress) -> Result<RunOutcome> {
    // A shard makes its own cases only; a shard run records nothing (`RunPlan::sharded`).
    let shard_run = plan.shard_run();
    let (mut set, mut shard) = match &shard_run {
        Some(run) => (
            CaseSet::default(),
            Some((run, shard_case_set(plan, run.shard)?)),
        ),
        None => (case_set(plan)?, None),
    };
    let mut recorder = plan
        .record
        .as_ref()
        .map(|r| Recorder::create(&r.path, Layout::Run))
        .transpose()?;
    let recorded = recorded_cases(&set, plan.record.as_ref());
    let named = match &plan.predictors {
        Predictors::Named(specs) => specs.as_slice(),
        Predictors::BuiltInAndTrained(_) => &PredictorSpec::BUILT_IN,
    };
    let outcome = match &plan.mode {
        Mode::OpenLoop => {
            let mut predictors = named
                .iter()
                .map(|spec| spec.scorer(&plan.settings))
                .collect::<Result<Vec<_>>>()?;
            for model in trained_models(plan, &plan.agents, recorder.as_mut(), progress)? {
                predictors.push(Scorer::Predictor(Box::new(model)));
            }
            let budget = MapBudget::default();
            let maps = predictors.iter().any(Scorer::needs_map).then_some(&budget);
            if let Some((run, input)) = shard.take() {
                let (file, own) = score_shard(input, &plan.settings, &predictors, run, maps)?;
                return Ok(RunOutcome::Shard {
                    file: Box::new(file),
                    own,
                });
            }
            if let Some(budget) = maps {
                set = set.with_maps(budget)?;
            }
            let (mut results, details) =
                evaluate_detailed(&set, &plan.settings, &predictors, &recorded)?;
            if let Some(spec) = plan.stratify {
                progress.note(&format!(
                    "stratified set: drawing {} cases per class from a pool of {} pairs",
                    spec.per_class, spec.pool
                ));
                let drawn = draw(spec, &plan.settings, &plan.agents)?;
                results.stratified = Some(Box::new(Stratified {
                    per_class: spec.per_class,
                    pool: drawn.pool,
                    pool_class_counts: drawn.pool_class_counts,
                    results: evaluate(&drawn.set, &plan.settings, &predictors)?,
                }));
            }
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
            // The closed loop's models are trained on the pair, and not recorded.
            let pair = Agents::pair(plan.settings.task);
            for model in trained_models(plan, &pair, None, progress)? {
                forecasters.push(Forecaster::Model(Box::new(model)));
            }
            let budget = MapBudget::default();
            let maps = forecasters
                .iter()
                .any(Forecaster::needs_map)
                .then_some(&budget);
            if let Some((run, input)) = shard.take() {
                let (file, own) = roll_shard(input, rollout, &forecasters, run, maps)?;
                return Ok(RunOutcome::Shard {
                    file: Box::new(file),
                    own,
                });
            }
            if let Some(budget) = maps {
                set = set.with_maps(budget)?;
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
    // Tens of thousands of cases, each a few vectors: freed on a thread of their own while the
    // caller goes on (writing the results), not waited for (here, when no thread can be made).
    let _ = std::thread::Builder::new().spawn(move || drop(set));
    Ok(outcome)
}
