//! A predictor's closed-loop scores over all its rollouts: means and rates, seeded bootstrap
//! 95 % intervals of the headline ones, and paired differences against the oracle on the same
//! cases.
//!
//! The intervals are percentile bootstraps (Efron & Tibshirani, "An Introduction to the
//! Bootstrap", 1993, ch. 13: B = 1000 resamples of the rollouts with replacement, the 2.5th and
//! 97.5th percentiles of the resampled means, linearly interpolated as numpy's `percentile`).
//! The resamples are drawn once per run from its seed, and every predictor and every paired
//! difference uses the same ones, so the intervals are paired as the rollouts are.

use planner::{Accuracy, AccuracyMean};
use rand::Rng;
use serde::Serialize;

use super::metrics::RolloutMetrics;
use crate::engine::seeds::{Stream, case_rng};

/// Bootstrap resamples per interval.
pub const BOOTSTRAP_RESAMPLES: usize = 1000;

/// A mean with its bootstrap 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// The mean over the rollouts.
    pub mean: f64,
    /// Its 95 % interval, `[low, high]`.
    pub ci95: [f64; 2],
}

/// The `q`-quantile (0..=1) of sorted `x`, interpolated linearly between order statistics.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let at = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (at - lo as f64)
}

/// The means of `series` (each one value per rollout, all of one length) with their bootstrap
/// 95 % intervals, every series resampled with the same [`BOOTSTRAP_RESAMPLES`] draws of the
/// rollouts from `seed`. Empty series give 0 and `[0, 0]`.
pub fn bootstrap_means(series: &[Vec<f64>], seed: u64) -> Vec<Interval> {
    let n = series.first().map_or(0, Vec::len);
    if n == 0 {
        return series
            .iter()
            .map(|_| Interval {
                mean: 0.0,
                ci95: [0.0; 2],
            })
            .collect();
    }
    let mut rng = case_rng(seed, "closed-loop aggregates", Stream::Bootstrap);
    let mut means = vec![Vec::with_capacity(BOOTSTRAP_RESAMPLES); series.len()];
    let mut sums = vec![0.0f64; series.len()];
    for _ in 0..BOOTSTRAP_RESAMPLES {
        sums.iter_mut().for_each(|s| *s = 0.0);
        for _ in 0..n {
            let i = rng.random_range(0..n);
            for (s, x) in sums.iter_mut().zip(series) {
                *s += x[i];
            }
        }
        for (m, s) in means.iter_mut().zip(&sums) {
            m.push(s / n as f64);
        }
    }
    series
        .iter()
        .zip(means)
        .map(|(x, mut m)| {
            m.sort_by(f64::total_cmp);
            Interval {
                mean: x.iter().sum::<f64>() / n as f64,
                ci95: [quantile(&m, 0.025), quantile(&m, 0.975)],
            }
        })
        .collect()
}

/// A predictor's rollouts against the oracle's on the same cases: the mean difference
/// (predictor minus oracle) with its paired bootstrap 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VsOracle {
    /// Score.
    pub score: Interval,
    /// At-fault collision rate.
    pub at_fault_collision_rate: Interval,
    /// Collision rate.
    pub collision_rate: Interval,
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
    /// Its bootstrap 95 % interval.
    pub collision_rate_ci95: [f64; 2],
    /// Rollouts in which the ego caused a collision (nuPlan's at-fault rule).
    pub at_fault_collisions: usize,
    /// `at_fault_collisions / rollouts`.
    pub at_fault_collision_rate: f64,
    /// Its bootstrap 95 % interval.
    pub at_fault_collision_rate_ci95: [f64; 2],
    /// Rollouts whose every fixed candidate collides at fault ([`super::RolloutMetrics::unavoidable`]).
    pub unavoidable: usize,
    /// The at-fault collision rate over the rollouts that are not unavoidable.
    pub at_fault_collision_rate_avoidable: f64,
    /// nuPlan's closed-loop score ([`super::score::RolloutScore::score`]).
    pub score_mean: f64,
    /// Its bootstrap 95 % interval.
    pub score_ci95: [f64; 2],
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
    /// Dynamic accuracy: the forecast of the chosen candidate against what happened, m.
    pub dynamic: Option<Accuracy>,
    /// What the planner can drive after a replan, in its order (the paper's three plans; the
    /// PDM planner's proposals and the brake).
    pub plan_labels: Vec<&'static str>,
    /// Share of replans that drove each of [`RolloutAggregates::plan_labels`].
    pub plan_shares: Vec<f64>,
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// The three headline series of the rollouts' `metrics`: score, at-fault collision, collision
/// (0 or 1).
pub fn headline_series(metrics: &[&RolloutMetrics]) -> [Vec<f64>; 3] {
    let m = || metrics.iter().map(|r| &r.score);
    [
        m().map(|s| s.score).collect(),
        m().map(|s| f64::from(u8::from(s.at_fault_collision)))
            .collect(),
        m().map(|s| f64::from(u8::from(s.collided))).collect(),
    ]
}

impl RolloutAggregates {
    /// The aggregates of the rollouts' `metrics`, whose candidates are `labels`, with the
    /// headline intervals `headline` ([`headline_series`] through [`bootstrap_means`]).
    pub fn of(
        metrics: &[&RolloutMetrics],
        labels: Vec<&'static str>,
        headline: [Interval; 3],
    ) -> Self {
        let m = || metrics.iter().copied();
        let mean0 = |f: &dyn Fn(&RolloutMetrics) -> f64| mean(m().map(f)).unwrap_or(0.0);
        let collisions = m().filter(|r| r.score.collided).count();
        let at_fault = m().filter(|r| r.score.at_fault_collision).count();
        let unavoidable = m().filter(|r| r.unavoidable).count();
        let avoidable_at_fault = m()
            .filter(|r| !r.unavoidable && r.score.at_fault_collision)
            .count();
        let mut dynamic = AccuracyMean::default();
        let mut counts = vec![0usize; labels.len()];
        for r in m() {
            if let Some(d) = &r.dynamic {
                dynamic.push(d);
            }
            for k in &r.chosen {
                if let Some(i) = labels.iter().position(|l| l == k) {
                    counts[i] += 1;
                }
            }
        }
        let replans = counts.iter().sum::<usize>().max(1) as f64;
        let n = metrics.len().max(1) as f64;
        let [score, at_fault_ci, collision_ci] = headline;
        Self {
            rollouts: metrics.len(),
            collisions,
            collision_rate: collisions as f64 / n,
            collision_rate_ci95: collision_ci.ci95,
            at_fault_collisions: at_fault,
            at_fault_collision_rate: at_fault as f64 / n,
            at_fault_collision_rate_ci95: at_fault_ci.ci95,
            unavoidable,
            at_fault_collision_rate_avoidable: avoidable_at_fault as f64
                / (metrics.len() - unavoidable).max(1) as f64,
            score_mean: score.mean,
            score_ci95: score.ci95,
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
            plan_shares: counts.iter().map(|&c| c as f64 / replans).collect(),
            plan_labels: labels,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_as_numpy() {
        // numpy.percentile([1, 2, 3, 4], [25, 50, 97.5]) = 1.75, 2.5, 3.925.
        let x = [1.0, 2.0, 3.0, 4.0];
        assert!((quantile(&x, 0.25) - 1.75).abs() < 1e-12);
        assert!((quantile(&x, 0.5) - 2.5).abs() < 1e-12);
        assert!((quantile(&x, 0.975) - 3.925).abs() < 1e-12);
    }

    #[test]
    fn bootstrap_intervals_hold_the_mean_and_repeat_with_the_seed() {
        // 100 rollouts, 10 % collisions: the mean is 0.1 and its interval holds it, inside
        // [0, 1]; a constant series has a zero-width interval at its value.
        let hits: Vec<f64> = (0..100).map(|i| f64::from(u8::from(i % 10 == 0))).collect();
        let flat = vec![0.5; 100];
        let a = bootstrap_means(&[hits.clone(), flat.clone()], 3);
        assert!((a[0].mean - 0.1).abs() < 1e-12);
        assert!(a[0].ci95[0] < 0.1 && 0.1 < a[0].ci95[1], "{:?}", a[0]);
        assert!(a[0].ci95[0] >= 0.0 && a[0].ci95[1] <= 1.0);
        // The binomial standard error is sqrt(0.1 * 0.9 / 100) = 0.03: the interval spans
        // about 4 of them.
        let width = a[0].ci95[1] - a[0].ci95[0];
        assert!((0.08..0.16).contains(&width), "{width}");
        assert_eq!(a[1].ci95, [0.5, 0.5]);
        assert_eq!(bootstrap_means(&[hits.clone(), flat], 3), a);
        assert_ne!(bootstrap_means(&[hits], 4)[0].ci95, a[0].ci95);
    }
}
