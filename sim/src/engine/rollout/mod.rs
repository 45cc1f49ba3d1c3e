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
//! 2. the three plans: [`planner::plan_candidates`] on the view (0.8x / 1.0x / 1.2x the
//!    reference progress from the ego's current speed, with the plans' acceleration limits);
//! 3. forecasts of the object under each plan: the predictor on the view; the `log` oracle runs
//!    a clone of the rollout's own object driver forward under each plan (a true oracle);
//! 4. the plan with the highest predicted task utility ([`planner::PlanDecision`]) is executed
//!    until the next replan, and becomes the object's view of the ego's intent
//!    ([`reactors::ObjectDriver::set_intent`]).
//!
//! Each step ([`step::step`], a pure function of an explicit [`state::SimState`]) moves the ego
//! to its plan's next point and the object by its driver ([`reactors::Reactor::driver`]: IDM by
//! default, log replay; the heuristic refuses) given the ego as it is now; the other agents of
//! the case replay their logs and count as obstacles. Nothing here draws random numbers: the
//! reactor gets the case's seed from the run's seed ([`super::seeds`]), so the same seed gives
//! the same rollouts whatever the thread count.
//!
//! The full history ([`RolloutHistory`]: every agent's pose and box at every step, the plans,
//! forecasts and choice at every replan) is public for recording; [`metrics`] scores it.
//! [`RolloutSettings`] are checked once, when they are made; [`run`] rolls cases out (in
//! parallel over a set, keeping the histories of the cases a recording shows).

pub mod forecaster;
pub mod history;
pub mod metrics;
pub mod results;
pub mod run;
pub mod settings;
pub mod state;
pub mod step;
pub mod view;

pub use forecaster::Forecaster;
pub use history::{AgentInfo, AgentRole, Frame, Pose, Replan, RolloutHistory};
pub use metrics::RolloutMetrics;
pub use results::{
    ClosedLoopResults, PredictorRollouts, Rollout, RolloutAggregates, RolloutRecord,
};
pub use run::{
    RecordedRollouts, RolledOut, roll_out, rollout_case, run_closed_loop, run_closed_loop_detailed,
};
pub use settings::{DEFAULT_REPLAN_S, RolloutSettings};
pub use state::{SimState, World};
pub use step::step;
