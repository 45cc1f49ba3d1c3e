//! The `log` predictor: the truth itself, an upper bound. It forecasts exactly what the run's
//! reactor answers to each plan (one sample, weight 1), so its AUC-ROC is 1 unless utilities tie.

use planner::{Forecast, JointForecast, Plan};
use predictor::{Predictor, PredictorError};
use reactors::{Reactor, ReactorKind};
use scenarios::case::{Case, PlanKind};

use super::seeds::{Stream, case_seed};

/// The oracle predictor, bound to the run's reactor and seed.
pub struct Oracle {
    reactor: Box<dyn Reactor>,
    run_seed: u64,
}

impl Oracle {
    /// The oracle of a run with this reactor and seed.
    pub fn new(reactor: ReactorKind, run_seed: u64) -> Self {
        Self {
            reactor: reactor.reactor(),
            run_seed,
        }
    }
}

/// The reactor's answer to a plan, with the run's per-case seed: the one definition of the
/// truth, shared by the evaluation and the oracle.
pub fn truth(
    reactor: &dyn Reactor,
    run_seed: u64,
    case: &Case,
    kind: PlanKind,
    plan_xy_m: &[[f32; 2]],
) -> Result<Vec<[f32; 2]>, reactors::ReactorError> {
    reactor.react(
        case,
        kind,
        plan_xy_m,
        case_seed(run_seed, &case.id, Stream::Reactor),
    )
}

/// [`truth`] of each of `plans`, in order ([`Reactor::react_each`]: the reactor shares its
/// per-case work between them).
pub fn truths(
    reactor: &dyn Reactor,
    run_seed: u64,
    case: &Case,
    plans: &[Plan],
) -> Result<Vec<Vec<[f32; 2]>>, reactors::ReactorError> {
    let each: Vec<(PlanKind, &[[f32; 2]])> =
        plans.iter().map(|p| (p.kind, p.xy_m.as_slice())).collect();
    reactor.react_each(case, &each, case_seed(run_seed, &case.id, Stream::Reactor))
}

/// [`truths`] of a case's three plans.
pub fn truths_of_three(
    reactor: &dyn Reactor,
    run_seed: u64,
    case: &Case,
    plans: &[Plan; 3],
) -> Result<[Vec<[f32; 2]>; 3], reactors::ReactorError> {
    let [a, b, c]: [Vec<[f32; 2]>; 3] = truths(reactor, run_seed, case, plans)?
        .try_into()
        .expect("one answer per plan");
    Ok([a, b, c])
}

/// The certain joint forecast of the ego's, the object's and the other agents' futures (one
/// sample each, weight 1): the truth of the warning task as a forecast.
pub fn joint_truth(
    ego: Vec<[f32; 2]>,
    object: Vec<[f32; 2]>,
    others: Vec<Vec<[f32; 2]>>,
) -> planner::Result<JointForecast> {
    JointForecast::certain(ego, object)?
        .with_others(others.into_iter().map(|xy| vec![xy]).collect())
}

/// The ego's logged future, steps after the current one: the ego's truth for warning.
pub fn ego_future(case: &Case) -> Vec<[f32; 2]> {
    case.ego.xy_m[case.current + 1..].to_vec()
}

fn reactor_failed(case: &Case, e: reactors::ReactorError) -> PredictorError {
    PredictorError::Input {
        case: case.id.clone(),
        reason: e.to_string(),
    }
}

impl Predictor for Oracle {
    fn name(&self) -> String {
        "log".into()
    }

    /// The reactor's answer to each plan (the heuristic answers by the plan's kind).
    fn forecast_plans(&self, case: &Case, plans: &[Plan]) -> Result<Vec<Forecast>, PredictorError> {
        truths(self.reactor.as_ref(), self.run_seed, case, plans)
            .map_err(|e| reactor_failed(case, e))?
            .into_iter()
            .map(|t| Ok(Forecast::certain(t)?))
            .collect()
    }

    fn forecast_joint(&self, case: &Case) -> Result<JointForecast, PredictorError> {
        let ego = ego_future(case);
        let object = truth(
            self.reactor.as_ref(),
            self.run_seed,
            case,
            PlanKind::Normal,
            &ego,
        )
        .map_err(|e| reactor_failed(case, e))?;
        let others = case.others_futures().ok_or_else(|| PredictorError::Input {
            case: case.id.clone(),
            reason: "another agent's logged future is not valid at every step".into(),
        })?;
        Ok(joint_truth(ego, object, others)?)
    }
}
