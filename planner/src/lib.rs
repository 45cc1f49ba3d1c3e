//! Ego plan candidates, task utilities, decisions and metrics: the planning half of the
//! paper's evaluation loop (DESIGN "The evaluation loop", steps 2, 4, 5 and 6).
//!
//! - [`plan`]: the ego's conservative / normal / aggressive plans (0.8x / 1.0x / 1.2x progress
//!   along its logged path, acceleration-limited) and the parked-ego test.
//! - [`forecast`]: weighted sets of trajectory samples, the predictor's output and the truth.
//! - [`utility`], [`planning`], [`altruistic`], [`warning`]: the task utilities u_P, u_Pa,
//!   u_W with d_safe = d_warn = 3.64 m and beta = 5 (paper, Sec. IV-V).
//! - [`task`]: the [`Task`] picked from the command line or a config; [`task_utility`]: its
//!   plan utility.
//! - [`decision`]: argmax plans, softmax class scores, ground-truth optimal plans, warnings.
//! - [`cls`]: nuPlan's closed-loop score and its pieces (at-fault collisions, drivable area and
//!   driving direction from the case map, progress, time to collision, comfort).
//! - [`metrics`]: minADE / minFDE / wADE / wFDE; [`auc`]: binary and one-vs-one macro AUC-ROC
//!   (scikit-learn's numbers), ROC curves and average precision; [`regret`]: what a decision
//!   costs in true utility (regret, its tail, wrong decisions, plan KL).
//!
//! Positions are f32 in the case frame (m); utilities and metrics are computed in f64.

pub mod altruistic;
pub mod auc;
pub mod cls;
pub mod decision;
pub mod error;
pub mod forecast;
pub mod metrics;
pub mod plan;
pub mod planning;
pub mod regret;
pub mod task;
pub mod task_utility;
pub mod utility;
pub mod warning;

pub use altruistic::AltruisticUtility;
pub use auc::{
    RocPoint, area_under, average_precision, binary_auc, class_counts, ovo_macro_auc, ovr_auc,
    ovr_roc_curves, roc_curve,
};
pub use decision::{
    OptimalPlan, PlanDecision, WarningDecision, argmax, decide_plan, decide_warning, optimal_plan,
    plan_utilities, softmax, softmax_with_temperature, top_is_tied,
};
pub use error::{Error, Result};
pub use forecast::{Forecast, JointForecast, WEIGHT_SUM_TOLERANCE};
pub use metrics::{Accuracy, AccuracyMean, accuracy, joint_accuracy, mean_accuracy};
pub use plan::{PARKED_END_SPREAD_M, Plan, is_parked, plan_candidates};
pub use planning::PlanningUtility;
pub use regret::{DecisionMetrics, is_contested, plan_kl, regret_m, upper_tail_mean};
pub use task::Task;
pub use utility::{
    BETA, D_SAFE_M, D_WARN_M, TaskUtility, closest_approach, distance_m, efficiency_m,
    expected_min_distance_m, min_distance_m, object_efficiency_m, safety_m,
};
pub use warning::WarningUtility;
