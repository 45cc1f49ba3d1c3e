//! The ego's three plan candidates: its logged future path, driven at 0.8x, 1.0x and 1.2x the
//! logged progress (paper, Sec. V-A "Task details"; DESIGN "The evaluation loop", step 2).
//!
//! Each plan re-times the ego along its own logged path from its current position (the three
//! at once, [`scenarios::path::retimed_progress_each`]): the logged progress per step is scaled
//! by [`PlanKind::scale`], the speed starts at the ego's current speed, stays >= 0 and at or below
//! [`scenarios::path::MAX_SPEED_MPS`] (the paper limits speed too; that constant's doc says
//! where the figure comes from), and changes by at most [`scenarios::path::MAX_ACCEL_MPS2`] /
//! [`scenarios::path::MAX_DECEL_MPS2`] per second; past the end of the logged path the plan goes
//! on along its last heading.

use scenarios::case::{Case, PlanKind};
use scenarios::geometry::dist;
use scenarios::path::{MotionLimits, Polyline, progress_m, retimed_progress_each};
use serde::Serialize;

use crate::error::{Error, Result};

/// Plans whose conservative and aggressive ends are closer than this belong to a parked ego,
/// m (DESIGN step 2: such cases are skipped as `SkipReason::ParkedEgo`).
pub const PARKED_END_SPREAD_M: f32 = 1.0;

/// One ego plan candidate, in the case frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// Which plan (its class index is `kind as usize`).
    pub kind: PlanKind,
    /// The ego's position at the current step, where the plan starts, m.
    pub start_xy_m: [f32; 2],
    /// The ego's planned positions at the future steps `current + 1 ..= end` (T_f points), m.
    pub xy_m: Vec<[f32; 2]>,
}

impl Plan {
    /// The planned position at the last future step, m (the start for a plan without steps).
    pub fn end_xy_m(&self) -> [f32; 2] {
        self.xy_m.last().copied().unwrap_or(self.start_xy_m)
    }
}

/// The three plans of `case`, in class order ([`PlanKind::ALL`]), each with
/// `case.future_steps()` points. Errors when the case has no future, the ego is invalid at a
/// step from the current one on, or a position, the step period or the current speed is not
/// finite.
pub fn plan_candidates(case: &Case) -> Result<[Plan; 3]> {
    let ego = &case.ego;
    let steps = ego.xy_m.len();
    if case.current + 1 >= steps {
        return Err(Error::NoFuture {
            case: case.id.clone(),
            current: case.current,
            steps,
        });
    }
    if let Some(step) = (case.current..steps).find(|&i| !ego.valid.get(i).copied().unwrap_or(false))
    {
        return Err(Error::InvalidEgoStep {
            case: case.id.clone(),
            step,
        });
    }
    if !(case.step_s.is_finite() && case.step_s > 0.0) {
        return Err(bad_case(case, format!("step period {} s", case.step_s)));
    }
    let logged = ego.from_current_m(case.current);
    if let Some(i) = logged
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(bad_case(
            case,
            format!("ego position at step {} is not finite", case.current + i),
        ));
    }
    let speed0_mps = ego.current_speed_mps(case.current, case.step_s);
    if !speed0_mps.is_finite() {
        return Err(bad_case(
            case,
            format!("ego current speed {speed0_mps} m/s"),
        ));
    }
    let path = Polyline::new(logged.iter().copied())
        .ok_or_else(|| bad_case(case, "empty ego path".to_owned()))?;
    let progress = progress_m(logged);
    let retimed = retimed_progress_each(
        &progress,
        PlanKind::ALL.map(PlanKind::scale),
        case.step_s,
        speed0_mps,
        MotionLimits::default(),
    );
    // Progress 0 (each re-timed trajectory's first) is the current position: kept apart from
    // the future points.
    let start_xy_m = path.point_at(0.0);
    Ok(std::array::from_fn(|k| Plan {
        kind: PlanKind::ALL[k],
        start_xy_m,
        xy_m: path.points_along(&retimed[k][1..]),
    }))
}

fn bad_case(case: &Case, what: String) -> Error {
    Error::BadCase {
        case: case.id.clone(),
        what,
    }
}

/// Whether the conservative and aggressive plans end less than [`PARKED_END_SPREAD_M`] apart
/// (a parked ego, DESIGN step 2). The plans are looked up by kind, whatever their order.
pub fn is_parked(plans: &[Plan; 3]) -> bool {
    let end = |kind: PlanKind| {
        plans
            .iter()
            .find(|p| p.kind == kind)
            .map(Plan::end_xy_m)
            .unwrap_or([0.0; 2])
    };
    let (a, b) = (end(PlanKind::Conservative), end(PlanKind::Aggressive));
    dist(a, b) < PARKED_END_SPREAD_M
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use scenarios::case::{CaseAgent, ObjectRelation};
    use scenarios::model::ObjectType;
    use scenarios::path::{MAX_ACCEL_MPS2, MAX_DECEL_MPS2, MAX_SPEED_MPS};

    /// An agent at `xy_m(step)` for WOMD's 91 steps, all valid.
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

    /// A WOMD-shaped case (current step 10, 0.1 s steps) with the given ego and object.
    pub(crate) fn case_with(
        ego: impl Fn(usize) -> [f32; 2],
        object: impl Fn(usize) -> [f32; 2],
    ) -> Case {
        Case {
            id: "test".to_owned(),
            step_s: 0.1,
            current: 10,
            ego: agent(ego),
            object: agent(object),
            others: Vec::new(),
            relation: ObjectRelation::None,
            origin_m: [0.0; 2],
            map: None,
        }
    }

    /// Speeds between consecutive points, the start included, m/s.
    fn speeds_mps(plan: &Plan, step_s: f32) -> Vec<f32> {
        let mut prev = plan.start_xy_m;
        plan.xy_m
            .iter()
            .map(|&p| {
                let v = dist(prev, p) / step_s;
                prev = p;
                v
            })
            .collect()
    }

    #[test]
    fn normal_plan_reproduces_a_constant_speed_log() {
        // 10 m/s along +x: 1 m a step, at x = 0 at the current step 10.
        let case = case_with(|i| [i as f32 - 10.0, 2.0], |_| [0.0, 0.0]);
        let plans = plan_candidates(&case).unwrap();
        assert_eq!(plans.each_ref().map(|p| p.kind), PlanKind::ALL);
        let normal = &plans[1];
        assert_eq!(normal.start_xy_m, [0.0, 2.0]);
        assert_eq!(normal.xy_m.len(), case.future_steps());
        assert_eq!(normal.xy_m.len(), 80);
        for (t, p) in normal.xy_m.iter().enumerate() {
            let logged = case.ego.xy_m[case.current + 1 + t];
            assert!(dist(*p, logged) < 1e-3, "step {t}: {p:?} vs {logged:?}");
        }
        assert!(!is_parked(&plans));
    }

    #[test]
    fn aggressive_goes_further_within_the_acceleration_limits() {
        let case = case_with(|i| [i as f32 - 10.0, 0.0], |_| [0.0, 0.0]);
        let [conservative, normal, aggressive] = plan_candidates(&case).unwrap();
        // Ends: 1.2x ends past 1.0x, which ends past 0.8x (all along +x).
        let ends = [&conservative, &normal, &aggressive].map(|p| p.end_xy_m()[0]);
        assert!(ends[0] < ends[1] && ends[1] < ends[2], "{ends:?}");
        for plan in [&conservative, &aggressive] {
            let v = speeds_mps(plan, 0.1);
            let mut prev = 10.0; // The ego's current speed, m/s.
            for (t, &vt) in v.iter().enumerate() {
                let a_mps2 = (vt - prev) / 0.1;
                assert!(
                    (-MAX_DECEL_MPS2 - 1e-2..=MAX_ACCEL_MPS2 + 1e-2).contains(&a_mps2),
                    "{:?} step {t}: {a_mps2} m/s^2",
                    plan.kind
                );
                assert!(vt >= 0.0);
                prev = vt;
            }
        }
        // 1.2x from 10 m/s: +2.87 m/s^2 caps the first step at 10.287 m/s (path.rs's test),
        // then it reaches 12 m/s; 0.8x: -4.05 m/s^2 gives 9.595 m/s, then 8 m/s.
        let va = speeds_mps(&aggressive, 0.1);
        let vc = speeds_mps(&conservative, 0.1);
        assert!((va[0] - 10.287).abs() < 1e-2 && (va[79] - 12.0).abs() < 1e-2);
        assert!((vc[0] - 9.595).abs() < 1e-2 && (vc[79] - 8.0).abs() < 1e-2);
        // 1.2x runs past the logged end (x = 80) along the last heading (+x, y = 0).
        assert!(aggressive.end_xy_m()[0] > 80.0 + 1.0);
        assert!(aggressive.end_xy_m()[1].abs() < 1e-4);
    }

    #[test]
    fn no_plan_goes_faster_than_the_speed_limit() {
        // 14 m/s along +x (1.4 m a step): the aggressive plan wants 16.8 m/s and is held at
        // 15 m/s; the normal plan (14 m/s) and the conservative one (11.2 m/s) are not touched.
        let case = case_with(|i| [1.4 * (i as f32 - 10.0), 0.0], |_| [0.0, 0.0]);
        let [conservative, normal, aggressive] = plan_candidates(&case).unwrap();
        let va = speeds_mps(&aggressive, 0.1);
        assert!(va.iter().all(|&v| v <= MAX_SPEED_MPS + 1e-3), "{va:?}");
        assert!((va[79] - MAX_SPEED_MPS).abs() < 1e-2);
        assert!((speeds_mps(&normal, 0.1)[79] - 14.0).abs() < 1e-2);
        assert!((speeds_mps(&conservative, 0.1)[79] - 11.2).abs() < 1e-2);
    }

    #[test]
    fn plans_follow_a_curved_path() {
        // A quarter circle of radius 50 m at 0.01 rad a step (0.5 m a step, 5 m/s).
        let case = case_with(
            |i| {
                let a = (i as f32 - 10.0) * 0.01;
                [50.0 * a.sin(), 50.0 * (1.0 - a.cos())]
            },
            |_| [0.0, 0.0],
        );
        let plans = plan_candidates(&case).unwrap();
        let path = Polyline::new(case.ego.from_current_m(10).iter().copied()).unwrap();
        for plan in &plans {
            for &p in &plan.xy_m[..60] {
                // Within the logged path: on it (chords of a 50 m circle, 0.5 m long).
                assert!(path.project(p).1 < 1e-3, "{:?} {p:?}", plan.kind);
            }
        }
    }

    #[test]
    fn a_parked_ego_is_detected() {
        let case = case_with(|_| [3.0, 4.0], |i| [i as f32, 0.0]);
        let plans = plan_candidates(&case).unwrap();
        assert!(
            plans
                .iter()
                .all(|p| p.xy_m.iter().all(|&q| q == [3.0, 4.0]))
        );
        assert!(is_parked(&plans));
        // Creeping at 0.1 m/s: 0.8x and 1.2x end 0.4 x 8 m x 0.1 = 0.32 m apart, parked too.
        let creeping = case_with(|i| [i as f32 * 0.01, 0.0], |_| [0.0, 0.0]);
        assert!(is_parked(&plan_candidates(&creeping).unwrap()));
    }

    #[test]
    fn bad_cases_are_errors() {
        let mut case = case_with(|i| [i as f32, 0.0], |_| [0.0, 0.0]);
        case.ego.valid[50] = false;
        assert!(matches!(
            plan_candidates(&case),
            Err(Error::InvalidEgoStep { step: 50, .. })
        ));
        let mut case = case_with(|i| [i as f32, 0.0], |_| [0.0, 0.0]);
        case.current = 90;
        assert!(matches!(
            plan_candidates(&case),
            Err(Error::NoFuture { current: 90, .. })
        ));
        let mut case = case_with(|i| [i as f32, 0.0], |_| [0.0, 0.0]);
        case.ego.xy_m[40][1] = f32::NAN;
        assert!(matches!(plan_candidates(&case), Err(Error::BadCase { .. })));
        let mut case = case_with(|i| [i as f32, 0.0], |_| [0.0, 0.0]);
        case.step_s = 0.0;
        assert!(matches!(plan_candidates(&case), Err(Error::BadCase { .. })));
    }
}
