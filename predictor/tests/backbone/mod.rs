//! The vector backbone end to end on toy crossings: its shape, its frame (rotating or moving
//! the whole case rotates or moves the forecast and nothing else), masking, training that is
//! the same on any thread count, exact resumption, checkpoints that refuse the other backbone.

use std::sync::Arc;

use candle_nn::VarMap;
use planner::{PlanningUtility, Task, WarningUtility, plan_candidates};
use predictor::nn::init::{SeededInit, sorted_vars};
use predictor::nn::seed::{Stream, rng};
use predictor::{
    Backbone, LearnedPredictor, ModelConfig, Predictor, PredictorError, Scene, TipModel,
    TrainConfig, Trainer, VectorConfig, toy,
};
use scenarios::case::Case;
use scenarios::case_map::{CaseMap, MapElementKind};

use super::{no_hook, weights};

fn vector(task: Task, epochs: usize) -> TrainConfig {
    TrainConfig {
        task,
        epochs,
        batch: 8,
        seed: 42,
        backbone: Backbone::Vector,
        ..TrainConfig::default()
    }
}

fn examples(n: usize, seed: u64) -> Vec<predictor::PlanExample> {
    toy::vector_plan_examples(
        n,
        seed,
        &PlanningUtility::default(),
        &VectorConfig::default(),
    )
    .unwrap()
}

#[test]
fn the_vector_model_has_about_three_hundred_thousand_parameters() {
    let vm = VarMap::new();
    let cfg = ModelConfig::vector(Task::Planning, 6, 11, 80);
    TipModel::new(&cfg, SeededInit::var_builder(&vm, rng(1, Stream::Init))).unwrap();
    let vars = sorted_vars(&vm).unwrap();
    let count: usize = vars.iter().map(|(_, v)| v.elem_count()).sum();
    // By hand, H 64, point width 32, decoder 128, K 6, T_f 80, T_p 11 (weights + biases):
    // agents 17*32+32 + 32*64+64 + 64*64+64 = 6,848; map 9*32+32 + 2,112 + 4,160 = 6,592;
    // per attention layer 2 norms of 128 + q 4,160 + kv 8,320 + out 4,160 + norm 128 +
    // ff1 8,320 + ff2 8,256 = 33,600, three layers 100,800; final norm 128; task 160*64+64 +
    // 4,160 = 14,464; decoder 192*128+128 + 128*128+128 + 128*960+960 + 128*6+6 = 165,830.
    assert_eq!(count, 294_662);
    let names: Vec<&str> = vars.iter().map(|(n, _)| n.as_str()).collect();
    for name in [
        "agents.point1.weight",
        "map.point2.bias",
        "attention.2.kv.weight",
        "attention.0.norm_q.weight",
        "norm.bias",
        "task.hidden.weight",
        "decoder.traj.weight",
        "decoder.logits.bias",
    ] {
        assert!(names.contains(&name), "{name} in {names:?}");
    }
}

/// `case` turned by `angle` rad about the world origin and moved by `shift` m, every
/// position, heading and map point with it (invalid states stay as they are).
fn moved(case: &Case, angle: f32, shift: [f32; 2]) -> Case {
    let (c, s) = (angle.cos(), angle.sin());
    let p = |q: [f32; 2]| {
        [
            c * q[0] - s * q[1] + shift[0],
            s * q[0] + c * q[1] + shift[1],
        ]
    };
    let mut out = case.clone();
    for a in std::iter::once(&mut out.ego)
        .chain(std::iter::once(&mut out.object))
        .chain(out.others.iter_mut())
    {
        for t in 0..a.xy_m.len() {
            if a.valid[t] {
                a.xy_m[t] = p(a.xy_m[t]);
                a.heading_rad[t] += angle;
            }
        }
    }
    let map = case.map.as_deref().unwrap();
    let mut map = map.clone();
    for e in &mut map.elements {
        e.xy_m.iter_mut().for_each(|q| *q = p(*q));
    }
    out.map = Some(Arc::new(map));
    out
}

#[test]
fn turning_or_moving_the_case_turns_or_moves_the_forecast_and_nothing_else() {
    let examples = examples(16, 3);
    let mut trainer = Trainer::for_examples(vector(Task::Planning, 1), &examples).unwrap();
    trainer.fit(&examples, &mut no_hook).unwrap();
    let model = trainer.predictor("vector").unwrap();
    let case = toy::case(17);
    let (angle, shift) = (0.7f32, [30.0f32, -12.0]);
    let turned = moved(&case, angle, shift);
    let forecast = |case: &Case| {
        let plans = plan_candidates(case).unwrap();
        model.forecast_plans(case, &plans).unwrap()
    };
    let (a, b) = (forecast(&case), forecast(&turned));
    let (c, s) = (angle.cos(), angle.sin());
    let mut worst = 0f32;
    for (fa, fb) in a.iter().zip(&b) {
        for (wa, wb) in fa.weights().iter().zip(fb.weights()) {
            assert!(
                (wa - wb).abs() < 1e-6,
                "the weights do not depend on the frame"
            );
        }
        for (sa, sb) in fa.samples().iter().zip(fb.samples()) {
            for (p, q) in sa.iter().zip(sb) {
                let r = [
                    c * p[0] - s * p[1] + shift[0],
                    s * p[0] + c * p[1] + shift[1],
                ];
                worst = worst.max((r[0] - q[0]).hypot(r[1] - q[1]));
            }
        }
    }
    // f32 rounding of frames 30 m away: well under a centimetre.
    assert!(worst < 5e-3, "{worst} m");
}

#[test]
fn masked_inputs_are_counted_and_never_reach_the_forecast() {
    let examples = examples(8, 4);
    let trainer = Trainer::for_examples(vector(Task::Planning, 1), &examples).unwrap();
    let model = trainer.predictor("vector").unwrap();
    let v = VectorConfig::default();
    let mut case = toy::case(5);
    // A gap in the object's past: what an invalid step holds is never read.
    for t in 2..5 {
        case.object.valid[t] = false;
        case.object.xy_m[t] = [0.0; 2];
    }
    let plans = plan_candidates(&case).unwrap();
    let clean = model.forecast_plans(&case, &plans).unwrap();
    let mut garbage = case.clone();
    garbage.object.xy_m[3] = [1e6, -1e6];
    garbage.object.heading_rad[3] = 42.0;
    assert_eq!(model.forecast_plans(&garbage, &plans).unwrap(), clean);
    let flags = model.masked_inputs(&case).unwrap();
    assert_eq!(flags.agents_with_gaps, 1 + usize::from(!case.ego.valid[0]));
    assert!(!flags.no_lane_in_range && !flags.map_without_lanes);
    // No lane in range, a map without lanes, no map element at all: forecasts all the same.
    let edges_only = |map_lanes| {
        let mut map = case.map.as_deref().unwrap().clone();
        map.elements.retain(|e| e.kind != MapElementKind::Lane);
        map.map_lanes = map_lanes;
        map
    };
    for (map, out_of_range, without) in [
        (edges_only(2), true, false),
        (edges_only(0), false, true),
        (CaseMap::default(), false, true),
    ] {
        let mut c = case.clone();
        c.map = Some(Arc::new(map));
        let f = model.forecast_plans(&c, &plans).unwrap();
        assert!(f.iter().all(|f| {
            f.samples()
                .iter()
                .flatten()
                .all(|p| p[0].is_finite() && p[1].is_finite())
        }));
        let flags = Scene::of_case(&c, &v).unwrap().flags;
        assert_eq!(
            (flags.no_lane_in_range, flags.map_without_lanes),
            (out_of_range, without)
        );
    }
    // A case without its map cannot be masked: an error naming the case.
    let mut bare = case.clone();
    bare.map = None;
    let e = model.forecast_plans(&bare, &plans).unwrap_err();
    assert!(
        matches!(&e, PredictorError::Input { case, .. } if case == "toy-5"),
        "{e}"
    );
    assert!(e.to_string().contains("without maps"), "{e}");
}

#[test]
fn vector_training_lowers_the_loss_on_any_thread_count() {
    // Batches of 12 in shards of 5 (5 + 5 + 2): 1 and 2 threads give bitwise the same
    // weights and losses, and the accuracy term falls from the first epoch to the third.
    let examples = examples(36, 8);
    let train = |threads| {
        let config = TrainConfig {
            batch: 12,
            shard: 5,
            threads,
            ..vector(Task::Planning, 3)
        };
        let mut t = Trainer::for_examples(config, &examples).unwrap();
        t.fit(&examples, &mut no_hook).unwrap();
        (weights(&t), t.history().to_vec())
    };
    let one = train(1);
    assert_eq!(train(2), one);
    let history = &one.1;
    assert!(
        history[2].train.acc < history[0].train.acc,
        "{:?}",
        history.iter().map(|h| h.train).collect::<Vec<_>>()
    );
    // Examples without scenes are refused, naming the case.
    let bare = toy::plan_examples(4, 8, &PlanningUtility::default()).unwrap();
    let e = Trainer::for_examples(vector(Task::Planning, 1), &bare)
        .unwrap()
        .fit(&bare, &mut no_hook)
        .unwrap_err();
    assert!(
        e.to_string().contains("toy-8-0") && e.to_string().contains("scene"),
        "{e}"
    );
}

#[test]
fn a_vector_checkpoint_resumes_exactly_and_refuses_the_paper_backbone() {
    let examples = examples(24, 6);
    let dir = tempfile::tempdir().unwrap();
    let straight_path = dir.path().join("straight.safetensors");
    let mut straight = Trainer::for_examples(vector(Task::Planning, 3), &examples)
        .unwrap()
        .with_checkpoint(&straight_path);
    straight.fit(&examples, &mut no_hook).unwrap();
    let path = dir.path().join("resumed.safetensors");
    let mut first = Trainer::for_examples(vector(Task::Planning, 2), &examples)
        .unwrap()
        .with_checkpoint(&path);
    first.fit(&examples, &mut no_hook).unwrap();
    let mut resumed = Trainer::resume_as(&path, Backbone::Vector).unwrap();
    resumed.set_epochs(3).unwrap();
    resumed.fit(&examples, &mut no_hook).unwrap();
    assert_eq!(weights(&resumed), weights(&straight));
    // The sidecar says which backbone, and loading gives the live model's forecasts.
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(predictor::sidecar_path(&path)).unwrap()).unwrap();
    assert_eq!(sidecar["model"]["backbone"], "vector");
    assert_eq!(sidecar["train"]["backbone"], "vector");
    let loaded = LearnedPredictor::load(&path, "tap:v").unwrap();
    assert_eq!(loaded.backbone(), Backbone::Vector);
    assert!(loaded.needs_map());
    let case = toy::case(31);
    let plans = plan_candidates(&case).unwrap();
    assert_eq!(
        loaded.forecast_plans(&case, &plans).unwrap(),
        resumed
            .predictor("live")
            .unwrap()
            .forecast_plans(&case, &plans)
            .unwrap()
    );
    // Going on as the other backbone is refused by name, both ways.
    let Err(e) = Trainer::resume_as(&path, Backbone::Paper) else {
        panic!("a vector checkpoint went on as the paper backbone");
    };
    let text = e.to_string();
    assert!(
        text.contains("vector backbone") && text.contains("as the paper backbone"),
        "{text}"
    );
    assert!(text.ends_with("resumed.safetensors"), "{text}");
    let paper_path = dir.path().join("paper.safetensors");
    let paper = toy::plan_examples(8, 6, &PlanningUtility::default()).unwrap();
    let config = TrainConfig {
        backbone: Backbone::Paper,
        ..vector(Task::Planning, 1)
    };
    Trainer::for_examples(config, &paper)
        .unwrap()
        .with_checkpoint(&paper_path)
        .fit(&paper, &mut no_hook)
        .unwrap();
    let Err(e) = Trainer::resume_as(&paper_path, Backbone::Vector) else {
        panic!("a paper checkpoint went on as the vector backbone");
    };
    assert!(
        e.to_string()
            .contains("paper backbone cannot go on as the vector"),
        "{e}"
    );
    // A model and a training of different backbones do not make a trainer.
    let mismatch = Trainer::new(
        vector(Task::Planning, 1),
        ModelConfig::paper(Task::Planning, 6, 11, 80),
    );
    assert!(matches!(mismatch, Err(PredictorError::Config { .. })));
}

#[test]
fn the_joint_vector_model_trains_and_forecasts_every_agent() {
    let examples =
        toy::vector_warning_examples(16, 2, &WarningUtility::default(), &VectorConfig::default())
            .unwrap();
    let mut t = Trainer::for_examples(vector(Task::Warning, 1), &examples).unwrap();
    t.fit(&examples, &mut no_hook).unwrap();
    assert!(t.history()[0].train.total.is_finite());
    let model = t.predictor("tipW").unwrap();
    let f = model.forecast_joint(&toy::case(3)).unwrap();
    assert_eq!(f.weights().len(), 6);
}
