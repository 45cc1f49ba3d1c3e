//! End-to-end tests of `sim sweep`: the files it writes, the models it trains, reuse of its
//! checkpoints, and refusal of checkpoints trained otherwise.

use std::path::Path;
use std::process::{Command, Output};

fn sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(args)
        .output()
        .expect("run sim")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A tiny sweep (one epoch on a few hundred cases) into `out`, with `extra` arguments.
fn tiny_sweep(out: &Path, axis: &[&str], extra: &[&str]) -> Output {
    let mut args = vec!["sweep"];
    args.extend_from_slice(axis);
    args.extend_from_slice(&[
        "--epochs",
        "1",
        "--train-cases",
        "200",
        "--validation-cases",
        "100",
        "--eval-cases",
        "400",
        "--out",
        out.to_str().unwrap(),
    ]);
    args.extend_from_slice(extra);
    sim(&args)
}

#[test]
fn k_sweep_trains_tap_and_tip_per_k_and_reuses_its_checkpoints() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("k");
    let axis = [
        "--k",
        "1,2",
        "--task",
        "warning",
        "--reactor",
        "heuristic",
        "--seeds",
        "0,1",
    ];
    let first = tiny_sweep(&out, &axis, &[]);
    assert!(first.status.success(), "{}", text(&first.stderr));
    // 2 values of K x (TAP, TIP_W) x 2 seeds.
    assert_eq!(text(&first.stderr).matches("trained heuristic").count(), 8);
    let runs = read(&out, "runs.csv");
    assert_eq!(runs.lines().count(), 1 + 8);
    assert!(runs.starts_with("reactor,model,k,seed,alpha,k,"));
    let summary = read(&out, "summary.csv");
    assert_eq!(summary.lines().count(), 1 + 4);
    let tables = read(&out, "tables.md");
    for row in [
        "| 1 | TAP |",
        "| 1 | TIP_W |",
        "| 2 | TAP |",
        "| 2 | TIP_W |",
    ] {
        assert!(tables.contains(row), "{row} missing from\n{tables}");
    }
    let json: serde_json::Value = serde_json::from_str(&read(&out, "sweep.json")).unwrap();
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    for r in rows {
        let auc = r["auc"]["W"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&auc), "{r}");
        assert!(r["min_fde_m"].as_f64().unwrap() > 0.0);
    }
    let svg = read(&out, "k-heuristic.svg");
    assert!(svg.contains("number of samples K") && svg.contains("task AUC-ROC"));

    // Again with the same settings: every checkpoint is reused and the scores are the same.
    let again = tiny_sweep(&out, &axis, &[]);
    assert!(again.status.success(), "{}", text(&again.stderr));
    assert_eq!(text(&again.stderr).matches("checkpoint of").count(), 8);
    assert_eq!(read(&out, "summary.csv"), summary);

    // Other training settings never reuse those checkpoints.
    let other = tiny_sweep(&out, &axis, &["--utility-noise", "0.25"]);
    assert!(!other.status.success());
    let err = text(&other.stderr);
    assert!(
        err.contains("was trained with other settings") && err.contains(".safetensors"),
        "{err}"
    );
}

#[test]
fn alpha_sweep_scores_every_planning_model_on_both_utilities() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("alpha");
    let run = tiny_sweep(
        &out,
        &["--alpha", "0,5", "--reactor", "idm", "--seeds", "3"],
        &[],
    );
    assert!(run.status.success(), "{}", text(&run.stderr));
    let json: serde_json::Value = serde_json::from_str(&read(&out, "sweep.json")).unwrap();
    let models: Vec<&str> = json["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            for task in ["P", "Pa"] {
                let auc = r["auc"][task].as_f64().unwrap();
                assert!((0.0..=1.0).contains(&auc), "{r}");
            }
            r["model"].as_str().unwrap()
        })
        .collect();
    // Alpha 0 is TAP, once; alpha 5 trains TIP_P and TIP_Pa.
    assert_eq!(models, ["TAP", "TIP_P", "TIP_Pa"]);
    assert!(read(&out, "tables.md").contains("| AUC-ROC_P | AUC-ROC_Pa |"));
    assert!(out.join("alpha-idm.svg").is_file());
    let bad = sim(&["sweep", "--alpha", "0,1", "--task", "altruistic"]);
    assert!(!bad.status.success());
    assert!(text(&bad.stderr).contains("sweep --task planning"));
}
