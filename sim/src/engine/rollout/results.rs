//! `results.json` of a closed-loop run: per-rollout records and per-predictor aggregates, and
//! the printed table.

use std::collections::BTreeMap;
use std::path::Path;

use planner::{Accuracy, AccuracyMean, Task};
use reactors::ReactorKind;
use serde::{Deserialize, Serialize};

use super::history::RolloutHistory;
use super::metrics::RolloutMetrics;
use super::settings::RolloutSettings;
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

/// A predictor's closed-loop scores over all rollouts (means over rollouts unless stated).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RolloutAggregates {
    /// Rollouts.
    pub rollouts: usize,
    /// Rollouts in which the ego collided with anyone.
    pub collisions: usize,
    /// `collisions / rollouts` (0 without rollouts).
    pub collision_rate: f64,
    /// Rollouts in which the ego collided with the object first.
    pub object_collisions: usize,
    /// Smallest ego-object box distance, m.
    pub mean_min_distance_m: f64,
    /// Smallest ego-object time to collision, over the rollouts that have one, s.
    pub mean_min_ttc_s: Option<f64>,
    /// Rollouts with a time to collision within the horizon.
    pub ttc_rollouts: usize,
    /// The ego's progress, m.
    pub mean_ego_progress_m: f64,
    /// The ego's reference progress (the smoothed log) over the same steps, m.
    pub mean_reference_progress_m: f64,
    /// The object's progress, m.
    pub mean_object_progress_m: f64,
    /// The ego's hard-braking events per rollout.
    pub mean_ego_hard_brakes: f64,
    /// The object's hard-braking events per rollout.
    pub mean_object_hard_brakes: f64,
    /// Root mean square of the ego's jerk, m/s^3.
    pub mean_ego_jerk_rms_mps3: f64,
    /// Dynamic accuracy: the forecast of the chosen plan against what happened, m.
    pub dynamic: Option<Accuracy>,
    /// Share of replans that chose each plan (conservative, normal, aggressive).
    pub plan_shares: [f64; 3],
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

impl RolloutAggregates {
    /// The aggregates of `records`.
    pub fn of(records: &[RolloutRecord]) -> Self {
        let m = || records.iter().map(|r| &r.metrics);
        let mean0 = |f: &dyn Fn(&RolloutMetrics) -> f64| mean(m().map(f)).unwrap_or(0.0);
        let collisions = m().filter(|r| r.collision.is_some()).count();
        let mut dynamic = AccuracyMean::default();
        let mut plans = [0usize; 3];
        for r in m() {
            if let Some(d) = &r.dynamic {
                dynamic.push(d);
            }
            for &k in &r.chosen {
                plans[k as usize] += 1;
            }
        }
        let replans = plans.iter().sum::<usize>().max(1) as f64;
        Self {
            rollouts: records.len(),
            collisions,
            collision_rate: collisions as f64 / records.len().max(1) as f64,
            object_collisions: m()
                .filter(|r| r.collision.as_ref().is_some_and(|c| c.with == "object"))
                .count(),
            mean_min_distance_m: mean0(&|r| r.min_distance_m),
            mean_min_ttc_s: mean(m().filter_map(|r| r.min_ttc_s)),
            ttc_rollouts: m().filter(|r| r.min_ttc_s.is_some()).count(),
            mean_ego_progress_m: mean0(&|r| r.ego_progress_m),
            mean_reference_progress_m: mean0(&|r| r.reference_progress_m),
            mean_object_progress_m: mean0(&|r| r.object_progress_m),
            mean_ego_hard_brakes: mean0(&|r| r.ego_hard_brakes as f64),
            mean_object_hard_brakes: mean0(&|r| r.object_hard_brakes as f64),
            mean_ego_jerk_rms_mps3: mean0(&|r| r.ego_jerk_rms_mps3),
            dynamic: dynamic.mean().ok(),
            plan_shares: plans.map(|n| n as f64 / replans),
        }
    }
}

/// One predictor's closed-loop run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictorRollouts {
    /// Predictor name.
    pub predictor: String,
    /// Its aggregates.
    pub aggregates: RolloutAggregates,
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
    /// The results of a run with `settings` on cases from `data`, `skipped` by reason name
    /// (parked egos included), the aggregates computed from each predictor's `runs`.
    pub fn new(
        settings: &RolloutSettings,
        data: &str,
        skipped: BTreeMap<String, usize>,
        runs: Vec<(String, Vec<RolloutRecord>)>,
    ) -> Self {
        Self {
            mode: "closed_loop",
            task: settings.task(),
            reactor: settings.reactor(),
            seed: settings.seed(),
            replan_s: settings.replan_s(),
            data: data.to_owned(),
            cases: runs.first().map_or(0, |r| r.1.len()),
            skipped,
            runs: runs
                .into_iter()
                .map(|(predictor, rollouts)| PredictorRollouts {
                    predictor,
                    aggregates: RolloutAggregates::of(&rollouts),
                    rollouts,
                })
                .collect(),
        }
    }

    /// The printed summary: the set and one row per predictor.
    pub fn table(&self) -> String {
        let name = name_width(self.runs.iter().map(|r| r.predictor.as_str()));
        let mut lines = vec![
            format!(
                "closed loop: task {}, reactor {}, seed {}, replan every {} s: {} rollouts from {}",
                self.task, self.reactor, self.seed, self.replan_s, self.cases, self.data
            ),
            skipped_line(&self.skipped),
            format!(
                "{:<name$}{:>8}{:>9}{:>9}{:>9}{:>9}{:>9}{:>8}{:>8}{:>8}{:>8}  {}",
                "predictor",
                "coll%",
                "obj.coll",
                "minDist",
                "minTTC",
                "egoProg",
                "objProg",
                "brakes",
                "jerk",
                "dynADE",
                "dynFDE",
                "plans c/n/a %"
            ),
        ];
        for run in &self.runs {
            let a = &run.aggregates;
            let cell = |v: Option<f64>, d: usize| v.map_or("-".into(), |v| format!("{v:.d$}"));
            lines.push(format!(
                "{:<name$}{:>8.2}{:>9}{:>9.2}{:>9}{:>9.1}{:>9.1}{:>8.2}{:>8.1}{:>8}{:>8}  {:.0}/{:.0}/{:.0}",
                run.predictor,
                100.0 * a.collision_rate,
                a.object_collisions,
                a.mean_min_distance_m,
                cell(a.mean_min_ttc_s, 2),
                a.mean_ego_progress_m,
                a.mean_object_progress_m,
                a.mean_ego_hard_brakes,
                a.mean_ego_jerk_rms_mps3,
                cell(a.dynamic.map(|d| d.min_ade_m), 2),
                cell(a.dynamic.map(|d| d.min_fde_m), 2),
                100.0 * a.plan_shares[0],
                100.0 * a.plan_shares[1],
                100.0 * a.plan_shares[2],
            ));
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
