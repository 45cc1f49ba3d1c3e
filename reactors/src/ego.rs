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

/// The ego's heading at a step, found only when asked: the direction of travel as a vector
/// (its `atan2` is the heading), or a heading given or kept while the ego stands. An IDM step
/// needs the angle only for a box found near the object's corridor, and most steps find none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Heading {
    /// This angle, rad.
    Rad(f32),
    /// The angle of this displacement, m.
    Towards([f32; 2]),
}

impl Heading {
    /// The angle, rad: the same bits as [`heading_towards`] gives.
    #[inline]
    pub(crate) fn rad(self) -> f32 {
        match self {
            Heading::Rad(h) => h,
            Heading::Towards(d) => d[1].atan2(d[0]),
        }
    }
}

/// The ego at one step with its heading found on demand: [`EgoAtStep`] before the `atan2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EgoPose {
    /// Box centre, m.
    pub(crate) centre_m: [f32; 2],
    pub(crate) heading: Heading,
    /// Velocity, m/s.
    pub(crate) vel_mps: [f32; 2],
}

impl From<&EgoAtStep> for EgoPose {
    fn from(ego: &EgoAtStep) -> Self {
        Self {
            centre_m: ego.centre_m,
            heading: Heading::Rad(ego.heading_rad),
            vel_mps: ego.vel_mps,
        }
    }
}

/// The ego's state at each step of a planned future: step `k` is the ego at `ego_points[k]`
/// (the start, then the plan), heading towards the next point (kept while it stands), moving
/// at its last displacement over `dt_s`. One value per plan point.
pub fn ego_along_plan(start: &EgoStart, plan_xy_m: &[[f32; 2]], dt_s: f32) -> Vec<EgoAtStep> {
    ego_poses(start, plan_xy_m, dt_s)
        .map(|pose| EgoAtStep {
            centre_m: pose.centre_m,
            heading_rad: pose.heading.rad(),
            vel_mps: pose.vel_mps,
        })
        .collect()
}

/// [`ego_along_plan`] with the headings left to be found ([`Heading`]).
pub(crate) fn ego_poses<'p>(
    start: &EgoStart,
    plan_xy_m: &'p [[f32; 2]],
    dt_s: f32,
) -> impl Iterator<Item = EgoPose> + 'p {
    let (mut before, mut at) = (start.before_xy_m, start.xy_m);
    let mut heading = Heading::Rad(start.heading_rad);
    plan_xy_m.iter().map(move |&next| {
        if is_moving(at, next) {
            heading = Heading::Towards(sub(next, at));
        }
        let pose = EgoPose {
            centre_m: at,
            heading,
            vel_mps: [(at[0] - before[0]) / dt_s, (at[1] - before[1]) / dt_s],
        };
        (before, at) = (at, next);
        pose
    })
}

/// The heading from `at` towards `next`, or `kept_rad` when they are closer than 1 mm
/// (`STILL_M`).
pub fn heading_towards(at: [f32; 2], next: [f32; 2], kept_rad: f32) -> f32 {
    if is_moving(at, next) {
        Heading::Towards(sub(next, at)).rad()
    } else {
        kept_rad
    }
}

/// Whether `next` is farther than 1 mm (`STILL_M`) from `at`, from the squares where they
/// decide it (every step of every plan asks).
#[inline]
fn is_moving(at: [f32; 2], next: [f32; 2]) -> bool {
    dist_cmp(next, at, STILL_M) == Some(std::cmp::Ordering::Greater)
}
