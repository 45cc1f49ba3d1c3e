//! One step of the world, a pure and infallible function of its state and the ego's action
//! (Waymax's `step(state, action) -> state`): the object and the other agents move given the
//! ego as it is now, then the ego takes its next pose.

use std::collections::VecDeque;

use reactors::Footprint;

use super::pose::EgoPose;
use super::settings::OthersMode;
use super::state::{EgoState, Observation, OtherAgent, SimState, World};

/// What the ego does at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Action {
    /// Its pose after the step.
    pub next: EgoPose,
    /// When it has just replanned: the path it is about to drive (its position now, then its
    /// plan), which the object and IDM-driven others read as its intent.
    pub intent: Option<Vec<[f32; 2]>>,
}

fn push_window(window: &mut VecDeque<Observation>, o: Observation) {
    window.pop_front();
    window.push_back(o);
}

/// Steps the IDM-driven others among the traffic of the state (the object first, then the
/// others present), each among everybody but itself.
fn step_others(world: &World, state: &mut SimState, seen: &reactors::EgoAtStep) -> Vec<Footprint> {
    let (object, others) = state.traffic(world);
    // Footprints of the others present, with the index of each agent in it.
    let mut around: Vec<Footprint> = Vec::with_capacity(others.len() + 1);
    let mut at: Vec<Option<usize>> = Vec::with_capacity(others.len());
    for f in &others {
        at.push(f.map(|f| {
            around.push(f);
            around.len() - 1
        }));
    }
    let for_object = around.clone();
    around.push(object);
    let last = around.len() - 1;
    for (i, agent) in state.others.iter_mut().enumerate() {
        let OtherAgent::Idm(d) = agent else { continue };
        match at[i] {
            Some(p) => {
                // Everybody but itself: move it to the end, step among the rest, move it back.
                around.swap(p, last);
                d.step_among(seen, &around[..last]);
                around.swap(p, last);
            }
            None => {
                d.step_among(seen, &around);
            }
        }
    }
    for_object
}

/// The state one step after `state` when the ego does `action`: a new intent first (the object
/// and IDM-driven others re-decide their yields), then the object and the others move given
/// the ego as it is now (all from the same instant), then the ego takes its next pose.
pub fn advance(world: &World, mut state: SimState, action: &Action) -> SimState {
    if let Some(intent) = &action.intent {
        state.object.set_intent(intent);
        for agent in &mut state.others {
            if let OtherAgent::Idm(d) = agent {
                d.set_intent(intent);
            }
        }
    }
    let seen = state.ego.seen(world.case.step_s);
    let object_xy_m = match world.others {
        OthersMode::Log => state.object.step(&seen),
        OthersMode::Idm => {
            let traffic = step_others(world, &mut state, &seen);
            state.object.step_among(&seen, &traffic)
        }
    };
    let next = action.next;
    state.ego = EgoState {
        xy_m: next.xy_m,
        before_xy_m: state.ego.xy_m,
        heading_rad: next.heading_rad,
        route_s_m: next.route_s_m,
        lateral_m: next.lateral_m,
        lateral_slope: next.lateral_slope,
    };
    push_window(
        &mut state.ego_window,
        Observation {
            xy_m: next.xy_m,
            heading_rad: next.heading_rad,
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
    state
}
