//! Synthetic pair generation throughput, scenarios per second: one scenario at a time on one
//! thread, and batches of 1,024 over rayon's pool (as `sim scenarios generate` runs it).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;
use scenarios::synth::{GenerateConfig, Generator, MapSource};

fn bench_generate(c: &mut Criterion) {
    let config = |maps| GenerateConfig {
        seed: 7,
        maps,
        background_agents: 0,
    };
    let procedural =
        Generator::new(config(MapSource::Procedural), &[]).expect("procedural generator");
    let mut group = c.benchmark_group("generate");
    group.throughput(Throughput::Elements(1));
    let mut index = 0u64;
    group.bench_function("procedural_one_thread", |b| {
        b.iter(|| {
            index += 1;
            black_box(procedural.scenario(index))
        })
    });
    group.throughput(Throughput::Elements(1024));
    group.bench_function("procedural_batch_1024_rayon", |b| {
        b.iter(|| {
            (0..1024u64)
                .into_par_iter()
                .map(|i| procedural.scenario(i))
                .collect::<Vec<_>>()
        })
    });
    let womd = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/womd/scenario");
    let real: Vec<_> = std::fs::read_dir(&womd)
        .expect("real WOMD fixtures")
        .filter_map(|e| e.ok())
        .flat_map(|e| scenarios::ScenarioReader::open(&e.path()).expect("fixture opens"))
        .map(|s| s.expect("fixture decodes").value)
        .collect();
    let real_gen = Generator::new(config(MapSource::Real), &real).expect("real-map generator");
    group.bench_function("real_maps_batch_1024_rayon", |b| {
        b.iter(|| {
            (0..1024u64)
                .into_par_iter()
                .map(|i| real_gen.scenario(i))
                .collect::<Vec<_>>()
        })
    });
    group.finish();
}

criterion_group!(benches, bench_generate);
criterion_main!(benches);
