//! Evaluation of predictors on cases: data sets, seeds, the per-case loop, results.

pub mod dataset;
pub mod evaluate;
pub mod oracle;
pub mod predictors;
pub mod recording;
pub mod results;
pub mod seeds;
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
pub use training::{model_name, train_model};
