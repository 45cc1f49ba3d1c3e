//! Time of one training step (forward, loss, backward, Adam) at K = 6 on toy crossings:
//! planning (three plans per example) at the paper's batch of 32 on one thread, and at batch
//! 96 on one and on two threads (the PyTorch comparison in `benches/results/speed.md`);
//! warning (joint) at batch 32; all in the default shards of 16 examples. The vector backbone
//! at batch 32 (one thread) and 96 (two threads) on examples of the procedural generator's
//! scenarios with their maps (as full as the default set's; the PyTorch reference
//! `benches/pytorch/vector_train_step.py` has the same sizes). Throughput is in examples.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use planner::{PlanningUtility, Task, WarningUtility};
use predictor::{Backbone, PlanExample, TrainConfig, Trainer, VectorConfig, toy};

fn planning(c: &mut Criterion, name: &str, plans: &[PlanExample], config: TrainConfig) {
    let mut trainer = Trainer::for_examples(config, plans).expect("trainer");
    let mut group = c.benchmark_group("train_step");
    group.throughput(Throughput::Elements(plans.len() as u64));
    group.bench_function(name, |b| {
        b.iter(|| trainer.train_epoch(plans).expect("step"))
    });
    group.finish();
}

fn train_step(c: &mut Criterion) {
    let utility = PlanningUtility::default();
    let plans32 = toy::plan_examples(32, 1, &utility).expect("toy examples");
    planning(c, "planning_b32_k6", &plans32, TrainConfig::default());
    let plans96 = toy::plan_examples(96, 1, &utility).expect("toy examples");
    for threads in [1, 2] {
        let config = TrainConfig {
            batch: 96,
            threads,
            ..TrainConfig::default()
        };
        let name = format!("planning_b96_k6_threads{threads}");
        planning(c, &name, &plans96, config);
    }
    let v = VectorConfig::default();
    for (batch, threads) in [(32, 1), (96, 2)] {
        let examples = toy::synthetic_plan_examples(batch, 2024, &utility, Some(&v))
            .expect("synthetic examples");
        let config = TrainConfig {
            batch,
            threads,
            backbone: Backbone::Vector,
            ..TrainConfig::default()
        };
        let name = format!("vector_planning_b{batch}_k6_threads{threads}");
        planning(c, &name, &examples, config);
    }
    let warnings = toy::warning_examples(32, 2, &WarningUtility::default()).expect("toy examples");
    let config = TrainConfig {
        task: Task::Warning,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::for_examples(config, &warnings).expect("trainer");
    let mut group = c.benchmark_group("train_step");
    group.throughput(Throughput::Elements(32));
    group.bench_function("warning_b32_k6", |b| {
        b.iter(|| trainer.train_epoch(&warnings).expect("step"))
    });
    group.finish();
}

criterion_group!(benches, train_step);
criterion_main!(benches);
