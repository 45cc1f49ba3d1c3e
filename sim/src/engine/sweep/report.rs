//! What a sweep found: one row per model (and per baseline, reactor and seed), with the
//! scores of each AUC task, and how it is written (`runs.csv`, `sweep.json`; the summary and
//! the markdown tables are [`super::tables`]'s, the SVG figures [`super::figures`]').

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use planner::Task;
use reactors::ReactorKind;
use serde::Serialize;

use super::spec::{AucTask, Axis, ModelKind};
use crate::engine::results::Metrics;
use crate::engine::results::write_atomic;
use crate::{Error, Result};

/// One model's scores under one AUC task (NaN where a number does not apply or is undefined).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TaskScores {
    /// AUC-ROC over every case (`auc_roc` of `results.json`).
    pub auc_roc: f64,
    /// AUC-ROC without tied truths (planning).
    pub auc_roc_untied: f64,
    /// Mean regret, m (planning).
    pub regret_mean_m: f64,
    /// Mean of the worst 10% of regrets, m (planning).
    pub regret_cvar10_m: f64,
    /// Share of wrong decisions (planning).
    pub wrong_decision_share: f64,
    /// Mean plan KL at temperature 1, nats (planning).
    pub plan_kl: f64,
    /// Contested cases (planning).
    pub contested_cases: f64,
    /// AUC-ROC over the contested cases (planning).
    pub contested_auc_roc: f64,
    /// Mean regret over the contested cases, m (planning).
    pub contested_regret_mean_m: f64,
    /// Average precision (warning).
    pub average_precision: f64,
    /// Share of positives (warning).
    pub positive_share: f64,
}

impl TaskScores {
    /// The scores of a run's metrics.
    pub fn of(m: &Metrics) -> Self {
        let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let p = m.plans();
        let d = p.map(|p| p.decision).unwrap_or_default();
        let c = p.map(|p| &p.contested);
        let w = m.warning();
        Self {
            auc_roc: nan(m.auc_roc),
            auc_roc_untied: nan(p.and_then(|p| p.auc_roc_untied)),
            regret_mean_m: nan(d.regret_mean_m),
            regret_cvar10_m: nan(d.regret_cvar10_m),
            wrong_decision_share: nan(d.wrong_decision_share),
            plan_kl: nan(d.plan_kl),
            contested_cases: nan(c.map(|c| c.cases as f64)),
            contested_auc_roc: nan(c.and_then(|c| c.auc_roc)),
            contested_regret_mean_m: nan(c.and_then(|c| c.decision.regret_mean_m)),
            average_precision: nan(w.and_then(|w| w.average_precision)),
            positive_share: nan(w.map(|w| w.positive_share)),
        }
    }
}

/// One model's (or baseline's) scores on one reactor and seed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// Reactor of the truths (training and scoring).
    pub reactor: ReactorKind,
    /// Swept value (`None` for a baseline, which does not depend on it).
    pub value: Option<f64>,
    /// Model or baseline.
    pub model: ModelKind,
    /// Seed.
    pub seed: u64,
    /// Task-loss weight (`None` for a baseline).
    pub alpha: Option<f64>,
    /// Samples (`None` for a baseline).
    pub k: Option<usize>,
    /// minADE, m (NaN for blind, which forecasts nothing).
    pub min_ade_m: f64,
    /// minFDE, m.
    pub min_fde_m: f64,
    /// wADE, m.
    pub w_ade_m: f64,
    /// wFDE, m.
    pub w_fde_m: f64,
    /// Scores by the task whose optimal plan (or label) scores them: `P`, `Pa` or `W`.
    pub scores: BTreeMap<AucTask, TaskScores>,
    /// Epochs the model trained (early stopping may end it before the sweep's epochs; 0 for
    /// a baseline).
    pub epochs: usize,
    /// Seconds this run spent on the model (training, or continuing or loading a checkpoint).
    pub train_s: f64,
}

impl SweepRow {
    /// The scores under `task` (all NaN when the row has none).
    pub fn scores_of(&self, task: AucTask) -> TaskScores {
        self.scores.get(&task).copied().unwrap_or(TaskScores {
            auc_roc: f64::NAN,
            auc_roc_untied: f64::NAN,
            regret_mean_m: f64::NAN,
            regret_cvar10_m: f64::NAN,
            wrong_decision_share: f64::NAN,
            plan_kl: f64::NAN,
            contested_cases: f64::NAN,
            contested_auc_roc: f64::NAN,
            contested_regret_mean_m: f64::NAN,
            average_precision: f64::NAN,
            positive_share: f64::NAN,
        })
    }

    /// The AUC-ROC under `task` (NaN when the row has none).
    pub fn auc_of(&self, task: AucTask) -> f64 {
        self.scores_of(task).auc_roc
    }
}

/// A finished sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepResults {
    /// `alpha` or `k`.
    pub axis: Axis,
    /// The swept values.
    pub values: Vec<f64>,
    /// `planning` or `warning`.
    pub family: Task,
    /// Agents per case (2; the paper's appendix: 4 for warning).
    pub agents: usize,
    /// How the models were trained and scored, in words.
    pub protocol: String,
    /// One row per model, then the baselines' rows (one per reactor and seed).
    pub rows: Vec<SweepRow>,
}

/// Mean and sample standard deviation (NaN for fewer than two values; non-finite values are
/// left out).
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    if v.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    (mean, var.sqrt())
}

/// Where a row sits in the tables: a swept value's index, or the baselines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Slot {
    /// Not swept (blind, cv, log).
    Baseline,
    /// The swept value at this index.
    Value(usize),
}

impl SweepResults {
    /// The slot of a row.
    pub fn slot(&self, r: &SweepRow) -> Slot {
        match r.value {
            None => Slot::Baseline,
            Some(v) => Slot::Value(
                self.values
                    .iter()
                    .position(|&x| x == v)
                    .unwrap_or(usize::MAX),
            ),
        }
    }

    /// The label of a slot: the swept value, or `-` for the baselines.
    pub fn slot_label(&self, slot: Slot) -> String {
        match slot {
            Slot::Baseline => "-".into(),
            Slot::Value(i) => self
                .values
                .get(i)
                .map_or("?".into(), |&v| self.axis.label(v)),
        }
    }

    /// Rows grouped by (reactor, model, slot), each group's rows over seeds.
    pub fn groups(&self) -> BTreeMap<(ReactorKind, ModelKind, Slot), Vec<&SweepRow>> {
        let mut g: BTreeMap<_, Vec<&SweepRow>> = BTreeMap::new();
        for r in &self.rows {
            g.entry((r.reactor, r.model, self.slot(r)))
                .or_default()
                .push(r);
        }
        g
    }

    /// The reactors of the rows, in order of appearance.
    pub fn reactors(&self) -> Vec<ReactorKind> {
        let mut r: Vec<ReactorKind> = Vec::new();
        for row in &self.rows {
            if !r.contains(&row.reactor) {
                r.push(row.reactor);
            }
        }
        r
    }

    /// The blind baseline's row of `row`'s reactor and seed.
    pub fn blind_of(&self, row: &SweepRow) -> Option<&SweepRow> {
        self.rows
            .iter()
            .find(|b| b.model == ModelKind::Blind && b.reactor == row.reactor && b.seed == row.seed)
    }

    /// One CSV line per row.
    pub fn runs_csv(&self) -> String {
        let tasks = AucTask::of_family(self.family);
        let mut head = format!(
            "reactor,model,{},seed,alpha,k,min_ade_m,min_fde_m,w_ade_m,w_fde_m",
            self.axis
        );
        for t in tasks {
            let n = t.name().to_lowercase();
            head.push_str(&format!(
                ",auc_roc_{n},auc_roc_untied_{n},regret_mean_m_{n},regret_cvar10_m_{n},wrong_decision_share_{n},plan_kl_{n},contested_cases_{n},contested_auc_roc_{n},contested_regret_mean_m_{n},average_precision_{n},positive_share_{n}"
            ));
        }
        let mut out = head + ",epochs,train_s\n";
        let opt = |v: Option<String>| v.unwrap_or_default();
        for r in &self.rows {
            out.push_str(&format!(
                "{},{},{},{},{},{},{:.4},{:.4},{:.4},{:.4}",
                r.reactor,
                r.model.name(),
                opt(r.value.map(|v| self.axis.label(v))),
                r.seed,
                opt(r.alpha.map(|a| a.to_string())),
                opt(r.k.map(|k| k.to_string())),
                r.min_ade_m,
                r.min_fde_m,
                r.w_ade_m,
                r.w_fde_m
            ));
            for &t in tasks {
                let s = r.scores_of(t);
                for v in [
                    s.auc_roc,
                    s.auc_roc_untied,
                    s.regret_mean_m,
                    s.regret_cvar10_m,
                    s.wrong_decision_share,
                    s.plan_kl,
                    s.contested_cases,
                    s.contested_auc_roc,
                    s.contested_regret_mean_m,
                    s.average_precision,
                    s.positive_share,
                ] {
                    out.push_str(&format!(",{v:.6}"));
                }
            }
            out.push_str(&format!(",{},{:.1}\n", r.epochs, r.train_s));
        }
        out
    }

    /// Writes `runs.csv`, `summary.csv`, `tables.md`, `sweep.json` and the figures into `dir`
    /// (each atomically); returns the paths written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        let mut files = vec![
            ("runs.csv".to_string(), self.runs_csv()),
            ("summary.csv".to_string(), self.summary_csv()),
            ("tables.md".to_string(), self.markdown()),
            (
                "sweep.json".to_string(),
                serde_json::to_string_pretty(self).map_err(|e| Error::Write {
                    path: dir.join("sweep.json"),
                    error: std::io::Error::other(e),
                })?,
            ),
        ];
        files.extend(self.figures());
        let mut written = Vec::new();
        for (name, text) in files {
            let path = dir.join(name);
            write_atomic(&path, text.as_bytes()).map_err(|error| Error::Write {
                path: path.clone(),
                error,
            })?;
            written.push(path);
        }
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_sd_by_hand() {
        // (1, 2, 6): mean 3, squared deviations 4 + 1 + 9 = 14, / 2 = 7.
        let (m, s) = mean_sd(&[1.0, 2.0, f64::NAN, 6.0]);
        assert_eq!(m, 3.0);
        assert!((s - 7f64.sqrt()).abs() < 1e-12);
        assert!(mean_sd(&[4.0]).1.is_nan());
        assert!(mean_sd(&[]).0.is_nan());
    }
}
