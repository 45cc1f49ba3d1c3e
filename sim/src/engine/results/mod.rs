//! `results.json`: what a run measured, per predictor and per case, and its printed table.
//!
//! - [`labels`]: the labels and scores of a predictor's cases (the AUC-ROC's, the average
//!   precision's and the ROC curves');
//! - [`metrics`]: every metric of a predictor, from its case records;
//! - [`table`]: the printed summary.

pub mod labels;
pub mod metrics;
pub mod table;

use std::collections::BTreeMap;
use std::path::Path;

use planner::{Accuracy, Task};
use predictor::SceneCounts;
use reactors::ReactorKind;
use scenarios::case::SkipReason;
use serde::{Deserialize, Serialize};

pub use labels::{LabelledScores, Ties};
pub use metrics::{Metrics, PlanMetrics, SubsetMetrics, TaskMetrics, WarningMetrics};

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

/// A results file whose runs each hold a list of per-case records (`cases`, `rollouts`).
pub(crate) trait CaseLists: Serialize {
    /// One case's record.
    type Record: Serialize;
    /// The name of each run's list in the file.
    const LIST: &'static str;
    /// Each run's predictor and list, in run order.
    fn lists(&mut self) -> Vec<(String, &mut Vec<Self::Record>)>;
}

/// Writes `results` to `path` atomically, its case records inline or, with
/// [`CaseRecords::Jsonl`], apart ([`write_split`]): the lists are taken out for the write and put
/// back after it.
pub(crate) fn write_results<T: CaseLists>(
    results: &mut T,
    path: &Path,
    records: CaseRecords,
) -> std::io::Result<()> {
    if records == CaseRecords::Inline {
        return write_json_atomic(results, path);
    }
    let (names, taken): (Vec<String>, Vec<Vec<T::Record>>) = results
        .lists()
        .into_iter()
        .map(|(name, list)| (name, std::mem::take(list)))
        .unzip();
    let written = write_split(path, &*results, T::LIST, &names, &taken);
    for ((_, list), records) in results.lists().into_iter().zip(taken) {
        *list = records;
    }
    written
}

/// Where a results file keeps its per-case records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseRecords {
    /// In `results.json`, in each run's `cases` (closed loop: `rollouts`) list.
    #[default]
    Inline,
    /// In a JSON-lines file beside it, `NAME.cases.jsonl` for `NAME.json` ([`case_lines_path`]):
    /// one `{"predictor": NAME, ...record}` per line, run after run in case order; the summary
    /// names it in its `case_records` field and holds no per-case list (a 50,000-case run's
    /// `results.json` is tens of MB).
    Jsonl,
}

impl std::str::FromStr for CaseRecords {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "inline" => Ok(CaseRecords::Inline),
            "jsonl" => Ok(CaseRecords::Jsonl),
            other => Err(format!(
                "unknown case records form {other:?}: inline or jsonl"
            )),
        }
    }
}

/// The summary's field that names its JSON-lines file of case records.
pub const CASE_RECORDS_KEY: &str = "case_records";

/// The JSON-lines file of the case records of the results file `summary`:
/// `results.json` -> `results.cases.jsonl`.
pub fn case_lines_path(summary: &Path) -> std::path::PathBuf {
    let stem = summary
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "results".into());
    summary.with_file_name(format!("{stem}.cases.jsonl"))
}

/// One line of the JSON-lines file: the predictor, then the record's fields.
#[derive(Serialize)]
struct CaseLine<'a, R> {
    predictor: &'a str,
    #[serde(flatten)]
    record: &'a R,
}

/// Writes `summary` (a results value whose runs' `list` were taken out: they are `records`, by
/// run, of the predictors `names`) to `path` with a `case_records` field naming the JSON-lines
/// file ([`case_lines_path`]) that holds the records; both files atomically, the lines first.
pub(crate) fn write_split<S: Serialize, R: Serialize>(
    path: &Path,
    summary: &S,
    list: &str,
    names: &[String],
    records: &[Vec<R>],
) -> std::io::Result<()> {
    use std::io::Write as _;
    let lines = case_lines_path(path);
    write_atomic_with(&lines, |w| {
        for (name, run) in names.iter().zip(records) {
            for record in run {
                let line = CaseLine {
                    predictor: name,
                    record,
                };
                serde_json::to_writer(&mut *w, &line).map_err(std::io::Error::other)?;
                w.write_all(b"\n")?;
            }
        }
        Ok(())
    })?;
    let mut value = serde_json::to_value(summary).map_err(std::io::Error::other)?;
    if let Some(runs) = value.get_mut("runs").and_then(|r| r.as_array_mut()) {
        for run in runs.iter_mut().filter_map(|r| r.as_object_mut()) {
            run.remove(list);
        }
    }
    if let Some(map) = value.as_object_mut() {
        let name = lines
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        map.insert(CASE_RECORDS_KEY.into(), name.into());
    }
    write_json_atomic(&value, path)
}

/// Writes `value` as pretty JSON to `path` atomically ([`write_atomic`]).
pub fn write_json_atomic(value: &impl Serialize, path: &Path) -> std::io::Result<()> {
    // Streamed: a 50,000-case file is not held whole in memory first.
    write_atomic_with(path, |w| {
        serde_json::to_writer_pretty(w, value).map_err(std::io::Error::other)
    })
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, renamed into place, so a
/// reader never sees half a file and an interrupted write leaves the old one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes what `write` writes to `path` atomically ([`write_atomic`]), streamed through a
/// buffer rather than held whole in memory.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    use std::io::Write as _;
    let tmp = path.with_file_name(format!(
        ".{}.tmp-{}",
        path.file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default(),
        std::process::id()
    ));
    let written = std::fs::File::create(&tmp).and_then(|file| {
        let mut w = std::io::BufWriter::new(file);
        write(&mut w)?;
        w.flush()
    });
    written
        .and_then(|()| std::fs::rename(&tmp, path))
        .inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
}
