//! Evaluation of predictors on cases: data sets, seeds, the per-case loop, results, training,
//! studies, recordings, reports and closed-loop rollouts, and the plan that `sim run` runs.

pub mod agents;
pub mod case_cache;
pub mod dataset;
pub mod evaluate;
pub mod oracle;
pub mod outcome;
pub mod plan;
pub mod plot;
pub mod predictors;
pub mod proposal_eval;
pub mod proposal_scatter;
pub mod recording;
pub mod report;
pub mod results;
pub mod rollout;
pub mod run;
pub mod seeds;
pub mod shard;
pub mod stratify;
pub mod sweep;
pub mod training;

pub use agents::Agents;
pub use dataset::{
    CaseSet, DEFAULT_SET_CASES, DEFAULT_SET_SEED, DEFAULT_TRAIN_SEED, DEFAULT_VALIDATION_SEED,
    ScenarioSource, default_case_set, load_case_set, split_for_validation, synthetic_case_set,
};
pub use evaluate::{
    CaseDetail, CaseForecast, CaseTally, EvalSettings, Scored, ScoredCase, Truth, evaluate,
    evaluate_detailed, score_cases, tally,
};
pub use oracle::Oracle;
pub use outcome::RunOutcome;
pub use plan::{Mode, Predictors, RecordRequest, RunData, RunOptions, RunPlan};
pub use predictors::PredictorSpec;
pub use recording::{Layout, Recorder};
pub use results::RunResults;
pub use rollout::{ClosedLoopResults, Forecaster, RolloutSettings, run_closed_loop};
pub use run::run;
pub use shard::{Shard, ShardFile, merge};
pub use sweep::{SweepAxis, SweepResults, SweepSpec, run_sweep};
pub use training::{TrainProgress, model_name, train_model};
