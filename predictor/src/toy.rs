//! Toy examples for tests and benchmarks: right-angle crossings at constant speed with a simple
//! reaction to the ego's plan, built through the same constructors the engine uses.
//!
//! Case (WOMD layout: 91 steps of 0.1 s, current step 10): the ego drives along +x and reaches
//! the crossing at (0, 0) in 1-4 s at 3-10 m/s; the object drives along +y and reaches it in
//! 1-4 s at 2-8 m/s. The frame is centred on the two current positions (the paper's
//! normalisation). The first observed steps are invalid with probability 1/4, to exercise the
//! mask. Under the aggressive plan the object slows to 0.6x its speed, under the conservative
//! plan it speeds up to 1.2x, under the normal plan it keeps its speed (a crude stand-in for the
//! engine's reactors). Not a data set for results: only for tests and timing.
//!
//! Every toy case carries its map ([`Case::map`], the default budget): the two roads' lane
//! centres along the axes (world frame) and their edges 3.5 m either side, so the vector
//! backbone can read it; [`vector_plan_examples`] attach the scenes. For timing on maps as full
//! as the default set's (about 61 elements of 64), [`synthetic_plan_examples`] builds examples
//! from the procedural generator's scenarios, with the object's logged future as the truth
//! under every plan (no reactor: this crate has none).

use planner::{TaskUtility, WarningUtility, plan_candidates};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenarios::case::{Case, CaseAgent, ObjectRelation, PlanKind, build_case};
use scenarios::case_map::MapBudget;
use scenarios::model::{LaneCenter, MapFeature, MapFeatureKind, ObjectType, RoadEdgeType, RoadMap};
use scenarios::synth::{GenerateConfig, Generator, MapSource};

use crate::error::PredictorError;
use crate::example::{PlanExample, WarningExample};
use crate::model::config::VectorConfig;
use crate::scene::Scene;

const STEPS: usize = 91;
const CURRENT: usize = 10;
const STEP_S: f32 = 0.1;

fn agent(track_id: i32, xy_m: Vec<[f32; 2]>, valid: Vec<bool>, heading_rad: f32) -> CaseAgent {
    CaseAgent {
        track_index: track_id as usize,
        track_id,
        object_type: ObjectType::Vehicle,
        length_m: 4.5,
        width_m: 2.0,
        heading_rad: vec![heading_rad; xy_m.len()],
        xy_m,
        valid,
    }
}

/// The object's position at step `i` along +y: `start_y + speed (i - current) dt`, with the
/// future re-timed by `scale` from the current step on.
fn object_y(start_y: f32, speed_mps: f32, i: usize, scale: f32) -> f32 {
    let t = (i as f32 - CURRENT as f32) * STEP_S;
    if t <= 0.0 {
        start_y + speed_mps * t
    } else {
        start_y + speed_mps * scale * t
    }
}

/// The toy world's map: lanes along +x and +y through the origin, 160 m long, with road edges
/// 3.5 m either side.
pub fn road_map() -> RoadMap {
    let line = |a: [f64; 2], b: [f64; 2]| vec![[a[0], a[1], 0.0], [b[0], b[1], 0.0]];
    let mut features = vec![
        MapFeatureKind::Lane(LaneCenter {
            polyline_m: line([-80.0, 0.0], [80.0, 0.0]),
            ..LaneCenter::default()
        }),
        MapFeatureKind::Lane(LaneCenter {
            polyline_m: line([0.0, -80.0], [0.0, 80.0]),
            ..LaneCenter::default()
        }),
    ];
    for side in [-3.5, 3.5] {
        for polyline_m in [
            line([-80.0, side], [80.0, side]),
            line([side, -80.0], [side, 80.0]),
        ] {
            features.push(MapFeatureKind::RoadEdge {
                edge_type: RoadEdgeType::default(),
                polyline_m,
            });
        }
    }
    RoadMap {
        features: features
            .into_iter()
            .enumerate()
            .map(|(id, kind)| MapFeature {
                id: id as i64,
                kind,
            })
            .collect(),
    }
}

/// One toy crossing case, drawn from `rng`, with the object's speed and its current y (before
/// centring) returned for the reactions.
fn toy_case(id: String, rng: &mut ChaCha8Rng) -> (Case, f32, f32) {
    let ego_speed = rng.random_range(3.0..10.0f32);
    let obj_speed = rng.random_range(2.0..8.0f32);
    let ego_x0 = -ego_speed * rng.random_range(1.0..4.0f32);
    let obj_y0 = -obj_speed * rng.random_range(1.0..4.0f32);
    let origin = [ego_x0 / 2.0, obj_y0 / 2.0];
    let missing = if rng.random_bool(0.25) {
        rng.random_range(1..CURRENT)
    } else {
        0
    };
    let valid: Vec<bool> = (0..STEPS).map(|i| i >= missing).collect();
    let ego_xy = (0..STEPS)
        .map(|i| {
            let t = (i as f32 - CURRENT as f32) * STEP_S;
            [ego_x0 + ego_speed * t - origin[0], -origin[1]]
        })
        .collect();
    let obj_xy = (0..STEPS)
        .map(|i| [-origin[0], object_y(obj_y0, obj_speed, i, 1.0) - origin[1]])
        .collect();
    let mask = |xy: Vec<[f32; 2]>| -> Vec<[f32; 2]> {
        xy.into_iter()
            .zip(&valid)
            .map(|(p, &v)| if v { p } else { [0.0; 2] })
            .collect()
    };
    let case = Case {
        id,
        step_s: STEP_S,
        current: CURRENT,
        ego: agent(1, mask(ego_xy), valid.clone(), 0.0),
        object: agent(2, mask(obj_xy), valid.clone(), std::f32::consts::FRAC_PI_2),
        others: Vec::new(),
        relation: ObjectRelation::None,
        origin_m: [f64::from(origin[0]), f64::from(origin[1])],
        map: None,
    }
    .with_map(&road_map(), &MapBudget::default());
    (case, obj_speed, obj_y0 - origin[1])
}

/// The planning example of a toy case (its object of `speed` m/s starting at `y0` m), with
/// the toy reactions as truths.
fn plan_example(
    case: &Case,
    speed: f32,
    y0: f32,
    utility: &dyn TaskUtility,
) -> Result<PlanExample, PredictorError> {
    let plans = plan_candidates(case)?;
    let x = case.object.xy_m[CURRENT][0];
    let truths = PlanKind::ALL.map(|kind| {
        let scale = match kind {
            PlanKind::Conservative => 1.2,
            PlanKind::Normal => 1.0,
            PlanKind::Aggressive => 0.6,
        };
        (CURRENT + 1..STEPS)
            .map(|s| [x, object_y(y0, speed, s, scale)])
            .collect::<Vec<_>>()
    });
    PlanExample::labelled(case, &plans, truths, utility)
}

/// `n` planning examples from `seed`, labelled by `utility` on the toy reactions. Errors only
/// if the planner rejects a case (a bug in the toy).
pub fn plan_examples(
    n: usize,
    seed: u64,
    utility: &dyn TaskUtility,
) -> Result<Vec<PlanExample>, PredictorError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let (case, speed, y0) = toy_case(format!("toy-{seed}-{i}"), &mut rng);
            plan_example(&case, speed, y0, utility)
        })
        .collect()
}

/// [`plan_examples`] with the scene of each case for a vector backbone of sizes `v`.
pub fn vector_plan_examples(
    n: usize,
    seed: u64,
    utility: &dyn TaskUtility,
    v: &VectorConfig,
) -> Result<Vec<PlanExample>, PredictorError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let (case, speed, y0) = toy_case(format!("toy-{seed}-{i}"), &mut rng);
            Ok(plan_example(&case, speed, y0, utility)?.with_scene(Scene::of_case(&case, v)?))
        })
        .collect()
}

/// `n` warning examples from `seed`: the logged (constant-speed) futures, labelled by
/// `utility`.
pub fn warning_examples(
    n: usize,
    seed: u64,
    utility: &WarningUtility,
) -> Result<Vec<WarningExample>, PredictorError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let (case, _, _) = toy_case(format!("toy-{seed}-{i}"), &mut rng);
            WarningExample::from_log(&case, utility)
        })
        .collect()
}

/// One toy case (for predictor tests that need a [`Case`]).
pub fn case(seed: u64) -> Case {
    toy_case(format!("toy-{seed}"), &mut ChaCha8Rng::seed_from_u64(seed)).0
}

/// [`warning_examples`] with the scene of each case for a vector backbone of sizes `v`.
pub fn vector_warning_examples(
    n: usize,
    seed: u64,
    utility: &WarningUtility,
    v: &VectorConfig,
) -> Result<Vec<WarningExample>, PredictorError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let (case, _, _) = toy_case(format!("toy-{seed}-{i}"), &mut rng);
            Ok(WarningExample::from_log(&case, utility)?.with_scene(Scene::of_case(&case, v)?))
        })
        .collect()
}

/// Up to `n` planning examples from the procedural generator's scenarios of `seed` (cases
/// built with their maps in the default budget; scenarios without a usable pair or with a
/// parked ego are passed over), the object's logged future as the truth under every plan,
/// labelled by `utility`; with their scenes for a vector backbone of sizes `v`. For timing
/// only.
pub fn synthetic_plan_examples(
    n: usize,
    seed: u64,
    utility: &dyn TaskUtility,
    v: Option<&VectorConfig>,
) -> Result<Vec<PlanExample>, PredictorError> {
    let config = GenerateConfig {
        seed,
        maps: MapSource::Procedural,
        background_agents: 0,
    };
    let generator = Generator::new(config, &[]).map_err(|e| PredictorError::Config {
        reason: e.to_string(),
    })?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut examples = Vec::with_capacity(n);
    for index in 0..(20 * n as u64) {
        if examples.len() == n {
            break;
        }
        let scenario = generator.scenario(index);
        let Ok(case) = build_case(&scenario, &mut rng) else {
            continue;
        };
        let case = case.with_map(&scenario.map, &MapBudget::default());
        let plans = plan_candidates(&case)?;
        if planner::is_parked(&plans) {
            continue;
        }
        let log = case.object.xy_m[case.current + 1..].to_vec();
        let example =
            PlanExample::labelled(&case, &plans, [log.clone(), log.clone(), log], utility)?;
        examples.push(match v {
            Some(v) => example.with_scene(Scene::of_case(&case, v)?),
            None => example,
        });
    }
    Ok(examples)
}

/// The first usable case of the procedural generator's scenarios of `seed`, with its map.
pub fn synthetic_case(seed: u64) -> Option<Case> {
    let config = GenerateConfig {
        seed,
        maps: MapSource::Procedural,
        background_agents: 0,
    };
    let generator = Generator::new(config, &[]).ok()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..100).find_map(|index| {
        let scenario = generator.scenario(index);
        let case = build_case(&scenario, &mut rng).ok()?;
        let plans = plan_candidates(&case).ok()?;
        (!planner::is_parked(&plans)).then(|| case.with_map(&scenario.map, &MapBudget::default()))
    })
}
