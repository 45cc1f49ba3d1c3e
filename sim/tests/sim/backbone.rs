//! The vector backbone end to end through the command line: `sim train --backbone vector`
//! (maps requested, masked inputs reported, a checkpoint of one backbone refused as the other),
//! `sim run` with its checkpoint (the cases get their maps because the model reads them, on
//! synthetic and real WOMD cases), the front door's `--backbone` refused beside named
//! predictors, and `sim sweep --backbone vector` on a small grid.

use std::path::Path;

use crate::common::{sim, text};
use crate::studies::{read, tiny_sweep};

/// `sim ARGS`, which must succeed; its stderr.
fn ok(args: &[&str]) -> String {
    let out = sim(args);
    assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
    text(&out.stderr)
}

fn results(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_vector_model_trains_runs_on_real_cases_and_refuses_the_paper_backbone() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("v.safetensors");
    let m = model.to_str().unwrap();
    let train = [
        "train",
        "--backbone",
        "vector",
        "--alpha",
        "0",
        "--epochs",
        "1",
        "--train-cases",
        "160",
        "--validation-cases",
        "60",
        "--seed",
        "3",
        "--out",
        m,
    ];
    let err = ok(&train);
    assert!(err.contains("training the vector backbone"), "{err}");
    // The masked inputs of both sets are reported (the synthetic sets have none to mask).
    assert!(
        err.contains("training set masked inputs of") && err.contains("validation set masked"),
        "{err}"
    );
    let sidecar = results(&dir.path().join("v.json"));
    assert_eq!(sidecar["model"]["backbone"], "vector");
    assert_eq!(sidecar["train"]["backbone"], "vector");

    // Going on as the paper's backbone is refused by name.
    let resume = sim(&[
        "train",
        "--backbone",
        "paper",
        "--alpha",
        "0",
        "--epochs",
        "2",
        "--train-cases",
        "160",
        "--validation-cases",
        "60",
        "--seed",
        "3",
        "--resume",
        "--out",
        m,
    ]);
    assert!(!resume.status.success());
    let e = text(&resume.stderr);
    assert!(
        e.contains("vector backbone cannot go on as the paper backbone") && e.contains(m),
        "{e}"
    );

    // Scored by `sim run`: the default set gets its maps because the model reads them.
    let out = dir.path().join("synthetic.json");
    let spec = format!("tap:{m}");
    ok(&[
        "run",
        "--predictor",
        &spec,
        "--predictor",
        "cv",
        "--default-cases",
        "120",
        "--out",
        out.to_str().unwrap(),
    ]);
    let json = results(&out);
    let runs = json["runs"].as_array().unwrap();
    assert!(runs[0]["metrics"]["min_fde_m"].as_f64().unwrap() > 0.0);
    assert_eq!(
        runs[0]["masked_inputs"]["cases"].as_u64().unwrap(),
        json["cases"].as_u64().unwrap()
    );
    assert!(runs[1].get("masked_inputs").is_none(), "cv masks nothing");

    // The front door's backbone picks the models it trains, never named ones.
    let named = sim(&["run", "--backbone", "vector", "--predictor", "cv"]);
    assert!(!named.status.success());
    assert!(
        text(&named.stderr).contains("--backbone vector chooses the backbone"),
        "{}",
        text(&named.stderr)
    );

    // On the real WOMD pairs: real maps, agents that appear late; masked and counted, never a
    // panic.
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let real = dir.path().join("real.json");
    ok(&[
        "run",
        "--predictor",
        &spec,
        "--data",
        womd.to_str().unwrap(),
        "--out",
        real.to_str().unwrap(),
    ]);
    let json = results(&real);
    let masked = &json["runs"][0]["masked_inputs"];
    assert_eq!(masked["cases"], json["cases"]);
    assert!(masked["cases"].as_u64().unwrap() >= 1, "{json}");
    assert!(masked["agents_with_gaps"].as_u64().is_some(), "{masked}");
}

#[test]
fn a_vector_sweep_trains_scores_and_reuses_its_checkpoints() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("vector");
    let axis = ["--alpha", "0,20", "--reactor", "idm", "--seeds", "0"];
    let first = tiny_sweep(&out, &axis, &["--backbone", "vector"]);
    assert!(first.status.success(), "{}", text(&first.stderr));
    // TAP at alpha 0, TIP_P and TIP_Pa at 20, each in a checkpoint named for its backbone.
    assert_eq!(text(&first.stderr).matches("trained idm").count(), 3);
    let names: Vec<String> = std::fs::read_dir(out.join("models"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".safetensors"))
        .collect();
    assert_eq!(names.len(), 3);
    assert!(
        names.iter().all(|n| n.contains("-vector-alpha")),
        "{names:?}"
    );
    let json: serde_json::Value = serde_json::from_str(&read(&out, "sweep.json")).unwrap();
    assert!(
        json["protocol"]
            .as_str()
            .unwrap()
            .starts_with("vector backbone"),
        "{}",
        json["protocol"]
    );
    let rows = json["rows"].as_array().unwrap();
    // The three models, then the baselines blind, cv and log.
    assert_eq!(rows.len(), 3 + 3);
    for r in &rows[..3] {
        for task in ["P", "Pa"] {
            let auc = r["scores"][task]["auc_roc"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&auc), "{r}");
        }
        assert!(r["min_fde_m"].as_f64().unwrap() > 0.0, "{r}");
    }
    let summary = read(&out, "summary.csv");
    // Again: every checkpoint is reused, the scores are the same.
    let again = tiny_sweep(&out, &axis, &["--backbone", "vector"]);
    assert!(again.status.success(), "{}", text(&again.stderr));
    assert_eq!(text(&again.stderr).matches("checkpoint of").count(), 3);
    assert_eq!(read(&out, "summary.csv"), summary);
}
