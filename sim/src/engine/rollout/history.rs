//! What happened in a rollout, step by step: the record that metrics score and a recorder can
//! log on the `sim_time` timeline.

use planner::{Forecast, Plan};
use scenarios::ObjectType;
use scenarios::case::CaseAgent;
use serde::Serialize;

pub use super::pose::Pose;
use super::state::{SimState, World};

/// Who an agent is in the rollout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentRole {
    /// The planning ego.
    Ego,
    /// The reactive object.
    Object,
    /// Another agent: replaying its log, or driving IDM along it.
    Other,
}

/// An agent's identity and box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgentInfo {
    /// Its role.
    pub role: AgentRole,
    /// Track id in the scenario.
    pub track_id: i32,
    /// Object type.
    pub object_type: ObjectType,
    /// Box length, m.
    pub length_m: f32,
    /// Box width, m.
    pub width_m: f32,
}

impl AgentInfo {
    fn of(role: AgentRole, agent: &CaseAgent) -> Self {
        Self {
            role,
            track_id: agent.track_id,
            object_type: agent.object_type,
            length_m: agent.length_m,
            width_m: agent.width_m,
        }
    }

    /// Half length and half width, m.
    pub fn half_extents_m(&self) -> [f32; 2] {
        [0.5 * self.length_m, 0.5 * self.width_m]
    }

    /// How results name it: `object`, `ego`, or `track ID`.
    pub fn label(&self) -> String {
        match self.role {
            AgentRole::Ego => "ego".into(),
            AgentRole::Object => "object".into(),
            AgentRole::Other => format!("track {}", self.track_id),
        }
    }
}

/// Every agent's pose at one step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frame {
    /// Steps since the rollout's start.
    pub step: usize,
    /// The `sim_time` timeline: seconds since the rollout's start.
    pub time_s: f64,
    /// One pose per agent of [`RolloutHistory::agents`], `None` where the agent's log has no
    /// valid state (other agents only).
    pub poses: Vec<Option<Pose>>,
}

/// What the ego saw and chose at one replan, case frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Replan {
    /// The step it happened at.
    pub step: usize,
    /// The candidates' names, in the planner's order (the paper's: its three plans in class
    /// order; the PDM planner's: its proposals).
    pub labels: Vec<&'static str>,
    /// The candidates' points, one plan per label.
    pub plans: Vec<Plan>,
    /// The predictor's forecast of the object under each candidate (`None` for the blind
    /// baseline and the always-aggressive policy).
    pub forecasts: Option<Vec<Forecast>>,
    /// What the planner scored each candidate: the paper's predicted utility (m) or the PDM
    /// planner's expected score (in [0, 1]).
    pub utilities: Vec<f64>,
    /// Index of the best candidate.
    pub chosen: usize,
    /// What was driven until the next replan: the chosen candidate's label, or `brake` when
    /// the emergency brake overrode it.
    pub executed: &'static str,
    /// Whether the emergency brake overrode the choice.
    pub emergency_brake: bool,
}

/// A rollout from start to end.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RolloutHistory {
    /// Case id.
    pub case_id: String,
    /// Step period, s.
    pub step_s: f32,
    /// World position of the case frame's origin, m.
    pub origin_m: [f64; 2],
    /// The agents: the ego first, the object second, then the others (nearest first).
    pub agents: Vec<AgentInfo>,
    /// One frame per step, the start (step 0) included.
    pub frames: Vec<Frame>,
    /// Every replan, in order.
    pub replans: Vec<Replan>,
}

/// Index of the ego in [`RolloutHistory::agents`].
pub const EGO: usize = 0;
/// Index of the object.
pub const OBJECT: usize = 1;

impl RolloutHistory {
    /// The history holding the start state.
    pub fn start(world: &World, state: &SimState) -> Self {
        let case = world.case;
        let mut agents = vec![
            AgentInfo::of(AgentRole::Ego, &case.ego),
            AgentInfo::of(AgentRole::Object, &case.object),
        ];
        agents.extend(
            case.others
                .iter()
                .map(|a| AgentInfo::of(AgentRole::Other, a)),
        );
        let mut history = Self {
            case_id: case.id.clone(),
            step_s: case.step_s,
            origin_m: case.origin_m,
            agents,
            frames: Vec::with_capacity(world.steps + 1),
            replans: Vec::new(),
        };
        history.push(world, state, None);
        history
    }

    /// Adds the frame of `state` (and the replan that led to it).
    pub fn push(&mut self, world: &World, state: &SimState, replan: Option<Replan>) {
        let case = world.case;
        let mut poses = Vec::with_capacity(self.agents.len());
        poses.push(Some(Pose {
            xy_m: state.ego.xy_m,
            heading_rad: state.ego.heading_rad,
        }));
        poses.push(Some(state.object_pose()));
        poses.extend((0..case.others.len()).map(|i| state.other_pose(world, i, 0)));
        self.frames.push(Frame {
            step: state.step,
            time_s: state.step as f64 * f64::from(case.step_s),
            poses,
        });
        self.replans.extend(replan);
    }

    /// The positions of agent `index` at every frame, m (`None` where invalid).
    pub fn track_m(&self, index: usize) -> Vec<Option<[f32; 2]>> {
        self.frames
            .iter()
            .map(|f| f.poses[index].map(|p| p.xy_m))
            .collect()
    }
}
