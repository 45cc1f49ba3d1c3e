//! `results.json` of a closed-loop run: per-rollout records and per-predictor aggregates, and
//! the printed table.

use std::collections::BTreeMap;
use std::path::Path;

use planner::Task;
use reactors::ReactorKind;
use serde::{Deserialize, Serialize};

use super::aggregates::{Interval, RolloutAggregates, VsOracle, bootstrap_means, headline_series};
use super::history::RolloutHistory;
use super::metrics::RolloutMetrics;
use super::policy::labels;
use super::settings::{OthersMode, PlannerKind, RolloutSettings};
use crate::engine::results::{CaseLists, CaseRecords, name_width, skipped_line, write_results};

/// One scored rollout.
#[derive(Debug, Clone)]
pub struct Rollout {
    /// Everything that happened.
    pub history: RolloutHistory,
    /// Its scores.
    pub metrics: RolloutMetrics,
}

/// One rollout as results record it (its metrics; the history stays in memory).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutRecord {
    /// Case id.
    pub case_id: String,
    /// Its scores.
    #[serde(flatten)]
    pub metrics: RolloutMetrics,
}

impl RolloutRecord {
    /// The record of `rollout` of case `case_id`.
    pub fn new(case_id: &str, rollout: &Rollout) -> Self {
        Self {
            case_id: case_id.to_owned(),
            metrics: rollout.metrics.clone(),
        }
    }
}

/// The metrics of `records`, in order.
fn metrics_of(records: &[RolloutRecord]) -> Vec<&RolloutMetrics> {
    records.iter().map(|r| &r.metrics).collect()
}

/// One predictor's closed-loop run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictorRollouts {
    /// Predictor name.
    pub predictor: String,
    /// Its aggregates.
    pub aggregates: RolloutAggregates,
    /// Its differences from the oracle (`log`) on the same cases (`None` for the oracle, or
    /// without one in the run).
    pub vs_oracle: Option<VsOracle>,
    /// Every rollout, in case order.
    pub rollouts: Vec<RolloutRecord>,
}

/// Everything a closed-loop run measured: the content of its `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClosedLoopResults {
    /// Always `closed_loop` (open-loop results have no such field).
    pub mode: &'static str,
    /// The planning task.
    pub task: Task,
    /// The object's reactor.
    pub reactor: ReactorKind,
    /// The run's seed.
    pub seed: u64,
    /// Time between replans, s.
    pub replan_s: f32,
    /// The planner.
    pub planner: PlannerKind,
    /// How the other agents moved.
    pub others: OthersMode,
    /// Where the cases came from.
    pub data: String,
    /// Cases rolled out.
    pub cases: usize,
    /// Scenarios or cases not rolled out, by reason.
    pub skipped: BTreeMap<String, usize>,
    /// One run per predictor.
    pub runs: Vec<PredictorRollouts>,
}

impl ClosedLoopResults {
    /// The results of a run with `settings` on cases from `data`, `skipped` by reason name:
    /// each run's aggregates, their bootstrap intervals from the run's seed, and each
    /// predictor's paired differences from the oracle (`log`) when the run has one.
    pub fn new(
        settings: &RolloutSettings,
        data: &str,
        skipped: BTreeMap<String, usize>,
        runs: Vec<(String, Vec<RolloutRecord>)>,
    ) -> Self {
        let seed = settings.seed();
        let series: Vec<[Vec<f64>; 3]> = runs
            .iter()
            .map(|(_, r)| headline_series(&metrics_of(r)))
            .collect();
        let oracle = runs.iter().position(|(name, _)| name == "log");
        let runs = runs
            .into_iter()
            .zip(&series)
            .enumerate()
            .map(|(i, ((predictor, rollouts), own))| {
                let [a, b, c]: [Interval; 3] = bootstrap_means(own, seed)
                    .try_into()
                    .expect("three series, three intervals");
                let vs_oracle = oracle.filter(|&o| o != i).map(|o| {
                    let diff: Vec<Vec<f64>> = own
                        .iter()
                        .zip(&series[o])
                        .map(|(x, y)| x.iter().zip(y).map(|(x, y)| x - y).collect())
                        .collect();
                    let d = bootstrap_means(&diff, seed);
                    VsOracle {
                        score: d[0],
                        at_fault_collision_rate: d[1],
                        collision_rate: d[2],
                    }
                });
                PredictorRollouts {
                    predictor,
                    aggregates: RolloutAggregates::of(
                        &metrics_of(&rollouts),
                        labels(settings.planner()),
                        [a, b, c],
                    ),
                    vs_oracle,
                    rollouts,
                }
            })
            .collect();
        Self {
            mode: "closed_loop",
            task: settings.task(),
            reactor: settings.reactor(),
            seed,
            replan_s: settings.replan_s(),
            planner: settings.planner(),
            others: settings.others(),
            data: data.to_owned(),
            cases: series.first().map_or(0, |s| s[0].len()),
            skipped,
            runs,
        }
    }

    /// The printed summary: the set and one row per predictor, then each predictor against
    /// the oracle.
    pub fn table(&self) -> String {
        let name = name_width(self.runs.iter().map(|r| r.predictor.as_str()));
        let mut lines = vec![
            format!(
                "closed loop: planner {}, others {}, task {}, reactor {}, seed {}, replan every {} s: {} rollouts from {}",
                self.planner,
                self.others,
                self.task,
                self.reactor,
                self.seed,
                self.replan_s,
                self.cases,
                self.data
            ),
            skipped_line(&self.skipped),
            format!(
                "{:<name$}{:>21}{:>22}{:>8}{:>8}{:>9}{:>9}{:>9}{:>8}{:>8}{:>8}  {}",
                "predictor",
                "score [95% CI]",
                "at-fault% [95% CI]",
                "coll%",
                "unavd",
                "minDist",
                "egoProg",
                "objProg",
                "brakes",
                "dynADE",
                "dynFDE",
                "plans %"
            ),
        ];
        let cell = |v: Option<f64>, d: usize| v.map_or("-".into(), |v| format!("{v:.d$}"));
        for run in &self.runs {
            let a = &run.aggregates;
            let shares: Vec<String> = a
                .plan_labels
                .iter()
                .zip(&a.plan_shares)
                .filter(|(_, s)| **s >= 0.005)
                .map(|(l, s)| format!("{l} {:.0}", 100.0 * s))
                .collect();
            lines.push(format!(
                "{:<name$}{:>21}{:>22}{:>8.2}{:>8}{:>9.2}{:>9.1}{:>9.1}{:>8.2}{:>8}{:>8}  {}",
                run.predictor,
                format!(
                    "{:.3} [{:.3}, {:.3}]",
                    a.score_mean, a.score_ci95[0], a.score_ci95[1]
                ),
                format!(
                    "{:.2} [{:.2}, {:.2}]",
                    100.0 * a.at_fault_collision_rate,
                    100.0 * a.at_fault_collision_rate_ci95[0],
                    100.0 * a.at_fault_collision_rate_ci95[1]
                ),
                100.0 * a.collision_rate,
                a.unavoidable,
                a.mean_min_distance_m,
                a.mean_ego_progress_m,
                a.mean_object_progress_m,
                a.mean_ego_hard_brakes,
                cell(a.dynamic.map(|d| d.min_ade_m), 2),
                cell(a.dynamic.map(|d| d.min_fde_m), 2),
                shares.join(" / "),
            ));
        }
        let paired: Vec<&PredictorRollouts> =
            self.runs.iter().filter(|r| r.vs_oracle.is_some()).collect();
        if !paired.is_empty() {
            lines.push(
                "against the oracle (predictor - log, paired over the same rollouts, 95% CI):"
                    .into(),
            );
            for run in paired {
                let v = run.vs_oracle.as_ref().expect("filtered");
                let pct = |i: &Interval| {
                    format!(
                        "{:+.2} [{:+.2}, {:+.2}] pp",
                        100.0 * i.mean,
                        100.0 * i.ci95[0],
                        100.0 * i.ci95[1]
                    )
                };
                lines.push(format!(
                    "  {:<26} score {:+.3} [{:+.3}, {:+.3}], at-fault {}, collisions {}",
                    run.predictor,
                    v.score.mean,
                    v.score.ci95[0],
                    v.score.ci95[1],
                    pct(&v.at_fault_collision_rate),
                    pct(&v.collision_rate)
                ));
            }
        }
        lines.join("\n")
    }

    /// Writes `results.json` atomically, its rollout records as `records` says (the JSON-lines
    /// form keeps them apart, [`CaseRecords::Jsonl`]).
    pub fn write_json(&mut self, path: &Path, records: CaseRecords) -> std::io::Result<()> {
        write_results(self, path, records)
    }
}

impl CaseLists for ClosedLoopResults {
    type Record = RolloutRecord;
    const LIST: &'static str = "rollouts";

    fn lists(&mut self) -> Vec<(String, &mut Vec<RolloutRecord>)> {
        self.runs
            .iter_mut()
            .map(|r| (r.predictor.clone(), &mut r.rollouts))
            .collect()
    }
}
