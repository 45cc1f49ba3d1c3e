//! The predictor interface every model plugs into: an observed case in, forecasts out.

use planner::{Forecast, JointForecast, Plan};
use scenarios::case::Case;

use crate::error::PredictorError;
use crate::scene::SceneFlags;

/// A motion predictor.
pub trait Predictor: Send + Sync {
    /// Name shown in tables and results (`cv`, `tip:model.safetensors`, ...).
    fn name(&self) -> String;

    /// Whether the object's forecast depends on the ego's plan. [`forecasts_for`] asks a
    /// plan-conditioned predictor about every plan at once and a plan-free one about one plan.
    fn conditions_on_plan(&self) -> bool {
        true
    }

    /// Object forecasts conditioned on each of `plans` (any number, at least one), in order.
    /// One call per case, so a learned model runs all the plans as one batch. A plan-free
    /// predictor answers the same forecast for every plan. The plans' kinds are the caller's
    /// labels: a predictor reads their points, never their order.
    fn forecast_plans(&self, case: &Case, plans: &[Plan]) -> Result<Vec<Forecast>, PredictorError>;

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

/// The forecasts of `predictor` under each of `plans`, in order: one call with every plan for a
/// plan-conditioned predictor, one call with the first plan for a plan-free one (its forecast
/// repeated). Errors as the predictor does, when `plans` is empty, or when it answers another
/// number of forecasts than it was asked for.
pub fn forecasts_for(
    predictor: &dyn Predictor,
    case: &Case,
    plans: &[Plan],
) -> Result<Vec<Forecast>, PredictorError> {
    if plans.is_empty() {
        return Err(PredictorError::Input {
            case: case.id.clone(),
            reason: "no plan to forecast under".into(),
        });
    }
    let asked = if predictor.conditions_on_plan() {
        plans
    } else {
        &plans[..1]
    };
    let forecasts = predictor.forecast_plans(case, asked)?;
    if forecasts.len() != asked.len() {
        return Err(PredictorError::Config {
            reason: format!(
                "{} answered {} forecasts for {} plans",
                predictor.name(),
                forecasts.len(),
                asked.len()
            ),
        });
    }
    if asked.len() == plans.len() {
        return Ok(forecasts);
    }
    let one = forecasts.into_iter().next().expect("one forecast, checked");
    Ok(vec![one; plans.len()])
}

/// [`forecasts_for`] the paper's three plans, as an array in plan order.
pub fn forecasts_for_three(
    predictor: &dyn Predictor,
    case: &Case,
    plans: &[Plan; 3],
) -> Result<[Forecast; 3], PredictorError> {
    let v = forecasts_for(predictor, case, plans)?;
    let [a, b, c]: [Forecast; 3] = v.try_into().expect("three forecasts, checked");
    Ok([a, b, c])
}
