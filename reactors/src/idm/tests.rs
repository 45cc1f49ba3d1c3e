//! The IDM reactor's behaviour end to end: leaders never hit, free-road speeds, yielding at
//! crossings, presets and bad parameters.

use scenarios::ObjectType;
use scenarios::case::{Case, ObjectRelation, PlanKind};
use scenarios::geometry::{OrientedBox, norm, sub};

use super::driver::top_logged_speed_mps;
use super::{Idm, IdmConfig, IdmParams, IdmPreset, MIN_LOOKAHEAD_M};
use crate::testing::{
    CAR_M, CURRENT, STEP_S, agent, case, crossing_case, logged_plan, speeds_mps, straight, track,
};
use crate::{ObjectDriver, Reactor, ReactorError};

/// Box-to-box distance between the object at `object_m` heading `object_rad` and the ego
/// at `ego_m` heading `ego_rad`, m (0 when they touch or overlap).
fn box_distance_m(
    c: &Case,
    object_m: [f32; 2],
    object_rad: f32,
    ego_m: [f32; 2],
    ego_rad: f32,
) -> f32 {
    let object = OrientedBox {
        centre_m: object_m,
        heading_rad: object_rad,
        half_m: [0.5 * c.object.length_m, 0.5 * c.object.width_m],
    };
    let ego = OrientedBox {
        centre_m: ego_m,
        heading_rad: ego_rad,
        half_m: [0.5 * c.ego.length_m, 0.5 * c.ego.width_m],
    };
    object.distance_m(&ego)
}

/// Headings of the object along `out` (the direction of its last motion).
fn headings_rad(start_m: [f32; 2], start_rad: f32, out: &[[f32; 2]]) -> Vec<f32> {
    let mut h = start_rad;
    let mut prev = start_m;
    out.iter()
        .map(|&p| {
            let d = sub(p, prev);
            if norm(d) > 1e-4 {
                h = d[1].atan2(d[0]);
            }
            prev = p;
            h
        })
        .collect()
}

/// A car driving +x from the origin at `speed_mps` (the whole log), and an ego standing at
/// `ego_m` with heading `ego_rad`.
fn standing_ego_case(speed_mps: f32, ego_m: [f32; 2], ego_rad: f32) -> Case {
    let object = agent(
        ObjectType::Vehicle,
        CAR_M,
        track(straight([0.0, 0.0], 0.0, speed_mps)),
        0.0,
    );
    let ego = agent(ObjectType::Vehicle, CAR_M, track(|_| ego_m), ego_rad);
    case("standing", ego, object, ObjectRelation::Following)
}

#[test]
fn a_stopped_leader_is_never_hit() {
    for speed_mps in [5.0f32, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0] {
        // Centre distances: just past the stopping distance at BARK's -5 m/s^2 (v^2 / 10)
        // plus both half lengths and 5 m, and two farther ones.
        let near_m = speed_mps * speed_mps / 10.0 + CAR_M[0] + 5.0;
        for ego_at_m in [near_m, 60.0, 100.0] {
            // On the lane's axis, aligned; and off-centre and turned, still in the lane.
            for (lateral_m, ego_rad) in [(0.0, 0.0), (0.6, 0.3), (-0.8, -1.2)] {
                let c = standing_ego_case(speed_mps, [ego_at_m, lateral_m], ego_rad);
                let plan = logged_plan(&c);
                let out = Idm::bark().react(&c, PlanKind::Normal, &plan, 0).unwrap();
                assert_eq!(out.len(), 80);
                for (k, &p) in out.iter().enumerate() {
                    let d = box_distance_m(&c, p, 0.0, plan[k], ego_rad);
                    assert!(
                        d > 0.0,
                        "v {speed_mps} ego at {ego_at_m} ({lateral_m}, {ego_rad}): \
                         touched at step {k}"
                    );
                    assert!(p[1].abs() < 1e-4);
                }
                let v = speeds_mps(c.object.xy_m[CURRENT], &out);
                assert!(v.iter().all(|&x| x >= 0.0));
                // Reachable within the horizon: it comes to rest, creeping (IDM approaches
                // the standstill gap s0 = 2 m from above) at under 0.2 m/s after 8 s.
                if ego_at_m == near_m {
                    assert!(v[79] < 0.2, "v {speed_mps}: still at {} m/s", v[79]);
                    let d = box_distance_m(&c, out[79], 0.0, plan[79], ego_rad);
                    assert!(d > 1.5, "v {speed_mps}: rests {d} m away");
                }
            }
        }
    }
}

#[test]
fn a_stopped_leader_on_a_curve_is_never_hit() {
    // A left-hand arc of radius 30 m at 10 m/s; the ego stands on it 1 rad (30 m) ahead,
    // along the tangent.
    let radius_m = 30.0f32;
    let on_arc = move |arc_m: f32| {
        let th = arc_m / radius_m;
        [radius_m * th.sin(), radius_m * (1.0 - th.cos())]
    };
    let object = agent(ObjectType::Vehicle, CAR_M, track(|t| on_arc(10.0 * t)), 0.0);
    let ego_m = on_arc(30.0);
    let ego = agent(ObjectType::Vehicle, CAR_M, track(|_| ego_m), 1.0);
    let c = case("curve", ego, object, ObjectRelation::Following);
    let plan = logged_plan(&c);
    let out = Idm::bark().react(&c, PlanKind::Normal, &plan, 0).unwrap();
    let h = headings_rad(c.object.xy_m[CURRENT], 0.0, &out);
    for (k, (&p, &heading_rad)) in out.iter().zip(&h).enumerate() {
        let d = box_distance_m(&c, p, heading_rad, ego_m, 1.0);
        assert!(d > 0.0, "touched at step {k}");
    }
    let v = speeds_mps(c.object.xy_m[CURRENT], &out);
    assert!(v[79] < 0.2, "still at {} m/s", v[79]);
}

#[test]
fn an_ego_in_the_next_lane_is_no_leader() {
    // 3.7 m to the side (a lane width): the object keeps its 10 m/s, its desired speed, and
    // so its log.
    let c = standing_ego_case(10.0, [30.0, 3.7], 0.0);
    let out = Idm::bark()
        .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
        .unwrap();
    for (p, q) in out.iter().zip(&c.object.xy_m[CURRENT + 1..]) {
        assert!(norm(sub(*p, *q)) < 1e-3, "{p:?} vs {q:?}");
    }
}

/// Speed after `t_s` of dv/dt = a (1 - (v / v0)^4) from `v_mps`: RK4 at 1 ms, a reference
/// independent of the reactor's ballistic steps.
fn free_road_reference_mps(p: &IdmParams, v_mps: f32, v0_mps: f32, t_s: f32) -> f32 {
    let f = |v: f64| p.max_accel_mps2 as f64 * (1.0 - (v / v0_mps as f64).powi(4));
    let (mut v, h) = (v_mps as f64, 1e-3);
    for _ in 0..(t_s as f64 / h).round() as usize {
        let k1 = f(v);
        let k2 = f(v + 0.5 * h * k1);
        let k3 = f(v + 0.5 * h * k2);
        let k4 = f(v + h * k3);
        v += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    v as f32
}

/// An object of `object_type` whose log speeds up from 5 m/s now to `top_mps` at the end,
/// with the ego far away on a parallel road.
fn free_road_case(object_type: ObjectType, top_mps: f32) -> Case {
    let accel = (top_mps - 5.0) / 8.0;
    let object = agent(
        object_type,
        CAR_M,
        track(|t| {
            let t_pos = t.max(0.0);
            [5.0 * t + 0.5 * accel * t_pos * t_pos, 0.0]
        }),
        0.0,
    );
    let ego = agent(
        ObjectType::Vehicle,
        CAR_M,
        track(straight([0.0, 200.0], 0.0, 10.0)),
        0.0,
    );
    case("free", ego, object, ObjectRelation::None)
}

#[test]
fn on_a_free_road_the_speed_converges_to_the_desired_speed() {
    let c = free_road_case(ObjectType::Vehicle, 12.0);
    let out = Idm::bark()
        .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
        .unwrap();
    let v = speeds_mps(c.object.xy_m[CURRENT], &out);
    // The log accelerates at a = 7/8 m/s^2; its fastest raw step is its last, 5 + a 7.95 =
    // 11.956 m/s (mean over it). Smoothing with a centred window keeps the speed of a
    // constant acceleration where the window is whole (each point moves by a dt^2 h (h + 1)
    // / 6, the same for its neighbour) and, where it shrinks towards the end from h = 1 to
    // h = 0, takes a dt / 3 off the last step: 11.956 - 0.875 * 0.1 / 3 = 11.927 m/s.
    let v0 = top_logged_speed_mps(&c.object, STEP_S);
    assert!((v0 - 11.927).abs() < 0.001, "{v0}");
    // Step speeds are means over a step: compare the last with the reference at 7.95 s.
    let reference = free_road_reference_mps(&IdmParams::bark(), 5.0, v0, 7.95);
    assert!((v[79] - reference).abs() < 0.05, "{} vs {reference}", v[79]);
    assert!(v.windows(2).all(|w| w[1] >= w[0] - 1e-4));
    assert!(v.iter().all(|&x| x <= v0 + 1e-3));
    // The reference itself gets within 0.7 m/s of the desired speed in 8 s.
    assert!(v0 - reference < 0.7, "{reference}");
}

#[test]
fn the_desired_speed_is_the_smoothed_log_not_its_noise() {
    // 10 m/s along +x with +-5 cm of lateral jitter on alternate steps (position noise of the
    // size real logs carry). A raw step moves 1 m along and 10 cm across: sqrt(1 + 0.01) / 0.1
    // = 10.05 m/s. The centred 1 s window (11 points) leaves a hundredth of the jitter in the
    // middle; at the ends, where the window shrinks to 3 points and then 1, the last step
    // still moves 5 - 5/3 = 3.3 cm across: sqrt(1 + 0.033^2) / 0.1 = 10.006 m/s, the top.
    let mut object = agent(
        ObjectType::Vehicle,
        CAR_M,
        track(straight([0.0, 0.0], 0.0, 10.0)),
        0.0,
    );
    for (i, p) in object.xy_m.iter_mut().enumerate() {
        p[1] += if i % 2 == 0 { 0.05 } else { -0.05 };
    }
    let raw = (1..object.xy_m.len())
        .map(|i| norm(sub(object.xy_m[i], object.xy_m[i - 1])) / STEP_S)
        .fold(0.0f32, f32::max);
    assert!((raw - 10.05).abs() < 1e-3, "{raw}");
    let smoothed = top_logged_speed_mps(&object, STEP_S);
    assert!((smoothed - 10.0056).abs() < 1e-3, "{smoothed}");
    // An invalid step splits the log into runs, each smoothed on its own: no step across the
    // gap counts.
    object.valid[40] = false;
    object.xy_m[40] = [1.0e4, 1.0e4];
    let split = top_logged_speed_mps(&object, STEP_S);
    assert!((split - 10.0).abs() < 0.01, "{split}");
}

#[test]
fn pedestrians_are_capped_at_their_desired_speed() {
    // Logged at 5 -> 8 m/s, a pedestrian wants at most 3 m/s: it slows from 5 m/s towards
    // 3 m/s and never below.
    let c = free_road_case(ObjectType::Pedestrian, 8.0);
    let out = Idm::bark()
        .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
        .unwrap();
    let v = speeds_mps(c.object.xy_m[CURRENT], &out);
    assert!(v.windows(2).all(|w| w[1] <= w[0] + 1e-4));
    assert!(v.iter().all(|&x| x >= 3.0 - 1e-3));
    assert!(v[79] < 3.5, "{}", v[79]);
    // A cyclist's cap (10 m/s) is above the log's 8 m/s: it speeds up like a vehicle.
    let c = free_road_case(ObjectType::Cyclist, 8.0);
    let out = Idm::bark()
        .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
        .unwrap();
    let v = speeds_mps(c.object.xy_m[CURRENT], &out);
    assert!(v[79] > 7.0 && v[79] <= 8.0 + 1e-3, "{}", v[79]);
}

/// A right-angle crossing at the origin: the object drives +x from (-12, 0) at 4 m/s
/// (reaching the origin after 3 s), the ego +y from (0, -2.5) at 1 m/s (reaching it after
/// 2.5 s and clearing the object's lane, its rear 1 m past the origin, after
/// 2.5 + 2.25 + 1 = 5.75 s).
fn yield_case() -> Case {
    let object = agent(
        ObjectType::Vehicle,
        CAR_M,
        track(straight([-12.0, 0.0], 0.0, 4.0)),
        0.0,
    );
    let ego = agent(
        ObjectType::Vehicle,
        CAR_M,
        track(straight([0.0, -2.5], std::f32::consts::FRAC_PI_2, 1.0)),
        0.0,
    );
    case("yield", ego, object, ObjectRelation::ObjectYields)
}

#[test]
fn an_object_that_must_yield_stops_before_the_crossing_and_then_goes() {
    let c = yield_case();
    let plan = logged_plan(&c);
    let out = Idm::bark().react(&c, PlanKind::Normal, &plan, 0).unwrap();
    let v = speeds_mps(c.object.xy_m[CURRENT], &out);
    // The ego clears the lane at 5.75 s: step index 57 of the future.
    let released = 57;
    let (stop_k, _) = v[..released]
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    // At rest: creeping at under 0.1 m/s towards its standstill point (IDM approaches the
    // gap s0 from above).
    assert!(v[stop_k] < 0.1, "never stopped: {}", v[stop_k]);
    // Until then its front stays short of the ego's side (x = -1): it rests with its
    // centre l/2 + s0 = 4.25 m before the ego's footprint, x = -5.25.
    for (k, p) in out[..released].iter().enumerate() {
        assert!(p[0] + 2.25 < -1.0, "step {k}: front at {}", p[0] + 2.25);
    }
    assert!(
        (out[stop_k][0] + 5.25).abs() < 0.5,
        "rests at {}",
        out[stop_k][0]
    );
    // Then it goes (it had not moved before the release: speed up only after), and the
    // boxes never touch.
    assert!(v[stop_k..=released].windows(2).all(|w| w[1] <= w[0] + 1e-4));
    assert!(
        v[79] > 1.0 && out[79][0] > out[released][0] + 1.0,
        "{:?}",
        out[79]
    );
    let h = headings_rad(c.object.xy_m[CURRENT], 0.0, &out);
    for (k, ((&p, &heading_rad), &e)) in out.iter().zip(&h).zip(&plan).enumerate() {
        let d = box_distance_m(&c, p, heading_rad, e, std::f32::consts::FRAC_PI_2);
        assert!(d > 0.0, "touched at step {k}");
    }
}

#[test]
fn an_object_that_arrives_first_goes() {
    // The object reaches the crossing after 2 s, the ego (from (0, -30) at 10 m/s) after 3
    // s: the object keeps its desired speed, its log.
    let object = agent(
        ObjectType::Vehicle,
        CAR_M,
        track(straight([-20.0, 0.0], 0.0, 10.0)),
        0.0,
    );
    let ego = agent(
        ObjectType::Vehicle,
        CAR_M,
        track(straight([0.0, -30.0], std::f32::consts::FRAC_PI_2, 10.0)),
        0.0,
    );
    let c = case("goes", ego, object, ObjectRelation::ObjectLeads);
    let out = Idm::bark()
        .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
        .unwrap();
    for (p, q) in out.iter().zip(&c.object.xy_m[CURRENT + 1..]) {
        assert!(norm(sub(*p, *q)) < 1e-3, "{p:?} vs {q:?}");
    }
}

#[test]
fn the_answer_depends_on_the_plan() {
    // The crossing case: at right angles each half zone is l / 2 + w_other / 2 = 3.25 m. The
    // object (from x = -40 at its desired 10 m/s) clears the zone at 43.25 m, after 4.325 s.
    // Under the ego's logged plan (from y = -20 at 10 m/s) the ego enters it at 16.75 m,
    // after 1.675 s: the object yields (it can stop comfortably: 10^2 / (2 1.67) = 29.9 m
    // plus its half length is short of the ego's footprint at 39 m). A plan at 4 m/s enters
    // after 4.19 s, within 1 s of 4.325 s: it still yields. At 3 m/s the ego enters after
    // 5.58 s, over the object's 5.325 s: the object goes first, keeping its log.
    let c = crossing_case();
    let idm = Idm::bark();
    let yielding = idm
        .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
        .unwrap();
    let at = |mps: f32| -> Vec<[f32; 2]> {
        (1..=80)
            .map(|k| [0.0, -20.0 + mps * 0.1 * k as f32])
            .collect()
    };
    let close = idm.react(&c, PlanKind::Conservative, &at(4.0), 0).unwrap();
    let free = idm.react(&c, PlanKind::Conservative, &at(3.0), 0).unwrap();
    assert!(yielding[79][0] < free[79][0] - 1.0);
    assert!(close[79][0] < free[79][0] - 1.0, "{:?}", close[79]);
    for (p, q) in free.iter().zip(&c.object.xy_m[CURRENT + 1..]) {
        assert!(norm(sub(*p, *q)) < 1e-3, "{p:?} vs {q:?}");
    }
}

#[test]
fn an_object_that_cannot_stop_comfortably_goes() {
    // The ego (from y = -10 at 10 m/s) enters the zone after 0.675 s, long before the object
    // clears it. From 40 m back (the crossing case) the object yields. From 25 m back at
    // 10 m/s it would need 29.9 m at b = 1.67 m/s^2, more than the 25 - 1 - 2.25 m to the
    // ego's footprint: it is committed and goes.
    let decides = |start_x_m: f32| {
        let object = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(straight([start_x_m, 0.0], 0.0, 10.0)),
            0.0,
        );
        let ego = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(straight([0.0, -10.0], std::f32::consts::FRAC_PI_2, 10.0)),
            0.0,
        );
        let c = case("committed", ego, object, ObjectRelation::ObjectYields);
        let ObjectDriver::Idm(mut d) = Idm::bark().driver_of(&c).unwrap() else {
            panic!("an IDM driver")
        };
        let mut intent = vec![c.ego.xy_m[CURRENT]];
        intent.extend_from_slice(&logged_plan(&c));
        d.set_intent(&intent);
        d.is_yielding()
    };
    assert!(decides(-40.0));
    assert!(!decides(-25.0));
}

#[test]
fn traffic_ahead_on_the_lane_is_a_leader() {
    // The object drives +x from x = 0 at 5 m/s (its log reaches 10 m/s and 60 m); a car
    // stands on its lane at x = 40 and the ego is far away: stepped among that traffic it
    // stops behind the car (its front short of the car's rear at 37.75), and without it it
    // drives past.
    let c = free_road_case(ObjectType::Vehicle, 10.0);
    let standing = crate::Footprint {
        centre_m: [c.object.xy_m[CURRENT][0] + 40.0, c.object.xy_m[CURRENT][1]],
        heading_rad: 0.0,
        half_m: [2.25, 1.0],
        vel_mps: [0.0, 0.0],
    };
    let far = crate::EgoAtStep {
        centre_m: [1000.0, 1000.0],
        heading_rad: 0.0,
        vel_mps: [0.0, 0.0],
    };
    let mut among = Idm::bark().driver_of(&c).unwrap();
    let mut alone = among.clone();
    let (mut p, mut q) = ([0.0; 2], [0.0; 2]);
    for _ in 0..80 {
        p = among.step_among(&far, &[standing]);
        q = alone.step(&far);
    }
    let rear = standing.centre_m[0] - 2.25;
    assert!(p[0] + 0.5 * CAR_M[0] < rear, "{p:?}");
    assert!(q[0] > rear + 10.0, "{q:?}");
}

#[test]
fn the_answer_is_deterministic() {
    let c = yield_case();
    let plan = logged_plan(&c);
    let idm = Idm::bark();
    let first = idm.react(&c, PlanKind::Normal, &plan, 0).unwrap();
    for seed in [0, 7, u64::MAX] {
        for kind in PlanKind::ALL {
            assert_eq!(idm.react(&c, kind, &plan, seed).unwrap(), first);
        }
    }
}

#[test]
fn a_parked_object_keeps_its_log() {
    // Jitter of a few centimetres around one point: no path to drive along.
    let object = agent(
        ObjectType::Vehicle,
        CAR_M,
        track(|t| [0.03 * (7.0 * t).sin(), 0.02 * (5.0 * t).cos()]),
        0.0,
    );
    let ego = agent(
        ObjectType::Vehicle,
        CAR_M,
        track(straight([-30.0, 5.0], 0.0, 8.0)),
        0.0,
    );
    let c = case("parked", ego, object, ObjectRelation::None);
    let out = Idm::bark()
        .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
        .unwrap();
    assert_eq!(out, &c.object.xy_m[CURRENT + 1..]);
}

#[test]
fn every_preset_runs_and_sees_stopped_leaders() {
    for preset in IdmPreset::ALL {
        let config = preset.config();
        config.validate().unwrap();
        assert_eq!(preset.name().parse::<IdmPreset>(), Ok(preset));
        let p = config.vehicle;
        for v in [0.0f32, 5.0, 10.0, 20.0, 30.0, 40.0] {
            assert!(p.lookahead_m(v, 4.5) >= p.braking_distance_m(v) + p.min_gap_m);
            assert!(p.lookahead_m(v, 4.5) >= MIN_LOOKAHEAD_M);
        }
        let c = standing_ego_case(10.0, [40.0, 0.0], 0.0);
        let plan = logged_plan(&c);
        let out = Idm::preset(preset)
            .react(&c, PlanKind::Normal, &plan, 0)
            .unwrap();
        for (k, &q) in out.iter().enumerate() {
            assert!(
                box_distance_m(&c, q, 0.0, plan[k], 0.0) > 0.0,
                "{preset} step {k}"
            );
        }
    }
    assert!("carla".parse::<IdmPreset>().is_err());
}

#[test]
fn bad_parameters_and_boxes_are_errors() {
    let mut config = IdmConfig::bark();
    config.cyclist.comfort_decel_mps2 = 0.0;
    let err = Idm::new(config).unwrap_err();
    assert!(
        matches!(
            err,
            ReactorError::IdmParams {
                object: "cyclist",
                ..
            }
        ),
        "{err}"
    );
    let mut config = IdmConfig::bark();
    config.vehicle.accel_clip_mps2 = [1.0, 8.0];
    assert!(Idm::new(config).is_err());
    let mut config = IdmConfig::bark();
    config.pedestrian.max_desired_speed_mps = f32::NAN;
    assert!(Idm::new(config).is_err());
    assert!(Idm::new(IdmConfig::bark()).is_ok());

    let mut c = crossing_case();
    c.object.width_m = f32::NAN;
    let plan = logged_plan(&c);
    assert!(matches!(
        Idm::bark().react(&c, PlanKind::Normal, &plan, 0),
        Err(ReactorError::BoxSize {
            agent: "object",
            ..
        })
    ));
}

#[test]
fn react_each_answers_and_fails_as_react_plan_by_plan() {
    // The case's states are checked with the first plan only: a second plan of the wrong
    // length, a non-finite one, and an object invalid at its last step still give react's
    // error (for the first plan that has one), and good plans react's answers.
    let idm = Idm::bark();
    let case = crossing_case();
    let good = logged_plan(&case);
    let short = good[..40].to_vec();
    let mut nan = good.clone();
    nan[7] = [f32::NAN, 0.0];
    let each = |case: &Case, plans: &[&[[f32; 2]]]| {
        let asked: Vec<_> = plans.iter().map(|p| (PlanKind::Normal, *p)).collect();
        idm.react_each(case, &asked, 0)
    };
    let one = |case: &Case, plan: &[[f32; 2]]| idm.react(case, PlanKind::Normal, plan, 0);
    let whole = one(&case, &good).unwrap();
    assert_eq!(
        each(&case, &[&good, &good]).unwrap(),
        [whole.clone(), whole]
    );
    for bad in [&short, &nan] {
        assert_eq!(
            each(&case, &[&good, bad, &good]).unwrap_err(),
            one(&case, bad).unwrap_err()
        );
    }
    let mut broken = case.clone();
    let last = broken.object.valid.len() - 1;
    broken.object.valid[last] = false;
    let err = one(&broken, &good).unwrap_err();
    assert!(matches!(err, ReactorError::InvalidStep { .. }), "{err}");
    assert_eq!(each(&broken, &[&good, &good]).unwrap_err(), err);
}
