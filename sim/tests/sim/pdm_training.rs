//! Task-informed training for the `pdm` planner (issue 16): the surrogate of the planner's score
//! against the planner's own scorer, and the closed-loop score of a small fixed-seed TIP
//! against its committed baseline (`tests/closed_loop_baseline.json`, which says how to update
//! it).

use std::path::Path;

use planner::cls::collision::TrackClass;
use predictor::pdm_score::{PdmChecks, proposal_checks, soft_pdm_scores_of};
use sim::engine::rollout::policy::forecasts::Track;
use sim::engine::rollout::policy::pdm::score::{Hypothesis, Scored, geometry_of, score_proposals};
use sim::engine::rollout::{EgoPose, Pose};

use std::process::Command;

const DT_S: f32 = 0.1;
/// Half length and half width of both cars, m.
const HALF_M: [f32; 2] = [2.25, 1.0];

/// The ego driving along +x from the origin at `v0` m/s now, then at `v` m/s (80 steps).
fn proposal(v0: f32, v: f32) -> (Vec<EgoPose>, Vec<f32>) {
    let poses: Vec<EgoPose> = (0..=80)
        .map(|t| {
            let x = v * DT_S * t as f32;
            EgoPose {
                xy_m: [x, 0.0],
                heading_rad: 0.0,
                route_s_m: x,
                lateral_m: 0.0,
                lateral_slope: 0.0,
            }
        })
        .collect();
    let speeds = std::iter::once(v0)
        .chain(std::iter::repeat_n(v, 80))
        .collect();
    (poses, speeds)
}

/// A car driving along +x at `speed` m/s from `x0`, `y` to the left, now first.
fn car(x0: f32, y: f32, speed: f32) -> Track {
    Track {
        class: TrackClass::Vehicle,
        half_m: HALF_M,
        poses: (0..=80)
            .map(|t| {
                Some(Pose {
                    xy_m: [x0 + speed * DT_S * t as f32, y],
                    heading_rad: 0.0,
                })
            })
            .collect(),
    }
}

#[test]
fn the_surrogate_is_the_planners_score_in_the_limit_of_a_sharp_sigmoid() {
    // Proposals at 0 to 15 m/s from 8 m/s now; a car ahead in the ego's lane (the geometry in
    // which the surrogate's departures vanish: parallel boxes, an at-fault rear-end, the car
    // ahead) at several gaps and speeds, and one in the next lane. The exact scores come from
    // the planner's own scorer, the surrogate's inputs from the function the training examples
    // use (geometry_of).
    let made: Vec<_> = [0.0, 3.0, 6.0, 9.0, 12.0, 15.0]
        .iter()
        .map(|&v| proposal(8.0, v))
        .collect();
    let proposals: Vec<Scored> = made
        .iter()
        .map(|(poses, speeds)| Scored::new(poses, speeds[0], None, HALF_M, DT_S))
        .collect();
    let (mut zeroed, mut ttc_only, mut compared) = (0, 0, 0);
    for (x0, y, speed) in [
        (12.0, 0.0, 0.0),
        (25.0, 0.0, 0.0),
        (25.0, 0.0, 4.0),
        (40.0, 0.0, 6.0),
        (60.0, 0.0, 2.0),
        (20.0, 3.5, 0.0),
    ] {
        let object = car(x0, y, speed);
        let hypotheses: Vec<Vec<Hypothesis>> = proposals
            .iter()
            .map(|_| {
                vec![Hypothesis {
                    weight: 1.0,
                    tracks: vec![&object],
                }]
            })
            .collect();
        let exact = score_proposals(&proposals, &hypotheses, HALF_M, DT_S, 20).scores;
        // The surrogate: the object's samples from step 1 on, relative to its start.
        let origin = object.poses[0].unwrap().xy_m;
        let sample: Vec<[f32; 2]> = object.poses[1..]
            .iter()
            .map(|p| {
                let p = p.unwrap().xy_m;
                [p[0] - origin[0], p[1] - origin[1]]
            })
            .collect();
        let per: Vec<_> = proposals
            .iter()
            .map(|p| {
                let g = geometry_of(p, DT_S);
                let fixed = [g.multiplier, g.progress_m, g.comfort];
                (proposal_checks(&g, origin, DT_S, false), fixed)
            })
            .collect();
        let checks = PdmChecks::new(&[per], &[[2.0 * HALF_M[0], 2.0 * HALF_M[1]]]).unwrap();
        let n = proposals.len();
        let soft =
            soft_pdm_scores_of(&checks, &vec![vec![sample]; n], &vec![vec![1.0]; n], 1e-4).unwrap();
        for (i, (s, e)) in soft.iter().zip(&exact).enumerate() {
            assert!(
                (s - e).abs() < 1e-4,
                "car at {x0} m, {y} m, {speed} m/s: proposal {i} surrogate {s} exact {e}"
            );
            compared += 1;
            // What the comparison covered: a collision (score 0), a TTC violation alone
            // (score at most 7/12 with a non-zero score).
            if *e == 0.0 {
                zeroed += 1;
            } else if *e < 7.5 / 12.0 {
                ttc_only += 1;
            }
        }
    }
    assert_eq!(compared, 36);
    assert!(zeroed >= 3 && ttc_only >= 1, "{zeroed} {ttc_only}");
}

/// The closed-loop score of TAP and TIP trained for the pdm planner by `sim run` itself.
#[test]
fn pdm_tip_closed_loop_score_does_not_regress() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results.json");
    let output = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args([
            "run",
            "--closed-loop",
            "--planner",
            "pdm",
            "--reactor",
            "idm",
            "--seed",
            "0",
            "--default-cases",
            "60",
            "--train-cases",
            "300",
            "--validation-cases",
            "60",
            "--epochs",
            "2",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "{stderr}");
    let results: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert!(stderr.contains("pdm proposals"), "{stderr}");
    let runs = results["runs"].as_array().unwrap();
    let names: Vec<&str> = runs
        .iter()
        .map(|r| r["predictor"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 5, "{names:?}");
    let score = |prefix: &str| {
        runs.iter()
            .find(|r| r["predictor"].as_str().unwrap().starts_with(prefix))
            .map(|r| r["aggregates"]["score_mean"].as_f64().unwrap())
            .unwrap()
    };
    let (tip, tap, cv, log) = (score("tip:"), score("tap:"), score("cv"), score("log"));
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/closed_loop_baseline.json");
    if std::env::var_os("TIPSIM_UPDATE_BASELINE").is_some() {
        let mut baseline: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        baseline["tip_score"] = tip.into();
        baseline["tap_score"] = tap.into();
        baseline["cv_score"] = cv.into();
        baseline["log_score"] = log.into();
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
    let (want, tolerance) = (number("tip_score"), number("tolerance"));
    assert!(
        tip >= want - tolerance,
        "TIP's closed-loop score {tip:.4} fell below the baseline {want:.4} - {tolerance} (TAP {tap:.4}, cv {cv:.4}, log {log:.4})"
    );
}

#[test]
fn the_open_loop_of_the_proposals_scores_the_oracle_perfect_and_draws_the_scatter() {
    // `sim proposals` on 30 cases: the oracle's scores are the truth, so its per-case AUC-ROC
    // is 1, its regret 0 and it never chooses wrong; the others' regret is a difference of
    // scores in [0, 1]. With a closed-loop results file of the same predictors, the rank
    // correlation is printed and the scatter drawn (here with no trained model: none to rank).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("open.json");
    let sim = |args: &[&str]| {
        let output = Command::new(env!("CARGO_BIN_EXE_sim"))
            .args(args)
            .env("RAYON_NUM_THREADS", "2")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(output.status.success(), "{stderr}");
        String::from_utf8_lossy(&output.stdout).into_owned()
    };
    let predictors = [
        "--predictor",
        "log",
        "--predictor",
        "blind",
        "--predictor",
        "cv",
    ];
    let mut args = vec![
        "proposals",
        "--default-cases",
        "30",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(predictors);
    sim(&args);
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let row = |i: usize, key: &str| rows[i][key].as_f64().unwrap();
    assert_eq!(rows[0]["predictor"], "log");
    assert_eq!(
        (
            row(0, "auc_roc"),
            row(0, "mean_regret"),
            row(0, "wrong_choices")
        ),
        (1.0, 0.0, 0.0)
    );
    assert!(row(0, "ranked_cases") >= 1.0);
    for i in 1..3 {
        let r = row(i, "mean_regret");
        assert!((0.0..=1.0).contains(&r), "{rows}");
    }
    let closed = dir.path().join("closed.json");
    let mut run = vec![
        "run",
        "--closed-loop",
        "--planner",
        "pdm",
        "--default-cases",
        "30",
        "--out",
        closed.to_str().unwrap(),
    ];
    run.extend(predictors);
    sim(&run);
    let figure = dir.path().join("s.svg");
    args.extend([
        "--closed",
        closed.to_str().unwrap(),
        "--figure",
        figure.to_str().unwrap(),
    ]);
    let stdout = sim(&args);
    assert!(stdout.contains("0 trained models"), "{stdout}");
    assert!(
        std::fs::read_to_string(&figure)
            .unwrap()
            .starts_with("<svg")
    );
}
