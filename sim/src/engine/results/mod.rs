//! `results.json`: what a run measured, per predictor and per case, and its printed table.
//!
//! - [`labels`]: the labels and scores of a predictor's cases (the AUC-ROC's, the average
//!   precision's and the ROC curves');
//! - [`metrics`]: every metric of a predictor, from its case records;
//! - [`table`]: the printed summary;
//! - [`write`]: the files, written atomically, their case records inline or apart.

pub mod labels;
pub mod metrics;
pub mod table;
pub mod write;

use std::collections::BTreeMap;
use std::path::Path;

use planner::{Accuracy, Task};
use predictor::SceneCounts;
use reactors::ReactorKind;
use scenarios::case::SkipReason;
use serde::{Deserialize, Serialize};

pub use labels::{LabelledScores, Ties};
pub use metrics::{Metrics, PlanMetrics, SubsetMetrics, TaskMetrics, WarningMetrics};
pub use write::{
    CASE_RECORDS_KEY, CaseRecords, case_lines_path, write_atomic, write_atomic_with,
    write_json_atomic,
};
pub(crate) use write::{CaseLists, write_results};

/// A planning-task case as one predictor saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// Whether the true utilities tie at the top (`optimal_plan` is then the tie rule's lowest
    /// index): such cases are in `auc_roc`, not in `auc_roc_untied`.
    pub tied: bool,
    /// The ego's distance travelled under each plan (u_efficiency), m.
    pub plan_progress_m: [f64; 3],
    /// Whether the decision depends on the object ([`planner::is_contested`]): the blind
    /// choice has a regret above 0, or the true utilities are not ordered by `plan_progress_m`.
    pub contested: bool,
    /// Accuracy of the forecasts against the truth, averaged over the three plans (`None` for
    /// the blind baseline, which forecasts nothing).
    #[serde(skip)]
    pub accuracy: Option<Accuracy>,
}

/// A warning-task case as one predictor saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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

    /// Whether the case is contested (planning; never for warning).
    pub fn is_contested(&self) -> bool {
        matches!(self, CaseRecord::Plan(p) if p.contested)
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
    /// counted in `class_counts`, kept in `auc_roc`, left out of `auc_roc_untied`). 0 for
    /// warning.
    pub tied_truths: usize,
    /// Planning tasks: cases whose decision depends on the object ([`planner::is_contested`]).
    /// 0 for warning.
    pub contested: usize,
    /// Scenarios or cases not evaluated, by reason.
    pub skipped: BTreeMap<String, usize>,
    /// One run per predictor.
    pub runs: Vec<PredictorRun>,
    /// `--stratify N`: the same predictors on N cases per optimal class drawn from a larger
    /// generated pool, reported apart from (never instead of) the natural set above.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stratified: Option<Box<Stratified>>,
}

/// A stratified evaluation set's results (`--stratify N`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stratified {
    /// Cases drawn per ground-truth class.
    pub per_class: usize,
    /// Where they were drawn from, in words (generator seed, pool size).
    pub pool: String,
    /// Cases per ground-truth class in the pool.
    pub pool_class_counts: Vec<usize>,
    /// The results on the drawn cases.
    pub results: RunResults,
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

/// The width of a table's predictor column: the longest name and two spaces, at least 28
/// characters (`tap:./tap-planning-idm.safetensors` does not push the numbers out of their
/// columns).
pub fn name_width<'a>(names: impl Iterator<Item = &'a str>) -> usize {
    names
        .map(|n| n.chars().count() + 2)
        .max()
        .unwrap_or(0)
        .max(28)
}

impl RunResults {
    /// Writes `results.json` atomically (a temporary file renamed into place), its case
    /// records as `records` says.
    pub fn write_json(&mut self, path: &Path, records: CaseRecords) -> std::io::Result<()> {
        write_results(self, path, records)
    }
}

impl CaseLists for RunResults {
    type Record = CaseRecord;
    const LIST: &'static str = "cases";

    fn lists(&mut self) -> Vec<(String, &mut Vec<CaseRecord>)> {
        self.runs
            .iter_mut()
            .map(|r| (r.predictor.clone(), &mut r.cases))
            .collect()
    }
}
