//! Closed-loop rollouts: the log oracle against a log-replaying object reproduces the logged
//! progress within the plans' limits, an ego blind to the object collides at a crossing (and a
//! reactive object saves it, unless it is committed), the PDM planner stops for what it sees
//! and a stop too late is unavoidable, bad cases are skipped by reason, and one seed gives
//! identical results whatever the thread count.

use planner::{Forecast, JointForecast, Plan, Task};
use predictor::{ConstantVelocity, Predictor, PredictorError};
use reactors::ReactorKind;
use scenarios::ObjectType;
use scenarios::case::{Case, CaseAgent, ObjectRelation, SkipReason};
use sim::Error;
use sim::engine::rollout::{Forecaster, OthersMode, PlannerKind, RolloutSettings, rollout_case};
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
/// from (`object_x_m`, 0).
fn crossing_from(object_x_m: f32) -> Case {
    Case {
        id: "crossing".into(),
        step_s: 0.1,
        current: 10,
        ego: car([0.0, -30.0], std::f32::consts::FRAC_PI_2, 10.0),
        object: car([object_x_m, 0.0], 0.0, 10.0),
        others: Vec::new(),
        relation: ObjectRelation::None,
        origin_m: [0.0; 2],
        map: None,
    }
}

/// The crossing with the object reaching it after 3 s in its log.
fn crossing() -> Case {
    crossing_from(-30.0)
}

fn one(case: &Case, reactor: ReactorKind, f: &Forecaster) -> sim::engine::rollout::Rollout {
    one_with(case, &settings(reactor), f)
}

fn one_with(case: &Case, s: &RolloutSettings, f: &Forecaster) -> sim::engine::rollout::Rollout {
    let utility = s.utility();
    rollout_case(case, s, utility.as_ref(), s.reactor().reactor().as_ref(), f)
        .unwrap()
        .unwrap()
}

fn pdm(reactor: ReactorKind) -> RolloutSettings {
    settings(reactor).with(PlannerKind::Pdm, OthersMode::Log)
}

#[test]
fn an_ego_blind_to_the_object_collides_at_a_crossing() {
    let blind = Forecaster::Model(Box::new(Blind));
    let r = one(&crossing(), ReactorKind::Log, &blind);
    // Every plan is equally safe under the blind forecast, so the fastest wins every replan.
    assert!(r.metrics.chosen.iter().all(|&k| k == "aggressive"));
    let hit = r.metrics.collision.as_ref().expect("a collision");
    assert_eq!(hit.with, "object");
    // A log object does not wait: at step 27 (2.7 s) its front (x = -30 + 27 + 2.25 = -0.75)
    // is past the ego's side (x = -1) while the ego's rear (y = 12 * 2.7 - 0.6 - 30 - 2.25 =
    // -0.45) is still short of the object's far side (y = 1); a step earlier its front was at
    // -1.75.
    assert_eq!(hit.step, 27, "{hit:?}");
    assert_eq!(r.metrics.min_distance_m, 0.0);
    assert_eq!(r.metrics.min_ttc_s, Some(0.0));
    // Both move, the object's box is on the ego's side, not ahead of its bumper: a side hit,
    // not the ego's fault (it keeps its lane: no map here says otherwise).
    assert!(r.metrics.score.collided && !r.metrics.score.at_fault_collision);
    assert!(r.metrics.score.min_box_distance_m <= 0.0);
    // The same ego against an IDM object 40 m back: the ego enters the conflict zone (3.25 m
    // before the crossing) after 2.28 s, long before the object could clear it (43.25 m at
    // 10 m/s), and the object can stop comfortably (29.9 m at 1.67 m/s^2, with 39 m to go):
    // it yields, and nobody is hurt.
    let r = one(&crossing_from(-40.0), ReactorKind::Idm, &blind);
    assert!(r.metrics.collision.is_none(), "{:?}", r.metrics.collision);
    assert!(
        r.metrics.min_distance_m > 0.5,
        "{}",
        r.metrics.min_distance_m
    );
    assert!(r.metrics.score.min_box_distance_m > 0.5);
    assert!(
        r.metrics.object_progress_m < 70.0,
        "{}",
        r.metrics.object_progress_m
    );
}

#[test]
fn a_committed_object_is_what_the_pdm_planner_stops_for() {
    // 30 m back at 10 m/s the IDM object cannot stop comfortably (29.9 m plus its half length
    // beyond the 29 m to the ego's footprint): it goes, whatever the ego does. The oracle
    // sees it coming under every proposal and lets it pass; the blind planner, which sees
    // nothing, drives into it.
    let s = pdm(ReactorKind::Idm);
    let oracle = one_with(&crossing(), &s, &Forecaster::Oracle);
    assert!(
        !oracle.metrics.score.at_fault_collision,
        "{:?}",
        oracle.metrics.chosen
    );
    assert!(oracle.metrics.score.min_box_distance_m > 0.0);
    assert!(
        oracle.metrics.chosen.iter().any(|&c| c != "v100"),
        "{:?}",
        oracle.metrics.chosen
    );
    let blind = one_with(&crossing(), &s, &Forecaster::Blind);
    assert!(blind.metrics.score.collided, "{:?}", blind.metrics.chosen);
    assert!(blind.metrics.score.min_box_distance_m <= 0.0);
    assert!(oracle.metrics.score.score > blind.metrics.score.score);
    // Not unavoidable: the stop (among others) holds clear of it from the start.
    assert!(!oracle.metrics.unavoidable && !blind.metrics.unavoidable);
}

/// The ego at 10 m/s along +x from the origin towards a car parked `gap_m` ahead (centre to
/// centre), which stays put.
fn parked_ahead(gap_m: f32) -> Case {
    let mut parked = car([gap_m, 0.0], 0.0, 0.0);
    parked.track_id = 8;
    Case {
        id: "parked".into(),
        step_s: 0.1,
        current: 10,
        ego: car([0.0, 0.0], 0.0, 10.0),
        object: parked,
        others: Vec::new(),
        relation: ObjectRelation::Following,
        origin_m: [0.0; 2],
        map: None,
    }
}

#[test]
fn a_stop_too_late_is_unavoidable_and_counted_apart() {
    // 10 m ahead, centre to centre, leaves 5.5 m between the bumpers: no proposal brakes from
    // 10 m/s in that (the stop's 3 m/s^2 needs 16.7 m): every one hits the standing car, the
    // ego's fault (a stopped track).
    let s = pdm(ReactorKind::Idm);
    let r = one_with(&parked_ahead(10.0), &s, &Forecaster::Oracle);
    assert!(r.metrics.unavoidable);
    assert!(r.metrics.score.at_fault_collision);
    assert_eq!(r.metrics.score.terms.no_at_fault_collisions, 0.0);
    assert_eq!(r.metrics.score.score, 0.0);
    // 60 m ahead the oracle stops behind it: no collision, and it was avoidable.
    let r = one_with(&parked_ahead(60.0), &s, &Forecaster::Oracle);
    assert!(!r.metrics.unavoidable);
    assert!(!r.metrics.score.collided, "{:?}", r.metrics.chosen);
    assert!(r.metrics.score.min_box_distance_m > 0.0);
    // Standing behind it for most of the 8 s is little progress against the log's 80 m, but
    // more than the 20 % that nuPlan counts as making progress.
    let t = r.metrics.score.terms;
    assert!(t.progress < 1.0 && t.making_progress == 1.0, "{t:?}");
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

fn run_on(set: &CaseSet, s: &RolloutSettings, threads: usize) -> sim::engine::ClosedLoopResults {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let forecasters = [
        Forecaster::Oracle,
        Forecaster::Model(Box::new(ConstantVelocity)),
        Forecaster::Blind,
    ];
    pool.install(|| run_closed_loop(set, s, &forecasters).unwrap())
}

#[test]
fn the_same_seed_gives_identical_rollouts_whatever_the_thread_count() {
    let set = default_case_set(150, 5).unwrap();
    let s = settings(ReactorKind::Idm);
    let one = run_on(&set, &s, 1);
    let two = run_on(&set, &s, 2);
    assert_eq!(one, two);
    assert_eq!(one.runs.len(), 3);
    assert!(one.cases >= 140);
    // The PDM planner with reactive others on synthetic cases with maps, and on the real pairs
    // (with their maps and dozens of other agents).
    let s = pdm(ReactorKind::Idm).with(PlannerKind::Pdm, OthersMode::Idm);
    let synth = default_case_set(40, 5)
        .unwrap()
        .with_maps(&scenarios::case_map::MapBudget::default())
        .unwrap();
    assert_eq!(run_on(&synth, &s, 1), run_on(&synth, &s, 2));
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let real = sim::engine::load_case_set(&[womd], 0)
        .unwrap()
        .with_maps(&scenarios::case_map::MapBudget::default())
        .unwrap();
    let one = run_on(&real, &s, 1);
    assert_eq!(one, run_on(&real, &s, 2));
    // Reactive: the others that could drive did (the parked cars of 1c365f15b70ebdbf keep
    // their logs, the traffic of ee519cf571686d19 drives).
    let driving = one.runs[0].rollouts.iter().any(|r| {
        let case = real.cases.iter().find(|c| c.id == r.case_id).unwrap();
        r.metrics.others_on_log < case.others.len()
    });
    assert!(driving);
}

#[test]
fn the_pdm_planner_ranks_the_baselines_on_a_small_set() {
    // 200 default cases with maps: the oracle scores above constant velocity, constant
    // velocity above the blind planner, the blind planner above the always-aggressive policy;
    // the oracle causes no collision it could have avoided. (The measured table over 10,000
    // cases is in results/closed_loop.md.)
    let set = default_case_set(200, 0)
        .unwrap()
        .with_maps(&scenarios::case_map::MapBudget::default())
        .unwrap();
    let forecasters = [
        Forecaster::Oracle,
        Forecaster::Model(Box::new(ConstantVelocity)),
        Forecaster::Blind,
        Forecaster::Aggressive,
    ];
    let r = run_closed_loop(&set, &pdm(ReactorKind::Idm), &forecasters).unwrap();
    let score: Vec<f64> = r.runs.iter().map(|x| x.aggregates.score_mean).collect();
    assert!(score.windows(2).all(|w| w[0] > w[1]), "{score:?}");
    let oracle = &r.runs[0].aggregates;
    assert_eq!(oracle.at_fault_collision_rate_avoidable, 0.0, "{oracle:?}");
    assert!(r.runs[0].vs_oracle.is_none());
    let vs = r.runs[3].vs_oracle.unwrap();
    assert!(vs.score.mean < 0.0 && vs.score.ci95[1] < 0.0, "{vs:?}");
    // Every rollout's box distance is <= 0 exactly when it collided.
    for run in &r.runs {
        for x in &run.rollouts {
            let s = &x.metrics.score;
            assert_eq!(s.min_box_distance_m <= 0.0, s.collided, "{}", x.case_id);
        }
    }
}

#[test]
fn bad_cases_are_skipped_with_a_counted_reason() {
    let good = crossing();
    let mut ragged = crossing();
    ragged.id = "ragged".into();
    ragged.object.heading_rad.pop();
    let mut short = crossing();
    short.id = "short".into();
    short.ego.valid[50] = false;
    let mut gap = crossing();
    gap.id = "gap".into();
    gap.object.valid[60] = false;
    for s in [settings(ReactorKind::Idm), pdm(ReactorKind::Idm)] {
        let utility = s.utility();
        let reactor = ReactorKind::Idm.reactor();
        let skip = |c: &Case| {
            rollout_case(
                c,
                &s,
                utility.as_ref(),
                reactor.as_ref(),
                &Forecaster::Oracle,
            )
            .unwrap()
            .unwrap_err()
        };
        assert_eq!(skip(&ragged), SkipReason::MissingStates);
        assert_eq!(skip(&short), SkipReason::RouteTooShort);
        assert_eq!(skip(&gap), SkipReason::MissingStates);
        let set = CaseSet {
            source: "hand-built".into(),
            cases: vec![good.clone(), ragged.clone(), short.clone(), gap.clone()],
            ..CaseSet::default()
        };
        let results = run_closed_loop(&set, &s, &[Forecaster::Oracle]).unwrap();
        assert_eq!(results.cases, 1);
        assert_eq!(results.skipped["missing_states"], 2);
        assert_eq!(results.skipped["route_too_short"], 1);
    }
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
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let set = sim::engine::load_case_set(&[womd], 0).unwrap();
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
