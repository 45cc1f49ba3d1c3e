//! The predictor interface every model plugs into: an observed case in, forecasts out.

use planner::{Forecast, JointForecast, Plan};
use scenarios::case::Case;

use crate::error::PredictorError;
use crate::scene::SceneFlags;

/// A motion predictor.
pub trait Predictor: Send + Sync {
    /// Name shown in tables and results (`cv`, `tip:model.safetensors`, ...).
    fn name(&self) -> String;

    /// Object forecasts conditioned on each of the three plans, in plan order. One call per
    /// case, so a learned model can run the three plans as one batch.
    fn forecast_plans(
        &self,
        case: &Case,
        plans: &[Plan; 3],
    ) -> Result<[Forecast; 3], PredictorError>;

    /// Joint forecast of the ego, the object and `case.others` from the observed steps alone
    /// (warning task; the engine passes exactly the others the task scores, none for the
    /// pair). A learned model of N agents forecasts the ego, the object and the first N - 2
    /// others, and errors when the case has fewer.
    fn forecast_joint(&self, case: &Case) -> Result<JointForecast, PredictorError>;

    /// Whether the predictor reads the map around a case ([`Case::map`]): the case sets it
    /// runs on must be built with maps. None of the built-in predictors does.
    fn needs_map(&self) -> bool {
        false
    }

    /// What the predictor masks of `case`'s input, for the run's output (the vector
    /// backbone's [`SceneFlags`]); `None` for a predictor that reads all of what it needs.
    fn masked_inputs(&self, _case: &Case) -> Option<SceneFlags> {
        None
    }
}
