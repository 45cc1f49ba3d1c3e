//! A predictor's metrics over a run, all computed from its per-case records (so that
//! `scripts/check_metrics.py` can recompute every one of them from `results.json`): accuracy,
//! the AUC-ROC with every case and without tied truths, the decision metrics (regret, wrong
//! decisions, plan KL) over all cases and over the contested ones, and for warning the
//! average precision and the share of positives.

use planner::{AccuracyMean, DecisionMetrics};
use serde::Serialize;

use super::labels::{LabelledScores, Ties};
use super::{CaseRecord, PlanCaseRecord};

/// The decision metrics of a set of planning cases ([`DecisionMetrics`]), each `None` (JSON
/// null) without cases.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct DecisionColumns {
    /// Mean regret, m: true utility of the optimal plan minus that of the chosen one.
    pub regret_mean_m: Option<f64>,
    /// Mean of the worst ceil(10%) regrets, m.
    pub regret_cvar10_m: Option<f64>,
    /// Share of cases whose chosen plan has a regret above 0.
    pub wrong_decision_share: Option<f64>,
    /// Mean KL(softmax(u_true) || softmax(u_pred)) over the plans at temperature 1, nats.
    pub plan_kl: Option<f64>,
}

impl DecisionColumns {
    fn of<'a>(cases: impl IntoIterator<Item = &'a PlanCaseRecord>) -> Self {
        match DecisionMetrics::of(
            cases
                .into_iter()
                .map(|p| (&p.true_utilities, &p.predicted_utilities)),
        ) {
            Some(m) => Self {
                regret_mean_m: Some(m.regret_mean_m),
                regret_cvar10_m: Some(m.regret_cvar10_m),
                wrong_decision_share: Some(m.wrong_decision_share),
                plan_kl: Some(m.plan_kl),
            },
            None => Self::default(),
        }
    }
}

/// An AUC-ROC, or why it is undefined.
fn split(auc: planner::Result<f64>) -> (Option<f64>, Option<String>) {
    match auc {
        Ok(a) => (Some(a), None),
        Err(e) => (None, Some(e.to_string())),
    }
}

/// The metrics of the contested planning cases (their decision depends on the object:
/// [`planner::is_contested`]), every case kept.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SubsetMetrics {
    /// Cases in the subset.
    pub cases: usize,
    /// One-vs-one macro AUC-ROC over them; null when undefined.
    pub auc_roc: Option<f64>,
    /// Why the AUC is undefined, when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auc_error: Option<String>,
    /// Their decision metrics.
    #[serde(flatten)]
    pub decision: DecisionColumns,
}

/// What the planning tasks add to [`Metrics`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanMetrics {
    /// The one-vs-one AUC-ROC without the cases whose true utilities tie at the top; null when
    /// undefined.
    pub auc_roc_untied: Option<f64>,
    /// Why it is undefined, when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auc_untied_error: Option<String>,
    /// Cases whose true utilities tie at the top (in `auc_roc`, not in `auc_roc_untied`).
    pub tied_cases: usize,
    /// Decision metrics over every case.
    #[serde(flatten)]
    pub decision: DecisionColumns,
    /// The contested cases.
    pub contested: SubsetMetrics,
}

/// What the warning task adds to [`Metrics`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WarningMetrics {
    /// Average precision of u_W(warn) for the near-collision label (scikit-learn's
    /// `average_precision_score`); null without positives.
    pub average_precision: Option<f64>,
    /// Share of cases labelled near collision.
    pub positive_share: f64,
}

/// The task's own metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TaskMetrics {
    /// Planning or altruistic task.
    Plans(PlanMetrics),
    /// Warning task.
    Warning(WarningMetrics),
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
    /// AUC-ROC over every case: one-vs-one macro (planning; cases whose true utilities tie at
    /// the top keep the tie rule's label, the lowest index) or binary (warning); null when
    /// undefined.
    pub auc_roc: Option<f64>,
    /// Why the AUC is undefined (a class without cases), when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auc_error: Option<String>,
    /// The task's own metrics (flattened into this object).
    #[serde(flatten)]
    pub task: TaskMetrics,
}

impl Metrics {
    /// The metrics of one predictor's `records`: the mean accuracy over every case, the
    /// AUC-ROC of [`LabelledScores::of`] them (every case; and without tied truths), and the
    /// task's own metrics.
    pub fn of(records: &[CaseRecord]) -> Self {
        // Each metric is a pass (or a sort) over tens of thousands of records: side by side.
        let (accuracy, (all, auc)) = rayon::join(
            || {
                let mut mean = AccuracyMean::default();
                for a in records.iter().filter_map(CaseRecord::accuracy) {
                    mean.push(a);
                }
                mean.mean().ok()
            },
            || {
                let all = LabelledScores::of(records, Ties::Keep);
                let auc = all.auc();
                (all, auc)
            },
        );
        let (auc_roc, auc_error) = split(auc);
        let task = match all.average_precision() {
            Some((ap, positive_share)) => TaskMetrics::Warning(WarningMetrics {
                average_precision: ap.ok(),
                positive_share,
            }),
            None => TaskMetrics::Plans(plan_metrics(records)),
        };
        Self {
            min_ade_m: accuracy.map(|a| a.min_ade_m),
            min_fde_m: accuracy.map(|a| a.min_fde_m),
            w_ade_m: accuracy.map(|a| a.w_ade_m),
            w_fde_m: accuracy.map(|a| a.w_fde_m),
            auc_roc,
            auc_error,
            task,
        }
    }

    /// The planning metrics, `None` for warning.
    pub fn plans(&self) -> Option<&PlanMetrics> {
        match &self.task {
            TaskMetrics::Plans(p) => Some(p),
            TaskMetrics::Warning(_) => None,
        }
    }

    /// The warning metrics, `None` for the planning tasks.
    pub fn warning(&self) -> Option<&WarningMetrics> {
        match &self.task {
            TaskMetrics::Warning(w) => Some(w),
            TaskMetrics::Plans(_) => None,
        }
    }
}

fn plan_metrics(records: &[CaseRecord]) -> PlanMetrics {
    let plans: Vec<&PlanCaseRecord> = records
        .iter()
        .filter_map(|r| match r {
            CaseRecord::Plan(p) => Some(p),
            CaseRecord::Warning(_) => None,
        })
        .collect();
    let contested = || records.iter().filter(|r| r.is_contested());
    let ((untied, decision), (c_auc, c_decision)) = rayon::join(
        || {
            rayon::join(
                || LabelledScores::of(records, Ties::Drop).auc(),
                || DecisionColumns::of(plans.iter().copied()),
            )
        },
        || {
            (
                LabelledScores::of_iter(contested(), Ties::Keep).auc(),
                DecisionColumns::of(plans.iter().copied().filter(|p| p.contested)),
            )
        },
    );
    let (auc_roc_untied, auc_untied_error) = split(untied);
    let (c_auc, c_error) = split(c_auc);
    PlanMetrics {
        auc_roc_untied,
        auc_untied_error,
        tied_cases: plans.iter().filter(|p| p.tied).count(),
        decision,
        contested: SubsetMetrics {
            cases: contested().count(),
            auc_roc: c_auc,
            auc_error: c_error,
            decision: c_decision,
        },
    }
}
