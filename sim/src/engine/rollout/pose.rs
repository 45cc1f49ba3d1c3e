//! Poses: where an agent is at one step (its box's centre and heading), and where the ego is
//! on its route (progress and lateral offset as well).

use scenarios::geometry::OrientedBox;
use serde::Serialize;

/// An agent's box centre and heading at one step, case frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    /// Box centre, m.
    pub xy_m: [f32; 2],
    /// Heading, rad.
    pub heading_rad: f32,
}

impl Pose {
    /// The box of half length and half width `half_m` at this pose.
    pub fn body(&self, half_m: [f32; 2]) -> OrientedBox<f32> {
        OrientedBox {
            centre_m: self.xy_m,
            heading_rad: self.heading_rad,
            half_m,
        }
    }
}

/// The ego at one step of a trajectory, case frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EgoPose {
    /// Box centre, m.
    pub xy_m: [f32; 2],
    /// Heading, rad.
    pub heading_rad: f32,
    /// Progress along the route since the rollout's start, m (for the paper's plans, which
    /// follow the route, the distance driven).
    pub route_s_m: f32,
    /// Offset from the route, to its left, m (0 for the paper's plans).
    pub lateral_m: f32,
    /// How fast that offset changes along the route, m per m of progress.
    pub lateral_slope: f32,
}

impl EgoPose {
    /// Centre and heading.
    pub fn pose(&self) -> Pose {
        Pose {
            xy_m: self.xy_m,
            heading_rad: self.heading_rad,
        }
    }
}
