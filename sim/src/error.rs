//! The `sim` error type: one enum for the whole engine, every message naming what it concerns
//! (the case, the predictor, the file).
//!
//! The rule: a variant that wraps another error **prints it** in its own message and does
//! **not** expose it as [`std::error::Error::source`]. The crates below (`scenarios`,
//! `planner`, `reactors`, `predictor`) print their causes in their messages too, so a chain
//! walked through `source()` would say things twice; with this rule the chain of a `sim` error
//! is its message alone, and `main` prints the plain chain of whatever context the binary
//! added. So the fields that hold wrapped errors are named `error`, never `source` (which
//! `thiserror` would expose), and the `From` conversions are written out below rather than
//! derived with `#[from]` (which would expose them too).

use std::path::PathBuf;

use planner::Task;
use predictor::PredictorError;
use reactors::ReactorError;
use scenarios::case::Case;
use scenarios::synth::SynthError;

/// What can go wrong in the engine.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The planner rejected a case, a view or a forecast.
    #[error("case {case}: planner: {error}")]
    Planner {
        /// Case id.
        case: String,
        /// What the planner said.
        error: planner::Error,
    },
    /// The reactor failed, or has no closed-loop form.
    #[error("case {case}: reactor: {error}")]
    Reactor {
        /// Case id.
        case: String,
        /// What the reactor said.
        error: ReactorError,
    },
    /// A predictor failed on a case.
    #[error("case {case}: predictor {predictor}: {error}")]
    Predictor {
        /// Case id.
        case: String,
        /// Predictor name.
        predictor: String,
        /// What the predictor said (boxed: it is large).
        error: Box<PredictorError>,
    },
    /// A case that the task or the rollout cannot use (warning: another agent's future is not
    /// valid throughout; a rollout: tracks of different lengths).
    #[error("case {case}: {reason}")]
    Case {
        /// Case id.
        case: String,
        /// What is wrong.
        reason: String,
    },
    /// A predictor could not be built (a checkpoint that cannot be loaded).
    #[error("predictor {predictor}: {error}")]
    Model {
        /// The predictor as named (`tip:PATH`).
        predictor: String,
        /// What the predictor crate said.
        error: Box<PredictorError>,
    },
    /// Training a model failed (its examples, the trainer, its checkpoint).
    #[error("training {model}: {error}")]
    Training {
        /// The model's checkpoint file.
        model: PathBuf,
        /// What the predictor crate said.
        error: Box<PredictorError>,
    },
    /// An agent count that the task cannot use.
    #[error(
        "--agents {agents} needs the warning task and at least 2 (the ego and the object); planning tasks use the pair"
    )]
    Agents {
        /// The agent count asked for.
        agents: usize,
    },
    /// A scorer that forecasts nothing (the blind baseline) asked for where forecasts are needed.
    #[error(
        "predictor {predictor} forecasts nothing: it is a baseline of the loop (its plans \
         scored without a forecast), no predictor"
    )]
    NoForecasts {
        /// Its name.
        predictor: String,
    },
    /// A closed loop's option given to an open-loop run.
    #[error("--planner, --others and --replan-s set up closed-loop runs: add --closed-loop")]
    ClosedLoopOption,
    /// A baseline policy named where only the closed loop has it.
    #[error("{predictor} is a closed-loop policy: the open loop scores forecasts, it has none")]
    ClosedLoopOnly {
        /// Its name.
        predictor: String,
    },
    /// The task chooses no plan for the ego to drive.
    #[error(
        "closed-loop rollouts need a planning task (planning or altruistic): the {0} task \
         chooses no plan for the ego to drive"
    )]
    NotPlanning(Task),
    /// `--backbone` given beside named predictors, whose checkpoints carry their own.
    #[error(
        "--backbone {0} chooses the backbone of the models a run trains itself; the named \
         predictors' checkpoints carry their own (drop --backbone, or name no predictor)"
    )]
    BackboneOfNamed(predictor::Backbone),
    /// The replan interval is not a positive number of seconds.
    #[error("replan interval {0} s is not a positive number")]
    ReplanInterval(f32),
    /// A run's settings that cannot be run (training sizes of 0).
    #[error("run settings: {reason}")]
    Settings {
        /// What is wrong.
        reason: String,
    },
    /// `--stratify` cannot draw its cases.
    #[error("--stratify {per_class}: {reason}")]
    Stratify {
        /// Cases asked per class.
        per_class: usize,
        /// Why not.
        reason: String,
    },
    /// The settings make no sweep.
    #[error("sweep settings: {reason}")]
    Sweep {
        /// What is wrong.
        reason: String,
    },
    /// An existing checkpoint does not belong to this sweep.
    #[error(
        "{path}: the checkpoint was trained with other settings ({reason}); remove it or use another output folder"
    )]
    Mismatch {
        /// The checkpoint.
        path: PathBuf,
        /// What differs.
        reason: String,
    },
    /// Scenario files could not be read.
    #[error("{0}")]
    Scenarios(Box<scenarios::Error>),
    /// A synthetic set could not be generated (or its generator rebuilt).
    #[error("synthetic set: {0}")]
    Synth(SynthError),
    /// The set does not know where its scenarios came from.
    #[error("case {case}: the case set has no source to re-read its scenario from")]
    NoSource {
        /// Case id.
        case: String,
    },
    /// A synthetic id that this generator did not make.
    #[error(
        "case {case}: not a scenario of the synthetic set with generator seed {seed} (expected id synth-{seed}-INDEX-KIND)"
    )]
    NotSynthetic {
        /// Case id.
        case: String,
        /// The set's generator seed.
        seed: u64,
    },
    /// No scenario of the files has the case's id.
    #[error("case {case}: no scenario with this id in {paths}")]
    NotFound {
        /// Case id.
        case: String,
        /// The files searched.
        paths: String,
    },
    /// A recording could not be created or written.
    #[error("recording {path}: {error}")]
    Recording {
        /// The recording file.
        path: PathBuf,
        /// What Rerun said.
        error: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An input of `sim report` could not be read.
    #[error("{reason}, in {path}")]
    Report {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A shard that cannot be run: a bad `--shard I/N` or shard variable, or a plan that
    /// cannot be split (it trains, draws or records).
    #[error("shard: {reason}")]
    Shard {
        /// What is wrong, naming the flag or the variable and its value.
        reason: String,
    },
    /// Shard files that `sim merge` refuses (missing, duplicate, of another run, unreadable),
    /// named; nothing is written then.
    #[error("sim merge: {reason}")]
    Merge {
        /// What is wrong, naming the files.
        reason: String,
    },
    /// An output could not be written.
    #[error("cannot write {path}: {error}")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
}

/// The `sim` result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The planner's `error` on `case` (for `map_err`).
    pub(crate) fn planner(case: &Case) -> impl Fn(planner::Error) -> Error + '_ {
        |error| Error::Planner {
            case: case.id.clone(),
            error,
        }
    }

    /// The `error` of `predictor` on `case` (for `map_err`).
    pub(crate) fn predictor<'a>(
        case: &'a Case,
        predictor: &'a dyn predictor::Predictor,
    ) -> impl Fn(PredictorError) -> Error + 'a {
        |error| Error::Predictor {
            case: case.id.clone(),
            predictor: predictor.name(),
            error: Box::new(error),
        }
    }

    /// The reactor's `error` on `case` (for `map_err`).
    pub(crate) fn reactor(case: &Case) -> impl Fn(ReactorError) -> Error + '_ {
        |error| Error::Reactor {
            case: case.id.clone(),
            error,
        }
    }
}

impl Error {
    /// The predictor crate's `error` while training the model at `model` (for `map_err`).
    pub(crate) fn training(model: &std::path::Path) -> impl Fn(PredictorError) -> Error + '_ {
        |error| Error::Training {
            model: model.to_path_buf(),
            error: Box::new(error),
        }
    }
}

impl From<scenarios::Error> for Error {
    fn from(error: scenarios::Error) -> Self {
        Error::Scenarios(Box::new(error))
    }
}

impl From<SynthError> for Error {
    fn from(error: SynthError) -> Self {
        Error::Synth(error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapped_errors_are_printed_not_exposed() {
        use std::error::Error as _;
        let io = std::io::Error::other("disk full");
        let e = Error::Write {
            path: "out/results.json".into(),
            error: io,
        };
        assert_eq!(e.to_string(), "cannot write out/results.json: disk full");
        assert!(e.source().is_none());
        let e = Error::from(scenarios::Error::Empty {
            path: "a.tfrecord".into(),
        });
        assert_eq!(e.to_string(), "file is empty (0 bytes), in a.tfrecord");
        assert!(e.source().is_none());
    }
}
