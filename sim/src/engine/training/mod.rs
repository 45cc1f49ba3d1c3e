//! Training TIP/TAP inside the loop: cases become examples (plans, the reactor's truths, the
//! optimal plan), the trainer runs, and after every epoch the snapshot is scored on a separate
//! validation set by the same evaluation as `sim run`.
//!
//! - [`examples`]: the examples of a case set;
//! - [`model`]: one model trained, validated, reported and recorded epoch by epoch;
//! - [`sets`]: the training and validation sets;
//! - [`proposals`]: the `pdm` planner's examples of a case set;
//! - [`for_run`]: a run's own training of TAP and TIP.

pub mod examples;
pub mod for_run;
pub mod model;
pub mod proposals;
pub mod sets;

pub use examples::{Examples, build_examples};
pub use for_run::{RUN_EPOCHS, RUN_TRAIN_CASES, RUN_VALIDATION_CASES, RunTraining, train_for_run};
pub use model::{Objective, Quiet, TrainProgress, Watch, model_name, train_model, train_model_for};
pub use sets::{TrainingSets, VALIDATION_EVERY, training_sets};
