//! Time of one planning forecast as `sim run` calls it: `LearnedPredictor::forecast_plans` on
//! one case and its three plans (K = 6): the paper's model after one epoch of training on toy
//! crossings, and the vector backbone after one epoch on cases of the procedural generator,
//! forecasting such a case with its map (the scene built from the case is part of the time).
//! Throughput is in (case, plan) pairs, so criterion's elements/s inverted is the time per
//! (case, plan).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use planner::{PlanningUtility, plan_candidates};
use predictor::{Backbone, Predictor, TrainConfig, Trainer, VectorConfig, toy};

fn inference(c: &mut Criterion) {
    let examples = toy::plan_examples(64, 3, &PlanningUtility::default()).expect("toy examples");
    let mut trainer = Trainer::for_examples(TrainConfig::default(), &examples).expect("trainer");
    trainer.train_epoch(&examples).expect("epoch");
    let predictor = trainer.predictor("tip").expect("predictor");
    let case = toy::case(5);
    let plans = plan_candidates(&case).expect("plans");
    let mut group = c.benchmark_group("inference");
    group.throughput(Throughput::Elements(3));
    group.bench_function("planning_one_case_three_plans_k6", |b| {
        b.iter(|| {
            predictor
                .forecast_plans(black_box(&case), &plans)
                .expect("forecast")
        })
    });
    let utility = PlanningUtility::default();
    let examples = toy::synthetic_plan_examples(64, 2024, &utility, Some(&VectorConfig::default()))
        .expect("synthetic examples");
    let config = TrainConfig {
        backbone: Backbone::Vector,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::for_examples(config, &examples).expect("trainer");
    trainer.train_epoch(&examples).expect("epoch");
    let vector = trainer.predictor("tap-vector").expect("predictor");
    let case = toy::synthetic_case(2023).expect("a synthetic case");
    let plans = plan_candidates(&case).expect("plans");
    group.bench_function("vector_planning_one_case_three_plans_k6", |b| {
        b.iter(|| {
            vector
                .forecast_plans(black_box(&case), &plans)
                .expect("forecast")
        })
    });
    group.finish();
}

criterion_group!(benches, inference);
criterion_main!(benches);
