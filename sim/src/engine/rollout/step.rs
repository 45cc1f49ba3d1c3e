//! One step of a rollout, a pure function of its state: a replan when one is due (plans on the
//! predictor's view, forecasts, the decision), then the ego and the object move.

use std::collections::VecDeque;

use planner::{Forecast, Plan, PlanDecision, plan_candidates, plan_utilities};
use scenarios::case::Case;

use super::forecaster::Forecaster;
use super::history::Replan;
use super::state::{Observation, SimState, World};
use super::view::{shift_forecast, shift_plan, view_case};
use crate::{Error, Result};

/// The object's future if the ego drove `plan_m` (case frame) from `state` to its end: a clone
/// of the object's driver, stepped exactly as the rollout would step it, m.
fn oracle_future(world: &World, state: &SimState, plan_m: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let mut object = state.object.clone();
    let mut intent = Vec::with_capacity(plan_m.len() + 1);
    intent.push(state.ego.xy_m);
    intent.extend_from_slice(plan_m);
    object.set_intent(&intent);
    let mut ego = state.ego;
    plan_m
        .iter()
        .map(|&next| {
            let p = object.step(&ego.seen(world.case.step_s));
            ego = ego.advance(world, next);
            p
        })
        .collect()
}

/// Forecasts under each plan (view frame): the oracle drives clones of the object's state
/// under each plan; a model reads the view; the blind baseline has none.
fn forecasts(
    world: &World,
    forecaster: &Forecaster,
    state: &SimState,
    view: &Case,
    plans: &[Plan; 3],
    shift_m: [f32; 2],
) -> Result<Option<[Forecast; 3]>> {
    let case = world.case;
    match forecaster {
        Forecaster::Model(p) => predictor::forecasts_for_three(p.as_ref(), view, plans)
            .map(Some)
            .map_err(Error::predictor(case, p.as_ref())),
        Forecaster::Oracle => {
            let one = |plan: &Plan| {
                let plan_m = shift_plan(plan, [-shift_m[0], -shift_m[1]]).xy_m;
                let f = Forecast::certain(oracle_future(world, state, &plan_m))
                    .map_err(Error::planner(case))?;
                shift_forecast(&f, shift_m).map_err(Error::planner(case))
            };
            Ok(Some([one(&plans[0])?, one(&plans[1])?, one(&plans[2])?]))
        }
        Forecaster::Blind => Ok(None),
    }
}

/// Plans, forecasts and the decision at the state's step; the chosen plan becomes the state's
/// plan and the object's view of the ego's intent.
fn replan(world: &World, forecaster: &Forecaster, state: &mut SimState) -> Result<Replan> {
    let case = world.case;
    let (view, shift_m) = view_case(world, state);
    let plans = plan_candidates(&view).map_err(Error::planner(case))?;
    let forecasts = forecasts(world, forecaster, state, &view, &plans, shift_m)?;
    let object_now = view.object.xy_m[view.current];
    let utilities = match &forecasts {
        Some(forecasts) => plan_utilities(world.utility, &plans, object_now, forecasts)
            .map_err(Error::planner(case))?,
        None => plans.each_ref().map(|p| world.utility.blind_utility(p)),
    };
    let decision = PlanDecision::from_utilities(utilities);
    let back = [-shift_m[0], -shift_m[1]];
    let plans = plans.each_ref().map(|p| shift_plan(p, back));
    let forecasts = match forecasts {
        Some(forecasts) => {
            let [a, b, c] = forecasts.each_ref().map(|f| shift_forecast(f, back));
            Some([
                a.map_err(Error::planner(case))?,
                b.map_err(Error::planner(case))?,
                c.map_err(Error::planner(case))?,
            ])
        }
        None => None,
    };
    let chosen = &plans[decision.chosen as usize];
    state.plan_xy_m.clone_from(&chosen.xy_m);
    state.plan_next = 0;
    let mut intent = Vec::with_capacity(chosen.xy_m.len() + 1);
    intent.push(state.ego.xy_m);
    intent.extend_from_slice(&chosen.xy_m);
    state.object.set_intent(&intent);
    Ok(Replan {
        step: state.step,
        plans,
        forecasts,
        utilities,
        chosen: decision.chosen,
    })
}

fn push_window(window: &mut VecDeque<Observation>, o: Observation) {
    window.pop_front();
    window.push_back(o);
}

/// One step: a replan when one is due, then the ego moves to its plan's next point and the
/// object by its driver, given the ego as it is now (both from the same instant). Returns the
/// next state and the replan, if one happened.
pub fn step(
    world: &World,
    forecaster: &Forecaster,
    mut state: SimState,
) -> Result<(SimState, Option<Replan>)> {
    let due =
        state.step.is_multiple_of(world.replan_steps) || state.plan_next >= state.plan_xy_m.len();
    let replanned = if due {
        Some(replan(world, forecaster, &mut state)?)
    } else {
        None
    };
    let next = state.plan_xy_m[state.plan_next];
    state.plan_next += 1;
    let object_xy_m = state.object.step(&state.ego.seen(world.case.step_s));
    state.ego = state.ego.advance(world, next);
    let heading_rad = state.ego.heading_rad;
    push_window(
        &mut state.ego_window,
        Observation {
            xy_m: next,
            heading_rad,
            valid: true,
        },
    );
    push_window(
        &mut state.object_window,
        Observation {
            xy_m: object_xy_m,
            heading_rad: state.object.heading_rad(),
            valid: true,
        },
    );
    state.step += 1;
    Ok((state, replanned))
}
