//! The evaluation loop of one case (DESIGN.md, "The evaluation loop"), run over all cases in
//! parallel: plans, the reactor's truth for each, the optimal plan, then each predictor's
//! forecasts, predicted utilities, class scores and accuracy.

use std::collections::BTreeMap;

use planner::{
    Accuracy, AccuracyMean, Forecast, Plan, PlanDecision, Task, TaskUtility, WarningUtility,
    accuracy, binary_auc, decide_warning, is_parked, joint_accuracy, optimal_plan, ovo_macro_auc,
    plan_candidates, plan_utilities, top_is_tied,
};
use predictor::{Predictor, PredictorError};
use rayon::prelude::*;
use reactors::{ReactorError, ReactorKind};
use scenarios::case::{Case, PlanKind, SkipReason};

use super::dataset::CaseSet;
use super::oracle::{ego_future, truth};
use super::results::{
    CaseRecord, Metrics, PlanCaseRecord, PredictorRun, RunResults, WarningCaseRecord,
};

/// What a run evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalSettings {
    /// The decision task.
    pub task: Task,
    /// The reactor that gives the truth.
    pub reactor: ReactorKind,
    /// The run's seed.
    pub seed: u64,
}

/// A failure of the loop on one case: a bug in a component, never bad input (bad input is
/// skipped with a reason when the case is built).
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The planner rejected the case or a forecast.
    #[error("case {case}: planner: {source}")]
    Planner {
        /// Case id.
        case: String,
        /// The error.
        source: planner::Error,
    },
    /// The reactor failed.
    #[error("case {case}: reactor: {source}")]
    Reactor {
        /// Case id.
        case: String,
        /// The error.
        source: ReactorError,
    },
    /// A case the task cannot score (warning: another agent's future is not valid throughout;
    /// [`super::dataset::CaseSet::with_agents`] prepares warning sets).
    #[error("case {case}: {reason}")]
    Case {
        /// Case id.
        case: String,
        /// What is wrong.
        reason: String,
    },
    /// A predictor failed.
    #[error("predictor {predictor}: {source}")]
    Predictor {
        /// Predictor name.
        predictor: String,
        /// The error.
        source: PredictorError,
    },
}

/// The truth of one case.
pub(crate) enum Truth<'u> {
    /// Planning tasks: the utility that scores them, the plans, the object's answer to each,
    /// and the optimal plan.
    Plans {
        utility: &'u (dyn TaskUtility + Send + Sync),
        plans: Box<[Plan; 3]>,
        truths: [Vec<[f32; 2]>; 3],
        optimal: planner::OptimalPlan,
    },
    /// Warning: the logged ego future, the object's answer to it, the other agents' logged
    /// futures (`case.others`), and the near-collision label (the ego near any of them).
    Warning {
        ego: Vec<[f32; 2]>,
        object: Vec<[f32; 2]>,
        others: Vec<Vec<[f32; 2]>>,
        label: bool,
    },
}

fn planner_error(case: &Case) -> impl FnOnce(planner::Error) -> EngineError + '_ {
    |source| EngineError::Planner {
        case: case.id.clone(),
        source,
    }
}

fn predictor_error(p: &dyn Predictor) -> impl FnOnce(PredictorError) -> EngineError + '_ {
    |source| EngineError::Predictor {
        predictor: p.name(),
        source,
    }
}

/// The truth of a case; `Ok(None)` for a parked ego (planning tasks). `utility` is the task's
/// plan utility (`settings.task.plan_utility()`), `None` for warning.
pub(crate) fn case_truth<'u>(
    case: &Case,
    settings: &EvalSettings,
    utility: Option<&'u (dyn TaskUtility + Send + Sync)>,
    reactor: &dyn reactors::Reactor,
) -> Result<Option<Truth<'u>>, EngineError> {
    let react = |kind: PlanKind, plan_xy_m: &[[f32; 2]]| {
        truth(reactor, settings.seed, case, kind, plan_xy_m).map_err(|source| {
            EngineError::Reactor {
                case: case.id.clone(),
                source,
            }
        })
    };
    let object_start = case.object.xy_m[case.current];
    match utility {
        Some(utility) => {
            let plans = plan_candidates(case).map_err(planner_error(case))?;
            if is_parked(&plans) {
                return Ok(None);
            }
            let truths = [
                react(plans[0].kind, &plans[0].xy_m)?,
                react(plans[1].kind, &plans[1].xy_m)?,
                react(plans[2].kind, &plans[2].xy_m)?,
            ];
            let optimal = optimal_plan(
                utility,
                &plans,
                object_start,
                [&truths[0], &truths[1], &truths[2]],
            )
            .map_err(planner_error(case))?;
            Ok(Some(Truth::Plans {
                utility,
                plans: Box::new(plans),
                truths,
                optimal,
            }))
        }
        None => {
            let ego = ego_future(case);
            let object = react(PlanKind::Normal, &ego)?;
            let others = case.others_futures().ok_or_else(|| EngineError::Case {
                case: case.id.clone(),
                reason: "another agent's logged future is not valid at every step".into(),
            })?;
            let objects: Vec<&[[f32; 2]]> = std::iter::once(object.as_slice())
                .chain(others.iter().map(Vec::as_slice))
                .collect();
            let label = WarningUtility::default()
                .near_collision_any(&ego, &objects)
                .map_err(planner_error(case))?;
            Ok(Some(Truth::Warning {
                ego,
                object,
                others,
                label,
            }))
        }
    }
}

fn mean_over_plans(
    forecasts: &[Forecast; 3],
    truths: &[Vec<[f32; 2]>; 3],
) -> planner::Result<Accuracy> {
    let mut mean = AccuracyMean::default();
    for (f, t) in forecasts.iter().zip(truths) {
        mean.push(&accuracy(f, t)?);
    }
    mean.mean()
}

/// One predictor's record of one case.
fn record(case: &Case, truth: &Truth, p: &dyn Predictor) -> Result<CaseRecord, EngineError> {
    match truth {
        Truth::Plans {
            utility,
            plans,
            truths,
            optimal,
        } => {
            let forecasts = p.forecast_plans(case, plans).map_err(predictor_error(p))?;
            let utilities =
                plan_utilities(*utility, plans, case.object.xy_m[case.current], &forecasts)
                    .map_err(planner_error(case))?;
            let decision = PlanDecision::from_utilities(utilities);
            Ok(CaseRecord::Plan(PlanCaseRecord {
                case_id: case.id.clone(),
                optimal_plan: optimal.kind as usize,
                true_utilities: optimal.utilities,
                predicted_utilities: decision.utilities,
                scores: decision.scores,
                accuracy: mean_over_plans(&forecasts, truths).map_err(planner_error(case))?,
            }))
        }
        Truth::Warning {
            ego,
            object,
            others,
            label,
        } => {
            let forecast = p.forecast_joint(case).map_err(predictor_error(p))?;
            let decision = decide_warning(&WarningUtility::default(), &forecast);
            let truths: Vec<&[[f32; 2]]> = [ego.as_slice(), object.as_slice()]
                .into_iter()
                .chain(others.iter().map(Vec::as_slice))
                .collect();
            Ok(CaseRecord::Warning(WarningCaseRecord {
                case_id: case.id.clone(),
                label: u8::from(*label),
                score: decision.warn_score,
                accuracy: joint_accuracy(&forecast, &truths).map_err(planner_error(case))?,
            }))
        }
    }
}

fn run_metrics(records: &[CaseRecord]) -> Metrics {
    let mut mean = AccuracyMean::default();
    for r in records {
        mean.push(r.accuracy());
    }
    let auc = match records.first() {
        Some(CaseRecord::Warning(_)) => {
            let (labels, scores): (Vec<bool>, Vec<f64>) = records
                .iter()
                .filter_map(|r| match r {
                    CaseRecord::Warning(w) => Some((w.label == 1, w.score)),
                    CaseRecord::Plan(_) => None,
                })
                .unzip();
            binary_auc(&labels, &scores)
        }
        _ => {
            // Cases whose true utilities tie at the top have no best plan: left out.
            let (labels, scores): (Vec<usize>, Vec<[f64; 3]>) = records
                .iter()
                .filter_map(|r| match r {
                    CaseRecord::Plan(p) if !top_is_tied(&p.true_utilities) => {
                        Some((p.optimal_plan, p.scores))
                    }
                    _ => None,
                })
                .unzip();
            ovo_macro_auc(&labels, &scores)
        }
    };
    Metrics::new(mean.mean().ok(), auc)
}

/// Evaluates every predictor on every case of `set`. Cases run in parallel; the results are in
/// case order and do not depend on the number of threads.
pub fn evaluate(
    set: &CaseSet,
    settings: &EvalSettings,
    predictors: &[Box<dyn Predictor>],
) -> Result<RunResults, EngineError> {
    let mut skipped = set.skipped.clone();
    let reactor = settings.reactor.reactor();
    let utility = settings.task.plan_utility();
    let per_case: Vec<Option<(Truth, Vec<CaseRecord>)>> = set
        .cases
        .par_iter()
        .map(|case| {
            let Some(truth) = case_truth(case, settings, utility.as_deref(), reactor.as_ref())?
            else {
                return Ok(None);
            };
            let records = predictors
                .iter()
                .map(|p| record(case, &truth, p.as_ref()))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(Some((truth, records)))
        })
        .collect::<Result<_, EngineError>>()?;
    let mut runs: Vec<Vec<CaseRecord>> = predictors
        .iter()
        .map(|_| Vec::with_capacity(per_case.len()))
        .collect();
    let mut class_counts = vec![0usize; if settings.task == Task::Warning { 2 } else { 3 }];
    let mut tied_truths = 0;
    for item in per_case {
        let Some((truth, records)) = item else {
            *skipped.entry(SkipReason::ParkedEgo).or_default() += 1;
            continue;
        };
        match truth {
            Truth::Plans { optimal, .. } => {
                class_counts[optimal.kind as usize] += 1;
                tied_truths += usize::from(optimal.is_tied());
            }
            Truth::Warning { label, .. } => class_counts[usize::from(label)] += 1,
        }
        for (run, r) in runs.iter_mut().zip(records) {
            run.push(r);
        }
    }
    let skipped: BTreeMap<String, usize> = skipped
        .iter()
        .map(|(r, n)| (super::results::reason_name(*r), *n))
        .collect();
    Ok(RunResults {
        task: settings.task,
        reactor: settings.reactor,
        seed: settings.seed,
        data: set.source.clone(),
        cases: class_counts.iter().sum(),
        class_counts,
        tied_truths,
        skipped,
        runs: predictors
            .iter()
            .zip(runs)
            .map(|(p, cases)| PredictorRun {
                predictor: p.name(),
                metrics: run_metrics(&cases),
                cases,
            })
            .collect(),
    })
}
