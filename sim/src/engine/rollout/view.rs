//! The predictor's view of a rollout at a replan: a [`Case`] built from the last observed
//! window of simulated states, so that every predictor (`cv`, `tip:`, `tap:`) runs unchanged.

use std::sync::Arc;

use planner::{Forecast, Plan};
use scenarios::case::{Case, CaseAgent};
use scenarios::geometry::add;

use super::state::{Observation, SimState, World};

/// `plan` moved by `shift_m`, m.
pub fn shift_plan(plan: &Plan, shift_m: [f32; 2]) -> Plan {
    Plan {
        kind: plan.kind,
        start_xy_m: add(plan.start_xy_m, shift_m),
        xy_m: plan.xy_m.iter().map(|&p| add(p, shift_m)).collect(),
    }
}

/// `forecast` moved by `shift_m`, m (the weights unchanged).
pub fn shift_forecast(forecast: &Forecast, shift_m: [f32; 2]) -> planner::Result<Forecast> {
    let samples = forecast
        .samples()
        .iter()
        .map(|s| s.iter().map(|&p| add(p, shift_m)).collect())
        .collect();
    Forecast::new(samples, forecast.weights().to_vec())
}

/// The observed part of a view agent: `like`'s identity and box, the window moved by
/// `shift_m`; room for `steps` steps.
fn observed_agent(
    like: &CaseAgent,
    window: impl Iterator<Item = Observation>,
    shift_m: [f32; 2],
    steps: usize,
) -> CaseAgent {
    let mut agent = CaseAgent {
        track_index: like.track_index,
        track_id: like.track_id,
        object_type: like.object_type,
        length_m: like.length_m,
        width_m: like.width_m,
        xy_m: Vec::with_capacity(steps),
        heading_rad: Vec::with_capacity(steps),
        valid: Vec::with_capacity(steps),
    };
    for o in window {
        let xy_m = if o.valid {
            add(o.xy_m, shift_m)
        } else {
            [0.0; 2]
        };
        agent.xy_m.push(xy_m);
        agent.heading_rad.push(o.heading_rad);
        agent.valid.push(o.valid);
    }
    agent
}

/// The view at `state`, and the shift from the case frame into it (add it to a case-frame
/// point), m. The view is centred on the pair's current positions (the paper's normalisation,
/// as every case is); its observed steps are the windows; the ego's future is its reference
/// along the route (the logged path from its current progress at the coming logged step
/// lengths); the object's future is masked invalid, and the other agents are left out (the
/// planning predictors read ego and object only).
pub fn view_case(world: &World, state: &SimState) -> (Case, [f32; 2]) {
    let case = world.case;
    let (e, o) = (state.ego.xy_m, state.object.position_m());
    let centre = [(e[0] + o[0]) / 2.0, (e[1] + o[1]) / 2.0];
    let shift_m = [-centre[0], -centre[1]];
    let steps = case.current + 1 + world.steps;
    let mut ego = observed_agent(&case.ego, state.ego_window.iter().copied(), shift_m, steps);
    let mut along_m = state.ego.route_s_m;
    let reference_m: Vec<f32> = (0..world.steps)
        .map(|k| {
            along_m += world.reference_step(state.step + k);
            along_m
        })
        .collect();
    let line = world.route.line();
    for (p, &s) in line
        .points_along(&reference_m)
        .into_iter()
        .zip(&reference_m)
    {
        ego.xy_m.push(add(p, shift_m));
        ego.heading_rad.push(world.route.heading_at(s));
        ego.valid.push(true);
    }
    let mut object = observed_agent(
        &case.object,
        state.object_window.iter().copied(),
        shift_m,
        steps,
    );
    object.xy_m.resize(steps, [0.0; 2]);
    object.heading_rad.resize(steps, 0.0);
    object.valid.resize(steps, false);
    let view = Case {
        id: case.id.clone(),
        step_s: case.step_s,
        current: case.current,
        ego,
        object,
        others: Vec::new(),
        relation: case.relation,
        origin_m: [
            case.origin_m[0] + f64::from(centre[0]),
            case.origin_m[1] + f64::from(centre[1]),
        ],
        map: case.map.as_ref().map(|m| Arc::new(m.shifted(shift_m))),
    };
    (view, shift_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::rollout::settings::RolloutSettings;
    use planner::{PlanningUtility, Task, plan_candidates};
    use reactors::{LogReplay, Reactor, ReactorKind};
    use scenarios::ObjectType;
    use scenarios::case::ObjectRelation;
    use scenarios::geometry::dist;

    /// An agent at `xy_m(step)` for WOMD's 91 steps, heading +x, all valid.
    fn agent(xy_m: impl Fn(usize) -> [f32; 2]) -> CaseAgent {
        CaseAgent {
            track_index: 0,
            track_id: 1,
            object_type: ObjectType::Vehicle,
            length_m: 4.5,
            width_m: 2.0,
            xy_m: (0..91).map(xy_m).collect(),
            heading_rad: vec![0.0; 91],
            valid: vec![true; 91],
        }
    }

    #[test]
    fn the_first_view_is_the_case_recentred_with_the_object_future_masked() {
        // The ego at 10 m/s along y = 0, the object parked at (20, 10): the centre of their
        // current positions is (10, 5).
        let case = Case {
            id: "view".into(),
            step_s: 0.1,
            current: 10,
            ego: agent(|i| [i as f32 - 10.0, 0.0]),
            object: agent(|_| [20.0, 10.0]),
            others: Vec::new(),
            relation: ObjectRelation::None,
            origin_m: [100.0, 200.0],
            map: None,
        };
        let settings = RolloutSettings::new(Task::Planning, ReactorKind::Log, 0, 1.0).unwrap();
        let utility = PlanningUtility::default();
        let world = World::new(&case, &settings, &utility, None).unwrap();
        let state = SimState::start(&world, LogReplay.driver(&case, 0).unwrap(), Vec::new());
        let (view, shift_m) = view_case(&world, &state);
        assert_eq!(shift_m, [-10.0, -5.0]);
        assert_eq!(view.origin_m, [110.0, 205.0]);
        for i in 0..=10 {
            assert_eq!(view.ego.xy_m[i], [i as f32 - 20.0, -5.0]);
            assert_eq!(view.object.xy_m[i], [10.0, 5.0]);
        }
        assert!(view.object.valid[11..].iter().all(|&v| !v));
        assert_eq!(view.future_steps(), 80);
        // A straight log at constant speed is its own smoothing: the view's plans are the
        // case's open-loop plans, moved.
        let open = plan_candidates(&case).unwrap();
        let closed = plan_candidates(&view).unwrap();
        for (a, b) in open.iter().zip(&closed) {
            for (p, q) in a.xy_m.iter().zip(&b.xy_m) {
                let d = dist(add(*p, shift_m), *q);
                assert!(d < 1e-3, "{:?}: {p:?} vs {q:?}", a.kind);
            }
        }
    }
}
