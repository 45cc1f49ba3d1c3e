//! The ego's policy, kept apart from the world's step ([`super::advance`]): at each replan it
//! forecasts, proposes, scores and chooses a trajectory, then drives it a step at a time until
//! the next replan.
//!
//! Two planners ([`PlannerKind`]): [`paper`]'s three progress-scaled plans scored by the task
//! utility, and [`pdm`]'s IDM proposals scored by nuPlan's closed-loop score with an emergency
//! brake. [`forecasts`] says what either expects of the object and the other agents under each
//! candidate. The always-aggressive policy ([`Forecaster::Aggressive`]) takes the fastest
//! candidate without looking; the blind baseline ([`Forecaster::Blind`]) scores its candidates
//! with nothing known of the others.

pub mod forecasts;
pub mod paper;
pub mod pdm;

use planner::Plan;

use super::advance::Action;
use super::forecaster::Forecaster;
use super::history::Replan;
use super::pose::EgoPose;
use super::settings::PlannerKind;
use super::state::{SimState, World};
use crate::Result;

/// One candidate trajectory of a replan.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Its name in results (`aggressive`, `v60_left`, ...).
    pub label: &'static str,
    /// Its points as a plan for the predictors (case frame).
    pub plan: Plan,
    /// The ego's pose at each step of it (case frame).
    pub poses: Vec<EgoPose>,
}

/// What a replan decided: its record and the trajectory to drive.
pub struct Decision {
    /// The record.
    pub replan: Replan,
    /// The poses the ego drives from now on.
    pub trajectory: Vec<EgoPose>,
}

/// What the policy remembers between replans: the trajectory it is driving.
#[derive(Debug, Clone, Default)]
pub struct PolicyMemory {
    trajectory: Vec<EgoPose>,
    next: usize,
}

/// Everything `planner` can drive after a replan, in its order (what results share the
/// replans among).
pub fn labels(planner: PlannerKind) -> Vec<&'static str> {
    match planner {
        PlannerKind::Paper => scenarios::case::PlanKind::ALL
            .iter()
            .map(|k| k.name())
            .collect(),
        PlannerKind::Pdm => pdm::all_labels(),
    }
}

/// The decision of `world`'s planner at `state` with `forecaster`.
pub fn decide(world: &World, forecaster: &Forecaster, state: &SimState) -> Result<Decision> {
    match world.planner {
        PlannerKind::Paper => paper::decide(world, forecaster, state),
        PlannerKind::Pdm => pdm::decide(world, forecaster, state),
    }
}

/// The ego's action at `state`: on a replan step (every replan interval, or when the
/// trajectory runs out) a new decision, whose record is returned; otherwise the next pose of
/// the trajectory being driven.
pub fn act(
    world: &World,
    forecaster: &Forecaster,
    state: &SimState,
    memory: &mut PolicyMemory,
) -> Result<(Action, Option<Replan>)> {
    let due =
        state.step.is_multiple_of(world.replan_steps) || memory.next >= memory.trajectory.len();
    let mut intent = None;
    let mut replan = None;
    if due {
        let d = decide(world, forecaster, state)?;
        let mut path = Vec::with_capacity(d.trajectory.len() + 1);
        path.push(state.ego.xy_m);
        path.extend(d.trajectory.iter().map(|p| p.xy_m));
        intent = Some(path);
        memory.trajectory = d.trajectory;
        memory.next = 0;
        replan = Some(d.replan);
    }
    let next = memory.trajectory[memory.next];
    memory.next += 1;
    Ok((Action { next, intent }, replan))
}
