//! PDM-Closed's proposal scorer (`pdm_scorer.py`, tuplan_garage @ b51d5d0), a re-implementation
//! of nuPlan's closed-loop score over a short horizon, against weighted forecasts: each
//! hypothesis (a sample of the object's forecast with its weight, and the other agents'
//! futures) is scored as PDM scores its one forecast, and a proposal's score is the expected
//! score over the hypotheses.
//!
//! Per proposal and hypothesis, over the steps `0..=H` (H = [`SCORE_HORIZON_STEPS`]):
//! - no at-fault collision (multiplier): the first overlap with each track, classified by
//!   [`collision_type`] and [`is_at_fault`] (tracks overlapping the ego now, and tracks hit
//!   not at fault, are passed over afterwards): 0 for a vehicle or VRU, 0.5 for an object;
//! - drivable area (multiplier) and driving direction (multiplier, [`driving_direction`]);
//! - progress (weight 5): the route progress over the horizon, divided by the best over the
//!   proposals (after their multipliers; below 0.1 m of best progress every proposal with a
//!   non-zero multiplier gets 1);
//! - time to collision (weight 5): 0 when the ego's box, projected along its heading at its
//!   speed for 0, 0.3, 0.6 or 0.9 s, overlaps a track's forecast box then, for a track ahead
//!   of it (or not behind it while it is across lanes or off the road);
//! - comfort (weight 2): [`is_comfortable`] over the horizon.
//!
//! The expected score of proposal `p` is `sum_k w_k m_pk (5 progress_p + 5 ttc_pk +
//! 2 comfort_p) / 12`, with the progress normalised by the proposals' expected multipliers.

use planner::cls::collision::{
    Mover, TrackClass, collision_type, is_ahead, is_at_fault, is_behind,
};
use planner::cls::comfort::is_comfortable;
use planner::cls::lanes::{DIRECTION_WINDOW_S, LaneArea, Road, driving_direction};
use planner::cls::{COMFORT_WEIGHT, PROGRESS_WEIGHT, TTC_WEIGHT};
use scenarios::geometry::{OrientedBox, add, dist, scale};

use crate::engine::rollout::policy::forecasts::Track;
use crate::engine::rollout::pose::EgoPose;

/// Steps scored of each proposal: PDM's 40 poses at 0.1 s (`proposal_sampling.num_poses: 40`,
/// `pdm_closed_planner.yaml`), 4 s.
pub const SCORE_HORIZON_STEPS: usize = 40;
/// The ego is projected this many steps ahead for the time to collision (PDM's
/// `np.arange(0, 10, 3)`: 0, 0.3, 0.6, 0.9 s).
pub const TTC_PROJECTION_STEPS: [usize; 4] = [0, 3, 6, 9];
/// Below this speed the ego gets no time-to-collision violation, m/s (PDM's
/// `STOPPED_SPEED_THRESHOLD = 5e-03`).
pub const TTC_STOPPED_SPEED_MPS: f32 = 5e-3;
/// Best progress under this normalises to 1, m (PDM's `PROGRESS_DISTANCE_THRESHOLD = 0.1`).
pub const PROGRESS_DISTANCE_THRESHOLD_M: f64 = 0.1;

/// A proposal as the scorer reads it.
pub struct Scored<'a> {
    /// The ego now, then each pose of the proposal (at least `SCORE_HORIZON_STEPS + 1`).
    pub poses: &'a [EgoPose],
    /// The ego's speed at each of those, m/s.
    pub speeds_mps: Vec<f32>,
    /// The cosine and sine of the ego's heading at each of the first `SCORE_HORIZON_STEPS + 1`
    /// (the road and the time to collision read them).
    pub directions: Vec<[f32; 2]>,
    /// Where the ego's box is on the road at each of the first `SCORE_HORIZON_STEPS + 1`,
    /// up to the first step off the road (after it the proposal's drivable-area multiplier is
    /// 0 whatever the rest: [`Scored::roads`]).
    pub roads: Vec<Road>,
    /// The map's lanes, for whether the ego is in several lanes at a collision.
    pub lanes: Option<&'a LaneArea>,
}

impl<'a> Scored<'a> {
    /// The proposal `poses` (the ego now first) of an ego of half extents `ego_half_m` at
    /// steps of `dt_s`, `speed_now_mps` its speed now, on `lanes`.
    pub fn new(
        poses: &'a [EgoPose],
        speed_now_mps: f32,
        lanes: Option<&'a LaneArea>,
        ego_half_m: [f32; 2],
        dt_s: f32,
    ) -> Self {
        let speeds_mps = std::iter::once(speed_now_mps)
            .chain(poses.windows(2).map(|w| dist(w[0].xy_m, w[1].xy_m) / dt_s))
            .collect();
        let directions: Vec<[f32; 2]> = poses[..=SCORE_HORIZON_STEPS]
            .iter()
            .map(|p| [p.heading_rad.cos(), p.heading_rad.sin()])
            .collect();
        Self {
            poses,
            speeds_mps,
            roads: Self::roads(poses, &directions, lanes, ego_half_m),
            directions,
            lanes,
        }
    }

    /// [`LaneArea::road`] at each of the first `SCORE_HORIZON_STEPS + 1` poses, up to and
    /// including the first off the road (every step without lanes: nothing is judged).
    fn roads(
        poses: &[EgoPose],
        directions: &[[f32; 2]],
        lanes: Option<&LaneArea>,
        ego_half_m: [f32; 2],
    ) -> Vec<Road> {
        let scored = &poses[..=SCORE_HORIZON_STEPS];
        let Some(lanes) = lanes else {
            return vec![Road::default(); scored.len()];
        };
        let radius = ego_half_m[0].hypot(ego_half_m[1]);
        let mut roads: Vec<Road> = Vec::with_capacity(scored.len());
        let same = |a: &EgoPose, b: &EgoPose| {
            let bits = |q: &EgoPose| [q.xy_m[0], q.xy_m[1], q.heading_rad].map(f32::to_bits);
            bits(a) == bits(b)
        };
        for (t, p) in scored.iter().enumerate() {
            // A stopped ego's pose repeats, and so does its road.
            let road = match roads.last() {
                Some(&r) if same(&scored[t - 1], p) => r,
                _ => lanes.road_along(&ego_body(p, ego_half_m), directions[t], radius),
            };
            roads.push(road);
            if road.off_road {
                break;
            }
        }
        roads
    }

    /// Whether the ego is in several lanes or off the road at step `t`
    /// ([`planner::cls::lanes::EgoArea::off_lane`]).
    fn off_lane(&self, t: usize, ego_half_m: [f32; 2]) -> bool {
        self.lanes
            .is_some_and(|l| l.off_lane(&ego_body(&self.poses[t], ego_half_m)))
    }
}

/// One hypothesis about the others under a proposal: its weight, and the tracks.
pub struct Hypothesis<'a> {
    /// Its weight (a forecast sample's; the hypotheses of a proposal sum to 1).
    pub weight: f64,
    /// The tracks: the object's sample first, then the other agents.
    pub tracks: Vec<&'a Track>,
}

/// The scores of the proposals and the best of them.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// Each proposal's expected score, in [0, 1].
    pub scores: Vec<f64>,
    /// The best: the first of the highest scores.
    pub best: usize,
    /// The weight of the hypotheses in which the best causes a collision within the brake's
    /// horizon ([`super::BRAKE_TIME_TO_COLLISION_S`]).
    pub collision_soon: f64,
}

/// What one hypothesis gives one proposal.
struct HypothesisTerms {
    collision: f64,
    ttc: f64,
    /// Step of the first at-fault collision.
    collision_step: Option<usize>,
}

fn speed_of(track: &Track, t: usize, dt_s: f32) -> f32 {
    let at = |k: usize| track.poses.get(k).copied().flatten();
    match (t.checked_sub(1).and_then(at), at(t), at(t + 1)) {
        (Some(a), Some(b), _) => dist(a.xy_m, b.xy_m) / dt_s,
        (None, Some(b), Some(c)) => dist(b.xy_m, c.xy_m) / dt_s,
        _ => 0.0,
    }
}

fn ego_body(p: &EgoPose, half_m: [f32; 2]) -> OrientedBox<f32> {
    OrientedBox {
        centre_m: p.xy_m,
        heading_rad: p.heading_rad,
        half_m,
    }
}

/// Collisions and time to collision of one proposal under one hypothesis.
fn hypothesis_terms(
    proposal: &Scored,
    tracks: &[&Track],
    ego_half_m: [f32; 2],
    dt_s: f32,
) -> HypothesisTerms {
    let horizon = SCORE_HORIZON_STEPS;
    let body_at = |t: usize| ego_body(&proposal.poses[t], ego_half_m);
    let track_body = |j: usize, t: usize| {
        let tr = tracks[j];
        tr.poses
            .get(t)
            .copied()
            .flatten()
            .map(|p| p.body(tr.half_m))
    };
    // Tracks overlapping the ego now are passed over (PDM's `collided_track_ids`).
    let now = body_at(0);
    let mut passed: Vec<bool> = (0..tracks.len())
        .map(|j| track_body(j, 0).is_some_and(|b| b.overlaps(&now)))
        .collect();
    let mut ttc_passed = passed.clone();
    let (mut collision, mut collision_step) = (1.0f64, None);
    // Once a vehicle or VRU is hit, the collision term is 0 and its step the first: nothing
    // later changes them.
    for t in 0..=horizon {
        if collision == 0.0 {
            break;
        }
        let ego = body_at(t);
        for j in 0..tracks.len() {
            if passed[j] {
                continue;
            }
            let Some(b) = track_body(j, t) else { continue };
            if !ego.overlaps(&b) {
                continue;
            }
            let kind = collision_type(
                &Mover {
                    body: ego,
                    speed_mps: proposal.speeds_mps[t],
                },
                &Mover {
                    body: b,
                    speed_mps: speed_of(tracks[j], t, dt_s),
                },
            );
            if is_at_fault(kind, proposal.off_lane(t, ego_half_m)) {
                let value = match tracks[j].class {
                    TrackClass::Vru | TrackClass::Vehicle => 0.0,
                    TrackClass::Object => 0.5,
                };
                collision = collision.min(value);
                collision_step = Some(collision_step.map_or(t, |s: usize| s.min(t)));
            } else {
                passed[j] = true;
            }
        }
    }
    let mut ttc = 1.0;
    'steps: for t in 0..=horizon {
        let speed = proposal.speeds_mps[t];
        if speed < TTC_STOPPED_SPEED_MPS {
            continue;
        }
        let ego = body_at(t);
        let dir = proposal.directions[t];
        for ahead in TTC_PROJECTION_STEPS {
            let projected = OrientedBox {
                centre_m: add(ego.centre_m, scale(dir, speed * ahead as f32 * dt_s)),
                ..ego
            };
            for (j, passed) in ttc_passed.iter_mut().enumerate() {
                if *passed {
                    continue;
                }
                let Some(b) = track_body(j, t + ahead) else {
                    continue;
                };
                if !projected.overlaps(&b) {
                    continue;
                }
                if is_ahead(&ego, b.centre_m)
                    || (!is_behind(&ego, b.centre_m) && proposal.off_lane(t, ego_half_m))
                {
                    ttc = 0.0;
                    break 'steps;
                }
                *passed = true;
            }
        }
    }
    HypothesisTerms {
        collision,
        ttc,
        collision_step,
    }
}

/// The terms of a proposal that do not depend on the others: the map's multipliers (their
/// product), progress along the route (m) and comfort (0 or 1). A proposal whose multiplier is
/// 0 scores 0 whatever the rest, so its comfort is not judged.
fn fixed_terms(p: &Scored, dt_s: f32, window: usize) -> (f64, f64, f64) {
    let horizon = SCORE_HORIZON_STEPS;
    if p.roads.iter().any(|a| a.off_road) {
        return (0.0, 0.0, 0.0);
    }
    let areas = &p.roads[..=horizon];
    let oncoming: Vec<f64> = (0..=horizon)
        .map(|t| {
            if t > 0 && areas[t].oncoming {
                f64::from(dist(p.poses[t - 1].xy_m, p.poses[t].xy_m))
            } else {
                0.0
            }
        })
        .collect();
    let multiplier = driving_direction(&oncoming, window);
    let progress = f64::from(p.poses[horizon].route_s_m - p.poses[0].route_s_m).max(0.0);
    if multiplier == 0.0 {
        return (0.0, progress, 0.0);
    }
    let speeds: Vec<f64> = p.speeds_mps[..=horizon]
        .iter()
        .map(|&v| f64::from(v))
        .collect();
    let headings: Vec<f64> = p.poses[..=horizon]
        .iter()
        .map(|q| f64::from(q.heading_rad))
        .collect();
    let comfort = if is_comfortable(&speeds, &headings, f64::from(dt_s)) {
        1.0
    } else {
        0.0
    };
    (multiplier, progress, comfort)
}

/// What the surrogate of the score ([`predictor::pdm_score`]) knows of `p` (steps of `dt_s`):
/// the ego's poses and speeds at the scored steps and [`fixed_terms`] (a proposal whose
/// multiplier is 0 scores 0 in the surrogate too, whatever its progress and comfort).
pub fn geometry_of(p: &Scored, dt_s: f32) -> predictor::ProposalGeometry {
    let h = SCORE_HORIZON_STEPS;
    let window = (DIRECTION_WINDOW_S / f64::from(dt_s)).round() as usize;
    let (multiplier, progress_m, comfort) = fixed_terms(p, dt_s, window);
    predictor::ProposalGeometry {
        xy_m: p.poses[..=h].iter().map(|q| q.xy_m).collect(),
        heading_rad: p.poses[..=h].iter().map(|q| q.heading_rad).collect(),
        speed_mps: p.speeds_mps[..=h].to_vec(),
        multiplier,
        progress_m,
        comfort,
    }
}

/// Each hypothesis's weight and terms for one proposal (none: nothing else on the road).
fn terms_under(
    p: &Scored,
    hypotheses: &[Hypothesis],
    ego_half_m: [f32; 2],
    dt_s: f32,
) -> Vec<(f64, HypothesisTerms)> {
    if hypotheses.is_empty() {
        let free = HypothesisTerms {
            collision: 1.0,
            ttc: 1.0,
            collision_step: None,
        };
        return vec![(1.0, free)];
    }
    hypotheses
        .iter()
        .map(|h| (h.weight, hypothesis_terms(p, &h.tracks, ego_half_m, dt_s)))
        .collect()
}

/// The expected scores of `proposals`, each under its hypotheses (`hypotheses[p]`, weights
/// summing to 1; none: nothing else on the road), for an ego of half extents `ego_half_m` at
/// steps of `dt_s`, and the best; `brake_steps`: the steps within which a collision counts as
/// soon. The others are looked at only for proposals whose map multipliers leave a score (and
/// for the best, when nothing scores).
pub fn score_proposals(
    proposals: &[Scored],
    hypotheses: &[Vec<Hypothesis>],
    ego_half_m: [f32; 2],
    dt_s: f32,
    brake_steps: usize,
) -> Choice {
    let window = (DIRECTION_WINDOW_S / f64::from(dt_s)).round() as usize;
    let fixed: Vec<(f64, f64, f64)> = proposals
        .iter()
        .map(|p| fixed_terms(p, dt_s, window))
        .collect();
    // A proposal with a zero multiplier has a zero expected multiplier and score: its
    // hypotheses' terms are left for later.
    let terms: Vec<Option<Vec<(f64, HypothesisTerms)>>> = proposals
        .iter()
        .zip(hypotheses)
        .zip(&fixed)
        .map(|((p, hs), f)| (f.0 != 0.0).then(|| terms_under(p, hs, ego_half_m, dt_s)))
        .collect();
    let expected_multiplier: Vec<f64> = fixed
        .iter()
        .zip(&terms)
        .map(|(f, hs)| {
            hs.as_ref().map_or(0.0, |hs| {
                f.0 * hs.iter().map(|(w, h)| w * h.collision).sum::<f64>()
            })
        })
        .collect();
    let raw: Vec<f64> = fixed
        .iter()
        .zip(&expected_multiplier)
        .map(|(f, m)| f.1 * m)
        .collect();
    let best_progress = raw.iter().copied().fold(0.0, f64::max);
    let weights = PROGRESS_WEIGHT + TTC_WEIGHT + COMFORT_WEIGHT;
    let scores: Vec<f64> = fixed
        .iter()
        .zip(&terms)
        .enumerate()
        .map(|(p, (f, hs))| {
            let Some(hs) = hs else { return 0.0 };
            let progress = if best_progress > PROGRESS_DISTANCE_THRESHOLD_M {
                raw[p] / best_progress
            } else if expected_multiplier[p] > 0.0 {
                1.0
            } else {
                0.0
            };
            hs.iter()
                .map(|(w, h)| {
                    w * f.0
                        * h.collision
                        * (PROGRESS_WEIGHT * progress + TTC_WEIGHT * h.ttc + COMFORT_WEIGHT * f.2)
                        / weights
                })
                .sum()
        })
        .collect();
    let mut best = 0;
    for (i, &s) in scores.iter().enumerate() {
        if s > scores[best] {
            best = i;
        }
    }
    let soon = |hs: &[(f64, HypothesisTerms)]| {
        hs.iter()
            .filter(|(_, h)| h.collision_step.is_some_and(|s| s <= brake_steps))
            .map(|(w, _)| w)
            .sum()
    };
    let collision_soon = match &terms[best] {
        Some(hs) => soon(hs),
        None => soon(&terms_under(
            &proposals[best],
            &hypotheses[best],
            ego_half_m,
            dt_s,
        )),
    };
    Choice {
        scores,
        best,
        collision_soon,
    }
}
