//! Sharded runs: `sim run --shard I/N` and `sim merge` give the single run's bytes (planning
//! inline, warning with JSON-lines records, closed-loop rollouts), incomplete, duplicate and foreign shards are
//! refused by name with nothing written, the shard comes from Slurm's and Kubernetes' job-array
//! variables, and a plan that cannot be split is refused; a sweep's models trained in shards
//! are the unsharded sweep's, bit for bit.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::{BUILT_IN, JOB_ARRAY_VARS, checkpoints, text};
use crate::studies::tiny_sweep;

/// `sim ARGS` in `dir` with the variables `env` (and no other shard variable).
fn sim_in(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_sim"));
    // The 20,000-case runs fill the case cache: the test's folder, not the user's.
    command
        .current_dir(dir)
        .args(args)
        .env("TIPSIM_CACHE_DIR", dir.join("case-cache"));
    for var in JOB_ARRAY_VARS {
        command.env_remove(var);
    }
    command.envs(env.iter().copied());
    command.output().expect("run sim")
}

/// `sim ARGS`, which must succeed.
fn ok(dir: &Path, args: &[&str], env: &[(&str, &str)]) {
    let out = sim_in(dir, args, env);
    assert!(out.status.success(), "sim {args:?}: {}", text(&out.stderr));
}

/// `sim run` of `args` with the built-in predictors, to `out`, as `shard` when given.
fn run(dir: &Path, args: &[&str], shard: Option<&str>, out: &str) {
    let mut all = vec!["run", "--out", out];
    all.extend_from_slice(args);
    all.extend_from_slice(&BUILT_IN);
    if let Some(shard) = shard {
        all.extend_from_slice(&["--shard", shard]);
    }
    ok(dir, &all, &[]);
}

/// `sim merge SHARDS --out OUT`: its stderr when it fails, `None` when it succeeds.
fn merge(dir: &Path, shards: &[&str], out: &str) -> Option<String> {
    let mut args = vec!["merge", "--out", out];
    args.extend_from_slice(shards);
    let result = sim_in(dir, &args, &[]);
    (!result.status.success()).then(|| text(&result.stderr))
}

fn bytes(path: PathBuf) -> Vec<u8> {
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn json(path: PathBuf) -> serde_json::Value {
    serde_json::from_slice(&bytes(path)).expect("JSON")
}

#[test]
fn four_shards_merge_to_the_single_runs_bytes_and_bad_sets_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = ["--default-cases", "20000"];
    run(d, &args, None, "single.json");
    let shards = ["s0.json", "s1.json", "s2.json", "s3.json"];
    for (i, shard) in shards.iter().enumerate() {
        run(d, &args, Some(&format!("{i}/4")), shard);
    }
    // Given in any order, the merge is the single run, byte for byte.
    assert_eq!(
        merge(
            d,
            &["s2.json", "s0.json", "s3.json", "s1.json"],
            "merged.json"
        ),
        None
    );
    assert_eq!(bytes(d.join("merged.json")), bytes(d.join("single.json")));
    // Each shard holds about a quarter of the cases (20000/4 = 5000, binomial sd 61), and the
    // merged metrics are the whole set's, not one shard's: cv's AUC over every case differs
    // from its AUC over shard 0's alone (each is a ratio of pair counts over another set).
    let header = json(d.join("s0.json"))["header"].clone();
    let cases = header["cases"].as_u64().unwrap();
    assert!(cases.abs_diff(5000) < 400, "shard 0 has {cases} cases");
    assert_eq!(header["inputs"], 20000);
    // Each shard generated its own scenarios only: a quarter each, 20000 in all.
    let decoded = generated_share(d, &shards);
    assert_eq!(decoded.iter().sum::<u64>(), 20000, "{decoded:?}");
    assert!(
        decoded.iter().all(|&n| n.abs_diff(5000) < 400),
        "{decoded:?}"
    );
    assert_eq!(header["shard"], serde_json::json!({"index": 0, "count": 4}));
    assert_eq!(header["settings_hash"].as_str().unwrap().len(), 16);
    let single = json(d.join("single.json"));
    let merged_cases = single["runs"][2]["cases"].as_array().unwrap().len() as u64;
    assert_eq!(single["cases"].as_u64(), Some(merged_cases));
    assert!(merged_cases > 3 * cases, "{merged_cases} cases merged");

    // Three of four shards, a shard twice, a shard of another run: refused, naming the files,
    // and no results file written.
    let refused = |shards: &[&str], names: &[&str]| {
        let error = merge(d, shards, "refused.json").expect("the merge is refused");
        for name in names {
            assert!(error.contains(name), "{error:?} does not name {name}");
        }
        assert!(!d.join("refused.json").exists());
    };
    refused(&["s0.json", "s1.json", "s3.json"], &["2/4", "missing"]);
    refused(
        &["s0.json", "s1.json", "s1.json", "s2.json", "s3.json"],
        &["s1.json", "both shard 1/4"],
    );
    run(
        d,
        &["--default-cases", "2000", "--seed", "1"],
        Some("3/4"),
        "other.json",
    );
    refused(
        &["s0.json", "s1.json", "s2.json", "other.json"],
        &["other.json", "another run", "s0.json"],
    );
    std::fs::write(d.join("broken.json"), b"{\"header\": 1").unwrap();
    refused(&["s0.json", "broken.json"], &["broken.json"]);
    refused(&["single.json"], &["single.json", "not a shard file"]);
}

/// Each shard's inputs generated or decoded in full, checked against what it holds: every one
/// it decoded is one of its cases, a case its loop skipped, or an input that gave no case.
fn generated_share(dir: &Path, shards: &[&str]) -> Vec<u64> {
    shards
        .iter()
        .map(|name| {
            let file = json(dir.join(name));
            let decoded = file["header"]["decoded"].as_u64().unwrap();
            let held = file["header"]["cases"].as_u64().unwrap() as usize
                + file["skipped_cases"].as_array().unwrap().len()
                + file["skipped_inputs"].as_array().unwrap().len();
            assert_eq!(decoded, held as u64, "{name}");
            decoded
        })
        .collect()
}

#[test]
fn shards_of_files_decode_only_their_records_and_merge_to_the_single_runs_bytes() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 600 generated records (seed 5) in one TFRecord, and the fixture folder: two real
    // TFRecords and five GPUDrive JSON files, whose pairs the set skips in part.
    ok(
        d,
        &[
            "scenarios",
            "generate",
            "--count",
            "600",
            "--seed",
            "5",
            "--out",
            "gen.tfrecord",
        ],
        &[],
    );
    let womd = womd.to_str().unwrap();
    let args = ["--data", "gen.tfrecord", womd, "--reactor", "idm"];
    run(d, &args, None, "single.json");
    let shards = ["s0.json", "s1.json", "s2.json"];
    for (i, shard) in shards.iter().enumerate() {
        run(d, &args, Some(&format!("{i}/3")), shard);
    }
    assert_eq!(merge(d, &shards, "merged.json"), None);
    assert_eq!(bytes(d.join("merged.json")), bytes(d.join("single.json")));
    let single = json(d.join("single.json"));
    let inputs = json(d.join("s0.json"))["header"]["inputs"]
        .as_u64()
        .unwrap();
    let skipped: u64 = single["skipped"]
        .as_object()
        .unwrap()
        .values()
        .map(|n| n.as_u64().unwrap())
        .sum();
    // Every record is one case or one skip of the single run.
    assert_eq!(single["cases"].as_u64().unwrap() + skipped, inputs);
    assert!(inputs > 600, "{inputs} inputs");
    // A third of the records each (607 records, binomial sd 11.6), and no record twice.
    let decoded = generated_share(d, &shards);
    assert_eq!(decoded.iter().sum::<u64>(), inputs, "{decoded:?}");
    assert!(
        decoded.iter().all(|&n| n.abs_diff(inputs / 3) < 60),
        "{decoded:?}"
    );
}

#[test]
fn warning_shards_with_json_lines_records_merge_to_the_single_runs_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (single, sharded) = (dir.path().join("single"), dir.path().join("sharded"));
    std::fs::create_dir_all(&single).unwrap();
    std::fs::create_dir_all(&sharded).unwrap();
    let args = [
        "--task",
        "warning",
        "--agents",
        "3",
        "--default-cases",
        "3000",
        "--case-records",
        "jsonl",
    ];
    run(&single, &args, None, "results.json");
    for i in 0..3 {
        run(
            &sharded,
            &args,
            Some(&format!("{i}/3")),
            &format!("s{i}.json"),
        );
    }
    assert_eq!(
        merge(&sharded, &["s0.json", "s1.json", "s2.json"], "results.json"),
        None
    );
    for name in ["results.json", "results.cases.jsonl"] {
        assert_eq!(
            bytes(sharded.join(name)),
            bytes(single.join(name)),
            "{name}"
        );
    }
}

#[test]
fn the_shard_comes_from_slurm_or_kubernetes_variables() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = ["--default-cases", "2000"];
    let run_env = |env: &[(&str, &str)]| {
        let mut all = vec!["run"];
        all.extend_from_slice(&args);
        all.extend_from_slice(&BUILT_IN);
        sim_in(d, &all, env)
    };
    run(d, &args, Some("1/2"), "flag.json");
    // A Slurm array `--array=4-5`: task 5 is shard 1 of 2, written to the default shard name.
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "5"),
        ("SLURM_ARRAY_TASK_MIN", "4"),
        ("SLURM_ARRAY_TASK_COUNT", "2"),
    ];
    let out = run_env(&slurm);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let default_name = d.join("results.shard-1-of-2.json");
    assert_eq!(bytes(default_name.clone()), bytes(d.join("flag.json")));
    std::fs::remove_file(&default_name).unwrap();
    // A Kubernetes indexed job: JOB_COMPLETION_INDEX of TIPSIM_SHARD_COUNT.
    let out = run_env(&[("JOB_COMPLETION_INDEX", "1"), ("TIPSIM_SHARD_COUNT", "2")]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(bytes(default_name), bytes(d.join("flag.json")));
    // The flag wins over the variables.
    let mut flagged = vec!["run", "--out", "flagged.json", "--shard", "1/2"];
    flagged.extend_from_slice(&args);
    flagged.extend_from_slice(&BUILT_IN);
    ok(
        d,
        &flagged,
        &[("JOB_COMPLETION_INDEX", "0"), ("TIPSIM_SHARD_COUNT", "2")],
    );
    assert_eq!(bytes(d.join("flagged.json")), bytes(d.join("flag.json")));
    // Errors name the variable and its value.
    for (env, names) in [
        (
            vec![("JOB_COMPLETION_INDEX", "1")],
            "TIPSIM_SHARD_COUNT is not",
        ),
        (
            vec![
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
            ],
            "SLURM_ARRAY_TASK_ID=2",
        ),
        (
            vec![("SLURM_ARRAY_TASK_ID", "one")],
            "SLURM_ARRAY_TASK_ID=\"one\"",
        ),
    ] {
        let out = run_env(&env);
        assert!(!out.status.success());
        assert!(text(&out.stderr).contains(names), "{}", text(&out.stderr));
    }
    // A plan whose shards would not add up is refused: each shard would train TAP and TIP.
    let out = sim_in(d, &["run", "--shard", "0/2", "--default-cases", "100"], &[]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("named predictors"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn closed_loop_shards_merge_to_the_single_runs_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 1000 cases: one of the first 400 has a parked ego (a skip the merge must count once).
    let args = ["--closed-loop", "--default-cases", "1000"];
    run(d, &args, None, "single.json");
    for i in 0..3 {
        run(d, &args, Some(&format!("{i}/3")), &format!("s{i}.json"));
    }
    assert_eq!(
        merge(d, &["s1.json", "s2.json", "s0.json"], "merged.json"),
        None
    );
    assert_eq!(bytes(d.join("merged.json")), bytes(d.join("single.json")));
    let single = json(d.join("single.json"));
    assert_eq!(single["mode"], "closed_loop");
    assert!(single["skipped"]["parked_ego"].as_u64() >= Some(1));
    // A closed-loop shard is another run than an open-loop one.
    run(d, &["--default-cases", "1000"], Some("2/3"), "open.json");
    let error = merge(d, &["s0.json", "s1.json", "open.json"], "refused.json").unwrap();
    assert!(
        error.contains("open.json") && error.contains("another run"),
        "{error}"
    );
}

/// The axis of a tiny alpha sweep of 3 models: TAP, and TIP_P and TIP_Pa at alpha 20.
pub(crate) const THREE_MODELS: [&str; 6] = ["--alpha", "0,20", "--reactor", "idm", "--seeds", "0"];

#[test]
fn sweep_shards_train_the_models_the_unsharded_sweep_trains() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, sharded) = (dir.path().join("whole"), dir.path().join("sharded"));
    let out = tiny_sweep(&whole, &THREE_MODELS, &[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = tiny_sweep(&sharded, &THREE_MODELS, &["--shard", "0/2"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // A shard trains its models and writes no tables; models 0 and 2 of 3 are shard 0's.
    assert!(!sharded.join("tables.md").exists());
    assert_eq!(checkpoints(&sharded).len(), 2);
    // Scoring before every shard is in is refused, naming the missing model.
    let refused = tiny_sweep(&sharded, &THREE_MODELS, &["--trained"]);
    assert!(!refused.status.success());
    let message = text(&refused.stderr);
    assert!(
        message.contains("1 of the models") && message.contains(".safetensors"),
        "{message}"
    );
    assert!(!sharded.join("tables.md").exists());
    let out = tiny_sweep(&sharded, &THREE_MODELS, &["--shard", "1/2"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = tiny_sweep(&sharded, &THREE_MODELS, &["--trained"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // The same models, bit for bit, and the same tables (runs.csv and sweep.json also hold
    // the seconds each model trained, which differ).
    let (a, b) = (checkpoints(&whole), checkpoints(&sharded));
    assert_eq!(a.len(), 3);
    assert_eq!(a, b);
    for name in ["tables.md", "summary.csv"] {
        assert_eq!(bytes(sharded.join(name)), bytes(whole.join(name)), "{name}");
    }
}
