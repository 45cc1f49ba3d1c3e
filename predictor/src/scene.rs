//! What the vector backbone reads of a case ([`Scene`]: every encoded agent's observed states,
//! the map around the pair, and what had to be masked), and how scenes become its input
//! ([`scene_input`]: the object's frame, unit-ish scales, only the valid points, packed; the
//! layout is [`crate::model::input`]'s).
//!
//! A scene keeps the case frame and the map it shares with its case (an `Arc`), so an example
//! costs a few hundred numbers more than the paper's; the frame is applied when a batch is
//! built (about 1,100 points per case, a few microseconds).
//!
//! Bad input is masked and flagged, never an error: an agent step that is not valid is no point
//! (and a velocity after it is unknown), a map without lanes or without a lane in range leaves
//! only what there is ([`SceneFlags`], summed over a set by [`SceneCounts`]). Only what cannot
//! be masked is an error: a case built without its map, an ego or object invalid now, a valid
//! state that is not finite.

use std::sync::Arc;

use candle_core::{Device, Tensor};
use scenarios::case::{Case, CaseAgent};
use scenarios::case_map::{CaseMap, MapElementKind};
use scenarios::model::ObjectType;
use serde::{Deserialize, Serialize};

use crate::error::PredictorError;
use crate::model::config::VectorConfig;
use crate::model::input::{
    AGENT_FEATURES, BOX_SCALE_M, MAP_FEATURES, POS_SCALE_M, SPEED_SCALE_MPS, SceneInput,
};
use crate::nn::attention::AttentionMask;
use crate::nn::segment::Segments;

/// Who an agent of a scene is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The ego (agent 0).
    Ego,
    /// The object (agent 1).
    Object,
    /// Another agent (the nearest to the ego first).
    Other,
}

/// One agent's observed steps, case frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneAgent {
    /// Who it is.
    pub role: Role,
    /// What it is.
    pub object_type: ObjectType,
    /// Box length, m.
    pub length_m: f32,
    /// Box width, m.
    pub width_m: f32,
    /// Positions of the observed steps (T_p), m; `[0, 0]` where invalid.
    pub xy_m: Vec<[f32; 2]>,
    /// Headings of the observed steps, rad; 0 where invalid.
    pub heading_rad: Vec<f32>,
    /// Validity of the observed steps.
    pub valid: Vec<bool>,
}

/// What a scene had to mask.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneFlags {
    /// The map has lanes, but none within the budget's range of the pair.
    pub no_lane_in_range: bool,
    /// The map has no lanes at all.
    pub map_without_lanes: bool,
    /// Encoded agents with a gap: an observed step that is not valid (not yet seen, or lost
    /// for a while).
    pub agents_with_gaps: usize,
}

/// [`SceneFlags`] summed over cases: what a run masked, for its output.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SceneCounts {
    /// Cases counted.
    pub cases: usize,
    /// Cases whose map has lanes, none in range.
    pub no_lane_in_range: usize,
    /// Cases whose map has no lanes.
    pub map_without_lanes: usize,
    /// Cases with at least one agent with a gap.
    pub cases_with_agent_gaps: usize,
    /// Encoded agents with a gap, over all cases.
    pub agents_with_gaps: usize,
}

impl SceneCounts {
    /// Adds one case's flags.
    pub fn add(&mut self, flags: &SceneFlags) {
        self.cases += 1;
        self.no_lane_in_range += usize::from(flags.no_lane_in_range);
        self.map_without_lanes += usize::from(flags.map_without_lanes);
        self.cases_with_agent_gaps += usize::from(flags.agents_with_gaps > 0);
        self.agents_with_gaps += flags.agents_with_gaps;
    }

    /// The counts of these cases' scenes. Errors as [`Scene::of_case`].
    pub fn of_cases<'a>(
        cases: impl IntoIterator<Item = &'a Case>,
        v: &VectorConfig,
    ) -> Result<Self, PredictorError> {
        let mut counts = Self::default();
        for case in cases {
            counts.add(&Scene::of_case(case, v)?.flags);
        }
        Ok(counts)
    }
}

impl std::fmt::Display for SceneCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "masked inputs of {} cases: {} without a lane in range, {} on a map without lanes, {} with agent gaps ({} agents)",
            self.cases,
            self.no_lane_in_range,
            self.map_without_lanes,
            self.cases_with_agent_gaps,
            self.agents_with_gaps
        )
    }
}

/// What the vector backbone reads of one case, case frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The object's current position, m: the origin of the backbone's frame.
    pub origin_m: [f32; 2],
    /// The object's current heading, rad: the frame's +x.
    pub heading_rad: f32,
    /// Step period, s.
    pub step_s: f32,
    /// The encoded agents: the ego, the object, then the nearest others (at most
    /// [`VectorConfig::agents`]).
    pub agents: Vec<SceneAgent>,
    /// The map around the case (the case's own, shared).
    pub map: Arc<CaseMap>,
    /// What had to be masked.
    pub flags: SceneFlags,
}

impl Scene {
    /// The scene of `case` for a backbone of sizes `v`. Errors naming the case when it was
    /// built without its map, the ego or the object is not valid now, or a valid observed
    /// state is not finite.
    pub fn of_case(case: &Case, v: &VectorConfig) -> Result<Self, PredictorError> {
        let bad = |reason: String| PredictorError::Input {
            case: case.id.clone(),
            reason,
        };
        let Some(map) = &case.map else {
            return Err(bad(
                "the vector backbone reads the map around the case, and the case set was built without maps".into(),
            ));
        };
        let others = v.agents.saturating_sub(2).min(case.others.len());
        let roles = [(Role::Ego, &case.ego), (Role::Object, &case.object)]
            .into_iter()
            .chain(case.others[..others].iter().map(|a| (Role::Other, a)));
        let agents = roles
            .map(|(role, agent)| scene_agent(case, role, agent))
            .collect::<Result<Vec<_>, _>>()?;
        let now = case.current;
        let object = &agents[1];
        if !agents[0].valid[now] || !object.valid[now] {
            return Err(bad("the ego or the object is not valid now".into()));
        }
        let lanes = map.lanes().count();
        let flags = SceneFlags {
            no_lane_in_range: lanes == 0 && map.map_lanes > 0,
            map_without_lanes: map.map_lanes == 0,
            agents_with_gaps: agents.iter().filter(|a| a.valid.iter().any(|v| !v)).count(),
        };
        Ok(Self {
            origin_m: object.xy_m[now],
            heading_rad: object.heading_rad[now],
            step_s: case.step_s,
            agents,
            map: Arc::clone(map),
            flags,
        })
    }

    /// The rotation (cos, sin) from the backbone's frame to the case frame.
    pub fn rotation(&self) -> [f32; 2] {
        [self.heading_rad.cos(), self.heading_rad.sin()]
    }

    /// A case-frame point in the backbone's frame (rotated, relative to the origin, scaled).
    fn local(&self, p: [f32; 2]) -> [f32; 2] {
        let [c, s] = self.rotation();
        let (dx, dy) = (p[0] - self.origin_m[0], p[1] - self.origin_m[1]);
        [
            (c * dx + s * dy) / POS_SCALE_M,
            (-s * dx + c * dy) / POS_SCALE_M,
        ]
    }

    /// A case-frame vector in the backbone's frame, unscaled.
    fn turn(&self, d: [f32; 2]) -> [f32; 2] {
        let [c, s] = self.rotation();
        [c * d[0] + s * d[1], -s * d[0] + c * d[1]]
    }
}

fn scene_agent(case: &Case, role: Role, agent: &CaseAgent) -> Result<SceneAgent, PredictorError> {
    let steps = case.current + 1;
    let bad = |reason: String| PredictorError::Input {
        case: case.id.clone(),
        reason: format!("{role:?} track {}: {reason}", agent.track_id),
    };
    if agent.xy_m.len() < steps || agent.valid.len() < steps || agent.heading_rad.len() < steps {
        return Err(bad(format!("fewer states than the {steps} observed steps")));
    }
    let valid = agent.valid[..steps].to_vec();
    let mut xy_m = Vec::with_capacity(steps);
    let mut heading_rad = Vec::with_capacity(steps);
    for (t, &ok) in valid.iter().enumerate() {
        let (p, h) = (agent.xy_m[t], agent.heading_rad[t]);
        if ok {
            if !(p[0].is_finite() && p[1].is_finite() && h.is_finite()) {
                return Err(bad(format!("non-finite state at observed step {t}")));
            }
            xy_m.push(p);
            heading_rad.push(h);
        } else {
            xy_m.push([0.0; 2]);
            heading_rad.push(0.0);
        }
    }
    let size = |v: f32| if v.is_finite() && v > 0.0 { v } else { 0.0 };
    Ok(SceneAgent {
        role,
        object_type: agent.object_type,
        length_m: size(agent.length_m),
        width_m: size(agent.width_m),
        xy_m,
        heading_rad,
        valid,
    })
}

/// The type one-hot of an agent point (vehicle, pedestrian, cyclist, other).
fn type_index(t: ObjectType) -> usize {
    match t {
        ObjectType::Vehicle => 0,
        ObjectType::Pedestrian => 1,
        ObjectType::Cyclist => 2,
        ObjectType::Unset | ObjectType::Other => 3,
    }
}

/// Appends the points of `agent` (its valid steps) to `out`; returns how many.
fn push_agent(scene: &Scene, agent: &SceneAgent, out: &mut Vec<f32>) -> usize {
    let steps = agent.xy_m.len();
    let now = steps.saturating_sub(1) as f32;
    let mut n = 0;
    for t in 0..steps {
        if !agent.valid[t] {
            continue;
        }
        let p = scene.local(agent.xy_m[t]);
        let (v, known) = if t > 0 && agent.valid[t - 1] {
            let d = scene.turn([
                agent.xy_m[t][0] - agent.xy_m[t - 1][0],
                agent.xy_m[t][1] - agent.xy_m[t - 1][1],
            ]);
            let k = 1.0 / (scene.step_s * SPEED_SCALE_MPS);
            ([d[0] * k, d[1] * k], 1.0)
        } else {
            ([0.0; 2], 0.0)
        };
        let h = agent.heading_rad[t] - scene.heading_rad;
        let mut row = [0f32; AGENT_FEATURES];
        row[..7].copy_from_slice(&[p[0], p[1], v[0], v[1], known, h.cos(), h.sin()]);
        row[7] = (t as f32 - now) * scene.step_s;
        row[8] = agent.length_m / BOX_SCALE_M;
        row[9] = agent.width_m / BOX_SCALE_M;
        row[10 + type_index(agent.object_type)] = 1.0;
        row[14 + agent.role as usize] = 1.0;
        out.extend_from_slice(&row);
        n += 1;
    }
    n
}

/// Appends the points of map element `xy_m` of `kind` to `out`: of its first `max_points`,
/// every `stride`-th and the last. Returns how many.
fn push_element(
    scene: &Scene,
    kind: MapElementKind,
    xy_m: &[[f32; 2]],
    (max_points, stride): (usize, usize),
    out: &mut Vec<f32>,
) -> usize {
    let read = &xy_m[..xy_m.len().min(max_points)];
    let last = read.len().saturating_sub(1);
    let points: Vec<[f32; 2]> = read
        .iter()
        .enumerate()
        .filter(|(i, _)| i % stride.max(1) == 0 || *i == last)
        .map(|(_, &p)| scene.local(p))
        .collect();
    let kind = MapElementKind::ALL
        .iter()
        .position(|&k| k == kind)
        .unwrap_or(0);
    let mut dir = [0f32; 2];
    for (i, p) in points.iter().enumerate() {
        if let Some(next) = points.get(i + 1) {
            let (dx, dy) = (next[0] - p[0], next[1] - p[1]);
            let norm = (dx * dx + dy * dy).sqrt();
            if norm > 1e-6 {
                dir = [dx / norm, dy / norm];
            }
        }
        let mut row = [0f32; MAP_FEATURES];
        row[..4].copy_from_slice(&[p[0], p[1], dir[0], dir[1]]);
        row[4 + kind] = 1.0;
        out.extend_from_slice(&row);
    }
    points.len()
}

/// The vector backbone's input for `scenes` (one per example, all of `observed_steps`
/// steps), with each example's plans (case frame, T_f points each) for a plan head, for a
/// backbone of sizes `v`. Errors when the examples' plans differ in number or length, or a
/// scene has another number of observed steps.
pub fn scene_input(
    scenes: &[&Scene],
    plans: Option<&[Vec<&[[f32; 2]]>]>,
    v: &VectorConfig,
    observed_steps: usize,
) -> Result<SceneInput, PredictorError> {
    let b = scenes.len();
    // The most agents and map elements of any example (at least the pair and one element).
    let na = scenes
        .iter()
        .map(|s| s.agents.len())
        .fold(2, usize::max)
        .min(v.agents.max(2));
    let nm = scenes
        .iter()
        .map(|s| s.map.elements.len())
        .fold(1, usize::max)
        .min(v.map_elements.max(1));
    let mut agent_points = Vec::new();
    let mut map_points = Vec::new();
    let mut agent_segments = Segments::new(b * na);
    let mut map_segments = Segments::new(b * nm);
    let mut keys = Vec::with_capacity(b * (na + nm));
    let mut queries = Vec::with_capacity(b * na);
    for (i, scene) in scenes.iter().enumerate() {
        if scene.agents.iter().any(|a| a.xy_m.len() != observed_steps) {
            return Err(PredictorError::Config {
                reason: format!(
                    "a scene's agents have other than the batch's {observed_steps} observed steps"
                ),
            });
        }
        for slot in 0..na {
            let n = scene
                .agents
                .get(slot)
                .map_or(0, |a| push_agent(scene, a, &mut agent_points));
            if n > 0 {
                agent_segments.push(i * na + slot, n)?;
            }
            keys.push(n > 0);
            queries.push(n > 0);
        }
        for slot in 0..nm {
            let n = scene.map.elements.get(slot).map_or(0, |e| {
                push_element(
                    scene,
                    e.kind,
                    &e.xy_m,
                    (v.map_points, v.map_stride),
                    &mut map_points,
                )
            });
            if n > 0 {
                map_segments.push(i * nm + slot, n)?;
            }
            keys.push(n > 0);
        }
    }
    let dev = Device::Cpu;
    let plans = match plans {
        None => None,
        Some(plans) => {
            let (p, t) = (
                plans.first().map_or(0, Vec::len),
                plans.first().and_then(|p| p.first()).map_or(0, |p| p.len()),
            );
            let mut flat = Vec::with_capacity(b * p * t * 2);
            for (scene, example) in scenes.iter().zip(plans) {
                if example.len() != p || example.iter().any(|plan| plan.len() != t) {
                    return Err(PredictorError::Config {
                        reason: format!("plans of other than {p} x {t} points in one batch"),
                    });
                }
                for plan in example {
                    flat.extend(plan.iter().flat_map(|&q| scene.local(q)));
                }
            }
            Some(Tensor::from_vec(flat, (b, p, 2 * t), &dev)?)
        }
    };
    let (agent_rows, map_rows) = (
        agent_points.len() / AGENT_FEATURES,
        map_points.len() / MAP_FEATURES,
    );
    Ok(SceneInput {
        agents: na,
        map_elements: nm,
        agent_points: Tensor::from_vec(agent_points, (agent_rows, AGENT_FEATURES), &dev)?,
        agent_segments: Arc::new(agent_segments),
        map_points: Tensor::from_vec(map_points, (map_rows, MAP_FEATURES), &dev)?,
        map_segments: Arc::new(map_segments),
        mask: AttentionMask {
            keys: Arc::new(keys),
            queries: Arc::new(queries),
        },
        plans,
        rotations: Arc::new(scenes.iter().map(|s| s.rotation()).collect()),
    })
}
