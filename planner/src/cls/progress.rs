//! Progress along the route against the expert's (nuPlan's `ego_progress_along_expert_route`)
//! and the `ego_is_making_progress` multiplier.

/// Progress below this counts as none, m (`score_progress_threshold: 2`,
/// `ego_progress_along_expert_route_statistics.yaml`).
pub const SCORE_PROGRESS_THRESHOLD_M: f64 = 2.0;
/// The ego makes progress when its ratio reaches this (`min_progress_threshold: 0.2`,
/// `ego_is_making_progress_statistics.yaml`).
pub const MIN_PROGRESS_RATIO: f64 = 0.2;

/// The ego's progress ratio: `min(1, max(ego, 2 m) / max(expert, 2 m))`, and 0 when the ego
/// went backwards by more than 2 m (`EgoProgressAlongExpertRouteStatistics.compute`).
pub fn progress_ratio(ego_m: f64, expert_m: f64) -> f64 {
    if ego_m < -SCORE_PROGRESS_THRESHOLD_M {
        return 0.0;
    }
    (ego_m.max(SCORE_PROGRESS_THRESHOLD_M) / expert_m.max(SCORE_PROGRESS_THRESHOLD_M)).min(1.0)
}

/// `ego_is_making_progress`: 1 when the ratio is at least [`MIN_PROGRESS_RATIO`], else 0.
pub fn making_progress(ratio: f64) -> f64 {
    if ratio >= MIN_PROGRESS_RATIO {
        1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_ratios_by_hand() {
        // Half the expert's 40 m; more than the expert is capped at 1.
        assert_eq!(progress_ratio(20.0, 40.0), 0.5);
        assert_eq!(progress_ratio(50.0, 40.0), 1.0);
        // An expert that stands (under 2 m) and an ego that stands: 2 / 2 = 1.
        assert_eq!(progress_ratio(0.5, 1.0), 1.0);
        // Standing against 40 m: 2 / 40 = 0.05, under the making-progress bound.
        assert_eq!(progress_ratio(0.0, 40.0), 0.05);
        assert_eq!(making_progress(0.05), 0.0);
        assert_eq!(making_progress(0.2), 1.0);
        // Backwards by more than 2 m: 0.
        assert_eq!(progress_ratio(-2.5, 40.0), 0.0);
    }
}
