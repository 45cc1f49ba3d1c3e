//! The printed summary of a run: the set and its classes, one row per predictor (accuracy,
//! AUC-ROC, decision metrics, and the gain over the object-blind baseline), the contested
//! cases as rows of their own, and a stratified set's section when there is one.

use planner::Task;
use scenarios::case::PlanKind;

use super::metrics::{DecisionColumns, Metrics};
use super::{PredictorRun, RunResults, skipped_line};

/// The name of the object-blind baseline's run, against which gains are reported.
const BLIND: &str = "blind";
/// The first columns of both tasks' tables.
const LEADING: [&str; 4] = ["predictor", "minADE", "minFDE", "AUC-ROC"];

fn cell(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

/// `a - b` when both are known.
fn gain(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(a? - b?)
}

/// An AUC cell: the value, or `-` with the reason it is undefined.
fn auc_cell(auc: Option<f64>, error: Option<&str>) -> String {
    match (auc, error) {
        (Some(a), _) => format!("{a:.4}"),
        (None, Some(e)) if e.contains("no sample") => "- (class)".into(),
        _ => "-".into(),
    }
}

/// A table: its header and rows, each a list of cells; the first column is left-aligned at
/// the width of its longest cell, the others right-aligned.
fn render(header: &[&str], rows: &[Vec<String>]) -> Vec<String> {
    let width = |c: usize| {
        rows.iter()
            .map(|r| r[c].chars().count())
            .chain(std::iter::once(header[c].chars().count()))
            .max()
            .unwrap_or(0)
    };
    let widths: Vec<usize> = (0..header.len()).map(width).collect();
    let line = |cells: Vec<String>| {
        cells
            .iter()
            .enumerate()
            .map(|(c, v)| {
                if c == 0 {
                    format!("{v:<w$}", w = widths[0])
                } else {
                    format!("{v:>w$}", w = widths[c])
                }
            })
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_string()
    };
    std::iter::once(line(header.iter().map(|h| h.to_string()).collect()))
        .chain(rows.iter().map(|r| line(r.clone())))
        .collect()
}

fn decision(m: &Metrics) -> DecisionColumns {
    m.plans().map(|p| p.decision).unwrap_or_default()
}

impl RunResults {
    fn blind(&self) -> Option<&PredictorRun> {
        self.runs.iter().find(|r| r.predictor == BLIND)
    }

    fn header(&self) -> Vec<String> {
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
        let mut classes = format!("ground-truth classes: {}", shares.join(", "));
        if self.task != Task::Warning {
            classes.push_str(&format!(
                "; {} tied at the top (kept in AUC-ROC, left out of \"untied\"); {} contested",
                self.tied_truths, self.contested
            ));
        }
        vec![
            format!(
                "task {}, reactor {}, seed {}: {} cases from {}",
                self.task, self.reactor, self.seed, self.cases, self.data
            ),
            skipped_line(&self.skipped),
            classes,
        ]
    }

    fn plan_rows(&self) -> Vec<String> {
        let blind = self.blind().map(|b| &b.metrics);
        let rows: Vec<Vec<String>> = self
            .runs
            .iter()
            .map(|run| {
                let m = &run.metrics;
                let p = m.plans();
                let d = decision(m);
                let b = blind.map(decision).unwrap_or_default();
                vec![
                    run.predictor.clone(),
                    cell(m.min_ade_m, 3),
                    cell(m.min_fde_m, 3),
                    auc_cell(m.auc_roc, m.auc_error.as_deref()),
                    auc_cell(
                        p.and_then(|p| p.auc_roc_untied),
                        p.and_then(|p| p.auc_untied_error.as_deref()),
                    ),
                    cell(d.regret_mean_m, 3),
                    cell(d.regret_cvar10_m, 2),
                    cell(d.wrong_decision_share.map(|w| 100.0 * w), 1),
                    cell(d.plan_kl, 3),
                    cell(gain(m.auc_roc, blind.and_then(|b| b.auc_roc)), 4),
                    cell(gain(b.regret_mean_m, d.regret_mean_m), 3),
                ]
            })
            .collect();
        let mut header = LEADING.to_vec();
        header.extend([
            "untied", "regret", "CVaR10", "wrong%", "planKL", "+AUC", "-regret",
        ]);
        render(&header, &rows)
    }

    fn contested_rows(&self) -> Vec<String> {
        let blind = self.blind().and_then(|b| b.metrics.plans());
        let rows: Vec<Vec<String>> = self
            .runs
            .iter()
            .filter_map(|run| {
                let c = &run.metrics.plans()?.contested;
                let b = blind.map(|b| &b.contested);
                Some(vec![
                    run.predictor.clone(),
                    auc_cell(c.auc_roc, c.auc_error.as_deref()),
                    cell(c.decision.regret_mean_m, 3),
                    cell(c.decision.regret_cvar10_m, 2),
                    cell(c.decision.wrong_decision_share.map(|w| 100.0 * w), 1),
                    cell(gain(c.auc_roc, b.and_then(|b| b.auc_roc)), 4),
                    cell(
                        gain(
                            b.and_then(|b| b.decision.regret_mean_m),
                            c.decision.regret_mean_m,
                        ),
                        3,
                    ),
                ])
            })
            .collect();
        render(
            &[
                "predictor",
                "AUC-ROC",
                "regret",
                "CVaR10",
                "wrong%",
                "+AUC",
                "-regret",
            ],
            &rows,
        )
    }

    fn warning_rows(&self) -> Vec<String> {
        let blind = self.blind().map(|b| &b.metrics);
        let ap = |m: &Metrics| m.warning().and_then(|w| w.average_precision);
        let rows: Vec<Vec<String>> = self
            .runs
            .iter()
            .map(|run| {
                let m = &run.metrics;
                vec![
                    run.predictor.clone(),
                    cell(m.min_ade_m, 3),
                    cell(m.min_fde_m, 3),
                    auc_cell(m.auc_roc, m.auc_error.as_deref()),
                    cell(ap(m), 4),
                    cell(gain(m.auc_roc, blind.and_then(|b| b.auc_roc)), 4),
                    cell(gain(ap(m), blind.and_then(ap)), 4),
                ]
            })
            .collect();
        let mut header = LEADING.to_vec();
        header.extend(["AP", "+AUC", "+AP"]);
        render(&header, &rows)
    }

    /// The printed summary: the set, the class shares, one row per predictor, the contested
    /// cases (planning), and the stratified set's section (`--stratify`).
    pub fn table(&self) -> String {
        let mut lines = self.header();
        if self.task == Task::Warning {
            let share = self
                .runs
                .first()
                .and_then(|r| r.metrics.warning())
                .map(|w| w.positive_share);
            lines.push(format!(
                "positive share {} (a random score's AP); +AUC, +AP: the gain over blind",
                cell(share, 4)
            ));
            lines.extend(self.warning_rows());
        } else {
            lines.push(
                "regret, CVaR10 (mean of the worst 10%): true utility lost by the chosen plan, m; \
                 +AUC, -regret: the gain over blind (positive is better)"
                    .into(),
            );
            lines.extend(self.plan_rows());
            lines.push(String::new());
            lines.push(format!(
                "contested: {} cases (blind's choice is wrong, or the true utilities are not \
                 ordered by the plans' progress)",
                self.contested
            ));
            lines.extend(self.contested_rows());
        }
        for run in &self.runs {
            if let Some(counts) = &run.masked_inputs {
                lines.push(format!("{}: {counts}", run.predictor));
            }
        }
        if let Some(s) = &self.stratified {
            lines.push(String::new());
            lines.push(format!(
                "stratified: {} cases per ground-truth class drawn from {} (pool classes {:?}); \
                 not a replacement for the natural set above",
                s.per_class, s.pool, s.pool_class_counts
            ));
            lines.push(s.results.table());
        }
        lines.join("\n")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_fit_their_longest_cell() {
        let rows = vec![
            vec![
                "tip:/a/very/long/path/model.safetensors".to_string(),
                "1.0".into(),
            ],
            vec!["cv".to_string(), "12.25".into()],
        ];
        let lines = render(&["predictor", "x"], &rows);
        assert_eq!(lines[0], format!("{:<39}      x", "predictor"));
        assert_eq!(lines[1], "tip:/a/very/long/path/model.safetensors    1.0");
        assert_eq!(lines[2], format!("{:<39}  12.25", "cv"));
        assert_eq!(
            gain(Some(0.7), Some(0.5)).map(|g| (g * 10.0).round()),
            Some(2.0)
        );
        assert_eq!(gain(None, Some(0.5)), None);
    }
}
