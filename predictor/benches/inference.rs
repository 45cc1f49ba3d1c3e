//! Time of one planning forecast as `sim run` calls it: `LearnedPredictor::forecast_plans` on
//! one case and its three plans (K = 6): the paper's model after one epoch of training on toy
//! crossings, and the vector backbone after one epoch on cases of the procedural generator,
//! forecasting such a case with its map (the scene built from the case is part of the time).
//! Each on the host pass (`Pass::Host`, what the predictor runs) and, as the reference in the
//! same sitting, through candle's graph (`Pass::Graph`, the same forecasts bit for bit).
//! Throughput is in (case, plan) pairs, so criterion's elements/s inverted is the time per
//! (case, plan).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use planner::{PlanningUtility, plan_candidates};
use predictor::{Backbone, Pass, TrainConfig, Trainer, VectorConfig, toy};

fn inference(c: &mut Criterion) {
    let examples = toy::plan_examples(64, 3, &PlanningUtility::default()).expect("toy examples");
    let mut trainer = Trainer::for_examples(TrainConfig::default(), &examples).expect("trainer");
    trainer.train_epoch(&examples).expect("epoch");
    let paper = trainer.predictor("tip").expect("predictor");
    let paper_case = toy::case(5);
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
    let vector_case = toy::synthetic_case(2023).expect("a synthetic case");
    let mut group = c.benchmark_group("inference");
    group.throughput(Throughput::Elements(3));
    for (name, predictor, case) in [
        ("planning_one_case_three_plans_k6", &paper, &paper_case),
        (
            "vector_planning_one_case_three_plans_k6",
            &vector,
            &vector_case,
        ),
    ] {
        let plans = plan_candidates(case).expect("plans");
        for (pass, suffix) in [(Pass::Host, ""), (Pass::Graph, "_graph")] {
            group.bench_function(format!("{name}{suffix}"), |b| {
                b.iter(|| {
                    predictor
                        .forecast_plans_with(black_box(case), &plans, pass)
                        .expect("forecast")
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, inference);
criterion_main!(benches);
