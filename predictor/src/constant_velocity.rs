//! Constant velocity: each agent keeps the velocity of its last observed step. One sample,
//! weight 1, the same whatever the plan: the classic baseline that ignores interaction.

use planner::{Forecast, JointForecast, Plan};
use scenarios::case::{Case, CaseAgent};

use crate::error::PredictorError;
use crate::predictor::Predictor;

/// The constant-velocity predictor (`cv`).
#[derive(Debug, Clone, Copy, Default)]
pub struct ConstantVelocity;

/// Future positions of `agent` at its last observed velocity: the displacement from the last
/// valid observed step before the current one, per step. Errors when the agent is invalid at
/// the current step or has no earlier valid observed step.
pub fn extrapolate(case: &Case, agent: &CaseAgent) -> Result<Vec<[f32; 2]>, PredictorError> {
    let now = case.current;
    let missing = |reason: &str| PredictorError::Input {
        case: case.id.clone(),
        reason: format!("track {}: {reason}", agent.track_id),
    };
    if !agent.valid[now] {
        return Err(missing("invalid at the current step"));
    }
    let before = (0..now)
        .rev()
        .find(|&t| agent.valid[t])
        .ok_or_else(|| missing("no earlier valid observed step"))?;
    let (p0, p1) = (agent.xy_m[before], agent.xy_m[now]);
    let steps = (now - before) as f32;
    let v = [(p1[0] - p0[0]) / steps, (p1[1] - p0[1]) / steps];
    Ok((1..=case.future_steps())
        .map(|k| [p1[0] + v[0] * k as f32, p1[1] + v[1] * k as f32])
        .collect())
}

impl Predictor for ConstantVelocity {
    fn name(&self) -> String {
        "cv".into()
    }

    fn conditions_on_plan(&self) -> bool {
        false
    }

    fn forecast_plans(&self, case: &Case, plans: &[Plan]) -> Result<Vec<Forecast>, PredictorError> {
        let forecast = Forecast::certain(extrapolate(case, &case.object)?)?;
        Ok(vec![forecast; plans.len()])
    }

    /// The ego, the object and every one of `case.others`, each extrapolated.
    fn forecast_joint(&self, case: &Case) -> Result<JointForecast, PredictorError> {
        let others = case
            .others
            .iter()
            .map(|a| extrapolate(case, a).map(|xy| vec![xy]))
            .collect::<Result<_, _>>()?;
        Ok(JointForecast::certain(
            extrapolate(case, &case.ego)?,
            extrapolate(case, &case.object)?,
        )?
        .with_others(others)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenarios::model::ObjectType;

    fn agent(xy: Vec<[f32; 2]>, valid: Vec<bool>) -> CaseAgent {
        CaseAgent {
            track_index: 0,
            track_id: 7,
            object_type: ObjectType::Vehicle,
            length_m: 4.5,
            width_m: 2.0,
            heading_rad: vec![0.0; xy.len()],
            xy_m: xy,
            valid,
        }
    }

    #[test]
    fn keeps_the_last_velocity_across_a_gap() {
        // Observed at steps 0 and 2 (step 1 missing): (2, 1) m in 2 steps = (1, 0.5) m a step.
        let a = agent(
            vec![[0.0, 0.0], [0.0, 0.0], [2.0, 1.0], [9.0, 9.0], [9.0, 9.0]],
            vec![true, false, true, true, true],
        );
        let case = Case {
            id: "c".into(),
            step_s: 0.1,
            current: 2,
            ego: a.clone(),
            object: a,
            others: Vec::new(),
            relation: scenarios::case::ObjectRelation::None,
            origin_m: [0.0; 2],
            map: None,
        };
        let future = extrapolate(&case, &case.object).unwrap();
        assert_eq!(future, vec![[3.0, 1.5], [4.0, 2.0]]);
    }
}
