//! Throughput of WOMD I/O: TFRecord framing, `Scenario` decode and encode, GPUDrive JSON import,
//! on the real fixtures ([`fixtures::womd_path`]: `TIPSIM_WOMD_DIR`, or `../shared/womd/`).
//! `decode/RECORD` is the reader every command uses (one hand-written pass into the model,
//! validated); `prost_decode/RECORD` the same through prost's messages, its reference.
//! `benches/python/upb_decode.py` times Python protobuf (upb) on the same two records: compare
//! in one sitting.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use scenarios::tfrecord::{RecordReader, RecordWriter};

fn womd(rel: &str) -> PathBuf {
    fixtures::womd_path().join(rel)
}

fn bench_io(c: &mut Criterion) {
    let file = std::fs::read(womd("scenario/motion_data_one_scenario.tfrecord")).expect("fixture");
    let payload = file[12..file.len() - 4].to_vec();
    let scenario = scenarios::decode_scenario(&payload).expect("fixture decodes");
    let mut writer = RecordWriter::new(Vec::new());
    for _ in 0..16 {
        writer.write_record(&payload).unwrap();
    }
    let shard = writer.into_inner().unwrap();

    let mut group = c.benchmark_group("womd_io");
    group.throughput(Throughput::Bytes(shard.len() as u64));
    group.bench_function("tfrecord_framing_16_records", |b| {
        b.iter(|| {
            RecordReader::new(black_box(&shard[..]))
                .map(|r| r.unwrap().data.len())
                .sum::<usize>()
        })
    });
    for name in [
        "motion_data_one_scenario.tfrecord",
        "womd_scenario_input.tfrecord",
    ] {
        let file = std::fs::read(womd(&format!("scenario/{name}"))).expect("fixture");
        let record = file[12..file.len() - 4].to_vec();
        let stem = name.trim_end_matches(".tfrecord");
        group.throughput(Throughput::Bytes(record.len() as u64));
        group.bench_function(format!("decode/{stem}"), |b| {
            b.iter(|| scenarios::decode_scenario(black_box(&record)).unwrap())
        });
        group.bench_function(format!("prost_decode/{stem}"), |b| {
            b.iter(|| scenarios::decode_scenario_with_prost(black_box(&record)).unwrap())
        });
    }
    group.throughput(Throughput::Bytes(payload.len() as u64));
    group.bench_function("encode_scenario", |b| {
        b.iter(|| scenarios::encode_scenario(black_box(&scenario)))
    });
    let json = std::fs::read(womd("gpudrive-json/tests_pytest_data_test.json")).expect("fixture");
    group.throughput(Throughput::Bytes(json.len() as u64));
    group.bench_function("gpudrive_json_import", |b| {
        b.iter(|| scenarios::gpudrive::parse_scenario(black_box(&json)).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench_io);
criterion_main!(benches);
