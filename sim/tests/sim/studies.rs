//! End-to-end tests of the paper's studies: `sim sweep` (the files it writes, the models it
//! trains, reuse of its checkpoints, refusal of checkpoints trained otherwise) and the warning
//! task with 4 agents (the paper's appendix).

use std::path::Path;
use std::process::Output;

use crate::common::{sim, text};

pub(crate) fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// What makes a sweep tiny: one epoch on a few hundred cases.
pub(crate) const TINY: [&str; 8] = [
    "--epochs",
    "1",
    "--train-cases",
    "200",
    "--validation-cases",
    "100",
    "--eval-cases",
    "400",
];

/// A tiny sweep ([`TINY`]) into `out`, with `extra` arguments.
pub(crate) fn tiny_sweep(out: &Path, axis: &[&str], extra: &[&str]) -> Output {
    let mut args = vec!["sweep"];
    args.extend_from_slice(axis);
    args.extend_from_slice(&TINY);
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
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
    // 2 values of K x (TAP, TIP_W) x 2 seeds; the baselines (blind, cv, log) once per seed.
    assert_eq!(text(&first.stderr).matches("trained heuristic").count(), 8);
    let runs = read(&out, "runs.csv");
    assert_eq!(runs.lines().count(), 1 + 8 + 2 * 3);
    assert!(runs.starts_with("reactor,model,k,seed,alpha,k,"));
    let summary = read(&out, "summary.csv");
    assert_eq!(summary.lines().count(), 1 + 4 + 3);
    let tables = read(&out, "tables.md");
    for row in [
        "| 1 | TAP |",
        "| 1 | TIP_W |",
        "| 2 | TAP |",
        "| 2 | TIP_W |",
        "| - | blind |",
        "| - | log |",
    ] {
        assert!(tables.contains(row), "{row} missing from\n{tables}");
    }
    let json: serde_json::Value = serde_json::from_str(&read(&out, "sweep.json")).unwrap();
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8 + 2 * 3);
    for r in rows {
        let auc = r["scores"]["W"]["auc_roc"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&auc), "{r}");
        let ap = r["scores"]["W"]["average_precision"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&ap), "{r}");
        if r["model"] != "blind" {
            assert!(r["min_fde_m"].as_f64().unwrap() >= 0.0, "{r}");
        }
    }
    // The oracle's warning is exact; blind never warns (AUC 1/2).
    let of =
        |m: &str| rows.iter().find(|r| r["model"] == m).unwrap()["scores"]["W"]["auc_roc"].as_f64();
    assert_eq!(of("log"), Some(1.0));
    assert_eq!(of("blind"), Some(0.5));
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
                let auc = r["scores"][task]["auc_roc"].as_f64().unwrap();
                assert!((0.0..=1.0).contains(&auc), "{r}");
                assert!(r["scores"][task]["regret_mean_m"].as_f64().unwrap() >= 0.0);
            }
            r["model"].as_str().unwrap()
        })
        .collect();
    // Alpha 0 is TAP, once; alpha 5 trains TIP_P and TIP_Pa; then the baselines.
    assert_eq!(models, ["TAP", "TIP_P", "TIP_Pa", "blind", "cv", "log"]);
    let oracle = &json["rows"][5]["scores"]["P"];
    assert_eq!(oracle["regret_mean_m"].as_f64(), Some(0.0));
    let tables = read(&out, "tables.md");
    assert!(tables.contains("| AUC-ROC_P | AUC-ROC_Pa |"), "{tables}");
    // Table IV's TAP beside ours (IDM).
    assert!(tables.contains("| Table IV | TAP | 0 |"), "{tables}");
    assert!(tables.contains("+AUC vs blind"), "{tables}");
    assert!(out.join("alpha-idm.svg").is_file());
    // `sim report` of the folder: its tables, cell by cell, and its figure inline.
    let page = dir.path().join("sweep.html");
    let report = sim(&[
        "report",
        out.to_str().unwrap(),
        "--out",
        page.to_str().unwrap(),
    ]);
    assert!(report.status.success(), "{}", text(&report.stderr));
    let html = std::fs::read_to_string(&page).unwrap();
    let tables = read(&out, "tables.md");
    let rows: Vec<&str> = tables
        .lines()
        .filter(|l| l.starts_with("| ") && !l.contains("---"))
        .collect();
    assert!(rows.len() >= 4, "{tables}");
    for row in rows {
        let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
        let tag = if row.contains("| model |") {
            "th"
        } else {
            "td"
        };
        let html_row: String = cells
            .iter()
            .map(|c| format!("<{tag}>{}</{tag}>", c.replace('`', "")))
            .collect();
        assert!(html.contains(&html_row), "{html_row} not in the page");
    }
    let figure = read(&out, "alpha-idm.svg");
    assert!(html.contains(figure.trim()), "the figure is not inline");
    let bad = sim(&["sweep", "--alpha", "0,1", "--task", "altruistic"]);
    assert!(!bad.status.success());
    assert!(text(&bad.stderr).contains("sweep --task planning"));
}

/// `sim run --task warning` with `args`, its results.json.
fn warning_run(dir: &Path, name: &str, args: &[&str]) -> serde_json::Value {
    let out = dir.join(name);
    let mut all = vec![
        "run",
        "--task",
        "warning",
        "--predictor",
        "log",
        "--predictor",
        "cv",
        "--default-cases",
        "400",
        "--out",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let run = sim(&all);
    assert!(run.status.success(), "{}", text(&run.stderr));
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

#[test]
fn warning_with_four_agents_warns_for_any_near_object() {
    let dir = tempfile::tempdir().unwrap();
    // The same scenarios (4 background vehicles each), scored with the pair and with 4 agents.
    let pair = warning_run(dir.path(), "two.json", &["--background-agents", "4"]);
    let four = warning_run(dir.path(), "four.json", &["--agents", "4"]);
    assert!(four["data"].as_str().unwrap().contains("4 agents per case"));
    let skipped = four["skipped"]["too_few_agents"].as_u64().unwrap();
    assert!(skipped > 0 && four["cases"].as_u64().unwrap() + skipped == 400);
    let labels = |r: &serde_json::Value| -> std::collections::BTreeMap<String, u64> {
        r["runs"][0]["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                (
                    c["case_id"].as_str().unwrap().to_owned(),
                    c["label"].as_u64().unwrap(),
                )
            })
            .collect()
    };
    let (two, four_labels) = (labels(&pair), labels(&four));
    // More object agents can only add warnings: a pair warning stays a warning, and some
    // cases warn only because of another agent.
    let mut added = 0;
    for (id, &l4) in &four_labels {
        assert!(l4 >= two[id], "{id}");
        added += usize::from(l4 > two[id]);
    }
    assert!(added > 0);
    // The oracle holds every agent's truth.
    let auc =
        |r: &serde_json::Value, i: usize| r["runs"][i]["metrics"]["auc_roc"].as_f64().unwrap();
    assert_eq!(auc(&four, 0), 1.0);
    assert!(auc(&four, 1) < 1.0);
    // A joint model of 4 agents trains and is scored on the same cases.
    let model = dir.path().join("w4.safetensors");
    let m = model.to_str().unwrap();
    let train = sim(&[
        "train",
        "--task",
        "warning",
        "--agents",
        "4",
        "--epochs",
        "1",
        "--train-cases",
        "300",
        "--validation-cases",
        "100",
        "--out",
        m,
    ]);
    assert!(train.status.success(), "{}", text(&train.stderr));
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("w4.json")).unwrap())
            .unwrap();
    assert_eq!(sidecar["model"]["joint_agents"], 4);
    let tip = format!("tip:{m}");
    let scored = warning_run(
        dir.path(),
        "tip.json",
        &["--agents", "4", "--predictor", &tip],
    );
    let tip_auc = auc(&scored, 2);
    assert!((0.0..=1.0).contains(&tip_auc), "{tip_auc}");
    assert_eq!(scored["cases"], four["cases"]);
    // The pair's cases carry no others: the 4-agent model refuses them by name.
    let pair_only = sim(&[
        "run",
        "--task",
        "warning",
        "--predictor",
        &tip,
        "--default-cases",
        "20",
    ]);
    assert!(!pair_only.status.success());
    assert!(text(&pair_only.stderr).contains("needs 2 other agents"));
    let bad = sim(&["run", "--task", "planning", "--agents", "4"]);
    assert!(!bad.status.success());
    assert!(text(&bad.stderr).contains("needs the warning task"));
}

#[test]
fn tied_truths_are_counted_kept_in_the_headline_and_left_out_of_the_untied_auc() {
    // Under the heuristic the object often moves the same under two plans, so u_Pa ties at
    // the top (42% of the default set; DESIGN "Pitfalls"): such cases have no best plan. The
    // paper has no tie rule, so the headline AUC keeps them (labelled by the lowest index);
    // the untied AUC beside it leaves them out.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pa.json");
    let run = sim(&[
        "run",
        "--task",
        "altruistic",
        "--reactor",
        "heuristic",
        "--predictor",
        "log",
        "--default-cases",
        "1000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    assert!(
        text(&run.stdout).contains("tied at the top (kept in AUC-ROC, left out of \"untied\")"),
        "{}",
        text(&run.stdout)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let tied = r["runs"][0]["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| {
            let u: Vec<f64> = c["true_utilities"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let best = u.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            u.iter().filter(|&&x| x == best).count() > 1
        })
        .count();
    assert_eq!(r["tied_truths"].as_u64().unwrap() as usize, tied);
    let metrics = &r["runs"][0]["metrics"];
    assert_eq!(metrics["tied_cases"].as_u64().unwrap() as usize, tied);
    assert!(tied > 200, "{tied} of 1000");
    // Without the arbitrary labels the oracle ranks almost perfectly; with them it does not
    // (0.94 in issue 4), since a tied case's label is the tie rule's, not a preference.
    let (all, untied) = (
        metrics["auc_roc"].as_f64().unwrap(),
        metrics["auc_roc_untied"].as_f64().unwrap(),
    );
    assert!(untied > 0.98, "{untied}");
    assert!(all < untied - 0.01, "{all} vs {untied}");
}
