//! Where the forecasts at each replan come from: the `log` oracle, a predictor, or nowhere (the
//! blind baseline and the always-aggressive policy).

use predictor::Predictor;

use super::settings::RolloutSettings;
use crate::Result;
use crate::engine::predictors::PredictorSpec;

/// Where the forecasts at each replan come from.
pub enum Forecaster {
    /// The `log` oracle: the rollout's own reactor run forward from the current state under
    /// each plan.
    Oracle,
    /// A predictor on the view of the last observed states.
    Model(Box<dyn Predictor>),
    /// The object-blind baseline: no forecast; the paper's plans are scored by the task's
    /// blind utility ([`planner::TaskUtility::blind_utility`]), the PDM planner's proposals
    /// with nothing else on the road.
    Blind,
    /// The always-aggressive policy: no forecast and no score, the fastest candidate at every
    /// replan (the paper's aggressive plan, the PDM planner's 100 % proposal on the route).
    Aggressive,
}

impl Forecaster {
    /// The forecaster of a predictor named on the command line (`log` is the oracle).
    pub fn from_spec(spec: &PredictorSpec, settings: &RolloutSettings) -> Result<Self> {
        Ok(match spec {
            PredictorSpec::Log => Forecaster::Oracle,
            PredictorSpec::Blind => Forecaster::Blind,
            PredictorSpec::Aggressive => Forecaster::Aggressive,
            other => Forecaster::Model(other.build(&settings.eval_settings())?),
        })
    }

    /// The name in tables and results (`log`, `cv`, `tip:PATH`, ...).
    pub fn name(&self) -> String {
        match self {
            Forecaster::Oracle => "log".into(),
            Forecaster::Model(p) => p.name(),
            Forecaster::Blind => "blind".into(),
            Forecaster::Aggressive => "aggressive".into(),
        }
    }

    /// Whether it reads the map around a case (a model of the vector backbone): the rollouts'
    /// cases must carry maps (their views carry them re-centred).
    pub fn needs_map(&self) -> bool {
        matches!(self, Forecaster::Model(p) if p.needs_map())
    }
}
