//! Predictors by name, as `--predictor` and the experiment file give them.

use std::fmt;
use std::str::FromStr;

use std::path::PathBuf;

use predictor::{ConstantVelocity, LearnedPredictor, Predictor};
use serde::{Deserialize, Serialize};

use super::evaluate::{EvalSettings, Scorer};
use super::oracle::Oracle;
use crate::{Error, Result};

/// A predictor named on the command line.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum PredictorSpec {
    /// `log`: the reactor's truth (an upper bound).
    Log,
    /// `cv`: constant velocity.
    Cv,
    /// `blind`: the object-blind baseline, no forecast at all ([`Scorer::Blind`]).
    Blind,
    /// `aggressive`: the always-aggressive policy of a closed loop (the fastest candidate at
    /// every replan, no forecast); the open loop has no such scorer.
    Aggressive,
    /// `tip:PATH` or `tap:PATH`: a trained model's checkpoint (the prefix only names the row).
    Learned {
        /// `tip` or `tap`.
        prefix: String,
        /// The checkpoint's `.safetensors` file (its `.json` sidecar beside it).
        path: PathBuf,
    },
}

impl PredictorSpec {
    /// Every scorer available without a trained model, compared when none is named: the
    /// oracle, the blind baseline and constant velocity.
    pub const BUILT_IN: [PredictorSpec; 3] =
        [PredictorSpec::Log, PredictorSpec::Blind, PredictorSpec::Cv];

    /// The scorer of an open-loop run: the blind baseline, the truth ([`Scorer::Log`]), or
    /// [`PredictorSpec::build`]'s predictor.
    pub fn scorer(&self, settings: &EvalSettings) -> Result<Scorer> {
        match self {
            PredictorSpec::Blind => Ok(Scorer::Blind),
            PredictorSpec::Log => Ok(Scorer::Log),
            PredictorSpec::Aggressive => Err(Error::ClosedLoopOnly {
                predictor: self.to_string(),
            }),
            other => other.build(settings).map(Scorer::Predictor),
        }
    }

    /// The predictor for a run; a learned one is loaded from its checkpoint. `blind` is no
    /// predictor (it forecasts nothing): an error.
    pub fn build(&self, settings: &EvalSettings) -> Result<Box<dyn Predictor>> {
        Ok(match self {
            PredictorSpec::Log => Box::new(Oracle::new(settings.reactor, settings.seed)),
            PredictorSpec::Cv => Box::new(ConstantVelocity),
            PredictorSpec::Blind | PredictorSpec::Aggressive => {
                return Err(Error::NoForecasts {
                    predictor: self.to_string(),
                });
            }
            PredictorSpec::Learned { path, .. } => Box::new(
                LearnedPredictor::load(path, self.to_string()).map_err(|error| Error::Model {
                    predictor: self.to_string(),
                    error: Box::new(error),
                })?,
            ),
        })
    }

    /// The checkpoint of a learned predictor.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            PredictorSpec::Learned { path, .. } => Some(path),
            _ => None,
        }
    }
}

impl FromStr for PredictorSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "log" => Ok(PredictorSpec::Log),
            "cv" => Ok(PredictorSpec::Cv),
            "blind" => Ok(PredictorSpec::Blind),
            "aggressive" => Ok(PredictorSpec::Aggressive),
            other => match other.split_once(':') {
                Some((prefix @ ("tip" | "tap"), path)) if !path.is_empty() => {
                    Ok(PredictorSpec::Learned {
                        prefix: prefix.into(),
                        path: path.into(),
                    })
                }
                _ => Err(format!(
                    "unknown predictor {other:?}: expected log, blind, aggressive, cv, tip:MODEL.safetensors or tap:MODEL.safetensors"
                )),
            },
        }
    }
}

impl TryFrom<String> for PredictorSpec {
    type Error = String;

    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<PredictorSpec> for String {
    fn from(p: PredictorSpec) -> String {
        p.to_string()
    }
}

impl fmt::Display for PredictorSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PredictorSpec::Log => f.write_str("log"),
            PredictorSpec::Cv => f.write_str("cv"),
            PredictorSpec::Blind => f.write_str("blind"),
            PredictorSpec::Aggressive => f.write_str("aggressive"),
            PredictorSpec::Learned { prefix, path } => write!(f, "{prefix}:{}", path.display()),
        }
    }
}
