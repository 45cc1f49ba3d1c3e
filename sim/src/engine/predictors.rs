//! Predictors by name, as `--predictor` and the experiment file give them.

use std::fmt;
use std::str::FromStr;

use predictor::{ConstantVelocity, Predictor};
use serde::{Deserialize, Serialize};

use super::evaluate::EvalSettings;
use super::oracle::Oracle;

/// A predictor named on the command line.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum PredictorSpec {
    /// `log`: the reactor's truth (an upper bound).
    Log,
    /// `cv`: constant velocity.
    Cv,
}

impl PredictorSpec {
    /// Every predictor available without a trained model, compared when none is named.
    pub const BUILT_IN: [PredictorSpec; 2] = [PredictorSpec::Log, PredictorSpec::Cv];

    /// The predictor for a run.
    pub fn build(&self, settings: &EvalSettings) -> Box<dyn Predictor> {
        match self {
            PredictorSpec::Log => Box::new(Oracle::new(settings.reactor, settings.seed)),
            PredictorSpec::Cv => Box::new(ConstantVelocity),
        }
    }
}

impl FromStr for PredictorSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "log" => Ok(PredictorSpec::Log),
            "cv" => Ok(PredictorSpec::Cv),
            other => Err(format!("unknown predictor {other:?}: expected log or cv")),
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
        f.write_str(match self {
            PredictorSpec::Log => "log",
            PredictorSpec::Cv => "cv",
        })
    }
}
