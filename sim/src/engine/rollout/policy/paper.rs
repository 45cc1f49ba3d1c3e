//! The paper's planner in the loop: its three plans on the predictor's view (0.8x / 1.0x /
//! 1.2x the reference progress from the ego's current speed), the task utility of each under
//! its forecast, the argmax.

use planner::{Plan, PlanDecision, plan_candidates, plan_utilities};
use scenarios::case::PlanKind;
use scenarios::geometry::dist;

use super::forecasts::{Asked, forecasts};
use super::{Candidate, Decision};
use crate::engine::rollout::forecaster::Forecaster;
use crate::engine::rollout::history::Replan;
use crate::engine::rollout::pose::EgoPose;
use crate::engine::rollout::state::{SimState, World};
use crate::engine::rollout::view::{shift_plan, view_case};
use crate::{Error, Result};

/// The poses of a plan (case frame) driven from `state`: each point in turn, the route's
/// heading at the distance driven so far (the plans follow the route).
pub fn plan_poses(world: &World, state: &SimState, plan: &Plan) -> Vec<EgoPose> {
    let (mut at, mut s) = (state.ego.xy_m, state.ego.route_s_m);
    plan.xy_m
        .iter()
        .map(|&p| {
            s += dist(at, p);
            at = p;
            EgoPose {
                xy_m: p,
                heading_rad: world.route.heading_at(s),
                route_s_m: s,
                lateral_m: 0.0,
                lateral_slope: 0.0,
            }
        })
        .collect()
}

/// The paper's three plans at `state`: made on the predictor's view, driven in the case frame.
pub fn candidates(world: &World, state: &SimState) -> Result<Asked> {
    let (view, shift_m) = view_case(world, state);
    let plans = plan_candidates(&view).map_err(Error::planner(world.case))?;
    let back = [-shift_m[0], -shift_m[1]];
    let candidates = plans
        .iter()
        .map(|p| {
            let plan = shift_plan(p, back);
            Candidate {
                label: p.kind.name(),
                poses: plan_poses(world, state, &plan),
                plan,
            }
        })
        .collect();
    Ok(Asked {
        candidates,
        view_plans: plans.to_vec(),
        view,
        shift_m,
    })
}

/// Plans, forecasts and the decision at `state`: the highest predicted utility (the blind
/// baseline: its blind utility; the always-aggressive policy: the aggressive plan).
pub fn decide(world: &World, forecaster: &Forecaster, state: &SimState) -> Result<Decision> {
    let case = world.case;
    let asked = candidates(world, state)?;
    let futures = forecasts(world, forecaster, state, &asked, false)?;
    let Asked {
        candidates,
        view_plans,
        view,
        shift_m,
    } = asked;
    let plans: [Plan; 3] = view_plans
        .try_into()
        .expect("the paper's planner makes three plans");
    let object_now = view.object.xy_m[view.current];
    let (utilities, chosen) = match (&futures, forecaster) {
        (Some(f), _) => {
            let [a, b, c] = &f.object_in_view[..] else {
                unreachable!("three plans, three forecasts")
            };
            let u = plan_utilities(
                world.utility,
                &plans,
                object_now,
                &[a.clone(), b.clone(), c.clone()],
            )
            .map_err(Error::planner(case))?;
            (u, PlanDecision::from_utilities(u).chosen)
        }
        (None, Forecaster::Aggressive) => ([0.0; 3], PlanKind::Aggressive),
        (None, _) => {
            let u = plans.each_ref().map(|p| world.utility.blind_utility(p));
            (u, PlanDecision::from_utilities(u).chosen)
        }
    };
    let forecasts = futures
        .map(|f| f.object_in_case(case, shift_m))
        .transpose()?;
    let index = chosen as usize;
    let trajectory = candidates[index].poses.clone();
    Ok(Decision {
        replan: Replan {
            step: state.step,
            labels: candidates.iter().map(|c| c.label).collect(),
            plans: candidates.into_iter().map(|c| c.plan).collect(),
            forecasts,
            utilities: utilities.to_vec(),
            chosen: index,
            executed: chosen.name(),
            emergency_brake: false,
        },
        trajectory,
    })
}
