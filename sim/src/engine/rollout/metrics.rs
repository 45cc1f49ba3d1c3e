//! Scores of a rollout, computed afterwards from its history: collision (oriented-box overlap,
//! parry2d) and with whom, the closest box-to-box approach, the smallest time to collision, the
//! ego's and the object's progress, hard-braking events, the ego's jerk, and the predictor's
//! error against what happened ("dynamic" ADE/FDE).
//!
//! Everything is measured over the simulated steps (1 to the end; the start is the log's).
//! Speeds are step displacements over the step period, accelerations and jerks their finite
//! differences (longitudinal, m/s^2 and m/s^3), starting from the log's speed at the start.

use planner::{Accuracy, AccuracyMean, Forecast, accuracy};
use scenarios::geometry::OrientedBox;
use serde::{Deserialize, Serialize};

use super::history::{EGO, OBJECT, RolloutHistory};
use super::policy::labels;
use super::score::{RolloutScore, rollout_score};
use super::settings::PlannerKind;
use super::state::World;

/// Deceleration beyond which a step counts as hard braking, m/s^2: 3 m/s^2, about 0.3 g, the
/// usual harsh-braking threshold of driving-behaviour studies (below the plans' comfort bound
/// of 4.05 m/s^2, so an ego braking as hard as its plans allow counts).
pub const HARD_BRAKE_MPS2: f64 = 3.0;
/// Longest time to collision looked for, s.
pub const TTC_HORIZON_S: f32 = 10.0;

/// Speeds over each step of `xy_m` (one per step after the first), preceded by `speed0_mps`,
/// m/s.
pub fn speeds_mps(xy_m: &[[f32; 2]], speed0_mps: f64, dt_s: f64) -> Vec<f64> {
    std::iter::once(speed0_mps)
        .chain(
            xy_m.windows(2)
                .map(|w| planner::distance_m(w[0], w[1]) / dt_s),
        )
        .collect()
}

/// Finite differences of `x` over `dt_s` (one fewer value).
pub fn rates(x: &[f64], dt_s: f64) -> Vec<f64> {
    x.windows(2).map(|w| (w[1] - w[0]) / dt_s).collect()
}

/// Hard-braking events: runs of consecutive accelerations below `-threshold_mps2`.
pub fn hard_brake_events(accel_mps2: &[f64], threshold_mps2: f64) -> usize {
    let hard: Vec<bool> = accel_mps2.iter().map(|&a| a < -threshold_mps2).collect();
    hard.iter()
        .enumerate()
        .filter(|&(i, &h)| h && (i == 0 || !hard[i - 1]))
        .count()
}

/// Root mean square and largest magnitude of `x` (0 and 0 when empty).
pub fn rms_and_max_abs(x: &[f64]) -> (f64, f64) {
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    (rms, x.iter().fold(0.0, |m, v| m.max(v.abs())))
}

/// The first collision of the ego.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    /// Step of the first overlap.
    pub step: usize,
    /// Its time on the `sim_time` timeline, s.
    pub time_s: f64,
    /// With whom: `object` or `track ID`.
    pub with: String,
}

/// The scores of one rollout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutMetrics {
    /// The ego's first collision with the object or another agent, if any.
    pub collision: Option<Collision>,
    /// Smallest ego-object box-to-box distance, m (0 on collision).
    pub min_distance_m: f64,
    /// Smallest box-to-box distance from the ego to any other agent, m (`None` without others).
    pub min_distance_other_m: Option<f64>,
    /// Smallest ego-object time to collision at constant velocities, s (`None`: never within
    /// [`TTC_HORIZON_S`]).
    pub min_ttc_s: Option<f64>,
    /// Distance the ego drove, m.
    pub ego_progress_m: f64,
    /// Distance the ego's reference (its smoothed logged progress, the normal plan's target)
    /// covers over the same steps, m.
    pub reference_progress_m: f64,
    /// Distance the object drove, m.
    pub object_progress_m: f64,
    /// The ego's hard-braking events ([`HARD_BRAKE_MPS2`]).
    pub ego_hard_brakes: usize,
    /// The object's hard-braking events.
    pub object_hard_brakes: usize,
    /// Root mean square of the ego's jerk, m/s^3.
    pub ego_jerk_rms_mps3: f64,
    /// Largest magnitude of the ego's jerk, m/s^3.
    pub ego_jerk_max_mps3: f64,
    /// The predictor's accuracy against what happened: at each replan (but those the emergency
    /// brake overrode), the forecast under the chosen candidate against the object's simulated
    /// future (up to T_f steps or the rollout's
    /// end), averaged over replans; m (`None` for the blind baseline, which forecasts
    /// nothing).
    pub dynamic: Option<Accuracy>,
    /// What was driven after each replan: the chosen candidate's label (the paper's plan kind,
    /// a PDM proposal), or `brake`.
    #[serde(deserialize_with = "known_labels")]
    pub chosen: Vec<&'static str>,
    /// nuPlan's closed-loop score and its parts ([`RolloutScore`]).
    #[serde(flatten)]
    pub score: RolloutScore,
    /// Whether every fixed candidate of the planner, held from the start, collides at fault:
    /// no trajectory it could commit to avoids the collision (set by the run; reported apart).
    pub unavoidable: bool,
    /// Other agents that replayed their logs (all of them with `--others log`; with `--others
    /// idm` those that could not drive IDM: a gap in their log, fewer than two observed
    /// steps, a bad box, or standing still).
    pub others_on_log: usize,
}

fn positions(history: &RolloutHistory, agent: usize) -> Vec<[f32; 2]> {
    history
        .track_m(agent)
        .into_iter()
        .map(|p| p.unwrap_or([0.0; 2]))
        .collect()
}

fn boxes(history: &RolloutHistory, agent: usize) -> Vec<Option<OrientedBox<f32>>> {
    let half_m = history.agents[agent].half_extents_m();
    history
        .frames
        .iter()
        .map(|f| {
            f.poses[agent].map(|p| OrientedBox {
                centre_m: p.xy_m,
                heading_rad: p.heading_rad,
                half_m,
            })
        })
        .collect()
}

/// The first collision of the ego, in step order and, within a step, the object first.
fn first_collision(
    history: &RolloutHistory,
    ego: &[Option<OrientedBox<f32>>],
) -> Option<Collision> {
    let all: Vec<Vec<Option<OrientedBox<f32>>>> = (OBJECT..history.agents.len())
        .map(|a| boxes(history, a))
        .collect();
    for (k, e) in ego.iter().enumerate().skip(1) {
        let Some(e) = e else { continue };
        for (i, track) in all.iter().enumerate() {
            if track[k].is_some_and(|b| e.overlaps(&b)) {
                return Some(Collision {
                    step: k,
                    time_s: history.frames[k].time_s,
                    with: history.agents[OBJECT + i].label(),
                });
            }
        }
    }
    None
}

/// Smallest ego distance to the other agents (not the object), m.
fn min_distance_to_others(
    history: &RolloutHistory,
    ego: &[Option<OrientedBox<f32>>],
) -> Option<f64> {
    let mut best: Option<f32> = None;
    for other in OBJECT + 1..history.agents.len() {
        for (k, b) in boxes(history, other).iter().enumerate().skip(1) {
            let (Some(e), Some(b)) = (ego[k], b) else {
                continue;
            };
            let lower = e.centre_distance_m(b) - e.radius_m() - b.radius_m();
            if best.is_some_and(|d| lower >= d) {
                continue;
            }
            let d = e.distance_m(b);
            best = Some(best.map_or(d, |x| x.min(d)));
        }
    }
    best.map(f64::from)
}

fn velocity_mps(now: [f32; 2], before: [f32; 2], dt_s: f32) -> [f32; 2] {
    [(now[0] - before[0]) / dt_s, (now[1] - before[1]) / dt_s]
}

/// Smallest ego-object time to collision over the simulated steps, s.
fn min_ttc_s(
    ego: &[Option<OrientedBox<f32>>],
    object: &[Option<OrientedBox<f32>>],
    dt_s: f32,
) -> Option<f64> {
    let mut best: Option<f32> = None;
    for k in 1..ego.len() {
        let (Some(e), Some(o), Some(e0), Some(o0)) = (ego[k], object[k], ego[k - 1], object[k - 1])
        else {
            continue;
        };
        let ve = velocity_mps(e.centre_m, e0.centre_m, dt_s);
        let vo = velocity_mps(o.centre_m, o0.centre_m, dt_s);
        let horizon = best.unwrap_or(TTC_HORIZON_S);
        if let Some(t) = e.time_to_collision_s(ve, &o, vo, horizon) {
            best = Some(best.map_or(t, |b| b.min(t)));
        }
    }
    best.map(f64::from)
}

/// The predictor's accuracy against the object's simulated future, averaged over replans.
fn dynamic_accuracy(
    history: &RolloutHistory,
    object_m: &[[f32; 2]],
) -> planner::Result<Option<Accuracy>> {
    let mut mean = AccuracyMean::default();
    for r in &history.replans {
        let Some(forecasts) = &r.forecasts else {
            return Ok(None);
        };
        // The brake was driven, not the forecast's candidate: nothing to compare.
        if r.emergency_brake {
            continue;
        }
        let forecast = &forecasts[r.chosen];
        let truth = &object_m[r.step + 1..object_m.len().min(r.step + 1 + forecast.steps())];
        if truth.is_empty() {
            continue;
        }
        let samples = forecast
            .samples()
            .iter()
            .map(|s| s[..truth.len()].to_vec())
            .collect();
        let seen = Forecast::new(samples, forecast.weights().to_vec())?;
        mean.push(&accuracy(&seen, truth)?);
    }
    mean.mean().map(Some)
}

impl RolloutMetrics {
    /// The scores of `history`, a rollout of `world`'s case.
    pub fn of(world: &World, history: &RolloutHistory) -> planner::Result<Self> {
        let case = world.case;
        let dt_s = f64::from(case.step_s);
        let (ego_m, object_m) = (positions(history, EGO), positions(history, OBJECT));
        let (ego, object) = (boxes(history, EGO), boxes(history, OBJECT));
        let min_distance_m = ego
            .iter()
            .zip(&object)
            .skip(1)
            .filter_map(|(e, o)| Some(e.as_ref()?.distance_m(o.as_ref()?)))
            .fold(f32::INFINITY, f32::min);
        let speed0 = |a: &scenarios::case::CaseAgent| {
            f64::from(a.current_speed_mps(case.current, case.step_s))
        };
        let ego_accel = rates(&speeds_mps(&ego_m, speed0(&case.ego), dt_s), dt_s);
        let object_accel = rates(&speeds_mps(&object_m, speed0(&case.object), dt_s), dt_s);
        let (ego_jerk_rms_mps3, ego_jerk_max_mps3) = rms_and_max_abs(&rates(&ego_accel, dt_s));
        let reference_progress_m = (0..history.frames.len() - 1)
            .map(|k| f64::from(world.reference_step(k)))
            .sum();
        let score = rollout_score(world, history, speed0(&case.ego), reference_progress_m);
        Ok(Self {
            collision: first_collision(history, &ego),
            min_distance_m: f64::from(min_distance_m),
            min_distance_other_m: min_distance_to_others(history, &ego),
            min_ttc_s: min_ttc_s(&ego, &object, case.step_s),
            ego_progress_m: planner::efficiency_m(ego_m[0], &ego_m[1..]),
            reference_progress_m,
            object_progress_m: planner::efficiency_m(object_m[0], &object_m[1..]),
            ego_hard_brakes: hard_brake_events(&ego_accel, HARD_BRAKE_MPS2),
            object_hard_brakes: hard_brake_events(&object_accel, HARD_BRAKE_MPS2),
            ego_jerk_rms_mps3,
            ego_jerk_max_mps3,
            dynamic: dynamic_accuracy(history, &object_m)?,
            chosen: history.replans.iter().map(|r| r.executed).collect(),
            score,
            unavoidable: false,
            others_on_log: 0,
        })
    }
}

/// Reads [`RolloutMetrics::chosen`] back (a shard file): each label must be one of the
/// planners' own ([`labels`]), which are static.
fn known_labels<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<&'static str>, D::Error> {
    let names = Vec::<String>::deserialize(d)?;
    names
        .iter()
        .map(|n| {
            [PlannerKind::Paper, PlannerKind::Pdm]
                .into_iter()
                .flat_map(labels)
                .find(|l| l == n)
                .ok_or_else(|| serde::de::Error::custom(format!("unknown plan label {n:?}")))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_accelerations_jerk_and_hard_brakes_by_hand() {
        // Steps of 1.0, 1.0, 0.6, 0.2, 0.2 m at 0.1 s: speeds 10, 10, 6, 2, 2 m/s after a
        // start at 10 m/s; accelerations 0, 0, -40, -40, 0 m/s^2: one hard-braking event;
        // jerks 0, -400, 0, 400 m/s^3: rms sqrt(2 * 400^2 / 4) = 282.84, max 400.
        let xy = [
            [0.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [2.6, 0.0],
            [2.8, 0.0],
            [3.0, 0.0],
        ];
        let v = speeds_mps(&xy, 10.0, 0.1);
        let expected = [10.0, 10.0, 10.0, 6.0, 2.0, 2.0];
        assert!(
            v.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-4),
            "{v:?}"
        );
        let a = rates(&v, 0.1);
        assert_eq!(hard_brake_events(&a, HARD_BRAKE_MPS2), 1);
        let (rms, max) = rms_and_max_abs(&rates(&a, 0.1));
        assert!(
            (rms - 282.842).abs() < 0.1 && (max - 400.0).abs() < 0.1,
            "{rms} {max}"
        );
        // Two separate runs below -3 m/s^2 are two events; -3 itself is not hard.
        assert_eq!(hard_brake_events(&[-4.0, -5.0, 0.0, -3.5, -3.0], 3.0), 2);
        assert_eq!(hard_brake_events(&[-3.0, 1.0], 3.0), 0);
    }
}
