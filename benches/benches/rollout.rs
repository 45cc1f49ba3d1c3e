//! Closed-loop rollout throughput, simulated agent-steps per second (agents of a rollout times
//! its steps: ego and object on the default synthetic set, which has no other agents), with the
//! IDM object and a replan every second, as `sim run --closed-loop` runs it: cases over rayon's
//! pool, and on one thread.
//!
//! - `cv`: the constant-velocity predictor with the paper's planner (target: at least 1
//!   million agent-steps per second on the 2-core machine).
//! - `tip`: the candle TIP model replanning at 1 Hz. Its weights are a fresh seeded
//!   initialisation of the paper's shape (K = 6, width 32): inference costs the same whatever
//!   the weights, and the bench needs no training run.
//! - `pdm_cv`, `pdm_tip`: the same with the PDM planner (`--planner pdm`: 18 proposals and the
//!   nuPlan-style scorer; the cases carry their maps), the others replaying their logs (target
//!   with cv: at least 200,000 agent-steps per second on 2 threads). TIP is called per
//!   proposal, 18 plans in a batch at each replan.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use planner::Task;
use predictor::nn::init::SeededInit;
use predictor::nn::seed::{Stream, rng};
use predictor::{ConstantVelocity, LearnedPredictor, ModelConfig, TipModel};
use reactors::ReactorKind;
use scenarios::case_map::MapBudget;
use sim::engine::rollout::{Forecaster, OthersMode, PlannerKind, RolloutSettings};
use sim::engine::{CaseSet, default_case_set, run_closed_loop};

fn settings(planner: PlannerKind) -> RolloutSettings {
    RolloutSettings::new(Task::Planning, ReactorKind::Idm, 0, 1.0)
        .expect("planning settings")
        .with(planner, OthersMode::Log)
}

/// Agent-steps of the rollouts `forecaster` runs on `set` (parked egos are skipped).
fn agent_steps(set: &CaseSet, s: &RolloutSettings, forecaster: &Forecaster) -> u64 {
    let results = run_closed_loop(set, s, std::slice::from_ref(forecaster)).expect("rollouts run");
    results.runs[0]
        .rollouts
        .iter()
        .map(|r| {
            let case = set.cases.iter().find(|c| c.id == r.case_id).expect("case");
            ((2 + case.others.len()) * case.future_steps()) as u64
        })
        .sum()
}

fn tip_forecaster() -> Forecaster {
    let cfg = ModelConfig::paper(Task::Planning, 6, 11, 80);
    let varmap = candle_nn::VarMap::new();
    let model = TipModel::new(&cfg, SeededInit::var_builder(&varmap, rng(1, Stream::Init)))
        .expect("model builds");
    Forecaster::Model(Box::new(
        LearnedPredictor::from_model("tip:fresh".into(), Task::Planning, model)
            .expect("planning model"),
    ))
}

fn bench_group(
    c: &mut Criterion,
    name: &str,
    set: &CaseSet,
    planner: PlannerKind,
    forecaster: &Forecaster,
) {
    let s = settings(planner);
    let mut group = c.benchmark_group(format!("rollout_{name}"));
    group.sample_size(10);
    group.throughput(Throughput::Elements(agent_steps(set, &s, forecaster)));
    let forecasters = std::slice::from_ref(forecaster);
    group.bench_function(format!("{}_cases_rayon", set.cases.len()), |b| {
        b.iter(|| black_box(run_closed_loop(set, &s, forecasters).expect("runs")))
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    group.bench_function(format!("{}_cases_one_thread", set.cases.len()), |b| {
        b.iter(|| one.install(|| black_box(run_closed_loop(set, &s, forecasters).expect("runs"))))
    });
    group.finish();
}

fn bench_rollouts(c: &mut Criterion) {
    let cv = Forecaster::Model(Box::new(ConstantVelocity));
    let tip = tip_forecaster();
    let set = default_case_set(512, 0).expect("default set");
    bench_group(c, "cv", &set, PlannerKind::Paper, &cv);
    let small = default_case_set(64, 0).expect("default set");
    bench_group(c, "tip", &small, PlannerKind::Paper, &tip);
    let budget = MapBudget::default();
    let mapped = default_case_set(256, 0)
        .and_then(|s| s.with_maps(&budget))
        .expect("default set with maps");
    bench_group(c, "pdm_cv", &mapped, PlannerKind::Pdm, &cv);
    let small = default_case_set(32, 0)
        .and_then(|s| s.with_maps(&budget))
        .expect("default set with maps");
    bench_group(c, "pdm_tip", &small, PlannerKind::Pdm, &tip);
}

criterion_group!(benches, bench_rollouts);
criterion_main!(benches);
