//! Closed-loop rollouts: the ego re-plans as the world unfolds with a predictor in the loop,
//! the object reacts step by step to what the ego actually does, and the rollout is scored
//! afterwards from its recorded history (the "dynamics gap" that one-shot scores miss).
//!
//! # One rollout (one case)
//!
//! Every agent has a state at each step of the case's future (10 Hz, 80 steps in WOMD), from
//! the case's current step. Every replan interval (default [`DEFAULT_REPLAN_S`], 1 s):
//!
//! 1. the predictor's view ([`view`]): a [`Case`] whose observed steps are the last T_p
//!    simulated states of ego and object (the log's own past before the rollout began),
//!    re-centred on the pair's current positions as cases are (the paper's normalisation), and
//!    whose ego future is the ego's reference along its route: the logged path from the ego's
//!    current progress, at the logged step lengths of the coming T_f steps (past the log's end,
//!    the last one). The object's future is masked (invalid): predictors read the past only.
//! 2. the three plans: [`planner::plan_candidates`] on the view (0.8x / 1.0x / 1.2x the
//!    reference progress from the ego's current speed, with the plans' acceleration limits);
//! 3. forecasts of the object under each plan: the predictor on the view; the `log` oracle runs
//!    a clone of the rollout's own object driver forward under each plan (a true oracle);
//! 4. the plan with the highest predicted task utility ([`planner::PlanDecision`]) is executed
//!    until the next replan, and becomes the object's view of the ego's intent
//!    ([`reactors::ObjectDriver::set_intent`]).
//!
//! Each step ([`state::step`], a pure function of an explicit [`state::SimState`]) moves the ego
//! to its plan's next point and the object by its driver ([`reactors::Reactor::driver`]: IDM by
//! default, log replay; the heuristic refuses) given the ego as it is now; the other agents of
//! the case replay their logs and count as obstacles. Nothing here draws random numbers: the
//! reactor gets the case's seed from the run's seed ([`super::seeds`]), so the same seed gives
//! the same rollouts whatever the thread count.
//!
//! The full history ([`RolloutHistory`]: every agent's pose and box at every step, the plans,
//! forecasts and choice at every replan) is public for recording; [`metrics`] scores it.

pub mod history;
pub mod metrics;
pub mod record;
pub mod results;
pub mod state;
pub mod view;

use planner::{Task, TaskUtility, is_parked, plan_candidates};
use predictor::{Predictor, PredictorError};
use rayon::prelude::*;
use reactors::{Reactor, ReactorError, ReactorKind};
use scenarios::case::{Case, SkipReason};

use super::dataset::CaseSet;
use super::evaluate::EvalSettings;
use super::predictors::PredictorSpec;
use super::seeds::{Stream, case_seed};

pub use history::{AgentInfo, AgentRole, Frame, Pose, Replan, RolloutHistory};
pub use metrics::RolloutMetrics;
pub use results::{ClosedLoopResults, PredictorRollouts, RolloutAggregates, RolloutRecord};
pub use state::{SimState, World, step};

/// Default replan interval, s (the 1 s: 10 steps at 10 Hz).
pub const DEFAULT_REPLAN_S: f32 = 1.0;

/// What a closed-loop run does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutSettings {
    /// The planning task whose utility picks the plan (planning or altruistic).
    pub task: Task,
    /// The object's reactor (IDM or log replay).
    pub reactor: ReactorKind,
    /// The run's seed.
    pub seed: u64,
    /// Time between replans, s (rounded to whole steps, at least one).
    pub replan_s: f32,
}

impl RolloutSettings {
    /// Checks what every rollout needs: a planning task (the warning task chooses no plan to
    /// drive) and a positive replan interval.
    pub fn check(&self) -> Result<(), RolloutError> {
        if !self.task.is_planning() {
            return Err(RolloutError::NotPlanning(self.task));
        }
        if !(self.replan_s.is_finite() && self.replan_s > 0.0) {
            return Err(RolloutError::ReplanInterval(self.replan_s));
        }
        Ok(())
    }

    /// The open-loop settings of the same task, reactor and seed (predictors are built from
    /// them).
    pub fn eval_settings(&self) -> EvalSettings {
        EvalSettings {
            task: self.task,
            reactor: self.reactor,
            seed: self.seed,
        }
    }
}

/// Why a rollout could not run.
#[derive(Debug, thiserror::Error)]
pub enum RolloutError {
    /// The task chooses no plan for the ego to drive.
    #[error(
        "closed-loop rollouts need a planning task (planning or altruistic): the {0} task \
         chooses no plan for the ego to drive"
    )]
    NotPlanning(Task),
    /// The replan interval is not a positive number of seconds.
    #[error("replan interval {0} s is not a positive number")]
    ReplanInterval(f32),
    /// The planner rejected a view or a forecast.
    #[error("case {case}: planner: {source}")]
    Planner {
        /// Case id.
        case: String,
        /// The error.
        source: planner::Error,
    },
    /// The reactor failed or has no closed-loop form (its message names the case).
    #[error("reactor: {source}")]
    Reactor {
        /// Case id.
        case: String,
        /// The error.
        source: ReactorError,
    },
    /// A predictor failed.
    #[error("case {case}: predictor {predictor}: {source}")]
    Predictor {
        /// Case id.
        case: String,
        /// Predictor name.
        predictor: String,
        /// The error (boxed: it is large).
        source: Box<PredictorError>,
    },
    /// The case lacks what a rollout needs.
    #[error("case {case}: {reason}")]
    Case {
        /// Case id.
        case: String,
        /// What is wrong.
        reason: String,
    },
}

/// Where the forecasts at each replan come from.
pub enum Forecaster {
    /// The `log` oracle: the rollout's own reactor run forward from the current state under
    /// each plan.
    Oracle,
    /// A predictor on the view of the last observed states.
    Model(Box<dyn Predictor>),
}

impl Forecaster {
    /// The forecaster of a predictor named on the command line (`log` is the oracle).
    pub fn from_spec(
        spec: &PredictorSpec,
        settings: &RolloutSettings,
    ) -> Result<Self, PredictorError> {
        Ok(match spec {
            PredictorSpec::Log => Forecaster::Oracle,
            other => Forecaster::Model(other.build(&settings.eval_settings())?),
        })
    }

    /// The name in tables and results (`log`, `cv`, `tip:PATH`, ...).
    pub fn name(&self) -> String {
        match self {
            Forecaster::Oracle => "log".into(),
            Forecaster::Model(p) => p.name(),
        }
    }
}

/// One scored rollout.
#[derive(Debug, Clone)]
pub struct Rollout {
    /// Everything that happened.
    pub history: RolloutHistory,
    /// Its scores.
    pub metrics: RolloutMetrics,
}

/// The rollout of one case; `Ok(None)` for a parked ego (its plans at the start end less than
/// 1 m apart, skipped as in the open loop).
pub fn rollout_case(
    case: &Case,
    settings: &RolloutSettings,
    utility: &dyn TaskUtility,
    reactor: &dyn Reactor,
    forecaster: &Forecaster,
) -> Result<Option<Rollout>, RolloutError> {
    settings.check()?;
    let world = World::new(case, settings, utility)?;
    let plans = plan_candidates(case).map_err(|source| RolloutError::Planner {
        case: case.id.clone(),
        source,
    })?;
    if is_parked(&plans) {
        return Ok(None);
    }
    let driver = reactor
        .driver(case, case_seed(settings.seed, &case.id, Stream::Reactor))
        .map_err(|source| RolloutError::Reactor {
            case: case.id.clone(),
            source,
        })?;
    let mut state = SimState::start(&world, driver);
    let mut history = RolloutHistory::start(&world, &state);
    while !state.done(&world) {
        let (next, replan) = step(&world, forecaster, state)?;
        history.push(&world, &next, replan);
        state = next;
    }
    let metrics = RolloutMetrics::of(&world, &history).map_err(|source| RolloutError::Planner {
        case: case.id.clone(),
        source,
    })?;
    Ok(Some(Rollout { history, metrics }))
}

/// Rolls every case of `set` out with every forecaster, cases in parallel; the results are in
/// case order and do not depend on the number of threads.
pub fn run_closed_loop(
    set: &CaseSet,
    settings: &RolloutSettings,
    forecasters: &[Forecaster],
) -> Result<ClosedLoopResults, RolloutError> {
    settings.check()?;
    let utility = settings
        .task
        .plan_utility()
        .ok_or(RolloutError::NotPlanning(settings.task))?;
    let reactor = settings.reactor.reactor();
    let per_case: Vec<Option<Vec<RolloutRecord>>> = set
        .cases
        .par_iter()
        .map(|case| {
            let mut records = Vec::with_capacity(forecasters.len());
            for f in forecasters {
                match rollout_case(case, settings, utility.as_ref(), reactor.as_ref(), f)? {
                    Some(r) => records.push(RolloutRecord::new(&case.id, &r)),
                    None => return Ok(None),
                }
            }
            Ok(Some(records))
        })
        .collect::<Result<_, RolloutError>>()?;
    let mut skipped = set.skipped.clone();
    let mut runs: Vec<Vec<RolloutRecord>> = forecasters.iter().map(|_| Vec::new()).collect();
    for item in per_case {
        let Some(records) = item else {
            *skipped.entry(SkipReason::ParkedEgo).or_default() += 1;
            continue;
        };
        for (run, r) in runs.iter_mut().zip(records) {
            run.push(r);
        }
    }
    Ok(ClosedLoopResults::new(
        settings,
        &set.source,
        &skipped,
        forecasters.iter().map(Forecaster::name).zip(runs).collect(),
    ))
}
