//! nuPlan's closed-loop score (CLS) and its pieces, as pure functions over poses: what a
//! rollout is scored by afterwards, and what the PDM-style planner scores its proposals by.
//!
//! The score has nuPlan's form (`WeightedAverageMetricAggregator._compute_scenario_score`,
//! motional/nuplan-devkit @ e924167): the product of the multiplier metrics times the weighted
//! mean of the others,
//!
//! ```text
//! score = no_at_fault_collisions * drivable_area * driving_direction * making_progress
//!       * (5 progress + 5 ttc + 2 comfort) / 12
//! ```
//!
//! Every number comes from the devkit's configs (`config/simulation/metric_aggregator/
//! closed_loop_*_weighted_average.yaml`, `config/common/simulation_metric/`) or from PDM-Closed's
//! re-implementation (autonomousvision/tuplan_garage @ b51d5d0, `pdm_scorer.py`), each named
//! where it is used. One term is left out, as PDM-Closed leaves it out: nuPlan's speed-limit
//! compliance (weight 4), since the case maps carry no speed limits.
//!
//! - [`collision`]: nuPlan's collision types and at-fault rule, the multiplier per class.
//! - [`progress`]: progress against the expert's and the making-progress multiplier.
//! - [`ttc`]: time to collision within its bound and which tracks it looks at.
//! - [`comfort`]: Savitzky-Golay derivatives (scipy's `savgol_filter`) and the comfort bounds.
//! - [`lanes`]: the drivable area, lanes and driving direction from a case's map, judged only
//!   where the map's budget covers the ego.

pub mod collision;
pub mod comfort;
pub mod lanes;
pub mod progress;
pub mod ttc;

use serde::{Deserialize, Serialize};

/// Weight of progress along the route (`ego_progress_along_expert_route`, nuPlan: 5).
pub const PROGRESS_WEIGHT: f64 = 5.0;
/// Weight of the time to collision within bound (`time_to_collision_within_bound`, nuPlan: 5).
pub const TTC_WEIGHT: f64 = 5.0;
/// Weight of comfort (`ego_is_comfortable`, nuPlan: 2).
pub const COMFORT_WEIGHT: f64 = 2.0;

/// The terms of one score: multipliers (0, 0.5 or 1) and weighted metrics (in [0, 1]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScoreTerms {
    /// `no_ego_at_fault_collisions` ([`collision::no_at_fault_collisions`]).
    pub no_at_fault_collisions: f64,
    /// `drivable_area_compliance` (0 or 1).
    pub drivable_area: f64,
    /// `driving_direction_compliance` (0, 0.5 or 1).
    pub driving_direction: f64,
    /// `ego_is_making_progress` (0 or 1; PDM's proposal scorer has no such term: 1).
    pub making_progress: f64,
    /// Progress, in [0, 1].
    pub progress: f64,
    /// Time to collision within bound (0 or 1).
    pub ttc: f64,
    /// Comfort (0 or 1).
    pub comfort: f64,
}

impl ScoreTerms {
    /// The product of the multipliers.
    pub fn multiplier(&self) -> f64 {
        self.no_at_fault_collisions
            * self.drivable_area
            * self.driving_direction
            * self.making_progress
    }

    /// The weighted mean of progress, TTC and comfort (weights 5, 5, 2).
    pub fn weighted_mean(&self) -> f64 {
        (PROGRESS_WEIGHT * self.progress + TTC_WEIGHT * self.ttc + COMFORT_WEIGHT * self.comfort)
            / (PROGRESS_WEIGHT + TTC_WEIGHT + COMFORT_WEIGHT)
    }

    /// The score: the multipliers times the weighted mean, in [0, 1].
    pub fn score(&self) -> f64 {
        self.multiplier() * self.weighted_mean()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_score_is_the_multipliers_times_the_weighted_mean() {
        let all = ScoreTerms {
            no_at_fault_collisions: 1.0,
            drivable_area: 1.0,
            driving_direction: 1.0,
            making_progress: 1.0,
            progress: 1.0,
            ttc: 1.0,
            comfort: 1.0,
        };
        assert_eq!(all.score(), 1.0);
        // Half the progress, TTC violated, comfortable: (5 * 0.5 + 0 + 2) / 12 = 0.375; then
        // driving half against traffic (0.5): 0.1875.
        let t = ScoreTerms {
            progress: 0.5,
            ttc: 0.0,
            driving_direction: 0.5,
            ..all
        };
        assert!((t.weighted_mean() - 0.375).abs() < 1e-12);
        assert!((t.score() - 0.1875).abs() < 1e-12);
        // An at-fault collision zeroes it whatever the rest.
        let hit = ScoreTerms {
            no_at_fault_collisions: 0.0,
            ..all
        };
        assert_eq!(hit.score(), 0.0);
    }
}
