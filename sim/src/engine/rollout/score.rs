//! nuPlan's closed-loop score of a rollout, from its history ([`planner::cls`]): the ego's
//! collisions and whose fault they were, the closest box approach, the map's compliance terms
//! where the case's map covers the ego, progress against the log's, time to collision within
//! bound, comfort, and the score they make.
//!
//! Everything is measured over the simulated steps (1 to the end; the start is the log's), but
//! comfort, whose filters read the start too. Speeds are step displacements over the step
//! (the ego's first one its logged speed at the start).

use planner::cls::ScoreTerms;
use planner::cls::collision::{
    CollisionType, Mover, TrackClass, collision_type, is_at_fault, no_at_fault_collisions,
};
use planner::cls::comfort::is_comfortable;
use planner::cls::lanes::{DIRECTION_WINDOW_S, EgoArea, drivable_area, driving_direction};
use planner::cls::progress::{making_progress, progress_ratio};
use planner::cls::ttc::{is_relevant, time_to_collision_s, ttc_within_bound};
use scenarios::geometry::{OrientedBox, dist};
use serde::{Deserialize, Serialize};

use super::history::{EGO, OBJECT, RolloutHistory};
use super::state::World;

/// The closed-loop score of one rollout and what it is made of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutScore {
    /// Whether the ego's box overlapped any other agent's at a simulated step.
    pub collided: bool,
    /// Whether one of those collisions was the ego's fault (nuPlan's rule:
    /// [`planner::cls::collision`]).
    pub at_fault_collision: bool,
    /// The kind of the ego's first collision (`None` without one).
    pub first_collision_type: Option<CollisionType>,
    /// The smallest signed box distance from the ego to any other agent, m: `<= 0` exactly
    /// when their boxes overlapped (minus the penetration depth).
    pub min_box_distance_m: f64,
    /// The ego's progress along its route (its final position projected on it), m.
    pub route_progress_m: f64,
    /// The smallest time to collision within nuPlan's 3 s projection, s (`None`: none).
    pub min_ttc_within_3s_s: Option<f64>,
    /// Steps the case's map judged (where its lanes cover the ego).
    pub map_judged_steps: usize,
    /// The score's terms.
    pub terms: ScoreTerms,
    /// The score, in [0, 1].
    pub score: f64,
}

/// An agent's speed at frame `t` of the history: its displacement from the frame before (or
/// to the frame after, at its first present frame), m/s; 0 without either.
fn speed_at(history: &RolloutHistory, agent: usize, t: usize) -> f32 {
    let at = |k: usize| history.frames.get(k).and_then(|f| f.poses[agent]);
    let dt = history.step_s;
    match (t.checked_sub(1).and_then(at), at(t), at(t + 1)) {
        (Some(a), Some(b), _) => dist(a.xy_m, b.xy_m) / dt,
        (None, Some(b), Some(c)) => dist(b.xy_m, c.xy_m) / dt,
        _ => 0.0,
    }
}

fn body(history: &RolloutHistory, agent: usize, t: usize) -> Option<OrientedBox<f32>> {
    let half = history.agents[agent].half_extents_m();
    history.frames[t].poses[agent].map(|p| p.body(half))
}

/// The ego at frame `t` of the history, with its speed.
fn ego_mover(history: &RolloutHistory, t: usize) -> Option<Mover> {
    body(history, EGO, t).map(|b| Mover {
        body: b,
        speed_mps: speed_at(history, EGO, t),
    })
}

/// The ego's collisions in a history: the first overlap with each agent.
struct Collisions {
    /// Per agent, the frame of its first overlap with the ego.
    collided_at: Vec<Option<usize>>,
    /// The classes of the agents hit at fault, and the frames.
    at_fault: Vec<TrackClass>,
    at_fault_steps: Vec<usize>,
    /// The first collision's frame and kind.
    first: Option<(usize, CollisionType)>,
    /// The smallest signed box distance, m (infinite unless asked for).
    min_box: f32,
}

/// The ego's collisions over the simulated frames of `history`; `off_lane(t)`: whether the
/// ego is in several lanes or off the road at frame `t` (read only at a collision);
/// `with_min_box`: whether to measure the closest approach too.
fn collisions(
    history: &RolloutHistory,
    off_lane: impl Fn(usize) -> bool,
    with_min_box: bool,
) -> Collisions {
    let agents = history.agents.len();
    let mut c = Collisions {
        collided_at: vec![None; agents],
        at_fault: Vec::new(),
        at_fault_steps: Vec::new(),
        first: None,
        min_box: f32::INFINITY,
    };
    for t in 1..history.frames.len() {
        let Some(ego) = ego_mover(history, t) else {
            continue;
        };
        let radius = ego.body.radius_m();
        for (a, collided) in c.collided_at.iter_mut().enumerate().skip(OBJECT) {
            let Some(b) = body(history, a, t) else {
                continue;
            };
            if with_min_box {
                let lower = ego.body.centre_distance_m(&b) - radius - b.radius_m();
                if lower < c.min_box {
                    c.min_box = c.min_box.min(ego.body.signed_distance_m(&b));
                }
            }
            if collided.is_some() || !ego.body.overlaps(&b) {
                continue;
            }
            *collided = Some(t);
            let kind = collision_type(
                &ego,
                &Mover {
                    body: b,
                    speed_mps: speed_at(history, a, t),
                },
            );
            if c.first.is_none() {
                c.first = Some((t, kind));
            }
            if is_at_fault(kind, off_lane(t)) {
                c.at_fault
                    .push(TrackClass::of(history.agents[a].object_type));
                c.at_fault_steps.push(t);
            }
        }
    }
    c
}

/// Whether the ego collides at fault in `history` ([`RolloutScore::at_fault_collision`]),
/// without the rest of the score: where the ego is on the map is judged only at collisions.
pub fn at_fault_collision(world: &World, history: &RolloutHistory) -> bool {
    let ego_half = history.agents[EGO].half_extents_m();
    let off_lane = |t: usize| match (&world.lanes, history.frames[t].poses[EGO]) {
        (Some(l), Some(p)) => l.off_lane(&p.body(ego_half)),
        _ => false,
    };
    !collisions(history, off_lane, false).at_fault.is_empty()
}

/// The closed-loop score of `history`, a rollout of `world`'s case; `speed0_mps` is the ego's
/// logged speed at the start, `reference_progress_m` the log's progress over the same steps.
pub fn rollout_score(
    world: &World,
    history: &RolloutHistory,
    speed0_mps: f64,
    reference_progress_m: f64,
) -> RolloutScore {
    let frames = history.frames.len();
    let agents = history.agents.len();
    let ego_half = history.agents[EGO].half_extents_m();
    let areas: Vec<EgoArea> = (0..frames)
        .map(|t| match (&world.lanes, history.frames[t].poses[EGO]) {
            (Some(l), Some(p)) => l.area(&p.body(ego_half)),
            _ => EgoArea::default(),
        })
        .collect();
    let ego_mover = |t: usize| ego_mover(history, t);
    let Collisions {
        collided_at,
        at_fault,
        at_fault_steps,
        first,
        min_box,
    } = collisions(history, |t| areas[t].off_lane(), true);
    // Time to collision: 0 at an at-fault collision, else the projection against the tracks
    // that matter and have not collided yet.
    let mut min_ttc: Option<f32> = None;
    for (t, area) in areas.iter().enumerate().skip(1) {
        let Some(ego) = ego_mover(t) else { continue };
        let ttc = if at_fault_steps.contains(&t) {
            Some(0.0)
        } else {
            let off_lane = area.off_lane();
            let tracks: Vec<Mover> = (OBJECT..agents)
                .filter(|&a| collided_at[a].is_none_or(|s| s > t))
                .filter_map(|a| {
                    let b = body(history, a, t)?;
                    is_relevant(&ego.body, b.centre_m, off_lane).then(|| Mover {
                        body: b,
                        speed_mps: speed_at(history, a, t),
                    })
                })
                .collect();
            time_to_collision_s(&ego, &tracks)
        };
        if let Some(x) = ttc {
            min_ttc = Some(min_ttc.map_or(x, |m| m.min(x)));
        }
    }
    let ego_xy: Vec<[f32; 2]> = history
        .frames
        .iter()
        .filter_map(|f| f.poses[EGO].map(|p| p.xy_m))
        .collect();
    let line = world.route.line();
    let route_progress_m = match (ego_xy.first(), ego_xy.last()) {
        (Some(&a), Some(&b)) => f64::from(line.project(b).0 - line.project(a).0),
        _ => 0.0,
    };
    let ratio = progress_ratio(route_progress_m, reference_progress_m);
    let dt = f64::from(history.step_s);
    let window = (DIRECTION_WINDOW_S / dt).round() as usize;
    let oncoming: Vec<f64> = (1..ego_xy.len())
        .map(|t| {
            if areas[t].oncoming {
                f64::from(dist(ego_xy[t - 1], ego_xy[t]))
            } else {
                0.0
            }
        })
        .collect();
    let speeds: Vec<f64> = std::iter::once(speed0_mps)
        .chain((1..frames).map(|t| f64::from(speed_at(history, EGO, t))))
        .collect();
    let headings: Vec<f64> = history
        .frames
        .iter()
        .map(|f| f.poses[EGO].map_or(0.0, |p| f64::from(p.heading_rad)))
        .collect();
    let terms = ScoreTerms {
        no_at_fault_collisions: no_at_fault_collisions(at_fault.iter().copied()),
        drivable_area: drivable_area(&areas[1..]),
        driving_direction: driving_direction(&oncoming, window),
        making_progress: making_progress(ratio),
        progress: ratio,
        ttc: ttc_within_bound(min_ttc),
        comfort: if is_comfortable(&speeds, &headings, dt) {
            1.0
        } else {
            0.0
        },
    };
    RolloutScore {
        collided: collided_at.iter().any(Option::is_some),
        at_fault_collision: !at_fault.is_empty(),
        first_collision_type: first.map(|f| f.1),
        min_box_distance_m: f64::from(min_box),
        route_progress_m,
        min_ttc_within_3s_s: min_ttc.map(f64::from),
        map_judged_steps: areas[1..].iter().filter(|a| a.covered).count(),
        score: terms.score(),
        terms,
    }
}
