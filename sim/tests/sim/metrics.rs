//! The decision metrics of `results.json` checked independently: `scripts/check_metrics.py`
//! recomputes every one of them from the per-case records with scikit-learn and numpy, for
//! each task (and a stratified set); and the oracle's regret is 0 while blind's is not.
//!
//! The script needs a Python with scikit-learn and numpy: `TIPSIM_PYTHON` (which `.ci/run`
//! points at its cached venv, `scripts/requirements-ci.txt`), else `python3`. Without one the
//! check says so in one line and is skipped, except under `CI`, where it fails.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{BUILT_IN, python_with, sim, text};

/// The Python that runs the check, or `None` (after saying why) when it cannot run here.
fn python() -> Option<String> {
    python_with(
        "TIPSIM_PYTHON",
        "sklearn, numpy",
        ".ci/run installs scripts/requirements-ci.txt and sets TIPSIM_PYTHON",
    )
}

/// `sim run ARGS --predictor log --predictor blind --predictor cv` into `dir/NAME.json`.
fn run(dir: &Path, name: &str, args: &[&str]) -> PathBuf {
    let out = dir.join(format!("{name}.json"));
    let mut all = vec!["run", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    all.extend_from_slice(&BUILT_IN);
    let output = sim(&all);
    assert!(output.status.success(), "{}", text(&output.stderr));
    out
}

fn read(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn metric(results: &serde_json::Value, predictor: &str, key: &str) -> f64 {
    let run = results["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["predictor"] == predictor)
        .unwrap();
    key.split('.')
        .fold(&run["metrics"], |v, k| &v[k])
        .as_f64()
        .unwrap_or_else(|| panic!("{predictor} {key}: {}", run["metrics"]))
}

#[test]
fn every_metric_agrees_with_scikit_learn_for_each_task() {
    let Some(python) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/check_metrics.py");
    let files = [
        run(
            dir.path(),
            "planning",
            &[
                "--reactor",
                "idm",
                "--default-cases",
                "3000",
                "--stratify",
                "20",
                "--stratify-pool",
                "20000",
            ],
        ),
        run(
            dir.path(),
            "altruistic",
            &[
                "--task",
                "altruistic",
                "--reactor",
                "heuristic",
                "--default-cases",
                "2000",
            ],
        ),
        run(
            dir.path(),
            "warning",
            &[
                "--task",
                "warning",
                "--reactor",
                "idm",
                "--default-cases",
                "2000",
            ],
        ),
    ];
    for file in &files {
        let out = Command::new(&python)
            .arg(&script)
            .arg(file)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}\n{}",
            text(&out.stdout),
            text(&out.stderr)
        );
        assert!(
            text(&out.stdout).contains("checks agree"),
            "{}",
            text(&out.stdout)
        );
    }
    // The script fails on a metric that is off by more than its tolerance.
    let mut bad = read(&files[0]);
    let regret = bad["runs"][2]["metrics"]["regret_mean_m"].as_f64().unwrap();
    bad["runs"][2]["metrics"]["regret_mean_m"] = (regret + 1e-5).into();
    let tampered = dir.path().join("tampered.json");
    std::fs::write(&tampered, serde_json::to_vec(&bad).unwrap()).unwrap();
    let out = Command::new(&python)
        .arg(&script)
        .arg(&tampered)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("cv: regret_mean_m"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn the_oracle_loses_nothing_and_blind_does() {
    // The oracle (log) forecasts each plan's true future, so its predicted utilities are the
    // true ones and it always chooses an optimal plan: regret 0. Blind ranks plans by their own
    // progress and loses whenever a slower plan is truly better (the contested cases).
    let dir = tempfile::tempdir().unwrap();
    for (name, args) in [
        ("idm", ["--reactor", "idm", "--default-cases", "2000"]),
        (
            "heuristic",
            ["--reactor", "heuristic", "--default-cases", "2000"],
        ),
    ] {
        let results = read(&run(dir.path(), name, &args));
        for key in ["regret_mean_m", "regret_cvar10_m", "wrong_decision_share"] {
            assert_eq!(metric(&results, "log", key), 0.0, "{name} {key}");
            assert_eq!(metric(&results, "log", &format!("contested.{key}")), 0.0);
        }
        assert!(metric(&results, "blind", "regret_mean_m") > 0.0, "{name}");
        assert!(
            metric(&results, "blind", "contested.regret_mean_m") > 0.0,
            "{name}"
        );
        assert!(results["contested"].as_u64().unwrap() > 0, "{name}");
    }
}
