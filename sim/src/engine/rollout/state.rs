//! The rollout's explicit state: what stays fixed over a rollout ([`World`]) and what changes
//! from one step to the next ([`SimState`]); [`super::advance`] moves it on.

use std::collections::VecDeque;

use planner::TaskUtility;
use planner::cls::lanes::LaneArea;
use reactors::idm::{IdmDriver, top_logged_speed_mps};
use reactors::{EgoAtStep, EgoStart, Footprint, ObjectDriver};
use scenarios::case::{Case, CaseAgent, SkipReason};
use scenarios::case_map::MapBudget;
use scenarios::geometry::dist;
use scenarios::path::{HeadedPath, LOG_SMOOTHING_HALF_STEPS, progress_m, smooth_path};

use super::pose::{EgoPose, Pose};
use super::settings::{OthersMode, PlannerKind, RolloutSettings};

/// Half width of the window that smooths the ego's logged route, steps
/// ([`LOG_SMOOTHING_HALF_STEPS`]: a centred window of 1 s at 10 Hz).
pub const ROUTE_SMOOTHING_HALF_STEPS: usize = LOG_SMOOTHING_HALF_STEPS;

/// What stays fixed over a rollout: the case, the ego's route and reference speeds, timing, the
/// planner, the map's lanes.
pub struct World<'a> {
    /// The case.
    pub case: &'a Case,
    /// The ego's route: its logged path from the current step, smoothed
    /// ([`ROUTE_SMOOTHING_HALF_STEPS`]; it starts at the ego's current position), with the
    /// logged headings, m and rad (straight on past the end).
    pub route: HeadedPath,
    /// The reference progress per step, one per future step, m: the route's step lengths
    /// averaged over the same centred window (past the log's end, the last one); the paper's
    /// plans scale it.
    pub reference_step_m: Vec<f32>,
    /// The ego's speed on its route: the top of its smoothed logged speed (as the IDM object's
    /// desired speed is its own), m/s; the PDM planner's target speeds are fractions of it.
    pub route_speed_mps: f32,
    /// Steps of the rollout: the case's future steps.
    pub steps: usize,
    /// Steps between replans (at least 1).
    pub replan_steps: usize,
    /// The task utility that picks the paper's plan.
    pub utility: &'a dyn TaskUtility,
    /// The planner.
    pub planner: PlannerKind,
    /// How the other agents move.
    pub others: OthersMode,
    /// The lanes of the case's map (`None` without a map or lanes): where the ego may offset
    /// and what the drivable-area and driving-direction terms judge.
    pub lanes: Option<LaneArea>,
}

/// Why the case cannot be rolled out, when every agent's per-step vectors do not share the
/// ego's length with the current step inside them.
fn check_layout(case: &Case) -> Result<(), SkipReason> {
    let steps = case.ego.xy_m.len();
    let agents = [&case.ego, &case.object]
        .into_iter()
        .chain(case.others.iter());
    for a in agents {
        let lengths = [a.xy_m.len(), a.heading_rad.len(), a.valid.len()];
        if lengths.iter().any(|&n| n != steps) || case.current >= steps {
            return Err(SkipReason::MissingStates);
        }
    }
    Ok(())
}

/// Step lengths of `path` averaged over a centred window of `2 * half + 1` steps (clipped to
/// the steps there are), m.
fn reference_steps_m(path: &[[f32; 2]], half: usize) -> Vec<f32> {
    let progress = progress_m(path);
    let steps = path.len().saturating_sub(1);
    (0..steps)
        .map(|i| {
            let (from, to) = (i.saturating_sub(half), (i + half).min(steps - 1));
            (progress[to + 1] - progress[from]) / (to + 1 - from) as f32
        })
        .collect()
}

impl<'a> World<'a> {
    /// The world of `case` under `settings`, the case's map read within `budget` (the one it
    /// was taken with; `None`: no lanes are read). A case that cannot be rolled out is a skip
    /// reason: [`SkipReason::MissingStates`] when the agents' per-step vectors differ in length
    /// or the ego or the object is not finite from the current step on,
    /// [`SkipReason::RouteTooShort`] when the case has no future or the ego's logged route
    /// turns invalid before its end.
    pub fn new(
        case: &'a Case,
        settings: &RolloutSettings,
        utility: &'a dyn TaskUtility,
        budget: Option<&MapBudget>,
    ) -> Result<Self, SkipReason> {
        check_layout(case)?;
        let steps = case.future_steps();
        let ego = &case.ego;
        if steps == 0 || !ego.valid[case.current..].iter().all(|&v| v) {
            return Err(SkipReason::RouteTooShort);
        }
        let finite = |a: &CaseAgent| {
            a.xy_m[case.current..]
                .iter()
                .all(|p| p[0].is_finite() && p[1].is_finite())
        };
        if !finite(ego)
            || !finite(&case.object)
            || !case.object.valid[case.current..].iter().all(|&v| v)
        {
            return Err(SkipReason::MissingStates);
        }
        let logged = ego.from_current_m(case.current);
        let smoothed = smooth_path(logged, ROUTE_SMOOTHING_HALF_STEPS);
        let route = HeadedPath::new(&smoothed, &ego.heading_rad[case.current..])
            .ok_or(SkipReason::RouteTooShort)?;
        let reference_step_m = reference_steps_m(&smoothed, ROUTE_SMOOTHING_HALF_STEPS);
        let replan_steps = ((settings.replan_s() / case.step_s).round() as usize).max(1);
        let anchors = [ego.xy_m[case.current], case.object.xy_m[case.current]];
        let lanes = budget
            .zip(case.map.as_deref())
            .and_then(|(b, map)| LaneArea::new(map, b, &anchors));
        Ok(Self {
            case,
            route,
            reference_step_m,
            route_speed_mps: top_logged_speed_mps(ego, case.step_s),
            steps,
            replan_steps,
            utility,
            planner: settings.planner(),
            others: settings.others(),
            lanes,
        })
    }

    /// The reference step length `k` steps after the rollout's start, m.
    pub fn reference_step(&self, k: usize) -> f32 {
        let last = self.reference_step_m.len() - 1;
        self.reference_step_m[k.min(last)]
    }

    /// Observed steps the predictors read (T_p: the case's current step and those before).
    pub fn observed_steps(&self) -> usize {
        self.case.current + 1
    }

    /// The ego's pose at progress `s_m` along its route, `lateral_m` to its left, the offset
    /// changing by `lateral_slope` per metre: the point that far off the route's centre line
    /// (across its logged heading), heading that heading turned by `atan(lateral_slope)`.
    pub fn route_pose(&self, s_m: f32, lateral_m: f32, lateral_slope: f32) -> EgoPose {
        let mut segment = usize::MAX;
        self.route_pose_from(s_m, lateral_m, lateral_slope, &mut segment)
    }

    /// [`World::route_pose`], the route's segment found from `segment` on and left there
    /// ([`HeadedPath::point_and_heading_at`]): for poses along a trajectory.
    pub fn route_pose_from(
        &self,
        s_m: f32,
        lateral_m: f32,
        lateral_slope: f32,
        segment: &mut usize,
    ) -> EgoPose {
        self.route_point_from(s_m, segment)
            .offset(lateral_m, lateral_slope)
    }

    /// The route's centre point and heading at progress `s_m`, the segment found from
    /// `segment` on: what every pose at that progress shares, whatever its offset.
    pub fn route_point_from(&self, s_m: f32, segment: &mut usize) -> RoutePoint {
        let (xy_m, heading_rad) = self.route.point_and_heading_at(s_m, segment);
        let (sin, cos) = heading_rad.sin_cos();
        RoutePoint {
            s_m,
            xy_m,
            heading_rad,
            sin,
            cos,
        }
    }
}

/// `atan(slope)`, rad: the slope itself where it is 0 (`atan(±0) = ±0` exactly; most poses
/// have finished their lateral shift).
fn turn_rad(slope: f32) -> f32 {
    if slope == 0.0 { slope } else { slope.atan() }
}

/// A point on the ego's route centre line, with its heading's sine and cosine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoutePoint {
    /// Progress along the route, m.
    pub s_m: f32,
    /// The centre line's point, case frame, m.
    pub xy_m: [f32; 2],
    /// The route's heading there, rad.
    pub heading_rad: f32,
    sin: f32,
    cos: f32,
}

impl RoutePoint {
    /// The ego's pose `lateral_m` to the left of this point (across the route's heading), its
    /// offset changing by `lateral_slope` per metre: heading turned by `atan(lateral_slope)`.
    pub fn offset(&self, lateral_m: f32, lateral_slope: f32) -> EgoPose {
        let c = self.xy_m;
        EgoPose {
            xy_m: [c[0] - self.sin * lateral_m, c[1] + self.cos * lateral_m],
            heading_rad: self.heading_rad + turn_rad(lateral_slope),
            route_s_m: self.s_m,
            lateral_m,
            lateral_slope,
        }
    }
}

/// One agent's observed state in the predictor's window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Position, case frame, m (`[0, 0]` when invalid).
    pub xy_m: [f32; 2],
    /// Heading, rad.
    pub heading_rad: f32,
    /// Whether the state exists (the log's past can have gaps).
    pub valid: bool,
}

/// The ego's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoState {
    /// Position, case frame, m.
    pub xy_m: [f32; 2],
    /// Position a step before, m.
    pub before_xy_m: [f32; 2],
    /// Heading, rad.
    pub heading_rad: f32,
    /// Progress along the route since the start, m (the paper's plans: the distance driven).
    pub route_s_m: f32,
    /// Offset from the route, to its left, m.
    pub lateral_m: f32,
    /// How fast that offset changes along the route, m per m of progress.
    pub lateral_slope: f32,
}

impl EgoState {
    /// The ego as the object sees it now.
    pub fn seen(&self, dt_s: f32) -> EgoAtStep {
        EgoAtStep {
            centre_m: self.xy_m,
            heading_rad: self.heading_rad,
            vel_mps: [
                (self.xy_m[0] - self.before_xy_m[0]) / dt_s,
                (self.xy_m[1] - self.before_xy_m[1]) / dt_s,
            ],
        }
    }

    /// Its speed: the last step's displacement over the step, m/s.
    pub fn speed_mps(&self, dt_s: f32) -> f32 {
        dist(self.xy_m, self.before_xy_m) / dt_s
    }

    /// Where it is.
    pub fn pose(&self) -> EgoPose {
        EgoPose {
            xy_m: self.xy_m,
            heading_rad: self.heading_rad,
            route_s_m: self.route_s_m,
            lateral_m: self.lateral_m,
            lateral_slope: self.lateral_slope,
        }
    }
}

/// One of the case's other agents.
#[derive(Debug, Clone)]
pub enum OtherAgent {
    /// Replaying its log (present where the log is valid).
    Log,
    /// Driving IDM along its logged path ([`OthersMode::Idm`]).
    Idm(Box<IdmDriver>),
}

/// The state of a rollout at one step.
#[derive(Debug, Clone)]
pub struct SimState {
    /// Steps since the start.
    pub step: usize,
    /// The ego.
    pub ego: EgoState,
    /// The object, with its reactor's state.
    pub object: ObjectDriver,
    /// The other agents, in the case's order.
    pub others: Vec<OtherAgent>,
    /// The last T_p states of the ego, oldest first (the current one last).
    pub ego_window: VecDeque<Observation>,
    /// The last T_p states of the object, oldest first.
    pub object_window: VecDeque<Observation>,
}

fn window(case: &Case, agent: &CaseAgent) -> VecDeque<Observation> {
    (0..=case.current)
        .map(|i| Observation {
            xy_m: agent.xy_m[i],
            heading_rad: agent.heading_rad[i],
            valid: agent.valid[i],
        })
        .collect()
}

impl SimState {
    /// The state at the case's current step, with `object` driving the object and `others`
    /// the other agents (one per `case.others`).
    pub fn start(world: &World, object: ObjectDriver, others: Vec<OtherAgent>) -> Self {
        let case = world.case;
        let start = EgoStart::of_case(case, &[]);
        Self {
            step: 0,
            ego: EgoState {
                xy_m: start.xy_m,
                before_xy_m: start.before_xy_m,
                heading_rad: world.route.heading_at(0.0),
                route_s_m: 0.0,
                lateral_m: 0.0,
                lateral_slope: 0.0,
            },
            object,
            others,
            ego_window: window(case, &case.ego),
            object_window: window(case, &case.object),
        }
    }

    /// Whether the rollout has reached its last step.
    pub fn done(&self, world: &World) -> bool {
        self.step >= world.steps
    }

    /// The object's pose now.
    pub fn object_pose(&self) -> Pose {
        Pose {
            xy_m: self.object.position_m(),
            heading_rad: self.object.heading_rad(),
        }
    }

    /// The pose of other agent `i` `back` steps ago (0: now), `None` where its log has no
    /// valid state then (an IDM driver's past is not kept: `None` for `back > 0`).
    pub fn other_pose(&self, world: &World, i: usize, back: usize) -> Option<Pose> {
        match &self.others[i] {
            OtherAgent::Log => {
                let a = &world.case.others[i];
                let at = (world.case.current + self.step).checked_sub(back)?;
                (a.valid.get(at) == Some(&true)).then(|| Pose {
                    xy_m: a.xy_m[at],
                    heading_rad: a.heading_rad[at],
                })
            }
            OtherAgent::Idm(d) => (back == 0).then(|| Pose {
                xy_m: d.position_m(),
                heading_rad: d.heading_rad(),
            }),
        }
    }

    /// The velocity of other agent `i` now: an IDM driver's speed along its heading, a log's
    /// last displacement (0 without one), m/s.
    pub fn other_velocity_mps(&self, world: &World, i: usize) -> [f32; 2] {
        let dt = world.case.step_s;
        match &self.others[i] {
            OtherAgent::Idm(d) => {
                let (s, c) = d.heading_rad().sin_cos();
                [c * d.speed_mps(), s * d.speed_mps()]
            }
            OtherAgent::Log => match (self.other_pose(world, i, 0), self.other_pose(world, i, 1)) {
                (Some(now), Some(before)) => [
                    (now.xy_m[0] - before.xy_m[0]) / dt,
                    (now.xy_m[1] - before.xy_m[1]) / dt,
                ],
                _ => [0.0; 2],
            },
        }
    }

    /// The object's velocity now: its last displacement, m/s.
    pub fn object_velocity_mps(&self, dt_s: f32) -> [f32; 2] {
        let n = self.object_window.len();
        let (now, before) = (self.object_window[n - 1], self.object_window[n - 2]);
        if !(now.valid && before.valid) {
            return [0.0; 2];
        }
        [
            (now.xy_m[0] - before.xy_m[0]) / dt_s,
            (now.xy_m[1] - before.xy_m[1]) / dt_s,
        ]
    }

    /// The footprints of the object (first) and of the other agents present now (`None` where
    /// absent), as IDM drivers see them.
    pub fn traffic(&self, world: &World) -> (Footprint, Vec<Option<Footprint>>) {
        let case = world.case;
        let half = |a: &CaseAgent| [0.5 * a.length_m, 0.5 * a.width_m];
        let o = self.object_pose();
        let object = Footprint {
            centre_m: o.xy_m,
            heading_rad: o.heading_rad,
            half_m: half(&case.object),
            vel_mps: self.object_velocity_mps(case.step_s),
        };
        let others = (0..self.others.len())
            .map(|i| {
                let p = self.other_pose(world, i, 0)?;
                Some(Footprint {
                    centre_m: p.xy_m,
                    heading_rad: p.heading_rad,
                    half_m: half(&case.others[i]),
                    vel_mps: self.other_velocity_mps(world, i),
                })
            })
            .collect();
        (object, others)
    }
}
