//! The paper's studies as sweeps: train TAP and TIP at each value of alpha (Tables II, III) or
//! of K (Fig. 5), for several seeds and both reactors, and score every model in the loop.
//!
//! - Planning family (`Task::Planning`): every setting with alpha > 0 trains TIP_P (u_P) and
//!   TIP_Pa (u_Pa); alpha 0 trains TAP once (the task loss is off, so the task does not
//!   matter). Every model is scored on both AUC-ROC_P and AUC-ROC_Pa, as in the paper's
//!   Table I.
//! - Warning family (`Task::Warning`): TIP_W for alpha > 0, TAP for alpha 0, scored on the
//!   warning AUC-ROC.
//! - A K sweep trains, at each K, TAP (alpha 0) and the TIP models at the spec's alpha, as the
//!   paper's Fig. 5 compares them.
//!
//! Every sweep also scores the baselines on the same cases, once per reactor and seed: the
//! object-blind planner (`blind`), constant velocity (`cv`) and the reactor's truth (`log`), so
//! that each model's gain over blind and its distance from the oracle are in the tables.
//!
//! Models are trained on the default training set (generator seed 2024, validated on 2025) and
//! scored on the default evaluation set (2023), each with its own seed (which also drives the
//! ego choice and the reactor's coins). Checkpoints go to `DIR/models/`; a sweep run again
//! with the same settings continues or reuses them instead of training again.

pub mod figures;
pub mod paper;
pub mod report;
pub mod run;
pub mod spec;
pub mod tables;

pub use report::{SweepResults, SweepRow, TaskScores, mean_sd};
pub use run::{missing_models, run_sweep, shard_jobs, train_sweep_shard};
pub use spec::{AucTask, Axis, ModelKind, SweepAxis, SweepJob, SweepSpec, jobs};
