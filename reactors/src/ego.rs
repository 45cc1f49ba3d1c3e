//! The ego as the object sees it: where it starts a planned future ([`EgoStart`]) and where it
//! is, heading and moving at each step ([`EgoAtStep`], [`ego_along_plan`]). Case frame, m.

use scenarios::case::Case;
use scenarios::geometry::{dist_cmp, sub};

/// Plan points closer than this are the ego standing still (its heading is kept), m.
pub(crate) const STILL_M: f32 = 1e-3;

/// The ego as the object sees it at one step, case frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoAtStep {
    /// Box centre, m.
    pub centre_m: [f32; 2],
    /// Heading, rad.
    pub heading_rad: f32,
    /// Velocity, m/s.
    pub vel_mps: [f32; 2],
}

/// Where the ego starts a planned future: what [`crate::drive`] needs besides the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoStart {
    /// Position now, m.
    pub xy_m: [f32; 2],
    /// Position one step before, m (its velocity now is the displacement from it).
    pub before_xy_m: [f32; 2],
    /// Heading now, rad (kept while the ego stands still).
    pub heading_rad: f32,
}

impl EgoStart {
    /// The ego of `case` at its current step: the observed step before gives its velocity
    /// (when invalid, the first planned step mirrored); a non-finite heading counts as 0.
    pub fn of_case(case: &Case, plan_xy_m: &[[f32; 2]]) -> Self {
        let (ego, current) = (&case.ego, case.current);
        let xy_m = ego.xy_m[current];
        let observed = (current > 0 && ego.valid[current - 1])
            .then(|| ego.xy_m[current - 1])
            .filter(|p| p[0].is_finite() && p[1].is_finite());
        let before_xy_m = observed.unwrap_or_else(|| {
            let next = plan_xy_m.first().copied().unwrap_or(xy_m);
            [2.0 * xy_m[0] - next[0], 2.0 * xy_m[1] - next[1]]
        });
        let heading_rad = Some(ego.heading_rad[current])
            .filter(|h| h.is_finite())
            .unwrap_or(0.0);
        Self {
            xy_m,
            before_xy_m,
            heading_rad,
        }
    }
}

/// The ego's state at each step of a planned future: step `k` is the ego at `ego_points[k]`
/// (the start, then the plan), heading towards the next point (kept while it stands), moving
/// at its last displacement over `dt_s`. One value per plan point.
pub fn ego_along_plan(start: &EgoStart, plan_xy_m: &[[f32; 2]], dt_s: f32) -> Vec<EgoAtStep> {
    let mut out = Vec::with_capacity(plan_xy_m.len());
    let (mut before, mut at, mut heading_rad) = (start.before_xy_m, start.xy_m, start.heading_rad);
    for &next in plan_xy_m {
        heading_rad = heading_towards(at, next, heading_rad);
        out.push(EgoAtStep {
            centre_m: at,
            heading_rad,
            vel_mps: [(at[0] - before[0]) / dt_s, (at[1] - before[1]) / dt_s],
        });
        (before, at) = (at, next);
    }
    out
}

/// The heading from `at` towards `next`, or `kept_rad` when they are closer than 1 mm
/// (`STILL_M`).
pub fn heading_towards(at: [f32; 2], next: [f32; 2], kept_rad: f32) -> f32 {
    // `dist(next, at) > STILL_M`, from the squares where they decide it (every step of every
    // plan asks).
    if dist_cmp(next, at, STILL_M) == Some(std::cmp::Ordering::Greater) {
        let d = sub(next, at);
        d[1].atan2(d[0])
    } else {
        kept_rad
    }
}
