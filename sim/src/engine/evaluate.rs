//! The evaluation loop of one case (DESIGN.md, "The evaluation loop"), run over all cases in
//! parallel: plans, the reactor's truth for each, the optimal plan, then each predictor's
//! forecasts, predicted utilities, class scores and accuracy.

use std::collections::BTreeMap;

use planner::{
    Accuracy, AccuracyMean, Forecast, JointForecast, Plan, PlanDecision, Task, TaskUtility,
    WarningDecision, WarningUtility, accuracy, decide_warning, efficiency_m, is_contested,
    is_parked, joint_accuracy, optimal_plan, plan_candidates, plan_utilities,
};
use predictor::{Predictor, SceneCounts, SceneFlags, forecasts_for_three};
use rayon::prelude::*;
use reactors::ReactorKind;
use scenarios::case::{Case, PlanKind, SkipReason};
use serde::{Deserialize, Serialize};

use super::dataset::CaseSet;
use super::oracle::{ego_future, joint_truth, truth, truths_of_three};
use super::results::{
    CaseRecord, Metrics, PlanCaseRecord, PredictorRun, RunResults, WarningCaseRecord,
};
use crate::{Error, Result};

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

/// The truth of one case.
#[derive(Debug, Clone)]
pub enum Truth {
    /// Planning tasks: the plans, the object's answer to each, and the optimal plan.
    Plans {
        /// Conservative, normal and aggressive plans.
        plans: Box<[Plan; 3]>,
        /// The reactor's object future under each plan (T_f points, case frame, m).
        truths: [Vec<[f32; 2]>; 3],
        /// True utilities and the optimal plan (the label).
        optimal: planner::OptimalPlan,
        /// The ego's distance travelled under each plan, m.
        progress_m: [f64; 3],
        /// Whether the decision depends on the object ([`planner::is_contested`]).
        contested: bool,
    },
    /// Warning: the logged ego future, the object's answer to it, the other agents' logged
    /// futures (`case.others`), and the near-collision label (the ego near any of them).
    Warning {
        /// The ego's logged future (T_f points, m).
        ego: Vec<[f32; 2]>,
        /// The reactor's object future under it (T_f points, m).
        object: Vec<[f32; 2]>,
        /// The other agents' logged futures (`case.others`, T_f points each, m).
        others: Vec<Vec<[f32; 2]>>,
        /// True when the ego comes closer than d_warn to the object or another agent.
        label: bool,
    },
}

/// What scores a case's plans (or warns): a predictor's forecasts through the task's utility,
/// or nothing at all.
pub enum Scorer {
    /// A predictor: its forecasts, through the task utility.
    Predictor(Box<dyn Predictor>),
    /// The `log` predictor, the truth itself: its forecast under each plan is the reactor's
    /// answer that the loop computed for the case's truth (one sample, weight 1), not asked of
    /// the reactor again. [`super::oracle::Oracle`] is the same predictor where the loop has no
    /// truth at hand (the closed loop).
    Log,
    /// The object-blind baseline, `blind`: the task's utility with nothing known of the object
    /// ([`TaskUtility::blind_utility`]: the safety term at its cap, so plans rank by their own
    /// progress under u_P and tie under u_Pa); for warning, u_W(warn) = 0 (no sample comes
    /// near), so it never warns and its AUC-ROC is 0.5. It forecasts nothing and has no
    /// accuracy. Any gain over it is what the forecasts add.
    Blind,
}

impl Scorer {
    /// The name in tables and results (`blind`, `cv`, `tip:PATH`, ...).
    pub fn name(&self) -> String {
        match self {
            Scorer::Predictor(p) => p.name(),
            Scorer::Log => "log".into(),
            Scorer::Blind => "blind".into(),
        }
    }

    /// Whether it reads the map around a case ([`Predictor::needs_map`]).
    pub fn needs_map(&self) -> bool {
        match self {
            Scorer::Predictor(p) => p.needs_map(),
            Scorer::Log | Scorer::Blind => false,
        }
    }

    /// What it masks of `case`'s input ([`Predictor::masked_inputs`]).
    pub fn masked_inputs(&self, case: &Case) -> Option<SceneFlags> {
        match self {
            Scorer::Predictor(p) => p.masked_inputs(case),
            Scorer::Log | Scorer::Blind => None,
        }
    }
}

impl From<Box<dyn Predictor>> for Scorer {
    fn from(p: Box<dyn Predictor>) -> Self {
        Scorer::Predictor(p)
    }
}

/// One scorer's forecast of one case and the decision it led to.
#[derive(Debug, Clone)]
pub enum CaseForecast {
    /// Planning tasks: the object's samples under each plan and the predicted utilities.
    Plans {
        /// One forecast per plan, class order (`None` for the blind baseline).
        forecasts: Option<[Forecast; 3]>,
        /// Predicted utilities, class scores and the chosen plan.
        decision: PlanDecision,
    },
    /// Warning: joint samples of ego and object, and the warning decision.
    Joint {
        /// The joint forecast (`None` for the blind baseline).
        forecast: Option<JointForecast>,
        /// u_W(warn) and whether to warn.
        decision: WarningDecision,
    },
}

/// Everything the loop computed for one case, kept only for the cases a caller asks for (a
/// recording): the truth and each predictor's forecast, in predictor order.
#[derive(Debug, Clone)]
pub struct CaseDetail {
    /// Index of the case in its [`CaseSet`].
    pub index: usize,
    /// Plans, the reactor's answers and the optimal plan (or the warning truth).
    pub truth: Truth,
    /// One forecast per predictor, in the order the predictors were given.
    pub forecasts: Vec<CaseForecast>,
}

/// The task's plan utility (`settings.task.plan_utility()`), `None` for warning.
type PlanUtility<'u> = Option<&'u (dyn TaskUtility + Send + Sync)>;

/// The truth of a case; `Ok(None)` for a parked ego (planning tasks).
pub(crate) fn case_truth(
    case: &Case,
    settings: &EvalSettings,
    utility: PlanUtility<'_>,
    reactor: &dyn reactors::Reactor,
) -> Result<Option<Truth>> {
    let react = |kind: PlanKind, plan_xy_m: &[[f32; 2]]| {
        truth(reactor, settings.seed, case, kind, plan_xy_m).map_err(Error::reactor(case))
    };
    let object_start = case.object.xy_m[case.current];
    match utility {
        Some(utility) => {
            let plans = plan_candidates(case).map_err(Error::planner(case))?;
            if is_parked(&plans) {
                return Ok(None);
            }
            let truths = truths_of_three(reactor, settings.seed, case, &plans)
                .map_err(Error::reactor(case))?;
            let optimal = optimal_plan(
                utility,
                &plans,
                object_start,
                [&truths[0], &truths[1], &truths[2]],
            )
            .map_err(Error::planner(case))?;
            let progress_m = plans
                .each_ref()
                .map(|p| efficiency_m(p.start_xy_m, &p.xy_m));
            let blind = plans.each_ref().map(|p| utility.blind_utility(p));
            Ok(Some(Truth::Plans {
                contested: is_contested(&optimal.utilities, &blind, &progress_m),
                plans: Box::new(plans),
                truths,
                optimal,
                progress_m,
            }))
        }
        None => {
            let ego = ego_future(case);
            let object = react(PlanKind::Normal, &ego)?;
            let others = case.others_futures().ok_or_else(|| Error::Case {
                case: case.id.clone(),
                reason: "another agent's logged future is not valid at every step".into(),
            })?;
            let objects: Vec<&[[f32; 2]]> = std::iter::once(object.as_slice())
                .chain(others.iter().map(Vec::as_slice))
                .collect();
            let label = WarningUtility::default()
                .near_collision_any(&ego, &objects)
                .map_err(Error::planner(case))?;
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

/// One scorer's record of one case, with the forecast it came from (kept by the caller for
/// recorded cases only, dropped otherwise).
fn record(
    case: &Case,
    truth: &Truth,
    utility: PlanUtility<'_>,
    scorer: &Scorer,
) -> Result<(CaseRecord, CaseForecast)> {
    match truth {
        Truth::Plans {
            plans,
            truths,
            optimal,
            progress_m,
            contested,
        } => {
            let Some(utility) = utility else {
                unreachable!("plan truths are only built with a plan utility")
            };
            let forecasts = match scorer {
                Scorer::Predictor(p) => Some(
                    forecasts_for_three(p.as_ref(), case, plans)
                        .map_err(Error::predictor(case, p.as_ref()))?,
                ),
                Scorer::Log => Some(
                    Forecast::certain_each([&truths[0], &truths[1], &truths[2]])
                        .map_err(Error::planner(case))?,
                ),
                Scorer::Blind => None,
            };
            let (utilities, accuracy) = match &forecasts {
                Some(forecasts) => (
                    plan_utilities(utility, plans, case.object.xy_m[case.current], forecasts)
                        .map_err(Error::planner(case))?,
                    Some(mean_over_plans(forecasts, truths).map_err(Error::planner(case))?),
                ),
                None => (plans.each_ref().map(|p| utility.blind_utility(p)), None),
            };
            let decision = PlanDecision::from_utilities(utilities);
            let record = CaseRecord::Plan(PlanCaseRecord {
                case_id: case.id.clone(),
                optimal_plan: optimal.kind as usize,
                true_utilities: optimal.utilities,
                predicted_utilities: decision.utilities,
                scores: decision.scores,
                tied: optimal.is_tied(),
                plan_progress_m: *progress_m,
                contested: *contested,
                accuracy,
            });
            Ok((
                record,
                CaseForecast::Plans {
                    forecasts,
                    decision,
                },
            ))
        }
        Truth::Warning {
            ego,
            object,
            others,
            label,
        } => {
            let forecast = match scorer {
                Scorer::Predictor(p) => Some(
                    p.forecast_joint(case)
                        .map_err(Error::predictor(case, p.as_ref()))?,
                ),
                Scorer::Log => Some(
                    joint_truth(ego.clone(), object.clone(), others.clone())
                        .map_err(Error::planner(case))?,
                ),
                Scorer::Blind => None,
            };
            let (decision, accuracy) = match &forecast {
                Some(forecast) => {
                    let truths: Vec<&[[f32; 2]]> = [ego.as_slice(), object.as_slice()]
                        .into_iter()
                        .chain(others.iter().map(Vec::as_slice))
                        .collect();
                    (
                        decide_warning(&WarningUtility::default(), forecast),
                        Some(joint_accuracy(forecast, &truths).map_err(Error::planner(case))?),
                    )
                }
                None => (WarningDecision::blind(), None),
            };
            let record = CaseRecord::Warning(WarningCaseRecord {
                case_id: case.id.clone(),
                label: u8::from(*label),
                score: decision.warn_score,
                accuracy,
            });
            Ok((record, CaseForecast::Joint { forecast, decision }))
        }
    }
}

/// Evaluates every scorer (predictors and the blind baseline) on every case of `set`. Cases run in parallel; the results are in
/// case order and do not depend on the number of threads.
pub fn evaluate(
    set: &CaseSet,
    settings: &EvalSettings,
    predictors: &[Scorer],
) -> Result<RunResults> {
    evaluate_detailed(set, settings, predictors, &[]).map(|(results, _)| results)
}

/// What a run's totals need of one evaluated case's truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CaseTally {
    /// Its ground-truth class: the optimal plan (planning tasks) or the label (warning).
    pub class: usize,
    /// Planning tasks: whether its true utilities tie at the top.
    pub tied: bool,
    /// Planning tasks: whether its decision depends on the object.
    pub contested: bool,
}

impl CaseTally {
    fn of(truth: &Truth) -> Self {
        match truth {
            Truth::Plans {
                optimal, contested, ..
            } => Self {
                class: optimal.kind as usize,
                tied: optimal.is_tied(),
                contested: *contested,
            },
            Truth::Warning { label, .. } => Self {
                class: usize::from(*label),
                tied: false,
                contested: false,
            },
        }
    }
}

/// One evaluated case: its place in the set, its truth's tally, and each predictor's record
/// and what it masked, in predictor order.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoredCase {
    /// Index of the case in its [`CaseSet`] (a shard's: in the whole set).
    pub index: usize,
    /// What the totals need of its truth.
    pub tally: CaseTally,
    /// One record per predictor.
    pub records: Vec<CaseRecord>,
    /// What each predictor masked of its input (`None`: a predictor that masks nothing).
    pub masked: Vec<Option<SceneFlags>>,
}

/// The cases of a set through the loop, in case order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scored {
    /// The evaluated cases, by ascending index.
    pub cases: Vec<ScoredCase>,
    /// Indices of the cases skipped for a parked ego (planning tasks), ascending.
    pub parked: Vec<usize>,
}

/// [`evaluate`], also returning the details of the cases at `recorded` (indices into
/// `set.cases`, ascending), in case order; parked egos give no detail. The other cases cost
/// nothing more than in [`evaluate`]: their forecasts are dropped as soon as they are scored.
pub fn evaluate_detailed(
    set: &CaseSet,
    settings: &EvalSettings,
    predictors: &[Scorer],
    recorded: &[usize],
) -> Result<(RunResults, Vec<CaseDetail>)> {
    let (scored, details) = score_cases(set, settings, predictors, recorded)?;
    let names = predictors.iter().map(Scorer::name).collect();
    let skipped = skipped_names(&set.skipped);
    Ok((
        tally(settings, &set.source, skipped, names, scored),
        details,
    ))
}

/// The skip reasons of `skipped` by their names in `results.json`.
pub fn skipped_names(skipped: &BTreeMap<SkipReason, usize>) -> BTreeMap<String, usize> {
    skipped
        .iter()
        .map(|(r, n)| (super::results::reason_name(*r), *n))
        .collect()
}

/// Every case of `set` through the loop with every predictor, in parallel (the result is in
/// case order and does not depend on the number of threads), with the details of the cases at
/// `recorded` ([`evaluate_detailed`]).
pub fn score_cases(
    set: &CaseSet,
    settings: &EvalSettings,
    predictors: &[Scorer],
    recorded: &[usize],
) -> Result<(Scored, Vec<CaseDetail>)> {
    let reactor = settings.reactor.reactor();
    let utility = settings.task.plan_utility();
    let per_case: Vec<Option<(ScoredCase, Option<CaseDetail>)>> = set
        .cases
        .par_iter()
        .enumerate()
        .map(|(index, case)| {
            let Some(truth) = case_truth(case, settings, utility.as_deref(), reactor.as_ref())?
            else {
                return Ok(None);
            };
            let scored = predictors
                .iter()
                .map(|p| record(case, &truth, utility.as_deref(), p))
                .collect::<Result<Vec<_>>>()?;
            let keep = recorded.binary_search(&index).is_ok();
            let (records, forecasts): (Vec<CaseRecord>, Vec<CaseForecast>) =
                scored.into_iter().unzip();
            let masked = predictors.iter().map(|p| p.masked_inputs(case)).collect();
            let tally = CaseTally::of(&truth);
            let detail = keep.then_some(CaseDetail {
                index,
                truth,
                forecasts,
            });
            let case = ScoredCase {
                index,
                tally,
                records,
                masked,
            };
            Ok(Some((case, detail)))
        })
        .collect::<Result<_>>()?;
    let mut scored = Scored::default();
    let mut details = Vec::new();
    for (index, item) in per_case.into_iter().enumerate() {
        match item {
            Some((case, detail)) => {
                scored.cases.push(case);
                details.extend(detail);
            }
            None => scored.parked.push(index),
        }
    }
    Ok((scored, details))
}

/// A run's results from its scored cases (in case order), the predictors' `names`, where the
/// cases came from (`source`) and what was skipped before the loop (`skipped`, by name): the
/// counts and every metric computed from the case records. A single run and `sim merge` of its
/// shards both end here, so they write the same bytes.
pub fn tally(
    settings: &EvalSettings,
    source: &str,
    mut skipped: BTreeMap<String, usize>,
    names: Vec<String>,
    scored: Scored,
) -> RunResults {
    let mut runs: Vec<Vec<CaseRecord>> = names
        .iter()
        .map(|_| Vec::with_capacity(scored.cases.len()))
        .collect();
    let mut masked: Vec<Option<SceneCounts>> = vec![None; names.len()];
    let mut class_counts = vec![0usize; if settings.task == Task::Warning { 2 } else { 3 }];
    let (mut tied_truths, mut contested_cases) = (0, 0);
    for case in scored.cases {
        class_counts[case.tally.class] += 1;
        tied_truths += usize::from(case.tally.tied);
        contested_cases += usize::from(case.tally.contested);
        for ((run, counts), (r, flags)) in runs
            .iter_mut()
            .zip(&mut masked)
            .zip(case.records.into_iter().zip(case.masked))
        {
            run.push(r);
            if let Some(flags) = flags {
                counts.get_or_insert_with(SceneCounts::default).add(&flags);
            }
        }
    }
    if !scored.parked.is_empty() {
        *skipped
            .entry(super::results::reason_name(SkipReason::ParkedEgo))
            .or_default() += scored.parked.len();
    }
    RunResults {
        task: settings.task,
        reactor: settings.reactor,
        seed: settings.seed,
        data: source.to_owned(),
        cases: class_counts.iter().sum(),
        class_counts,
        tied_truths,
        contested: contested_cases,
        skipped,
        runs: names
            .into_iter()
            .zip(runs)
            .zip(masked)
            .map(|((predictor, cases), masked_inputs)| PredictorRun {
                predictor,
                metrics: Metrics::of(&cases),
                masked_inputs,
                cases,
            })
            .collect(),
        stratified: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::dataset::synthetic_case_set;
    use crate::engine::oracle::Oracle;

    #[test]
    fn the_log_scorer_scores_what_the_oracle_predictor_forecasts() {
        let set = synthetic_case_set(7, 40, 3).unwrap();
        for task in [Task::Planning, Task::Altruistic, Task::Warning] {
            for reactor in [ReactorKind::Idm, ReactorKind::Heuristic, ReactorKind::Log] {
                let settings = EvalSettings {
                    task,
                    reactor,
                    seed: 3,
                };
                let oracle = Scorer::Predictor(Box::new(Oracle::new(reactor, 3)));
                let results = evaluate(&set, &settings, &[Scorer::Log, oracle]).unwrap();
                let [log, asked] = &results.runs[..] else {
                    panic!("two runs")
                };
                assert_eq!(log.predictor, "log");
                assert_eq!(log.cases, asked.cases, "{task:?} {reactor:?}");
                assert_eq!(log.metrics, asked.metrics, "{task:?} {reactor:?}");
            }
        }
    }
}
