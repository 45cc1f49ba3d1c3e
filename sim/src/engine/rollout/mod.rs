//! Closed-loop rollouts: the ego re-plans as the world unfolds with a predictor in the loop,
//! the object reacts step by step to what the ego actually does, and the rollout is scored
//! afterwards from its recorded history (the "dynamics gap" that one-shot scores miss).
//!
//! # One rollout (one case)
//!
//! Every agent has a state at each step of the case's future (10 Hz, 80 steps in WOMD), from
//! the case's current step. Every replan interval (default [`DEFAULT_REPLAN_S`], 1 s):
//!
//! 1. the predictor's view ([`view`]): a [`Case`](scenarios::case::Case) whose observed steps
//!    are the last T_p simulated states of ego and object (the log's own past before the
//!    rollout began), re-centred on the pair's current positions as cases are (the paper's
//!    normalisation), and whose ego future is the ego's reference along its route: the logged
//!    path from the ego's current progress, at the logged step lengths of the coming T_f steps
//!    (past the log's end, the last one). The object's future is masked (invalid): predictors
//!    read the past only.
//! 2. the candidates of the planner ([`policy`], [`PlannerKind`]): the paper's three plans
//!    ([`planner::plan_candidates`] on the view: 0.8x / 1.0x / 1.2x the reference progress),
//!    or the PDM planner's IDM proposals (a stop and 20..100 % of the route's speed, on the
//!    route and 1 m to either side where the map's lanes cover the ego);
//! 3. forecasts of the object under each candidate ([`policy::forecasts`]): the predictor on
//!    the view (once when it does not read the plan); the `log` oracle runs the world itself
//!    forward under each candidate with the same [`advance`] (a true oracle);
//! 4. the choice: the paper's plan with the highest predicted task utility, or the PDM
//!    proposal with the best nuPlan-style score (its expected value over the forecast's
//!    samples; an emergency brake overrides it when it collides soon); the always-aggressive
//!    baseline takes the fastest candidate, the blind one scores with nothing known of the
//!    others. It is driven until the next replan and becomes the object's (and the IDM
//!    others') view of the ego's intent ([`reactors::ObjectDriver::set_intent`]).
//!
//! Each step ([`advance()`], a pure, infallible function of the [`World`], the [`SimState`]
//! and the ego's [`Action`], after Waymax) moves the object by its driver
//! ([`reactors::Reactor::driver`]: IDM by default, log replay; the heuristic refuses) and the
//! other agents ([`OthersMode`]: their logs, or IDM along their logged paths) given the ego as
//! it is now, then the ego to its next pose. Nothing here draws random numbers: the reactor
//! gets the case's seed from the run's seed ([`super::seeds`]), so the same seed gives the
//! same rollouts whatever the thread count; the bootstrap intervals ([`aggregates`]) draw from
//! the run's seed alone.
//!
//! The full history ([`RolloutHistory`]: every agent's pose and box at every step, the
//! candidates, forecasts and choice at every replan) is public for recording; [`metrics`] and
//! [`score`] (nuPlan's closed-loop score, at-fault collisions, box distances) score it.
//! [`RolloutSettings`] are checked once, when they are made; [`run`] rolls cases out (in
//! parallel over a set, keeping the histories of the cases a recording shows; a case that
//! cannot be rolled out is skipped by reason).

pub mod advance;
pub mod aggregates;
pub mod forecaster;
pub mod history;
pub mod metrics;
pub mod policy;
pub mod pose;
pub mod results;
pub mod run;
pub mod score;
pub mod settings;
pub mod state;
pub mod view;

pub use advance::{Action, advance};
pub use aggregates::{Interval, RolloutAggregates, VsOracle};
pub use forecaster::Forecaster;
pub use history::{AgentInfo, AgentRole, Frame, Replan, RolloutHistory};
pub use metrics::RolloutMetrics;
pub use pose::{EgoPose, Pose};
pub use results::{ClosedLoopResults, PredictorRollouts, Rollout, RolloutRecord};
pub use run::{
    CaseRollout, RecordedRollouts, RolledOut, roll_out, rollout_case, run_closed_loop,
    run_closed_loop_detailed,
};
pub use score::RolloutScore;
pub use settings::{DEFAULT_REPLAN_S, OthersMode, PlannerKind, RolloutSettings};
pub use state::{SimState, World};
