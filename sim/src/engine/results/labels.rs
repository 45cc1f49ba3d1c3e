//! The labels and scores of one predictor's cases: what its AUC-ROC, its average precision and
//! its ROC curves are computed from, the one place that picks them so that none disagree.

use planner::{RocPoint, average_precision, binary_auc, ovo_macro_auc, ovr_roc_curves, roc_curve};
use scenarios::case::PlanKind;

use super::{CaseRecord, PlanCaseRecord};

/// Which planning cases the labels keep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ties {
    /// Every case, those whose true utilities tie at the top labelled by the tie rule (the
    /// lowest index): the paper has no tie rule, so the headline AUC keeps them.
    Keep,
    /// Only the cases with a single best plan (the AUC "untied").
    Drop,
}

/// The labels and scores of one predictor's cases.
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
    /// records make a warning set, anything else a planning one); planning cases whose true
    /// utilities tie at the top are kept or dropped as `ties` says (warning has no ties).
    pub fn of(records: &[CaseRecord], ties: Ties) -> Self {
        Self::of_iter(records.iter(), ties)
    }

    /// [`LabelledScores::of`] over any selection of records (a subset of one run's cases).
    pub fn of_iter<'a>(records: impl Iterator<Item = &'a CaseRecord> + Clone, ties: Ties) -> Self {
        if let Some(CaseRecord::Warning(_)) = records.clone().next() {
            let (labels, scores) = records
                .filter_map(|r| match r {
                    CaseRecord::Warning(w) => Some((w.label == 1, w.score)),
                    CaseRecord::Plan(_) => None,
                })
                .unzip();
            return LabelledScores::Warning { labels, scores };
        }
        let kept = |p: &PlanCaseRecord| ties == Ties::Keep || !p.tied;
        let (labels, scores) = records
            .filter_map(|r| match r {
                CaseRecord::Plan(p) if kept(p) => Some((p.optimal_plan, p.scores)),
                _ => None,
            })
            .unzip();
        LabelledScores::Plans { labels, scores }
    }

    /// The AUC-ROC: binary for warning, one-vs-one macro over the plan classes otherwise.
    pub fn auc(&self) -> planner::Result<f64> {
        match self {
            LabelledScores::Warning { labels, scores } => binary_auc(labels, scores),
            LabelledScores::Plans { labels, scores } => ovo_macro_auc(labels, scores),
        }
    }

    /// Warning only: the average precision (scikit-learn's `average_precision_score`) and the
    /// share of positives; `None` for planning.
    pub fn average_precision(&self) -> Option<(planner::Result<f64>, f64)> {
        match self {
            LabelledScores::Warning { labels, scores } => {
                let positives = labels.iter().filter(|&&l| l).count();
                Some((
                    average_precision(labels, scores),
                    positives as f64 / labels.len().max(1) as f64,
                ))
            }
            LabelledScores::Plans { .. } => None,
        }
    }

    /// Each class's ROC curve, named: one-vs-rest per plan class (planning tasks), the binary
    /// curve (`warning`); none when undefined (a class without cases).
    pub fn roc_curves(&self) -> Vec<(&'static str, Vec<RocPoint>)> {
        match self {
            LabelledScores::Warning { labels, scores } => roc_curve(labels, scores)
                .map(|c| vec![("warning", c)])
                .unwrap_or_default(),
            LabelledScores::Plans { labels, scores } => ovr_roc_curves(labels, scores)
                .map(|curves| {
                    PlanKind::ALL
                        .iter()
                        .zip(curves)
                        .map(|(k, c)| (k.name(), c))
                        .collect()
                })
                .unwrap_or_default(),
        }
    }
}
