//! Closed-loop rollouts: the log oracle against a log-replaying object reproduces the logged
//! progress within the plans' limits, an ego blind to the object collides at a crossing (and a
//! reactive object saves it), and one seed gives identical results whatever the thread count.

use planner::{Forecast, JointForecast, Plan, Task};
use predictor::{ConstantVelocity, Predictor, PredictorError};
use reactors::ReactorKind;
use scenarios::ObjectType;
use scenarios::case::{Case, CaseAgent, ObjectRelation, PlanKind};
use sim::Error;
use sim::engine::rollout::{Forecaster, RolloutSettings, rollout_case};
use sim::engine::{CaseSet, default_case_set, run_closed_loop};

fn settings(reactor: ReactorKind) -> RolloutSettings {
    RolloutSettings::new(Task::Planning, reactor, 5, 1.0).unwrap()
}

/// A predictor that forecasts the object 1 km away whatever happens: an ego that ignores it.
struct Blind;

impl Predictor for Blind {
    fn name(&self) -> String {
        "blind".into()
    }

    fn forecast_plans(&self, case: &Case, plans: &[Plan]) -> Result<Vec<Forecast>, PredictorError> {
        let far = Forecast::certain(vec![[1000.0, 1000.0]; case.future_steps()])?;
        Ok(vec![far; plans.len()])
    }

    fn forecast_joint(&self, case: &Case) -> Result<JointForecast, PredictorError> {
        Err(PredictorError::Input {
            case: case.id.clone(),
            reason: "no joint forecasts".into(),
        })
    }
}

/// A car moving at `speed_mps` along `heading_rad` through `at_current_m` at step 10 (WOMD's
/// 91 steps at 10 Hz), every step valid.
fn car(at_current_m: [f32; 2], heading_rad: f32, speed_mps: f32) -> CaseAgent {
    let (s, c) = heading_rad.sin_cos();
    let xy_m = (0..91)
        .map(|i| {
            let d = speed_mps * (i as f32 - 10.0) * 0.1;
            [at_current_m[0] + c * d, at_current_m[1] + s * d]
        })
        .collect();
    CaseAgent {
        track_index: 0,
        track_id: 7,
        object_type: ObjectType::Vehicle,
        length_m: 4.5,
        width_m: 2.0,
        xy_m,
        heading_rad: vec![heading_rad; 91],
        valid: vec![true; 91],
    }
}

/// A right-angle crossing at the origin. The ego drives +y from (0, -30) at 10 m/s; its
/// aggressive plan (1.2x: from 10 m/s, +0.287 m/s a step for 7 steps, then 12 m/s) covers
/// 12 t - 0.6 m in t s and reaches the crossing after 2.55 s. The object drives +x at 10 m/s
/// from (-30, 0) and reaches it after 3 s, in its log.
fn crossing() -> Case {
    Case {
        id: "crossing".into(),
        step_s: 0.1,
        current: 10,
        ego: car([0.0, -30.0], std::f32::consts::FRAC_PI_2, 10.0),
        object: car([-30.0, 0.0], 0.0, 10.0),
        others: Vec::new(),
        relation: ObjectRelation::None,
        origin_m: [0.0; 2],
        map: None,
    }
}

fn one(case: &Case, reactor: ReactorKind, f: &Forecaster) -> sim::engine::rollout::Rollout {
    let s = settings(reactor);
    let utility = s.utility();
    rollout_case(case, &s, utility.as_ref(), reactor.reactor().as_ref(), f)
        .unwrap()
        .unwrap()
}

#[test]
fn an_ego_blind_to_the_object_collides_at_a_crossing() {
    let blind = Forecaster::Model(Box::new(Blind));
    let r = one(&crossing(), ReactorKind::Log, &blind);
    // Every plan is equally safe under the blind forecast, so the fastest wins every replan.
    assert!(r.metrics.chosen.iter().all(|&k| k == PlanKind::Aggressive));
    let hit = r.metrics.collision.as_ref().expect("a collision");
    assert_eq!(hit.with, "object");
    // A log object does not wait: at step 27 (2.7 s) its front (x = -30 + 27 + 2.25 = -0.75)
    // is past the ego's side (x = -1) while the ego's rear (y = 12 * 2.7 - 0.6 - 30 - 2.25 =
    // -0.45) is still short of the object's far side (y = 1); a step earlier its front was at
    // -1.75.
    assert_eq!(hit.step, 27, "{hit:?}");
    assert_eq!(r.metrics.min_distance_m, 0.0);
    assert_eq!(r.metrics.min_ttc_s, Some(0.0));
    // The same ego against an IDM object: the object sees the ego reach the crossing first
    // (2.55 s against its 3 s) and yields, and nobody is hurt.
    let r = one(&crossing(), ReactorKind::Idm, &blind);
    assert!(r.metrics.collision.is_none(), "{:?}", r.metrics.collision);
    assert!(
        r.metrics.min_distance_m > 0.5,
        "{}",
        r.metrics.min_distance_m
    );
    assert!(
        r.metrics.object_progress_m < 60.0,
        "{}",
        r.metrics.object_progress_m
    );
}

#[test]
fn the_oracle_against_a_log_object_keeps_the_logged_progress_within_the_plan_limits() {
    let set = default_case_set(120, 0).unwrap();
    let results =
        run_closed_loop(&set, &settings(ReactorKind::Log), &[Forecaster::Oracle]).unwrap();
    let run = &results.runs[0];
    assert_eq!(run.predictor, "log");
    assert!(run.rollouts.len() >= 100, "{}", run.rollouts.len());
    for r in &run.rollouts {
        let m = &r.metrics;
        // Every plan drives 0.8x to 1.2x the reference progress, from the ego's current speed
        // within the acceleration limits. That speed is its last logged displacement, noise
        // and all (4 cm per axis: about +-0.6 m/s), not the smoothed reference's, which the
        // limits close within a few steps: 0.5 m either side covers it.
        let (lo, hi) = (
            0.8 * m.reference_progress_m - 0.5,
            1.2 * m.reference_progress_m + 0.5,
        );
        assert!(
            (lo..=hi).contains(&m.ego_progress_m),
            "{}: {} not in [{lo}, {hi}]",
            r.case_id,
            m.ego_progress_m
        );
        // The oracle knows the log object's future exactly: no dynamic error.
        assert!(
            m.dynamic.unwrap().min_ade_m < 1e-4,
            "{}: {:?}",
            r.case_id,
            m.dynamic
        );
        assert_eq!(m.chosen.len(), 8);
    }
    // The reference is the log, smoothed: over the set the ego's reference progress is the
    // logged one within the noise the smoothing takes out (well under 5% here).
    let logged: f64 = set
        .cases
        .iter()
        .filter(|c| run.rollouts.iter().any(|r| r.case_id == c.id))
        .map(|c| planner::efficiency_m(c.ego.xy_m[10], &c.ego.xy_m[11..]))
        .sum();
    let reference: f64 = run
        .rollouts
        .iter()
        .map(|r| r.metrics.reference_progress_m)
        .sum();
    assert!(
        (reference / logged - 1.0).abs() < 0.05,
        "{reference} vs {logged}"
    );
}

fn run_on(set: &CaseSet, threads: usize) -> sim::engine::ClosedLoopResults {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let forecasters = [
        Forecaster::Oracle,
        Forecaster::Model(Box::new(ConstantVelocity)),
    ];
    pool.install(|| run_closed_loop(set, &settings(ReactorKind::Idm), &forecasters).unwrap())
}

#[test]
fn the_same_seed_gives_identical_rollouts_whatever_the_thread_count() {
    let set = default_case_set(150, 5).unwrap();
    let one = run_on(&set, 1);
    let two = run_on(&set, 2);
    assert_eq!(one, two);
    assert_eq!(one.runs.len(), 2);
    assert!(one.cases >= 140);
}

#[test]
fn a_malformed_case_is_an_error_that_names_it() {
    let mut case = crossing();
    case.object.heading_rad.pop();
    let s = settings(ReactorKind::Idm);
    let utility = s.utility();
    let err = rollout_case(
        &case,
        &s,
        utility.as_ref(),
        ReactorKind::Idm.reactor().as_ref(),
        &Forecaster::Oracle,
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "case crossing: object track 7 has [91, 90, 91] positions, headings and flags, \
         expected 91 each with the current step 10 inside"
    );
}

#[test]
fn warning_and_the_heuristic_are_refused_with_a_reason() {
    // The settings refuse what no rollout can do, once, when they are made.
    let err = RolloutSettings::new(Task::Warning, ReactorKind::Idm, 5, 1.0).unwrap_err();
    assert!(matches!(err, Error::NotPlanning(Task::Warning)));
    assert!(err.to_string().contains("chooses no plan"), "{err}");
    // The heuristic has no step form: each case says so.
    let set = default_case_set(5, 0).unwrap();
    let err = run_closed_loop(
        &set,
        &settings(ReactorKind::Heuristic),
        &[Forecaster::Oracle],
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .contains("the heuristic reactor cannot drive a closed-loop rollout"),
        "{err}"
    );
    assert!(matches!(
        RolloutSettings::new(Task::Planning, ReactorKind::Idm, 5, 0.0),
        Err(Error::ReplanInterval(_))
    ));
}

#[test]
fn real_pairs_get_the_lanes_around_them() {
    // The two objects-of-interest pairs of the fixtures that the loop evaluates (the TFRecord
    // ee519cf571686d19 and the GPUDrive pair 1c365f15b70ebdbf, ../shared/womd/README.md):
    // their maps are re-read from the files, and each keeps lanes within the budget.
    let set = sim::engine::load_case_set(&[crate::common::womd_dir()], 0).unwrap();
    assert!(!set.cases.is_empty());
    let budget = scenarios::case_map::MapBudget::default();
    let set = set.with_maps(&budget).unwrap();
    for case in &set.cases {
        let map = case.map.as_deref().unwrap();
        assert!(map.lanes().count() > 0, "{}", case.id);
        assert_eq!(map.elements.len(), budget.elements, "{}", case.id);
        assert!(
            map.elements
                .windows(2)
                .all(|w| w[0].distance_m <= w[1].distance_m),
            "{}",
            case.id
        );
    }
}
