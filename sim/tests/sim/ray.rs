//! The Ray driver, `scripts/ray_run.py`: 4 shards on a local cluster of 3 one-CPU workers merge
//! to the single run's bytes, and a worker killed during its task (the driver's test hook,
//! `TIPSIM_RAY_KILL_FIRST`) is retried with the same bytes at the end, while without retries
//! the run fails and writes nothing; a sweep's models trained one Ray task each are the
//! unsharded sweep's, bit for bit, and so are its tables.
//!
//! The driver needs a Python with Ray: `TIPSIM_RAY_PYTHON` (which `.ci/run` points at the venv
//! of `scripts/ray_venv.sh`), else `python3`. Without one the tests say so in one line and are
//! skipped, except under `CI`, where they fail. They run one at a time (each starts a cluster).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;

use crate::common::{BUILT_IN, JOB_ARRAY_VARS, checkpoints, python_with, text};
use crate::shard::THREE_MODELS;
use crate::studies::TINY;

/// One local cluster at a time.
static CLUSTER: Mutex<()> = Mutex::new(());

/// The run the tests shard: the built-in predictors (a sharded run needs named ones).
fn sim_args() -> Vec<&'static str> {
    let mut args = vec!["--default-cases", "4000"];
    args.extend_from_slice(&BUILT_IN);
    args
}

/// Variables that would change what the driver or a shard does, cleared for every run: the
/// kill hook here, and the job-array variables.
fn clear(command: &mut Command) {
    command.env_remove("TIPSIM_RAY_KILL_FIRST");
    for var in JOB_ARRAY_VARS {
        command.env_remove(var);
    }
}

fn ray_python() -> Option<String> {
    python_with(
        "TIPSIM_RAY_PYTHON",
        "ray",
        ".ci/run builds the venv of scripts/ray_venv.sh and sets TIPSIM_RAY_PYTHON",
    )
}

/// `scripts/ray_run.py --shards 4 --local-workers 3 --out DIR/OUT EXTRA -- SIM_ARGS` with the
/// variables `env`.
fn driver(python: &str, dir: &Path, out: &str, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let mut args = vec!["--shards", "4", "--out", out];
    args.extend_from_slice(extra);
    ray_run(python, dir, &args, &sim_args(), env)
}

/// `scripts/ray_run.py --local-workers 3 ARGS -- SIM_ARGS` in `dir` with the variables `env`.
fn ray_run(
    python: &str,
    dir: &Path,
    args: &[&str],
    sim_args: &[&str],
    env: &[(&str, &str)],
) -> Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/ray_run.py");
    let mut command = Command::new(python);
    command
        .current_dir(dir)
        .arg(script)
        .args(["--local-workers", "3"])
        .args(["--sim", env!("CARGO_BIN_EXE_sim")])
        .args(args)
        .arg("--")
        .args(sim_args);
    clear(&mut command);
    command.envs(env.iter().copied());
    command.output().expect("run scripts/ray_run.py")
}

/// The single-process run's results file in `dir`.
fn single_run(dir: &Path) -> Vec<u8> {
    let out = dir.join("single.json");
    let mut command = Command::new(env!("CARGO_BIN_EXE_sim"));
    command
        .args(["run", "--out", out.to_str().unwrap()])
        .args(sim_args());
    clear(&mut command);
    let result = command.output().expect("run sim");
    assert!(result.status.success(), "{}", text(&result.stderr));
    std::fs::read(out).unwrap()
}

fn read(path: PathBuf) -> Vec<u8> {
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_ray_driver_on_three_local_workers_gives_the_single_runs_bytes() {
    let Some(python) = ray_python() else { return };
    let _one = CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let out = driver(&python, dir.path(), "ray.json", &[], &[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(read(dir.path().join("ray.json")), single_run(dir.path()));
    // The shard files are kept beside it for a look.
    assert!(
        dir.path()
            .join("ray.json.shards/shard-3-of-4.json")
            .exists()
    );
}

#[test]
fn a_worker_killed_during_its_task_is_retried_and_the_merge_is_identical() {
    let Some(python) = ray_python() else { return };
    let _one = CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let hook = |marker: &str| format!("2:{}", d.join(marker).display());
    let killed = hook("killed");
    let out = driver(
        &python,
        d,
        "ray.json",
        &[],
        &[("TIPSIM_RAY_KILL_FIRST", &killed)],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        d.join("killed").exists(),
        "shard 2's first attempt did not run the hook"
    );
    assert_eq!(read(d.join("ray.json")), single_run(d));
    // Without retries the killed shard is lost: the driver fails and no results are written.
    let lost = hook("lost");
    let out = driver(
        &python,
        d,
        "lost.json",
        &["--max-retries", "0"],
        &[("TIPSIM_RAY_KILL_FIRST", &lost)],
    );
    assert!(!out.status.success());
    assert!(d.join("lost").exists());
    assert!(!d.join("lost.json").exists());
}

#[test]
fn the_ray_driver_trains_a_sweeps_models_one_task_each_and_scores_them() {
    let Some(python) = ray_python() else { return };
    let _one = CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep: Vec<&str> = THREE_MODELS.iter().chain(&TINY).copied().collect();
    let mut whole = vec!["sweep", "--out", "whole"];
    whole.extend_from_slice(&sweep);
    let mut command = Command::new(env!("CARGO_BIN_EXE_sim"));
    command.current_dir(d).args(&whole);
    clear(&mut command);
    let out = command.output().expect("run sim");
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = ray_run(
        &python,
        d,
        &["--sweep", "--shards", "3", "--out", "ray"],
        &sweep,
        &[],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    // The same three checkpoints, bit for bit, and the same tables.
    assert_eq!(checkpoints(&d.join("ray")).len(), 3);
    assert_eq!(checkpoints(&d.join("ray")), checkpoints(&d.join("whole")));
    for table in ["tables.md", "summary.csv"] {
        assert_eq!(
            read(d.join("ray").join(table)),
            read(d.join("whole").join(table))
        );
    }
}
