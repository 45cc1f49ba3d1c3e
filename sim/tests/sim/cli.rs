//! End-to-end tests of the `sim` binary on the real WOMD fixtures in `../shared/womd/`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{sim, text};

/// `sim scenarios inspect --json PATH`: one JSON object per scenario, and the stderr report.
fn inspect_json(path: &Path) -> (Vec<serde_json::Value>, String) {
    let out = sim(&["scenarios", "inspect", "--json", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let lines = text(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (lines, text(&out.stderr))
}

#[test]
fn inspect_json_reports_every_fixture() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = womd;
    let (lines, stderr) = inspect_json(&dir);
    assert_eq!(lines.len(), 7);
    let one = lines
        .iter()
        .find(|l| l["scenario_id"] == "637f20cafde22ff8")
        .unwrap();
    // Facts from ../shared/womd/README.md.
    assert_eq!(one["tracks"], 83);
    assert_eq!(one["tracks_by_type"]["vehicle"], 70);
    assert_eq!(one["tracks_by_type"]["pedestrian"], 10);
    assert_eq!(one["tracks_by_type"]["cyclist"], 3);
    assert_eq!(one["valid_at_current"], 50);
    assert_eq!(one["sdc"]["id"], 2406);
    assert_eq!(one["map"]["lane"]["features"], 199);
    assert_eq!(one["map"]["lane"]["points"], 10_135);
    assert_eq!(one["map_features"], 301);
    let ttp: Vec<i64> = one["tracks_to_predict"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["index"].as_i64().unwrap())
        .collect();
    assert_eq!(ttp, [72, 43, 42]);
    let input = lines
        .iter()
        .find(|l| l["scenario_id"] == "ee519cf571686d19")
        .unwrap();
    let ooi: Vec<i64> = input["objects_of_interest"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["id"].as_i64().unwrap())
        .collect();
    assert_eq!(ooi, [625, 2694]);
    // The README in the folder is neither format: left out, and said so.
    assert!(stderr.contains("left out"));
}

#[test]
fn inspect_text_names_the_interactive_pair() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let path = womd.join("gpudrive-json/tfrecord-00000-of-01000_4.json");
    let out = sim(&["scenarios", "inspect", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("scenario db4edc9bd0c9d18c"), "{stdout}");
    assert!(
        stdout.contains("objects of interest: 16 (id 18, vehicle), 79 (id 284, cyclist)"),
        "{stdout}"
    );
}

#[test]
fn corrupt_record_fails_unless_skipped() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let good = std::fs::read(womd.join("scenario/motion_data_one_scenario.tfrecord")).unwrap();
    let mut bad = good.clone();
    bad[4_000] ^= 0xff;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("three.tfrecord");
    std::fs::write(&path, [good.as_slice(), &bad, &good].concat()).unwrap();
    let path = path.to_str().unwrap();

    let out = sim(&["scenarios", "inspect", "--json", path]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "record 1 at byte {}: data CRC mismatch",
            good.len()
        )),
        "{stderr}"
    );
    assert!(stderr.contains(path), "{stderr}");

    let out = sim(&["scenarios", "inspect", "--json", "--skip-corrupt", path]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout).lines().count(), 2);
    assert!(text(&out.stderr).contains("1 corrupt records or files skipped"));
}

#[test]
fn missing_path_is_a_clear_error() {
    let out = sim(&["scenarios", "inspect", "/no/such/file.tfrecord"]);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("/no/such/file.tfrecord"));
}

/// The layering of ../shared/DESIGN.md: `scenarios` depends on no member, `reactors` and
/// `planner` only on `scenarios`, `predictor` on `planner` (never on `reactors`), nothing below
/// `predictor` compiles candle, nothing below `sim` compiles rerun, and no library depends on
/// the benchmarks or on `fixtures` (dev-only test support). Every workspace member has a row,
/// so a new crate cannot slip past.
#[test]
fn crate_layering_follows_the_design() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let forbidden: [(&str, &[&str]); 7] = [
        (
            "scenarios",
            &[
                "reactors",
                "planner",
                "predictor",
                "sim",
                "benches",
                "fixtures",
                "candle-core",
                "rerun",
            ],
        ),
        (
            "reactors",
            &[
                "planner",
                "predictor",
                "sim",
                "benches",
                "fixtures",
                "candle-core",
                "rerun",
            ],
        ),
        (
            "planner",
            &[
                "reactors",
                "predictor",
                "sim",
                "benches",
                "fixtures",
                "candle-core",
                "rerun",
            ],
        ),
        (
            "predictor",
            &["reactors", "sim", "rerun", "benches", "fixtures"],
        ),
        ("sim", &["benches", "fixtures"]),
        ("benches", &[]),
        // Dev-only test support: depends on no member and on no heavy crate.
        (
            "fixtures",
            &[
                "scenarios",
                "reactors",
                "planner",
                "predictor",
                "sim",
                "benches",
                "candle-core",
                "rerun",
            ],
        ),
    ];
    let metadata = Command::new(&cargo)
        .current_dir(&root)
        .args([
            "metadata",
            "--offline",
            "--no-deps",
            "--format-version",
            "1",
        ])
        .output()
        .expect("run cargo metadata");
    assert!(metadata.status.success(), "{}", text(&metadata.stderr));
    let metadata: serde_json::Value = serde_json::from_slice(&metadata.stdout).unwrap();
    let mut members: Vec<&str> = metadata["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    members.sort_unstable();
    let mut rows: Vec<&str> = forbidden.iter().map(|(k, _)| *k).collect();
    rows.sort_unstable();
    assert_eq!(rows, members, "every workspace member needs a layering row");
    for (krate, banned) in forbidden {
        let out = Command::new(&cargo)
            .current_dir(&root)
            .args([
                "tree",
                "--offline",
                "-q",
                "-e",
                "normal",
                "--prefix",
                "none",
                "-p",
                krate,
            ])
            .output()
            .expect("run cargo tree");
        assert!(out.status.success(), "{}", text(&out.stderr));
        let tree = text(&out.stdout);
        for line in tree.lines() {
            let name = line.split_whitespace().next().unwrap_or("");
            assert!(
                !banned.contains(&name),
                "{krate} depends on {name}:\n{tree}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// `sim run`: the evaluation loop end to end.

fn run_json(args: &[&str], threads: &str) -> (serde_json::Value, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results.json");
    let mut all = vec!["run", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let output = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(&all)
        .env("RAYON_NUM_THREADS", threads)
        // Tests leave the user's case cache alone (shard.rs tests the cache in its folder).
        .env("TIPSIM_CACHE_DIR", "")
        .output()
        .expect("run sim");
    assert!(output.status.success(), "{}", text(&output.stderr));
    let bytes = std::fs::read(&out).unwrap();
    (serde_json::from_slice(&bytes).unwrap(), bytes)
}

fn run_by_name<'a>(results: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    results["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["predictor"] == name)
        .unwrap()
}

#[test]
fn the_blind_baseline_knows_nothing_of_the_object() {
    // Planning: blind scores each plan by its own progress plus beta d_safe = 18.2 m, so its
    // predicted utilities follow the plans' progress (0.8x <= 1.0x <= 1.2x) and it forecasts
    // nothing (no accuracy).
    let (results, _) = run_json(
        &[
            "--predictor",
            "blind",
            "--predictor",
            "log",
            "--default-cases",
            "1000",
        ],
        "2",
    );
    let blind = run_by_name(&results, "blind");
    assert!(blind["metrics"]["min_ade_m"].is_null());
    assert!(blind["metrics"]["auc_roc"].as_f64().is_some());
    for case in blind["cases"].as_array().unwrap() {
        let u: Vec<f64> = case["predicted_utilities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(u[0] <= u[1] && u[1] <= u[2], "{case}");
        assert!(u[0] > 18.2 - 1e-9, "{case}");
    }
    // Altruistic: the object's progress is unknown, so every plan ties at 18.2 m and the
    // class scores are all 1/3: each pairwise AUC, and so the one-vs-one AUC, is 1/2.
    let (results, _) = run_json(
        &[
            "--task",
            "altruistic",
            "--predictor",
            "blind",
            "--default-cases",
            "1000",
        ],
        "2",
    );
    let blind = run_by_name(&results, "blind");
    assert_eq!(blind["metrics"]["auc_roc"].as_f64(), Some(0.5));
    // Warning: u_W(warn) = 0 for every case (no sample comes near): AUC 1/2.
    let (results, _) = run_json(
        &[
            "--task",
            "warning",
            "--predictor",
            "blind",
            "--default-cases",
            "1000",
        ],
        "2",
    );
    let blind = run_by_name(&results, "blind");
    assert_eq!(blind["metrics"]["auc_roc"].as_f64(), Some(0.5));
    assert!(
        blind["cases"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["score"] == 0.0)
    );
    // Closed loop: it drives, with no forecast to score (no dynamic accuracy).
    let (results, _) = run_json(
        &[
            "--closed-loop",
            "--predictor",
            "blind",
            "--default-cases",
            "50",
        ],
        "2",
    );
    let run = &results["runs"][0];
    assert_eq!(run["predictor"], "blind");
    assert!(
        run["rollouts"][0]["metrics"]["dynamic"].is_null(),
        "{}",
        run["rollouts"][0]
    );
}

#[test]
fn run_on_real_pairs_counts_what_it_skips() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    // Two paths after one `--data` (the README's `--data PATH...`): the fixtures' two folders.
    let (tfrecords, json) = (womd.join("scenario"), womd.join("gpudrive-json"));
    let (results, _) = run_json(
        &[
            "--reactor",
            "heuristic",
            "--data",
            tfrecords.to_str().unwrap(),
            json.to_str().unwrap(),
            "--predictor",
            "log",
            "--predictor",
            "cv",
        ],
        "2",
    );
    // Seven fixtures, three with an objects_of_interest pair (../shared/womd/README.md).
    assert_eq!(results["cases"], 3);
    assert_eq!(results["skipped"]["no_interactive_pair"], 4);
    assert_eq!(results["task"], "planning");
    assert_eq!(results["reactor"], "heuristic");
    for name in ["log", "cv"] {
        let run = run_by_name(&results, name);
        assert_eq!(run["cases"].as_array().unwrap().len(), 3);
        let case = &run["cases"][0];
        for key in [
            "case_id",
            "optimal_plan",
            "true_utilities",
            "predicted_utilities",
            "scores",
        ] {
            assert!(!case[key].is_null(), "{key} missing in {case}");
        }
        // Three cases cannot hold all three classes: the AUC is reported undefined, not NaN.
        assert!(run["metrics"]["auc_roc"].is_null());
        assert!(
            run["metrics"]["auc_error"]
                .as_str()
                .unwrap()
                .contains("no sample")
        );
    }
    // The oracle forecasts the truth: its utilities are the true ones, its error zero.
    let log = run_by_name(&results, "log");
    assert_eq!(log["metrics"]["min_ade_m"], 0.0);
    for case in log["cases"].as_array().unwrap() {
        assert_eq!(case["true_utilities"], case["predicted_utilities"]);
    }
}

#[test]
fn run_config_file_is_read_and_flags_override_it() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("exp.toml");
    let data = womd;
    std::fs::write(
        &config,
        format!("task = \"warning\"\nreactor = \"idm\"\npredictors = [\"cv\"]\nseed = 7\ndata = [{:?}]\n", data.to_str().unwrap()),
    )
    .unwrap();
    let (results, _) = run_json(
        &["--config", config.to_str().unwrap(), "--reactor", "log"],
        "2",
    );
    assert_eq!(results["task"], "warning");
    assert_eq!(results["reactor"], "log");
    assert_eq!(results["seed"], 7);
    let runs = results["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1);
    let case = &runs[0]["cases"][0];
    assert!(case["label"].is_u64() && case["score"].is_f64(), "{case}");

    std::fs::write(&config, "task = \"planning\"\nbogus = 1\n").unwrap();
    let out = sim(&["run", "--config", config.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("bogus"), "{}", text(&out.stderr));
}

#[test]
fn generate_is_byte_identical_whatever_the_thread_count_and_reads_back() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("synth-{threads}.tfrecord"));
        let status = Command::new(env!("CARGO_BIN_EXE_sim"))
            .args([
                "scenarios",
                "generate",
                "--count",
                "1500",
                "--seed",
                "11",
                "--maps",
                "mixed",
                "--background",
                "2",
            ])
            .args([
                "--real-maps",
                womd.join("scenario").to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(status.status.success(), "{}", text(&status.stderr));
        files.push(std::fs::read(&out).unwrap());
    }
    assert!(files[0] == files[1], "thread count changed the output");
    // The generated file passes the same reader and validation as real files.
    let path = dir.path().join("synth-1.tfrecord");
    let (lines, _) = inspect_json(&path);
    assert_eq!(lines.len(), 1500);
    assert!(
        lines
            .iter()
            .all(|l| l["steps"] == 91 && l["objects_of_interest"].as_array().unwrap().len() == 2)
    );
}

#[test]
fn run_results_do_not_depend_on_the_thread_count() {
    // A stratified set too: its pool is scored in parallel and drawn by a hash of the seed
    // and the case id, so the thread count changes nothing there either.
    let args = [
        "--reactor",
        "heuristic",
        "--default-cases",
        "600",
        "--seed",
        "3",
        "--predictor",
        "log",
        "--predictor",
        "cv",
        "--stratify",
        "5",
        "--stratify-pool",
        "4000",
    ];
    let (one, bytes_one) = run_json(&args, "1");
    let (_, bytes_two) = run_json(&args, "2");
    assert!(bytes_one == bytes_two, "thread count changed results.json");
    assert_eq!(one["seed"], 3);
    let counts: Vec<u64> = one["class_counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .collect();
    assert_eq!(counts.iter().sum::<u64>(), one["cases"].as_u64().unwrap());
    let stratified = &one["stratified"];
    assert_eq!(stratified["per_class"], 5);
    assert_eq!(
        stratified["results"]["class_counts"],
        serde_json::json!([5, 5, 5])
    );
    assert!(
        stratified["results"]["data"]
            .as_str()
            .unwrap()
            .contains("generator seed 2026")
    );
}

#[test]
fn the_oracle_ranks_plans_almost_perfectly_and_cv_does_worse() {
    // 20,000 default cases under IDM hold every class: 35 conservative (0.18%), 236 normal
    // (1.2%) since the object keeps SUMO's 1 s gap at a crossing and commits when it cannot
    // stop comfortably (before that rule: about 0.6% and 1.6%).
    let (results, _) = run_json(
        &[
            "--reactor",
            "idm",
            "--default-cases",
            "20000",
            "--predictor",
            "log",
            "--predictor",
            "cv",
        ],
        "2",
    );
    let counts: Vec<u64> = results["class_counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .collect();
    assert!(counts.iter().all(|&c| c >= 30), "{counts:?}");
    let auc = |name| {
        run_by_name(&results, name)["metrics"]["auc_roc"]
            .as_f64()
            .unwrap()
    };
    // Not exactly 1: one-vs-one AUC ranks cases by one class's softmax score, and a correct
    // decision in every case does not order those scores across cases perfectly.
    assert!(auc("log") > 0.999, "{}", auc("log"));
    assert!(
        auc("cv") < auc("log") - 0.1,
        "{} vs {}",
        auc("cv"),
        auc("log")
    );
}

#[test]
fn parked_egos_are_skipped_and_counted() {
    let (results, _) = run_json(
        &[
            "--reactor",
            "log",
            "--predictor",
            "cv",
            "--default-cases",
            "3000",
        ],
        "2",
    );
    // About 0.08% of the default pairs have an ego that barely moves (39 of 50,000).
    let parked = results["skipped"]["parked_ego"].as_u64().unwrap_or(0);
    assert!(parked >= 1, "{}", results["skipped"]);
    assert_eq!(results["cases"].as_u64().unwrap() + parked, 3000);
}

// ---------------------------------------------------------------------------------------------
// The AUC-ROC regression guard: TAP and TIP trained on a fixed-seed set, TIP's AUC-ROC checked
// against the committed baseline in tests/auc_baseline.json (which says how to update it).

fn train(dir: &Path, name: &str, alpha: &str) -> PathBuf {
    let out = dir.join(format!("{name}.safetensors"));
    let args = [
        "train",
        "--task",
        "planning",
        "--reactor",
        "idm",
        "--seed",
        "0",
        "--alpha",
        alpha,
    ];
    let sizes = [
        "--train-cases",
        "3000",
        "--validation-cases",
        "500",
        "--epochs",
        "4",
    ];
    let output = Command::new(env!("CARGO_BIN_EXE_sim"))
        .env("TIPSIM_CACHE_DIR", "")
        .args(args)
        .args(sizes)
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", text(&output.stderr));
    // One line per epoch, each with its validation metrics.
    assert_eq!(
        text(&output.stderr).matches("validation loss").count(),
        4,
        "{}",
        text(&output.stderr)
    );
    out
}

#[test]
fn tip_auc_roc_does_not_regress() {
    let dir = tempfile::tempdir().unwrap();
    let tap = train(dir.path(), "tap", "0");
    let tip = train(dir.path(), "tip", "20");
    let (results, _) = run_json(
        &[
            "--reactor",
            "idm",
            "--default-cases",
            "20000",
            "--predictor",
            "blind",
            "--predictor",
            &format!("tap:{}", tap.display()),
            "--predictor",
            &format!("tip:{}", tip.display()),
        ],
        "2",
    );
    let auc = |i: usize| results["runs"][i]["metrics"]["auc_roc"].as_f64().unwrap();
    let (blind_auc, tap_auc, tip_auc) = (auc(0), auc(1), auc(2));
    let gain = tip_auc - blind_auc;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/auc_baseline.json");
    if std::env::var_os("TIPSIM_UPDATE_BASELINE").is_some() {
        let mut baseline: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        baseline["tip_auc_roc"] = tip_auc.into();
        baseline["tap_auc_roc"] = tap_auc.into();
        baseline["blind_auc_roc"] = blind_auc.into();
        baseline["tip_gain_over_blind"] = gain.into();
        std::fs::write(
            &path,
            serde_json::to_string_pretty(&baseline).unwrap() + "\n",
        )
        .unwrap();
        return;
    }
    let baseline: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let number = |key: &str| baseline[key].as_f64().unwrap();
    let (want, want_gain, tolerance) = (
        number("tip_auc_roc"),
        number("tip_gain_over_blind"),
        number("tolerance"),
    );
    assert!(
        tip_auc >= want - tolerance,
        "TIP AUC-ROC {tip_auc:.4} fell below the baseline {want:.4} - {tolerance} (TAP: {tap_auc:.4})"
    );
    assert!(
        gain >= want_gain - tolerance,
        "TIP's gain over blind {gain:+.4} (TIP {tip_auc:.4}, blind {blind_auc:.4}) fell below the baseline {want_gain:+.4} - {tolerance}"
    );
}

#[test]
fn run_without_predictors_trains_tap_and_tip_and_compares_all() {
    // The README's main command, on small sets: log, blind, cv, and TAP and TIP trained here
    // (the front door trains 50,000 cases for up to 20 epochs; the test 400 for 2), recorded.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results.json");
    let rrd = dir.path().join("run.rrd");
    let output = sim(&[
        "run",
        "--task",
        "warning",
        "--reactor",
        "log",
        "--default-cases",
        "2000",
        "--train-cases",
        "400",
        "--validation-cases",
        "100",
        "--epochs",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--record",
        rrd.to_str().unwrap(),
        "--record-cases",
        "1",
    ]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let results: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let names: Vec<&str> = results["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["predictor"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 5, "{names:?}");
    assert_eq!(&names[..3], ["log", "blind", "cv"]);
    assert!(
        names[3].starts_with("tap:") && names[4].starts_with("tip:"),
        "{names:?}"
    );
    assert!(dir.path().join("tip-warning-log.safetensors").exists());
    assert!(dir.path().join("tip-warning-log.json").exists());
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains("tip:") && stdout.contains("AUC-ROC"),
        "{stdout}"
    );
    // The brief trainings have their panels in the recording's blueprint (a run that trains
    // nothing has none: `recording::training_and_run_recordings_...`), beside the case and the
    // warning task's one ROC plane.
    let recording = crate::recording::read(&rrd);
    let mut origins: Vec<&str> = recording
        .views
        .values()
        .map(|v| v.origin.as_str())
        .collect();
    origins.sort_unstable();
    for origin in [
        "/cases/0",
        "/roc/warning",
        "/training/loss",
        "/training/displacement_m",
        "/training/auc_roc",
        "/training/roc/warning",
    ] {
        assert!(origins.contains(&origin), "{origin} not in {origins:?}");
    }
}

#[test]
fn resumed_training_reaches_the_same_weights() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &Path, epochs: &str, resume: bool| {
        let mut args = vec![
            "train",
            "--task",
            "altruistic",
            "--reactor",
            "heuristic",
            "--seed",
            "5",
        ];
        args.extend([
            "--train-cases",
            "400",
            "--validation-cases",
            "100",
            "--epochs",
            epochs,
        ]);
        args.extend(["--out", out.to_str().unwrap()]);
        if resume {
            args.push("--resume");
        }
        let output = sim(&args);
        assert!(output.status.success(), "{}", text(&output.stderr));
    };
    let (straight, resumed) = (
        dir.path().join("straight.safetensors"),
        dir.path().join("resumed.safetensors"),
    );
    run(&straight, "3", false);
    run(&resumed, "2", false);
    run(&resumed, "3", true);
    assert!(
        std::fs::read(&straight).unwrap() == std::fs::read(&resumed).unwrap(),
        "weights differ"
    );
}

#[test]
fn closed_loop_results_do_not_depend_on_the_thread_count() {
    let args = [
        "--closed-loop",
        "--default-cases",
        "300",
        "--seed",
        "2",
        "--predictor",
        "log",
        "--predictor",
        "cv",
    ];
    let (one, bytes_one) = run_json(&args, "1");
    let (_, bytes_two) = run_json(&args, "2");
    assert!(bytes_one == bytes_two, "thread count changed results.json");
    assert_eq!(one["mode"], "closed_loop");
    assert_eq!(one["reactor"], "idm");
    assert_eq!(one["replan_s"], 1.0);
    for name in ["log", "cv"] {
        let run = run_by_name(&one, name);
        let rollouts = run["rollouts"].as_array().unwrap();
        assert_eq!(rollouts.len() as u64, one["cases"].as_u64().unwrap());
        let collisions = rollouts
            .iter()
            .filter(|r| !r["collision"].is_null())
            .count();
        assert_eq!(run["aggregates"]["collisions"], collisions as u64);
        // 8 s at 10 Hz, a replan every second: 8 choices per rollout.
        assert_eq!(rollouts[0]["chosen"].as_array().unwrap().len(), 8);
        // The paper's planner reads no map, but the score does: the default set's procedural
        // maps cover the ego from the start of every rollout (in these 300, at least the
        // first 21 of its 80 steps; all 80 in 162 of them, measured), until it drives out of
        // the map's budget.
        assert!(
            rollouts
                .iter()
                .all(|r| r["map_judged_steps"].as_u64().unwrap() > 0),
            "{name}"
        );
    }
    // The oracle knows what the IDM object will do better than constant velocity does.
    let dyn_ade = |name| run_by_name(&one, name)["aggregates"]["dynamic"]["min_ade_m"].as_f64();
    assert!(dyn_ade("log").unwrap() < dyn_ade("cv").unwrap());
}

#[test]
fn closed_loop_runs_on_real_pairs_with_their_other_agents() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = womd;
    let (results, _) = run_json(
        &[
            "--closed-loop",
            "--data",
            dir.to_str().unwrap(),
            "--predictor",
            "cv",
        ],
        "2",
    );
    // ../shared/womd/README.md: three of the seven scenarios hold a usable
    // objects_of_interest pair (as the open-loop test counts).
    assert_eq!(results["cases"], 3);
    let run = run_by_name(&results, "cv");
    for r in run["rollouts"].as_array().unwrap() {
        // Real scenes have other agents: the closest of them is measured.
        assert!(r["min_distance_other_m"].as_f64().is_some(), "{r}");
    }
}

#[test]
fn closed_loop_refuses_warning_and_the_heuristic() {
    for (flag, value, says) in [
        (
            "--task",
            "warning",
            "the warning task chooses no plan for the ego to drive",
        ),
        (
            "--reactor",
            "heuristic",
            "the heuristic reactor cannot drive a closed-loop rollout",
        ),
    ] {
        let out = sim(&[
            "run",
            "--closed-loop",
            flag,
            value,
            "--predictor",
            "cv",
            "--default-cases",
            "5",
        ]);
        assert!(!out.status.success());
        assert!(text(&out.stderr).contains(says), "{}", text(&out.stderr));
    }
}

#[test]
fn the_pdm_planner_writes_the_closed_loop_score_fields() {
    let (results, _) = run_json(
        &[
            "--closed-loop",
            "--planner",
            "pdm",
            "--others",
            "idm",
            "--default-cases",
            "30",
            "--predictor",
            "log",
            "--predictor",
            "aggressive",
        ],
        "2",
    );
    assert_eq!(results["planner"], "pdm");
    assert_eq!(results["others"], "idm");
    let oracle = run_by_name(&results, "log");
    for r in oracle["rollouts"].as_array().unwrap() {
        for key in ["case_id", "collided", "at_fault_collision", "unavoidable"] {
            assert!(!r[key].is_null(), "{key} in {r}");
        }
        let score = r["score"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&score), "{score}");
        let d = r["min_box_distance_m"].as_f64().unwrap();
        assert_eq!(d <= 0.0, r["collided"].as_bool().unwrap(), "{r}");
    }
    let a = &oracle["aggregates"];
    let mean = a["score_mean"].as_f64().unwrap();
    let ci = a["score_ci95"].as_array().unwrap();
    assert!(ci[0].as_f64().unwrap() <= mean && mean <= ci[1].as_f64().unwrap());
    assert!(a["at_fault_collision_rate"].as_f64().is_some());
    // The oracle has no difference from itself; the always-aggressive policy has one.
    assert!(oracle["vs_oracle"].is_null());
    let vs = &run_by_name(&results, "aggressive")["vs_oracle"]["score"];
    assert!(vs["mean"].as_f64().is_some(), "{vs}");
}

#[test]
fn closed_loop_options_need_the_closed_loop_and_known_names() {
    for (args, says) in [
        (
            vec!["--planner", "pdm"],
            "--planner, --others and --replan-s set up closed-loop runs: add --closed-loop",
        ),
        (
            vec!["--closed-loop", "--planner", "pdn"],
            "unknown planner `pdn` (expected one of: paper, pdm)",
        ),
        (
            vec!["--closed-loop", "--others", "replay"],
            "unknown others mode `replay` (expected one of: log, idm)",
        ),
    ] {
        let mut all = vec!["run", "--predictor", "cv", "--default-cases", "5"];
        all.extend(args);
        let out = sim(&all);
        assert!(!out.status.success());
        assert!(text(&out.stderr).contains(says), "{}", text(&out.stderr));
    }
}
