//! The reactors on the real WOMD fixtures in `../shared/womd/`: every interactive pair that
//! makes a case, under the ego's three plans (its logged path re-timed at 0.8x / 1.0x / 1.2x,
//! as DESIGN.md's step 2 builds them).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use reactors::{Heuristic, HeuristicResponse, ReactorKind};
use scenarios::ScenarioReader;
use scenarios::case::{Case, PlanKind, build_case};
use scenarios::path::{MotionLimits, Polyline, progress_m, retime};

/// The cases of the fixtures that name an interactive pair (README: three of the seven).
fn cases() -> Option<Vec<Case>> {
    let dir = fixtures::womd()?;
    let files = [
        dir.join("scenario/womd_scenario_input.tfrecord"),
        dir.join("gpudrive-json/tests_pytest_data_test.json"),
        dir.join("gpudrive-json/tfrecord-00000-of-01000_4.json"),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut out = Vec::new();
    for file in &files {
        for item in ScenarioReader::open(file).unwrap() {
            let scenario = item.unwrap().value;
            if let Ok(case) = build_case(&scenario, &mut rng) {
                out.push(case);
            }
        }
    }
    Some(out)
}

/// The ego's plan of `kind`: its logged future path, progress scaled and clamped.
fn plan(case: &Case, kind: PlanKind) -> Vec<[f32; 2]> {
    let from = case.ego.from_current_m(case.current);
    let path = Polyline::new(from.iter().copied()).unwrap();
    let speed0_mps = case.ego.current_speed_mps(case.current, case.step_s);
    retime(
        &path,
        &progress_m(from),
        kind.scale(),
        case.step_s,
        speed0_mps,
        MotionLimits::default(),
    )
    .into_iter()
    .skip(1)
    .collect()
}

#[test]
fn every_reactor_answers_every_plan_of_the_real_cases() {
    let Some(cases) = cases() else {
        return;
    };
    assert!(!cases.is_empty(), "no fixture made a case");
    for case in &cases {
        let log = &case.object.xy_m[case.current + 1..];
        let object_path =
            Polyline::new(case.object.from_current_m(case.current).iter().copied()).unwrap();
        for kind in PlanKind::ALL {
            let plan = plan(case, kind);
            for reactor in ReactorKind::ALL {
                let r = reactor.reactor();
                let out = r.react(case, kind, &plan, 42).unwrap();
                assert_eq!(out.len(), case.future_steps(), "{} {reactor}", case.id);
                assert!(out.iter().all(|p| p[0].is_finite() && p[1].is_finite()));
                // Every reactor keeps the object on its own logged path (or its extension).
                for p in &out {
                    let (_, off_m) = object_path.project(*p);
                    assert!(
                        off_m < 1e-2,
                        "{} {reactor} {kind:?}: {off_m} m off",
                        case.id
                    );
                }
                let keeps_log = match reactor {
                    ReactorKind::Log => true,
                    ReactorKind::Heuristic => {
                        Heuristic::response(case.relation, kind, 42) == HeuristicResponse::KeepLog
                    }
                    ReactorKind::Idm => false,
                };
                if keeps_log {
                    assert_eq!(out, log, "{} {reactor} {kind:?}", case.id);
                }
                // The same inputs give the same answer.
                assert_eq!(r.react(case, kind, &plan, 42).unwrap(), out);
            }
        }
    }
}
