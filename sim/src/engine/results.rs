//! `results.json`: what a run measured, per predictor and per case, and its printed table.

use std::collections::BTreeMap;
use std::path::Path;

use planner::{Accuracy, AccuracyMean, Task, binary_auc, ovo_macro_auc, top_is_tied};
use predictor::SceneCounts;
use reactors::ReactorKind;
use scenarios::case::{PlanKind, SkipReason};
use serde::Serialize;

/// A planning-task case as one predictor saw it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanCaseRecord {
    /// Case id.
    pub case_id: String,
    /// Ground-truth optimal plan: 0 conservative, 1 normal, 2 aggressive.
    pub optimal_plan: usize,
    /// True utility of each plan, m.
    pub true_utilities: [f64; 3],
    /// Predicted utility of each plan, m.
    pub predicted_utilities: [f64; 3],
    /// Class scores (softmax of the predicted utilities) used for the AUC.
    pub scores: [f64; 3],
    /// Accuracy of the forecasts against the truth, averaged over the three plans (`None` for
    /// the blind baseline, which forecasts nothing).
    #[serde(skip)]
    pub accuracy: Option<Accuracy>,
}

/// A warning-task case as one predictor saw it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WarningCaseRecord {
    /// Case id.
    pub case_id: String,
    /// 1 when the true future comes closer than d_warn, else 0.
    pub label: u8,
    /// u_W(warn) under the forecast: the binary AUC's score.
    pub score: f64,
    /// Accuracy of the joint forecast (mean over ego and object; `None` for the blind
    /// baseline).
    #[serde(skip)]
    pub accuracy: Option<Accuracy>,
}

/// One case of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum CaseRecord {
    /// Planning or altruistic task.
    Plan(PlanCaseRecord),
    /// Warning task.
    Warning(WarningCaseRecord),
}

impl CaseRecord {
    /// The forecast's accuracy on this case (`None` without a forecast).
    pub fn accuracy(&self) -> Option<&Accuracy> {
        match self {
            CaseRecord::Plan(p) => p.accuracy.as_ref(),
            CaseRecord::Warning(w) => w.accuracy.as_ref(),
        }
    }
}

/// The labels and scores of one predictor's cases: what its AUC-ROC and its ROC curves are
/// computed from, the one place that picks them so that the two never disagree.
#[derive(Debug, Clone, PartialEq)]
pub enum LabelledScores {
    /// Warning: near collision or not, scored by u_W(warn).
    Warning {
        /// True for a near collision.
        labels: Vec<bool>,
        /// u_W(warn), one per label.
        scores: Vec<f64>,
    },
    /// Planning tasks: the optimal plan, scored by the class scores.
    Plans {
        /// The optimal plan's class (0 conservative, 1 normal, 2 aggressive).
        labels: Vec<usize>,
        /// Class scores, one row per label.
        scores: Vec<[f64; 3]>,
    },
}

impl LabelledScores {
    /// The labels and scores of `records` (one predictor's cases, all of one task: warning
    /// records make a warning set, anything else a planning one). Cases whose true utilities
    /// tie at the top have no best plan and are left out ([`RunResults::tied_truths`]).
    pub fn of(records: &[CaseRecord]) -> Self {
        match records.first() {
            Some(CaseRecord::Warning(_)) => {
                let (labels, scores) = records
                    .iter()
                    .filter_map(|r| match r {
                        CaseRecord::Warning(w) => Some((w.label == 1, w.score)),
                        CaseRecord::Plan(_) => None,
                    })
                    .unzip();
                LabelledScores::Warning { labels, scores }
            }
            _ => {
                let (labels, scores) = records
                    .iter()
                    .filter_map(|r| match r {
                        CaseRecord::Plan(p) if !top_is_tied(&p.true_utilities) => {
                            Some((p.optimal_plan, p.scores))
                        }
                        _ => None,
                    })
                    .unzip();
                LabelledScores::Plans { labels, scores }
            }
        }
    }

    /// The AUC-ROC: binary for warning, one-vs-one macro over the plan classes otherwise.
    pub fn auc(&self) -> planner::Result<f64> {
        match self {
            LabelledScores::Warning { labels, scores } => binary_auc(labels, scores),
            LabelledScores::Plans { labels, scores } => ovo_macro_auc(labels, scores),
        }
    }
}

/// A predictor's metrics over the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Mean over cases of the best sample's average displacement, m.
    pub min_ade_m: Option<f64>,
    /// Mean over cases of the best sample's final displacement, m.
    pub min_fde_m: Option<f64>,
    /// Mean over cases of the weight-averaged displacement, m.
    pub w_ade_m: Option<f64>,
    /// Mean over cases of the weight-averaged final displacement, m.
    pub w_fde_m: Option<f64>,
    /// One-vs-one macro AUC-ROC (planning; over the cases whose true utilities do not tie at
    /// the top, [`RunResults::tied_truths`]) or binary AUC-ROC (warning); null when undefined.
    pub auc_roc: Option<f64>,
    /// Why the AUC is undefined (a class without cases), when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auc_error: Option<String>,
}

impl Metrics {
    /// The metrics of one predictor's `records`: the mean accuracy over every case, and the
    /// AUC-ROC of [`LabelledScores::of`] them.
    pub fn of(records: &[CaseRecord]) -> Self {
        let mut mean = AccuracyMean::default();
        for a in records.iter().filter_map(CaseRecord::accuracy) {
            mean.push(a);
        }
        Metrics::new(mean.mean().ok(), LabelledScores::of(records).auc())
    }

    /// Metrics from a mean accuracy and an AUC.
    pub fn new(accuracy: Option<Accuracy>, auc: planner::Result<f64>) -> Self {
        let (auc_roc, auc_error) = match auc {
            Ok(a) => (Some(a), None),
            Err(e) => (None, Some(e.to_string())),
        };
        Self {
            min_ade_m: accuracy.map(|a| a.min_ade_m),
            min_fde_m: accuracy.map(|a| a.min_fde_m),
            w_ade_m: accuracy.map(|a| a.w_ade_m),
            w_fde_m: accuracy.map(|a| a.w_fde_m),
            auc_roc,
            auc_error,
        }
    }
}

/// One predictor's run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictorRun {
    /// Predictor name.
    pub predictor: String,
    /// Its metrics.
    pub metrics: Metrics,
    /// What it masked of the evaluated cases' inputs (the vector backbone: no lane in range,
    /// a map without lanes, agents with gaps); absent for a predictor that masks nothing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub masked_inputs: Option<SceneCounts>,
    /// Every evaluated case, in case order.
    pub cases: Vec<CaseRecord>,
}

/// Everything a run measured: the content of `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunResults {
    /// The decision task.
    pub task: Task,
    /// The reactor that gave the truth.
    pub reactor: ReactorKind,
    /// The run's seed.
    pub seed: u64,
    /// Where the cases came from.
    pub data: String,
    /// Cases evaluated.
    pub cases: usize,
    /// Cases per ground-truth class: optimal plan (conservative, normal, aggressive) for
    /// planning tasks, label (no near collision, near collision) for warning.
    pub class_counts: Vec<usize>,
    /// Planning tasks: cases whose true utilities tie at the top (labelled by the lowest index,
    /// counted in `class_counts`, left out of the AUC-ROC: no plan is best). 0 for warning.
    pub tied_truths: usize,
    /// Scenarios or cases not evaluated, by reason.
    pub skipped: BTreeMap<String, usize>,
    /// One run per predictor.
    pub runs: Vec<PredictorRun>,
}

/// The snake-case name of a skip reason, as in `results.json`.
pub fn reason_name(reason: SkipReason) -> String {
    serde_json::to_value(reason)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_else(|| format!("{reason:?}"))
}

/// The printed line of skipped cases by reason (`skipped: none` without any).
pub fn skipped_line(skipped: &BTreeMap<String, usize>) -> String {
    let reasons: Vec<String> = skipped.iter().map(|(r, n)| format!("{r} {n}")).collect();
    if reasons.is_empty() {
        "skipped: none".into()
    } else {
        format!("skipped: {}", reasons.join(", "))
    }
}

fn cell(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

impl RunResults {
    /// The printed summary: the set, the class shares, and one row per predictor.
    pub fn table(&self) -> String {
        let plans = PlanKind::ALL.map(PlanKind::name);
        let names: &[&str] = if self.task == Task::Warning {
            &["no warning", "warning"]
        } else {
            &plans
        };
        let total = self.cases.max(1) as f64;
        let shares: Vec<String> = names
            .iter()
            .zip(&self.class_counts)
            .map(|(n, c)| format!("{n} {c} ({:.1}%)", 100.0 * *c as f64 / total))
            .collect();
        let mut lines = vec![
            format!(
                "task {}, reactor {}, seed {}: {} cases from {}",
                self.task, self.reactor, self.seed, self.cases, self.data
            ),
            skipped_line(&self.skipped),
            format!(
                "ground-truth classes: {}{}",
                shares.join(", "),
                if self.tied_truths > 0 {
                    format!(
                        "; {} tied at the top, left out of the AUC-ROC",
                        self.tied_truths
                    )
                } else {
                    String::new()
                }
            ),
            format!(
                "{:<28}{:>9}{:>9}{:>9}{:>9}{:>9}",
                "predictor", "minADE", "minFDE", "wADE", "wFDE", "AUC-ROC"
            ),
        ];
        for run in &self.runs {
            let m = &run.metrics;
            let auc = m.auc_roc.map_or_else(
                || format!("- ({})", m.auc_error.as_deref().unwrap_or("undefined")),
                |a| format!("{a:.4}"),
            );
            lines.push(format!(
                "{:<28}{:>9}{:>9}{:>9}{:>9}  {:>7}",
                run.predictor,
                cell(m.min_ade_m, 3),
                cell(m.min_fde_m, 3),
                cell(m.w_ade_m, 3),
                cell(m.w_fde_m, 3),
                auc
            ));
        }
        for run in &self.runs {
            if let Some(counts) = &run.masked_inputs {
                lines.push(format!("{}: {counts}", run.predictor));
            }
        }
        lines.join("\n")
    }

    /// Writes `results.json` atomically (a temporary file renamed into place).
    pub fn write_json(&self, path: &Path) -> std::io::Result<()> {
        write_json_atomic(self, path)
    }
}

/// Writes `value` as pretty JSON to `path` atomically ([`write_atomic`]).
pub fn write_json_atomic(value: &impl Serialize, path: &Path) -> std::io::Result<()> {
    let text = serde_json::to_vec_pretty(value).map_err(std::io::Error::other)?;
    write_atomic(path, &text)
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, renamed into place, so a
/// reader never sees half a file and an interrupted write leaves the old one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_file_name(format!(
        ".{}.tmp-{}",
        path.file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default(),
        std::process::id()
    ));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}
