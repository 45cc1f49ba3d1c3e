//! The PDM planner, after PDM-Closed (Dauner et al., "Parting with Misconceptions about
//! Learning-based Vehicle Motion Planning", CoRL 2023; autonomousvision/tuplan_garage @ b51d5d0):
//! IDM proposals along the ego's route, scored against the forecasts by nuPlan's closed-loop
//! score ([`score`]), the best driven unless an emergency brake overrides it.
//!
//! # Proposals
//!
//! IDM along the route ([`IdmParams::pdm`]: PDM-Closed's s0, T, a, b, exponent and clip)
//! towards target speeds of 20, 40, 60, 80 and 100 % of the route's speed (PDM's
//! `speed_limit_fraction`; the route's speed is the top of the ego's smoothed logged speed,
//! where PDM takes the lane's speed limit, which the case maps do not carry), and a stop: the
//! limit of IDM's target speed going to 0, braking at PDM's `decel_max` (3 m/s^2) to rest. Each
//! is unrolled over the horizon (the case's future steps, what the predictors forecast) at the
//! case's step with the ballistic update. Where the map's lanes cover the ego, each speed is
//! proposed on the route and 1 m to either side of it too (PDM's `lateral_offsets: [-1.0,
//! 1.0]`): the offset changes along the route with a minimum-jerk (quintic) profile over
//! [`LATERAL_SHIFT_S`] of travel at the current speed (at least 1 m/s), from the ego's present
//! offset and slope, so a replan mid-shift goes on smoothly; PDM tracks its offset paths with
//! an LQR controller and a kinematic bicycle, which this planner does not model. The order is
//! PDM's (paths, then speeds, slowest first) with the stop first: the argmax takes the first of
//! equal scores, so when nothing scores, the ego stops.
//!
//! # Emergency brake
//!
//! PDM-Closed's (`pdm_emergency_brake.py`): when the chosen proposal collides at fault within
//! [`BRAKE_TIME_TO_COLLISION_S`] (here: in hypotheses of at least half the weight) and the ego
//! is no faster than [`BRAKE_MAX_SPEED_MPS`], it brakes at [`BRAKE_DECEL_MPS2`] to rest
//! instead.

pub mod score;

use planner::Plan;
use reactors::idm::{IdmParams, integrate};
use scenarios::case::PlanKind;

use self::score::{Hypothesis, SCORE_HORIZON_STEPS, Scored, score_proposals};
use super::forecasts::{Asked, Track, forecasts};
use super::{Candidate, Decision};
use crate::Result;
use crate::engine::rollout::forecaster::Forecaster;
use crate::engine::rollout::history::Replan;
use crate::engine::rollout::pose::EgoPose;
use crate::engine::rollout::state::{RoutePoint, SimState, World};

/// Target speeds, fractions of the route's speed: the stop, then PDM's
/// `speed_limit_fraction: [0.2, 0.4, 0.6, 0.8, 1.0]`.
pub const SPEED_FRACTIONS: [f32; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
/// Lateral offsets from the route, to its left, m: the route, then PDM's `lateral_offsets`.
pub const LATERAL_OFFSETS_M: [f32; 3] = [0.0, -1.0, 1.0];
/// The names of the proposals, offsets by speeds.
pub const LABELS: [[&str; 6]; 3] = [
    ["stop", "v20", "v40", "v60", "v80", "v100"],
    [
        "stop_right",
        "v20_right",
        "v40_right",
        "v60_right",
        "v80_right",
        "v100_right",
    ],
    [
        "stop_left",
        "v20_left",
        "v40_left",
        "v60_left",
        "v80_left",
        "v100_left",
    ],
];
/// The name of the emergency brake.
pub const BRAKE_LABEL: &str = "brake";
/// The fastest proposal on the route, the always-aggressive policy's.
pub const FASTEST_LABEL: &str = "v100";
/// Travel time over which an offset shifts, s (a minimum-jerk shift of 1 m over 2 s peaks at
/// 5.77 d / T^2 = 1.44 m/s^2 of lateral acceleration, under nuPlan's 4.89 m/s^2 comfort bound).
pub const LATERAL_SHIFT_S: f32 = 2.0;
/// The emergency brake acts on collisions this soon, s (`time_to_infraction_threshold: 2.0`).
pub const BRAKE_TIME_TO_COLLISION_S: f32 = 2.0;
/// ... when the ego is no faster than this, m/s (`max_ego_speed: 5.0`).
pub const BRAKE_MAX_SPEED_MPS: f32 = 5.0;
/// ... braking this hard, m/s^2 (`min_long_accel: -4.05`, nuPlan's comfort bound).
pub const BRAKE_DECEL_MPS2: f32 = 4.05;

/// Every label the planner can drive, in its order, the brake last.
pub fn all_labels() -> Vec<&'static str> {
    LABELS
        .iter()
        .flatten()
        .copied()
        .chain([BRAKE_LABEL])
        .collect()
}

/// A minimum-jerk (quintic) offset from `d0` (slope `d1` per metre) to `target` over `length`
/// metres, at `x` metres: value and slope.
fn shift_at(d0: f32, d1: f32, target: f32, length: f32, x: f32) -> (f32, f32) {
    if x >= length {
        return (target, 0.0);
    }
    // d(u) = d0 + d1 L u + c3 u^3 + c4 u^4 + c5 u^5 with d(1) = target, d'(1) = d''(1) = 0.
    let (h, v) = (target - d0 - d1 * length, -d1 * length);
    let (c3, c4, c5) = (10.0 * h - 4.0 * v, -15.0 * h + 7.0 * v, 6.0 * h - 3.0 * v);
    let u = (x / length).max(0.0);
    let value = d0 + d1 * length * u + c3 * u.powi(3) + c4 * u.powi(4) + c5 * u.powi(5);
    let du = d1 * length + 3.0 * c3 * u * u + 4.0 * c4 * u.powi(3) + 5.0 * c5 * u.powi(4);
    (value, du / length)
}

/// The route points of the proposals at `fraction` of the route's speed, one per step: IDM
/// (or the stop, `fraction` 0) along the route from the ego's state. Every lateral offset at
/// that speed shares them ([`offset_poses`]).
fn route_points(world: &World, state: &SimState, fraction: f32) -> Vec<RoutePoint> {
    let p = IdmParams::pdm();
    let dt = world.case.step_s;
    let (mut s, mut v) = (state.ego.route_s_m, state.ego.speed_mps(dt));
    let target = fraction * world.route_speed_mps;
    let mut segment = usize::MAX;
    (0..world.steps)
        .map(|_| {
            let a = if fraction == 0.0 {
                p.accel_clip_mps2[0]
            } else {
                p.accel_mps2(v, target, None)
            };
            integrate(&mut s, &mut v, a, dt);
            world.route_point_from(s, &mut segment)
        })
        .collect()
}

/// One proposal's poses along `points` ([`route_points`]), shifting from the ego's offset
/// towards `offset_m` off the route over [`LATERAL_SHIFT_S`] of travel at its speed now.
fn offset_poses(
    world: &World,
    state: &SimState,
    points: &[RoutePoint],
    offset_m: f32,
) -> Vec<EgoPose> {
    let ego = &state.ego;
    let length = LATERAL_SHIFT_S * ego.speed_mps(world.case.step_s).max(1.0);
    let s0 = ego.route_s_m;
    points
        .iter()
        .map(|q| {
            let (d, slope) = shift_at(
                ego.lateral_m,
                ego.lateral_slope,
                offset_m,
                length,
                q.s_m - s0,
            );
            q.offset(d, slope)
        })
        .collect()
}

/// The emergency brake from the ego's state: [`BRAKE_DECEL_MPS2`] to rest along the route,
/// keeping its offset.
pub fn brake(world: &World, state: &SimState) -> Vec<EgoPose> {
    let dt = world.case.step_s;
    let ego = &state.ego;
    let (mut s, mut v) = (ego.route_s_m, ego.speed_mps(dt));
    let mut segment = usize::MAX;
    (0..world.steps)
        .map(|_| {
            integrate(&mut s, &mut v, -BRAKE_DECEL_MPS2, dt);
            world.route_pose_from(s, ego.lateral_m, 0.0, &mut segment)
        })
        .collect()
}

/// The proposals at `state` (see the module docs), case frame.
pub fn proposals(world: &World, state: &SimState) -> Vec<Candidate> {
    let case = world.case;
    let radius = 0.5 * case.ego.length_m.hypot(case.ego.width_m);
    let offsets = match &world.lanes {
        Some(l) if l.covers(state.ego.xy_m, radius) => LATERAL_OFFSETS_M.len(),
        _ => 1,
    };
    let points = SPEED_FRACTIONS.map(|fraction| route_points(world, state, fraction));
    let mut out = Vec::with_capacity(offsets * SPEED_FRACTIONS.len());
    for (o, &offset_m) in LATERAL_OFFSETS_M.iter().enumerate().take(offsets) {
        for (f, points) in points.iter().enumerate() {
            let poses = offset_poses(world, state, points, offset_m);
            out.push(Candidate {
                label: LABELS[o][f],
                plan: Plan {
                    // A proposal is none of the paper's classes; only the heuristic reactor,
                    // which no closed loop runs, reads the kind.
                    kind: PlanKind::Normal,
                    start_xy_m: state.ego.xy_m,
                    xy_m: poses.iter().map(|q| q.xy_m).collect(),
                },
                poses,
            });
        }
    }
    out
}

/// What the score's surrogate knows of each of `candidates` at `state` (the ego now first, then
/// the candidate's poses; [`score::geometry_of`]): the training examples' view of the scorer.
pub fn geometries(
    world: &World,
    state: &SimState,
    candidates: &[Candidate],
) -> Vec<predictor::ProposalGeometry> {
    let dt = world.case.step_s;
    let half = [0.5 * world.case.ego.length_m, 0.5 * world.case.ego.width_m];
    let speed_now = state.ego.speed_mps(dt);
    let now = state.ego.pose();
    candidates
        .iter()
        .map(|c| {
            let poses: Vec<EgoPose> = std::iter::once(now)
                .chain(c.poses.iter().copied())
                .collect();
            let scored = Scored::new(&poses, speed_now, world.lanes.as_ref(), half, dt);
            score::geometry_of(&scored, dt)
        })
        .collect()
}

/// Proposals, forecasts, scores and the decision at `state` (see the module docs); the blind
/// baseline scores its proposals with nothing else on the road, the always-aggressive policy
/// drives the fastest one.
pub fn decide(world: &World, forecaster: &Forecaster, state: &SimState) -> Result<Decision> {
    let case = world.case;
    let dt = case.step_s;
    let asked = Asked::new(world, state, proposals(world, state));
    let futures = forecasts(world, forecaster, state, &asked, true)?;
    let Asked {
        candidates,
        shift_m,
        ..
    } = asked;
    let object_forecasts = futures
        .as_ref()
        .map(|f| f.object_in_case(case, shift_m))
        .transpose()?;
    // Each candidate's poses with the ego now first.
    let now = state.ego.pose();
    let with_now: Vec<Vec<EgoPose>> = candidates
        .iter()
        .map(|c| {
            std::iter::once(now)
                .chain(c.poses.iter().copied())
                .collect()
        })
        .collect();
    let brake_steps = (BRAKE_TIME_TO_COLLISION_S / dt).round() as usize;
    let (utilities, chosen, soon) = if let Forecaster::Aggressive = forecaster {
        let fastest = candidates
            .iter()
            .position(|c| c.label == FASTEST_LABEL)
            .expect("the route's fastest proposal is always made");
        (vec![0.0; candidates.len()], fastest, 0.0)
    } else {
        let half = [0.5 * case.ego.length_m, 0.5 * case.ego.width_m];
        let speed_now = state.ego.speed_mps(dt);
        let proposals: Vec<Scored> = with_now
            .iter()
            .map(|p| Scored::new(p, speed_now, world.lanes.as_ref(), half, dt))
            .collect();
        let object_now = state.object_pose();
        let reach = SCORE_HORIZON_STEPS + score::TTC_PROJECTION_STEPS[3];
        // The object's samples as tracks, per candidate: the oracle's exact track, a
        // predictor's samples headed along their motion. A forecast equal to the one before
        // it (a predictor that does not read the plan answers the same for each) shares its
        // tracks.
        let exact = futures.as_ref().and_then(|f| f.exact_object.as_ref());
        let mut sample_tracks: Vec<Vec<(f64, Track)>> = Vec::new();
        let mut tracks_of: Vec<usize> = Vec::with_capacity(candidates.len());
        if let (None, Some(fs)) = (exact, &object_forecasts) {
            for (i, f) in fs.iter().enumerate() {
                if i == 0 || fs[i - 1] != *f {
                    sample_tracks.push(
                        f.iter()
                            .map(|(w, sample)| {
                                let xy: Vec<[f32; 2]> = std::iter::once(object_now.xy_m)
                                    .chain(sample.iter().take(reach).copied())
                                    .collect();
                                (
                                    f64::from(w),
                                    Track::along(&case.object, &xy, object_now.heading_rad),
                                )
                            })
                            .collect(),
                    );
                }
                tracks_of.push(sample_tracks.len() - 1);
            }
        }
        let hypotheses: Vec<Vec<Hypothesis>> = (0..candidates.len())
            .map(|i| {
                let others = futures.as_ref().map_or(&[][..], |f| f.others.under(i));
                fn with_others<'t>(
                    weight: f64,
                    t: &'t Track,
                    others: &'t [Track],
                ) -> Hypothesis<'t> {
                    Hypothesis {
                        weight,
                        tracks: std::iter::once(t).chain(others.iter()).collect(),
                    }
                }
                match (exact, tracks_of.get(i)) {
                    (Some(tracks), _) => vec![with_others(1.0, &tracks[i], others)],
                    (None, Some(&k)) => sample_tracks[k]
                        .iter()
                        .map(|(w, t)| with_others(*w, t, others))
                        .collect(),
                    (None, None) => Vec::new(),
                }
            })
            .collect();
        let choice = score_proposals(&proposals, &hypotheses, half, dt, brake_steps);
        (choice.scores, choice.best, choice.collision_soon)
    };
    let braking = soon >= 0.5 && state.ego.speed_mps(dt) <= BRAKE_MAX_SPEED_MPS;
    let trajectory = if braking {
        brake(world, state)
    } else {
        candidates[chosen].poses.clone()
    };
    Ok(Decision {
        replan: Replan {
            step: state.step,
            labels: candidates.iter().map(|c| c.label).collect(),
            executed: if braking {
                BRAKE_LABEL
            } else {
                candidates[chosen].label
            },
            plans: candidates.into_iter().map(|c| c.plan).collect(),
            forecasts: object_forecasts,
            utilities,
            chosen,
            emergency_brake: braking,
        },
        trajectory,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lateral_shift_is_a_quintic_by_hand() {
        // From 0 with no slope to 1 m over 20 m: half way, 10 h - 15 h + 6 h at u = 0.5 gives
        // 10/8 - 15/16 + 6/32 = 0.5 m, its slope 30 u^2 (1 - u)^2 / L = 30/16/20 = 0.09375.
        let (d, slope) = shift_at(0.0, 0.0, 1.0, 20.0, 10.0);
        assert!(
            (d - 0.5).abs() < 1e-6 && (slope - 0.093_75).abs() < 1e-6,
            "{d} {slope}"
        );
        assert_eq!(shift_at(0.0, 0.0, 1.0, 20.0, 25.0), (1.0, 0.0));
        // The start keeps the present offset and slope: at x = 0, 0.3 m with slope 0.01.
        let (d, slope) = shift_at(0.3, 0.01, -1.0, 20.0, 0.0);
        assert!((d - 0.3).abs() < 1e-6 && (slope - 0.01).abs() < 1e-6);
        // And it arrives: just short of the end, next to the target with a flat slope.
        let (d, slope) = shift_at(0.3, 0.01, -1.0, 20.0, 19.999);
        assert!((d + 1.0).abs() < 1e-3 && slope.abs() < 1e-3, "{d} {slope}");
        assert_eq!(all_labels().len(), 19);
    }
}
