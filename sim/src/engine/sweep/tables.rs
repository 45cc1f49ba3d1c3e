//! A sweep's markdown tables (mean ± sd over seeds), per reactor: accuracy and AUC-ROC with the
//! baselines (blind, cv, log) above the models; for each task its decision metrics and the
//! gains over blind (paired by seed); and the paper's numbers beside ours. Also `summary.csv`.

use planner::Task;
use reactors::ReactorKind;

use super::paper::paper_row;
use super::report::{Slot, SweepResults, SweepRow, TaskScores, mean_sd};
use super::spec::{AucTask, Axis, ModelKind};

/// A column of `summary.csv`: its name and how to read it from a row of the results.
pub type Column = (String, Box<dyn Fn(&SweepResults, &SweepRow) -> f64>);

/// `get(row) - get(blind of row)` (NaN without a blind row; `+ 0.0` writes blind's own
/// zero gain as 0, not -0).
fn over_blind(
    results: &SweepResults,
    row: &SweepRow,
    task: AucTask,
    get: fn(&TaskScores) -> f64,
) -> f64 {
    match results.blind_of(row) {
        Some(b) => get(&row.scores_of(task)) - get(&b.scores_of(task)) + 0.0,
        None => f64::NAN,
    }
}

/// The columns of `summary.csv` for `family`.
pub fn summary_columns(family: Task) -> Vec<Column> {
    let mut cols: Vec<Column> = vec![
        ("min_ade_m".into(), Box::new(|_, r| r.min_ade_m)),
        ("min_fde_m".into(), Box::new(|_, r| r.min_fde_m)),
        ("w_ade_m".into(), Box::new(|_, r| r.w_ade_m)),
        ("w_fde_m".into(), Box::new(|_, r| r.w_fde_m)),
    ];
    for &t in AucTask::of_family(family) {
        let n = t.name().to_lowercase();
        let score = |name: String, get: fn(&TaskScores) -> f64| -> Column {
            (
                name,
                Box::new(move |_: &SweepResults, r: &SweepRow| get(&r.scores_of(t))),
            )
        };
        let gain = |name: String, get: fn(&TaskScores) -> f64, sign: f64| -> Column {
            (
                name,
                Box::new(move |res: &SweepResults, r: &SweepRow| {
                    sign * over_blind(res, r, t, get) + 0.0
                }),
            )
        };
        cols.push(score(format!("auc_roc_{n}"), |s| s.auc_roc));
        if family == Task::Warning {
            cols.push(score(format!("average_precision_{n}"), |s| {
                s.average_precision
            }));
            cols.push(score(format!("positive_share_{n}"), |s| s.positive_share));
            cols.push(gain(format!("gain_auc_roc_{n}"), |s| s.auc_roc, 1.0));
            cols.push(gain(
                format!("gain_average_precision_{n}"),
                |s| s.average_precision,
                1.0,
            ));
        } else {
            cols.push(score(format!("auc_roc_untied_{n}"), |s| s.auc_roc_untied));
            cols.push(score(format!("regret_mean_m_{n}"), |s| s.regret_mean_m));
            cols.push(score(format!("regret_cvar10_m_{n}"), |s| s.regret_cvar10_m));
            cols.push(score(format!("wrong_decision_share_{n}"), |s| {
                s.wrong_decision_share
            }));
            cols.push(gain(format!("gain_auc_roc_{n}"), |s| s.auc_roc, 1.0));
            cols.push(gain(
                format!("gain_regret_m_{n}"),
                |s| s.regret_mean_m,
                -1.0,
            ));
            cols.push(score(format!("contested_cases_{n}"), |s| s.contested_cases));
            cols.push(score(format!("contested_auc_roc_{n}"), |s| {
                s.contested_auc_roc
            }));
            cols.push(score(format!("contested_regret_mean_m_{n}"), |s| {
                s.contested_regret_mean_m
            }));
        }
    }
    cols
}

/// `mean ± sd` of `values` with `digits` decimals (`mean` alone for one value, `-` for none).
fn pm(values: &[f64], digits: usize) -> String {
    let (m, s) = mean_sd(values);
    if !m.is_finite() {
        "-".into()
    } else if s.is_finite() {
        format!("{m:.digits$} ± {s:.digits$}")
    } else {
        format!("{m:.digits$}")
    }
}

/// A markdown table's header line and separator.
fn header(cols: &[&str]) -> String {
    format!("| {} |\n|{}\n", cols.join(" | "), "---|".repeat(cols.len()))
}

/// The groups of one reactor in table order: baselines first, then by value and model.
fn ordered<'a>(
    groups: &'a std::collections::BTreeMap<(ReactorKind, ModelKind, Slot), Vec<&'a SweepRow>>,
    reactor: ReactorKind,
) -> Vec<(Slot, ModelKind, &'a Vec<&'a SweepRow>)> {
    let mut keyed: Vec<(Slot, ModelKind, &Vec<&SweepRow>)> = groups
        .iter()
        .filter(|((r, _, _), _)| *r == reactor)
        .map(|((_, m, s), rows)| (*s, *m, rows))
        .collect();
    keyed.sort_by_key(|(s, m, _)| (*s, *m));
    keyed
}

impl SweepResults {
    /// One CSV line per (reactor, model, value): mean and standard deviation over seeds of the
    /// accuracy, of each task's AUC-ROC (every case and untied), regret and average precision,
    /// and of the gains over blind (paired by seed).
    pub fn summary_csv(&self) -> String {
        let cols = summary_columns(self.family);
        let mut out = format!("reactor,model,{},seeds", self.axis);
        for (name, _) in &cols {
            out.push_str(&format!(",{name}_mean,{name}_sd"));
        }
        out.push('\n');
        for ((reactor, model, slot), rows) in self.groups() {
            out.push_str(&format!(
                "{reactor},{},{},{}",
                model.name(),
                match slot {
                    Slot::Baseline => String::new(),
                    s => self.slot_label(s),
                },
                rows.len()
            ));
            for (_, get) in &cols {
                let (m, s) = mean_sd(&rows.iter().map(|r| get(self, r)).collect::<Vec<_>>());
                out.push_str(&format!(",{m:.6},{s:.6}"));
            }
            out.push('\n');
        }
        out
    }

    fn values_of(rows: &[&SweepRow], get: impl Fn(&SweepRow) -> f64) -> Vec<f64> {
        rows.iter().map(|r| get(r)).collect()
    }

    fn accuracy_table(&self, reactor: ReactorKind) -> String {
        let groups = self.groups();
        let tasks = AucTask::of_family(self.family);
        let mut cols = vec![
            self.axis.name().to_string(),
            "model".into(),
            "minADE (m)".into(),
            "minFDE (m)".into(),
            "wADE (m)".into(),
            "wFDE (m)".into(),
        ];
        cols.extend(tasks.iter().map(|t| format!("AUC-ROC_{}", t.name())));
        let names: Vec<&str> = cols.iter().map(String::as_str).collect();
        let mut out = header(&names);
        for (slot, model, rows) in ordered(&groups, reactor) {
            let mut cells = vec![
                self.slot_label(slot),
                model.name().into(),
                pm(&Self::values_of(rows, |r| r.min_ade_m), 2),
                pm(&Self::values_of(rows, |r| r.min_fde_m), 2),
                pm(&Self::values_of(rows, |r| r.w_ade_m), 2),
                pm(&Self::values_of(rows, |r| r.w_fde_m), 2),
            ];
            for &t in tasks {
                cells.push(pm(&Self::values_of(rows, |r| r.auc_of(t)), 3));
            }
            out.push_str(&format!("| {} |\n", cells.join(" | ")));
        }
        out
    }

    fn decision_table(&self, reactor: ReactorKind, task: AucTask) -> String {
        let groups = self.groups();
        let mut out = header(&[
            self.axis.name(),
            "model",
            "AUC-ROC",
            "untied",
            "regret (m)",
            "CVaR10 (m)",
            "wrong (%)",
            "+AUC vs blind",
            "-regret vs blind (m)",
            "contested AUC",
            "contested regret (m)",
        ]);
        for (slot, model, rows) in ordered(&groups, reactor) {
            let s =
                |get: fn(&TaskScores) -> f64| Self::values_of(rows, |r| get(&r.scores_of(task)));
            let gain = |get: fn(&TaskScores) -> f64, sign: f64| {
                Self::values_of(rows, |r| sign * over_blind(self, r, task, get) + 0.0)
            };
            let cells = [
                self.slot_label(slot),
                model.name().into(),
                pm(&s(|x| x.auc_roc), 3),
                pm(&s(|x| x.auc_roc_untied), 3),
                pm(&s(|x| x.regret_mean_m), 3),
                pm(&s(|x| x.regret_cvar10_m), 2),
                pm(&s(|x| 100.0 * x.wrong_decision_share), 1),
                pm(&gain(|x| x.auc_roc, 1.0), 3),
                pm(&gain(|x| x.regret_mean_m, -1.0), 3),
                pm(&s(|x| x.contested_auc_roc), 3),
                pm(&s(|x| x.contested_regret_mean_m), 3),
            ];
            out.push_str(&format!("| {} |\n", cells.join(" | ")));
        }
        out.push_str(&format!(
            "\nContested cases (blind's choice is wrong, or the true utilities are not ordered by the plans' progress): {} per seed.\n",
            pm(&self.per_seed(reactor, task, |s| s.contested_cases), 0)
        ));
        out
    }

    /// A number that is the same for every model of a (reactor, seed), read from the blind
    /// baseline's rows: one value per seed.
    fn per_seed(
        &self,
        reactor: ReactorKind,
        task: AucTask,
        get: fn(&TaskScores) -> f64,
    ) -> Vec<f64> {
        self.rows
            .iter()
            .filter(|r| r.reactor == reactor && r.model == ModelKind::Blind)
            .map(|r| get(&r.scores_of(task)))
            .collect()
    }

    fn warning_table(&self, reactor: ReactorKind) -> String {
        let groups = self.groups();
        let t = AucTask::W;
        let mut out = header(&[
            self.axis.name(),
            "model",
            "AUC-ROC",
            "AP",
            "+AUC vs blind",
            "+AP vs blind",
        ]);
        for (slot, model, rows) in ordered(&groups, reactor) {
            let s = |get: fn(&TaskScores) -> f64| Self::values_of(rows, |r| get(&r.scores_of(t)));
            let gain = |get: fn(&TaskScores) -> f64| {
                Self::values_of(rows, |r| over_blind(self, r, t, get))
            };
            let cells = [
                self.slot_label(slot),
                model.name().into(),
                pm(&s(|x| x.auc_roc), 3),
                pm(&s(|x| x.average_precision), 3),
                pm(&gain(|x| x.auc_roc), 3),
                pm(&gain(|x| x.average_precision), 3),
            ];
            out.push_str(&format!("| {} |\n", cells.join(" | ")));
        }
        out.push_str(&format!(
            "\nPositive share (near collisions; a random score's AP): {} per seed.\n",
            pm(&self.per_seed(reactor, t, |s| s.positive_share), 4)
        ));
        out
    }

    /// Our numbers beside the paper's rows for this reactor (alpha sweeps at the paper's K).
    fn paper_table(&self, reactor: ReactorKind) -> Option<String> {
        if self.axis != Axis::Alpha {
            return None;
        }
        let groups = self.groups();
        let tasks = AucTask::of_family(self.family);
        let mut cols = vec![
            "paper".to_string(),
            "model".into(),
            "alpha".into(),
            "minFDE ours".into(),
            "minFDE paper".into(),
        ];
        for t in tasks {
            cols.push(format!("AUC-ROC_{} ours", t.name()));
            if self.family == Task::Warning {
                cols.push("AP ours".into());
            }
            cols.push(format!("AUC_{} paper", t.name()));
        }
        let names: Vec<&str> = cols.iter().map(String::as_str).collect();
        let mut out = header(&names);
        let mut any = false;
        for (slot, model, rows) in ordered(&groups, reactor) {
            let Slot::Value(i) = slot else { continue };
            let Some(alpha) = self.values.get(i).copied() else {
                continue;
            };
            let Some(paper) = paper_row(self.family, self.agents, reactor, model, alpha) else {
                continue;
            };
            any = true;
            let num = |v: Option<f64>, d: usize| v.map_or("-".into(), |v| format!("{v:.d$}"));
            let mut cells = vec![
                paper.table.to_string(),
                model.name().into(),
                self.axis.label(alpha),
                pm(&Self::values_of(rows, |r| r.min_fde_m), 2),
                num(paper.min_fde_m, 2),
            ];
            for &t in tasks {
                cells.push(pm(&Self::values_of(rows, |r| r.auc_of(t)), 3));
                if self.family == Task::Warning {
                    cells.push(pm(
                        &Self::values_of(rows, |r| r.scores_of(t).average_precision),
                        3,
                    ));
                }
                cells.push(num(paper.auc(t), 3));
            }
            out.push_str(&format!("| {} |\n", cells.join(" | ")));
        }
        any.then_some(out)
    }

    /// The tables as markdown: per reactor, accuracy and AUC-ROC (baselines first), each task's
    /// decisions with the gains over blind, and the paper's numbers beside ours.
    pub fn markdown(&self) -> String {
        let mut out = format!(
            "# Sweep over {} ({} family)\n\n{}.\n\nMean ± standard deviation over seeds. The baselines (`-` in the {} column: blind, cv and the oracle log) are not trained; gains over blind are taken per seed, then averaged (positive is better).\n",
            self.axis, self.family, self.protocol, self.axis
        );
        for reactor in self.reactors() {
            out.push_str(&format!(
                "\n## Reactor `{reactor}`\n\n### Accuracy and AUC-ROC\n\n{}",
                self.accuracy_table(reactor)
            ));
            if self.family == Task::Warning {
                out.push_str(&format!(
                    "\n### Warning: ROC-AUC and average precision\n\n{}",
                    self.warning_table(reactor)
                ));
            } else {
                for &t in AucTask::of_family(self.family) {
                    out.push_str(&format!(
                        "\n### Decisions under u_{} (regret: true utility lost by the chosen plan)\n\n{}",
                        t.name(),
                        self.decision_table(reactor, t)
                    ));
                }
            }
            if let Some(table) = self.paper_table(reactor) {
                out.push_str(&format!("\n### Beside the paper\n\n{table}"));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;

    fn scores(auc: f64, regret: f64) -> TaskScores {
        TaskScores {
            auc_roc: auc,
            auc_roc_untied: auc,
            regret_mean_m: regret,
            regret_cvar10_m: 2.0 * regret,
            wrong_decision_share: 0.1,
            plan_kl: 0.5,
            contested_cases: 40.0,
            contested_auc_roc: 0.6,
            contested_regret_mean_m: 3.0 * regret,
            average_precision: f64::NAN,
            positive_share: f64::NAN,
        }
    }

    fn row(model: ModelKind, value: Option<f64>, seed: u64, auc: f64, regret: f64) -> SweepRow {
        SweepRow {
            reactor: ReactorKind::Heuristic,
            value,
            model,
            seed,
            alpha: value,
            k: value.map(|_| 6),
            min_ade_m: 1.0 + seed as f64,
            min_fde_m: 2.0,
            w_ade_m: 3.0,
            w_fde_m: 4.0,
            scores: BTreeMap::from([
                (AucTask::P, scores(auc, regret)),
                (AucTask::Pa, scores(0.5, regret)),
            ]),
            epochs: 3,
            train_s: 1.0,
        }
    }

    #[test]
    fn tables_hold_baselines_gains_and_the_paper() {
        let results = SweepResults {
            axis: Axis::Alpha,
            values: vec![0.0, 20.0],
            family: Task::Planning,
            agents: 2,
            protocol: "test".into(),
            rows: vec![
                row(ModelKind::Tap, Some(0.0), 0, 0.6, 1.0),
                row(ModelKind::Tap, Some(0.0), 1, 0.8, 1.0),
                row(ModelKind::TipP, Some(20.0), 0, 0.7, 0.5),
                row(ModelKind::Blind, None, 0, 0.65, 2.0),
                row(ModelKind::Blind, None, 1, 0.65, 2.0),
            ],
        };
        let md = results.markdown();
        // TAP over two seeds: minADE 1 and 2 -> 1.50 ± 0.71; AUC_P 0.6 and 0.8 -> 0.700 ± 0.141.
        assert!(
            md.contains("| 0 | TAP | 1.50 ± 0.71 | 2.00 ± 0.00 | 3.00 ± 0.00 | 4.00 ± 0.00 | 0.700 ± 0.141 | 0.500 ± 0.000 |"),
            "{md}"
        );
        // Blind is a baseline row, listed first; TIP_P at alpha 20, one seed.
        assert!(md.contains("| - | blind |"), "{md}");
        assert!(md.contains("| 20 | TIP_P | 1.00 |"), "{md}");
        // Gains over blind per seed: TAP 0.6 - 0.65 and 0.8 - 0.65 -> 0.050 ± 0.141; regret
        // 2 - 1 = 1 on both seeds.
        assert!(md.contains("| 0.050 ± 0.141 | 1.000 ± 0.000 |"), "{md}");
        // The paper's Table I/II rows beside ours (heuristic): TAP 0.594 / 0.616, TIP_P 0.667.
        assert!(md.contains("| Tables I, II | TAP | 0 |"), "{md}");
        assert!(md.contains("| 0.594 |") && md.contains("| 0.667 |"), "{md}");
        let summary = results.summary_csv();
        // TAP, TIP_P and blind groups.
        assert_eq!(summary.lines().count(), 1 + 3);
        assert!(summary.starts_with("reactor,model,alpha,seeds,min_ade_m_mean,min_ade_m_sd"));
        assert!(summary.contains("gain_regret_m_p_mean"));
        assert_eq!(results.runs_csv().lines().count(), 1 + 5);
        let figures = results.figures();
        assert_eq!(figures.len(), 1);
        assert_eq!(figures[0].0, "alpha-heuristic.svg");
    }
}
