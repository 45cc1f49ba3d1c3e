//! Evaluation of predictors on cases: data sets, seeds, the per-case loop, results, and
//! closed-loop rollouts.

pub mod dataset;
pub mod evaluate;
pub mod oracle;
pub mod plot;
pub mod predictors;
pub mod recording;
pub mod results;
pub mod rollout;
pub mod seeds;
pub mod sweep;
pub mod training;

pub use dataset::{
    CaseSet, DEFAULT_SET_CASES, DEFAULT_SET_SEED, DEFAULT_TRAIN_SEED, DEFAULT_VALIDATION_SEED,
    ScenarioLookupError, ScenarioSource, default_case_set, load_case_set, split_for_validation,
    synthetic_case_set,
};
pub use evaluate::{CaseDetail, CaseForecast, EvalSettings, Truth, evaluate, evaluate_detailed};
pub use oracle::Oracle;
pub use predictors::PredictorSpec;
pub use recording::{Layout, Recorder, RecordingError};
pub use results::RunResults;
pub use rollout::{ClosedLoopResults, Forecaster, RolloutSettings, run_closed_loop};
pub use sweep::{SweepAxis, SweepResults, SweepSpec, run_sweep};
pub use training::{model_name, train_model};
