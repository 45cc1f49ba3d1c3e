//! Training, checkpoints and the learned predictor end to end, on toy crossings
//! (`predictor::toy`): resumption is exact, one seed gives one model, checkpoints load back into
//! the same forecasts, and bad checkpoints are errors that name their file.

mod backbone;

use std::collections::HashMap;

use planner::{
    AltruisticUtility, Forecast, PlanningUtility, Task, WarningUtility, plan_candidates,
};
use predictor::{
    LearnedPredictor, Predictor, PredictorError, TrainConfig, Trainer, ValidationMetrics,
    sidecar_path, toy,
};

fn small(task: Task, epochs: usize) -> TrainConfig {
    TrainConfig {
        task,
        epochs,
        batch: 8,
        seed: 42,
        ..TrainConfig::default()
    }
}

fn no_hook(
    _: &Trainer,
    _: &predictor::EpochMetrics,
) -> Result<Option<ValidationMetrics>, Box<dyn std::error::Error + Send + Sync>> {
    Ok(None)
}

/// Validation metrics holding `loss`, the rest undefined (NaN).
fn validated(loss: f64) -> ValidationMetrics {
    ValidationMetrics {
        auc_roc: f64::NAN,
        loss,
        loss_acc: f64::NAN,
        loss_task: f64::NAN,
        min_ade_m: f64::NAN,
        min_fde_m: f64::NAN,
    }
}

fn weights(t: &Trainer) -> HashMap<String, Vec<f32>> {
    t.weights()
        .unwrap()
        .into_iter()
        .map(|(k, v)| (k, v.flatten_all().unwrap().to_vec1::<f32>().unwrap()))
        .collect()
}

#[test]
fn resuming_after_two_epochs_equals_four_in_one_go() {
    let examples = toy::plan_examples(36, 7, &PlanningUtility::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();

    let straight_path = dir.path().join("straight.safetensors");
    let mut straight = Trainer::for_examples(small(Task::Planning, 4), &examples)
        .unwrap()
        .with_checkpoint(&straight_path);
    straight.fit(&examples, &mut no_hook).unwrap();
    assert_eq!(straight.epochs_done(), 4);

    // The interrupted run: the hook fails after epoch 2 (as a killed process would stop);
    // the checkpoint of epoch 2 is written first.
    let path = dir.path().join("run.safetensors");
    let mut first = Trainer::for_examples(small(Task::Planning, 4), &examples)
        .unwrap()
        .with_checkpoint(&path);
    let mut stop_after_two = |t: &Trainer, _: &predictor::EpochMetrics| {
        if t.epochs_done() == 2 {
            Err("interrupted".into())
        } else {
            // A marker loss of 1 and an undefined AUC.
            Ok(Some(validated(1.0)))
        }
    };
    let err = first.fit(&examples, &mut stop_after_two).unwrap_err();
    assert!(matches!(err, PredictorError::Hook(_)), "{err}");
    drop(first);

    let mut resumed = Trainer::resume(&path).unwrap();
    assert_eq!(resumed.epochs_done(), 2);
    assert_eq!(resumed.history().len(), 2);
    let marked = resumed.history()[0].validation.unwrap();
    assert_eq!(marked.loss, 1.0);
    // A NaN (JSON null in the sidecar) survives the round trip as NaN.
    assert!(marked.auc_roc.is_nan());
    resumed.fit(&examples, &mut no_hook).unwrap();
    assert_eq!(resumed.epochs_done(), 4);

    // Bitwise equal: same streams for shuffles and dropout, Adam's moments restored exactly.
    assert_eq!(weights(&resumed), weights(&straight));
    // The losses of epochs 1-2 went through the JSON sidecar, whose f64 parsing may be off by
    // an ulp (serde_json without `float_roundtrip`); epochs 3-4 are bitwise equal.
    for (a, b) in resumed.history().iter().zip(straight.history()) {
        for (x, y) in [(a.train.total, b.train.total), (a.train.acc, b.train.acc)] {
            assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "{x} vs {y}");
        }
    }
    assert_eq!(resumed.history()[2..], straight.history()[2..]);
    // The sidecar records the whole history.
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sidecar_path(&path)).unwrap()).unwrap();
    assert_eq!(sidecar["epochs_done"], 4);
    assert_eq!(sidecar["history"].as_array().unwrap().len(), 4);
    assert_eq!(sidecar["train"]["alpha"], 20.0);
}

#[test]
fn early_stopping_ends_training_and_a_resumed_run_stops_where_a_straight_one_does() {
    // Validation losses 5, 4, 4.5, 4.2, 4.0, 3.0 ... with patience 3: epoch 2 is the best (4),
    // epochs 3, 4 and 5 bring nothing below it (4.0 is not below 4), so training stops after
    // epoch 5 of at most 10.
    let losses = [5.0, 4.0, 4.5, 4.2, 4.0, 3.0, 2.0, 1.0, 0.5, 0.25];
    let mut by_epoch =
        |t: &Trainer, _: &predictor::EpochMetrics| Ok(Some(validated(losses[t.epochs_done() - 1])));
    let examples = toy::plan_examples(24, 9, &PlanningUtility::default()).unwrap();
    let config = TrainConfig {
        patience: Some(3),
        ..small(Task::Planning, 10)
    };
    let dir = tempfile::tempdir().unwrap();
    let mut straight = Trainer::for_examples(config.clone(), &examples).unwrap();
    straight.fit(&examples, &mut by_epoch).unwrap();
    assert_eq!(straight.epochs_done(), 5);
    assert!(straight.stops_early());
    // Interrupted after 3 epochs (to at most 3), resumed to at most 10: it stops after 5 too,
    // with the same weights.
    let path = dir.path().join("early.safetensors");
    let mut first = Trainer::for_examples(
        TrainConfig {
            epochs: 3,
            ..config.clone()
        },
        &examples,
    )
    .unwrap()
    .with_checkpoint(&path);
    first.fit(&examples, &mut by_epoch).unwrap();
    assert!(!first.stops_early());
    let mut resumed = Trainer::resume(&path).unwrap();
    resumed.set_epochs(10).unwrap();
    resumed.fit(&examples, &mut by_epoch).unwrap();
    assert_eq!(resumed.epochs_done(), 5);
    assert_eq!(weights(&resumed), weights(&straight));
    // Without a patience it runs all 10.
    let mut all = Trainer::for_examples(
        TrainConfig {
            patience: None,
            ..config
        },
        &examples,
    )
    .unwrap();
    all.fit(&examples, &mut by_epoch).unwrap();
    assert_eq!(all.epochs_done(), 10);
}

#[test]
fn one_seed_one_model_and_training_lowers_the_loss() {
    let examples = toy::plan_examples(32, 3, &AltruisticUtility::default()).unwrap();
    let config = TrainConfig {
        epochs: 6,
        ..small(Task::Altruistic, 6)
    };
    let train = |seed| {
        let mut t = Trainer::for_examples(
            TrainConfig {
                seed,
                ..config.clone()
            },
            &examples,
        )
        .unwrap();
        let before = t.evaluate_loss(&examples).unwrap();
        t.fit(&examples, &mut no_hook).unwrap();
        (before, t.evaluate_loss(&examples).unwrap(), weights(&t))
    };
    let (before, after, w1) = train(1);
    let (_, _, w1_again) = train(1);
    let (_, _, w2) = train(2);
    assert_eq!(w1, w1_again);
    assert_ne!(w1, w2);
    // 24 Adam steps on 32 toy cases: the accuracy term (m of displacement) falls.
    assert!(after.acc < before.acc, "{before:?} -> {after:?}");
    assert!((-1.0..=0.0).contains(&after.task), "{after:?}");
}

#[test]
fn the_thread_count_never_changes_the_model() {
    // Batches of 12 in shards of 5 (5 + 5 + 2, so the shards differ in size): 1, 2 and 3
    // threads give bitwise the same weights and losses.
    let examples = toy::plan_examples(36, 8, &PlanningUtility::default()).unwrap();
    let train = |threads| {
        let config = TrainConfig {
            batch: 12,
            shard: 5,
            threads,
            ..small(Task::Planning, 2)
        };
        let mut t = Trainer::for_examples(config, &examples).unwrap();
        t.fit(&examples, &mut no_hook).unwrap();
        (weights(&t), t.history().to_vec())
    };
    let one = train(1);
    assert_eq!(train(2), one);
    assert_eq!(train(3), one);
}

#[test]
fn shards_sum_to_the_batch_loss() {
    // Without dropout (so that no mask depends on the split), the first epoch's training loss
    // is that of the initial weights: the shard means weighted by shard size give the batch
    // mean, whatever the split (float rounding aside).
    let examples = toy::plan_examples(24, 9, &PlanningUtility::default()).unwrap();
    let first_loss = |shard| {
        let config = TrainConfig {
            batch: 24,
            shard,
            ..small(Task::Planning, 1)
        };
        let model = predictor::ModelConfig {
            dropout: 0.0,
            ..predictor::ModelConfig::paper(Task::Planning, config.k, 11, 80)
        };
        let mut t = Trainer::new(config, model).unwrap();
        t.fit(&examples, &mut no_hook).unwrap();
        t.history()[0].train
    };
    let whole = first_loss(24);
    for shard in [5, 8, 12] {
        let split = first_loss(shard);
        for (a, b) in [
            (split.total, whole.total),
            (split.acc, whole.acc),
            (split.task, whole.task),
        ] {
            assert!(
                (a - b).abs() < 1e-5 * b.abs().max(1.0),
                "shard {shard}: {a} vs {b}"
            );
        }
    }
    let zero = TrainConfig {
        shard: 0,
        ..TrainConfig::default()
    };
    assert!(matches!(
        Trainer::for_examples(zero, &examples),
        Err(PredictorError::Config { .. })
    ));
}

#[test]
fn a_checkpoint_loads_into_the_same_forecasts() {
    let examples = toy::plan_examples(16, 5, &PlanningUtility::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub/tip.safetensors");
    let mut trainer = Trainer::for_examples(small(Task::Planning, 1), &examples)
        .unwrap()
        .with_checkpoint(&path);
    trainer.fit(&examples, &mut no_hook).unwrap();

    let loaded = LearnedPredictor::load(&path, "tip:test").unwrap();
    assert_eq!(loaded.name(), "tip:test");
    assert_eq!(loaded.task(), Task::Planning);
    let live = trainer.predictor("live").unwrap();
    let case = toy::case(99);
    let plans = plan_candidates(&case).unwrap();
    let a = loaded.forecast_plans(&case, &plans).unwrap();
    let b = live.forecast_plans(&case, &plans).unwrap();
    assert_eq!(a, b);
    // The trainer's own model, whose variables training updated in place, agrees too (no
    // tensor derived from the weights at construction may go stale).
    let input = predictor::batch::plan_input(
        &case.id,
        &predictor::Observed::from_case(&case).unwrap(),
        &plans,
    )
    .unwrap();
    let own = trainer.model().forward(&input).unwrap().xy_m().unwrap();
    let own = own.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let loaded_xy: Vec<f32> = a
        .iter()
        .flat_map(|f| {
            f.samples()
                .iter()
                .flatten()
                .flatten()
                .copied()
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(own, loaded_xy);
    for f in &a {
        assert_eq!((f.num_samples(), f.steps()), (6, 80));
    }
    // The plan matters: forecasts under the conservative and the aggressive plan differ.
    assert_ne!(a[0], a[2]);
    // A planning model has no joint forecast.
    assert!(matches!(
        loaded.forecast_joint(&case),
        Err(PredictorError::Config { .. })
    ));
}

#[test]
fn the_warning_model_trains_saves_and_forecasts_jointly() {
    let examples = toy::warning_examples(24, 8, &WarningUtility::default()).unwrap();
    assert!(examples.iter().any(|e| e.label) && examples.iter().any(|e| !e.label));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tipw.safetensors");
    let mut trainer = Trainer::for_examples(small(Task::Warning, 2), &examples)
        .unwrap()
        .with_checkpoint(&path);
    let mut validation = |t: &Trainer, _: &predictor::EpochMetrics| {
        let v = t.evaluate_loss(&examples)?;
        Ok(Some(validated(v.total)))
    };
    trainer.fit(&examples, &mut validation).unwrap();
    assert!(trainer.history()[1].validation.unwrap().loss.is_finite());

    let p = LearnedPredictor::load(&path, "tip_w").unwrap();
    let case = toy::case(3);
    let j = p.forecast_joint(&case).unwrap();
    assert_eq!((j.num_samples(), j.steps()), (6, 80));
    // Offsets from the current positions: the first predicted step is near the current one.
    let now = case.current;
    for (_, ego, object) in j.iter() {
        let d = |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        assert!(d(ego[0], case.ego.xy_m[now]) < 30.0);
        assert!(d(object[0], case.object.xy_m[now]) < 30.0);
    }
    let plans = plan_candidates(&case).unwrap();
    assert!(p.forecast_plans(&case, &plans).is_err());
    // Planning examples are refused by a warning trainer.
    let plan_examples = toy::plan_examples(4, 1, &PlanningUtility::default()).unwrap();
    assert!(matches!(
        trainer.train_epoch(&plan_examples),
        Err(PredictorError::Config { .. })
    ));
}

#[test]
fn bad_checkpoints_are_errors_that_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nothing.safetensors");
    let err = LearnedPredictor::load(&missing, "x").unwrap_err();
    assert!(err.to_string().ends_with("nothing.json"), "{err}");

    let examples = toy::plan_examples(8, 2, &PlanningUtility::default()).unwrap();
    let path = dir.path().join("m.safetensors");
    let mut trainer = Trainer::for_examples(small(Task::Planning, 1), &examples)
        .unwrap()
        .with_checkpoint(&path);
    trainer.fit(&examples, &mut no_hook).unwrap();

    // A sidecar whose model has another K: the weights do not fit.
    let sidecar = sidecar_path(&path);
    let original = std::fs::read_to_string(&sidecar).unwrap();
    let mut meta: serde_json::Value = serde_json::from_str(&original).unwrap();
    meta["model"]["k"] = 4.into();
    std::fs::write(&sidecar, serde_json::to_vec(&meta).unwrap()).unwrap();
    let err = LearnedPredictor::load(&path, "x").unwrap_err();
    assert!(matches!(err, PredictorError::Checkpoint { .. }), "{err}");
    assert!(err.to_string().ends_with("m.safetensors"), "{err}");

    // A sidecar from another epoch than its weights (an interrupted save).
    meta["model"]["k"] = 6.into();
    meta["epochs_done"] = 3.into();
    std::fs::write(&sidecar, serde_json::to_vec(&meta).unwrap()).unwrap();
    let err = Trainer::resume(&path).err().unwrap();
    assert!(err.to_string().contains("sidecar says epoch 3"), "{err}");

    // Unknown fields and garbage are refused.
    meta["epochs_done"] = 1.into();
    meta["surprise"] = 1.into();
    std::fs::write(&sidecar, serde_json::to_vec(&meta).unwrap()).unwrap();
    assert!(LearnedPredictor::load(&path, "x").is_err());
    std::fs::write(&sidecar, &original).unwrap();
    std::fs::write(&path, b"not a safetensors file").unwrap();
    let err = LearnedPredictor::load(&path, "x").unwrap_err();
    assert!(err.to_string().contains("malformed safetensors"), "{err}");
}

#[test]
fn examples_check_their_inputs() {
    let case = toy::case(1);
    let plans = plan_candidates(&case).unwrap();
    let truth: Vec<[f32; 2]> = case.object.xy_m[case.current + 1..].to_vec();
    let truths = [truth.clone(), truth.clone(), truth.clone()];
    assert!(predictor::PlanExample::new(&case, &plans, truths.clone(), 1).is_ok());
    assert!(predictor::PlanExample::new(&case, &plans, truths.clone(), 3).is_err());
    let mut short = truths.clone();
    short[2].pop();
    assert!(predictor::PlanExample::new(&case, &plans, short, 1).is_err());
    let mut swapped = plans.clone();
    swapped.swap(0, 2);
    assert!(predictor::PlanExample::new(&case, &swapped, truths.clone(), 1).is_err());
    let mut nan = truths;
    nan[0][5] = [f32::NAN, 0.0];
    assert!(predictor::PlanExample::new(&case, &plans, nan, 1).is_err());
    let mut invalid_now = case.clone();
    invalid_now.object.valid[invalid_now.current] = false;
    assert!(matches!(
        predictor::Observed::from_case(&invalid_now),
        Err(PredictorError::Input { .. })
    ));
    // The forecast of a learned model is a valid planner forecast (weights sum to 1).
    let examples = toy::plan_examples(8, 2, &PlanningUtility::default()).unwrap();
    let trainer = Trainer::for_examples(small(Task::Planning, 1), &examples).unwrap();
    let f: Vec<Forecast> = trainer
        .predictor("p")
        .unwrap()
        .forecast_plans(&case, &plans)
        .unwrap();
    assert_eq!(f.len(), 3);
    let sum: f32 = f[1].weights().iter().sum();
    assert!((sum - 1.0).abs() < 1e-5);
}
