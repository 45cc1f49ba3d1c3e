//! Time of one training step (forward, loss, backward, Adam) at the paper's batch of 32, K = 6:
//! planning (three plans per example) and warning (joint), on toy crossings.

use criterion::{Criterion, criterion_group, criterion_main};
use planner::{PlanningUtility, Task, WarningUtility};
use predictor::{TrainConfig, Trainer, toy};

fn train_step(c: &mut Criterion) {
    let plans = toy::plan_examples(32, 1, &PlanningUtility::default()).expect("toy examples");
    let config = TrainConfig::default();
    let mut trainer = Trainer::for_examples(config.clone(), &plans).expect("trainer");
    c.bench_function("train_step/planning_b32_k6", |b| {
        b.iter(|| trainer.train_epoch(&plans).expect("step"))
    });
    let warnings = toy::warning_examples(32, 2, &WarningUtility::default()).expect("toy examples");
    let config = TrainConfig {
        task: Task::Warning,
        ..config
    };
    let mut trainer = Trainer::for_examples(config, &warnings).expect("trainer");
    c.bench_function("train_step/warning_b32_k6", |b| {
        b.iter(|| trainer.train_epoch(&warnings).expect("step"))
    });
}

criterion_group!(benches, train_step);
criterion_main!(benches);
