//! Motion predictors for the evaluation loop: the [`Predictor`] interface every model plugs into,
//! and the non-learned constant-velocity baseline.
//!
//! A predictor turns an observed case into a forecast: K weighted samples of the object's future
//! conditioned on an ego plan (planning tasks), or K joint samples of ego and object without a
//! plan (warning). It reads only the observed steps (up to `case.current`) and the plan.

pub mod constant_velocity;

pub use constant_velocity::ConstantVelocity;

use planner::{Forecast, JointForecast, Plan};
use scenarios::case::Case;

/// Why a predictor could not forecast a case.
#[derive(Debug, thiserror::Error)]
pub enum PredictorError {
    /// The forecast it built is malformed.
    #[error("forecast rejected: {0}")]
    Forecast(#[from] planner::Error),
    /// The case lacks what the predictor needs.
    #[error("case {case}: {reason}")]
    Input {
        /// Case id.
        case: String,
        /// What is missing.
        reason: String,
    },
}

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

    /// Joint forecast of ego and object from the observed steps alone (warning task).
    fn forecast_joint(&self, case: &Case) -> Result<JointForecast, PredictorError>;
}
