//! The open loop of `sim run`, piece by piece: the IDM reactor alone in agent-steps per second
//! (one reaction = one object stepped along one plan of 80 steps; each plan on its own, and a
//! case's three plans in one `react_each` call as `sim run` asks them), the default set's cases
//! made from the case cache against generating them, and the evaluation of the cases under
//! IDM with cv.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use planner::{Task, plan_candidates};
use reactors::{Idm, ReactorKind};
use scenarios::case::Case;
use scenarios::synth::{GenerateConfig, MapSource};
use sim::engine::dataset::{cached_case_set, synthetic_cases_at};
use sim::engine::{DEFAULT_SET_SEED, EvalSettings, PredictorSpec, default_case_set, evaluate};

/// Cases of the reactor and loop benches (a slice of the default set).
const CASES: u64 = 1_000;
/// Cases of the set-making benches.
const SET_CASES: u64 = 5_000;

fn bench_idm(c: &mut Criterion) {
    let set = default_case_set(CASES, 0).expect("default set");
    // Every (case, plan) of the set that is not a parked ego, with its plan.
    let work: Vec<(&Case, [planner::Plan; 3])> = set
        .cases
        .iter()
        .filter_map(|case| Some((case, plan_candidates(case).ok()?)))
        .collect();
    let steps: u64 = work
        .iter()
        .map(|(_, plans)| plans.iter().map(|p| p.xy_m.len() as u64).sum::<u64>())
        .sum();
    let idm = Idm::bark();
    let mut group = c.benchmark_group("idm");
    group.sample_size(10);
    // One agent-step is the object's step against one ego pose.
    group.throughput(Throughput::Elements(steps));
    group.bench_function("react_1000_cases_3_plans_one_thread", |b| {
        b.iter(|| {
            for (case, plans) in &work {
                for plan in plans {
                    let out = reactors::Reactor::react(&idm, case, plan.kind, &plan.xy_m, 0);
                    black_box(out.expect("reaction"));
                }
            }
        })
    });
    group.bench_function("react_each_1000_cases_one_thread", |b| {
        b.iter(|| {
            for (case, plans) in &work {
                let asked: Vec<_> = plans.iter().map(|p| (p.kind, p.xy_m.as_slice())).collect();
                let out = reactors::Reactor::react_each(&idm, case, &asked, 0);
                black_box(out.expect("reactions"));
            }
        })
    });
    group.finish();
}

fn bench_sets(c: &mut Criterion) {
    let config = GenerateConfig {
        seed: DEFAULT_SET_SEED,
        maps: MapSource::Procedural,
        background_agents: 0,
    };
    let indices: Vec<u64> = (0..SET_CASES).collect();
    let dir = tempfile::tempdir().expect("temporary folder");
    // Fill the cache once; every iteration below reads it.
    cached_case_set(dir.path(), config, SET_CASES, 0, String::new()).expect("cached set");
    let mut group = c.benchmark_group("default_set");
    group.sample_size(10);
    group.throughput(Throughput::Elements(SET_CASES));
    group.bench_function("generate_5000_cases_rayon", |b| {
        b.iter(|| black_box(synthetic_cases_at(config, &indices, 0, String::new())))
    });
    group.bench_function("cached_5000_cases_rayon", |b| {
        b.iter(|| {
            black_box(cached_case_set(
                dir.path(),
                config,
                SET_CASES,
                0,
                String::new(),
            ))
        })
    });
    group.finish();
}

fn bench_loop(c: &mut Criterion) {
    let settings = EvalSettings {
        task: Task::Planning,
        reactor: ReactorKind::Idm,
        seed: 0,
    };
    let set = default_case_set(CASES, settings.seed).expect("default set");
    let cv = [PredictorSpec::Cv.scorer(&settings).expect("cv")];
    let mut group = c.benchmark_group("open_loop");
    group.sample_size(10);
    group.throughput(Throughput::Elements(CASES));
    group.bench_function("evaluate_1000_cases_idm_cv_rayon", |b| {
        b.iter(|| black_box(evaluate(&set, &settings, &cv).expect("evaluation")))
    });
    group.finish();
}

criterion_group!(benches, bench_idm, bench_sets, bench_loop);
criterion_main!(benches);
