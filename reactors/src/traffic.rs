//! The other road users as an IDM driver sees them at one step: their footprints and
//! velocities (reactive traffic follows whoever is ahead on its path, nuPlan's CLS-R).

/// Another road user at one step, case frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Box centre, m.
    pub centre_m: [f32; 2],
    /// Heading, rad.
    pub heading_rad: f32,
    /// Half length and half width, m.
    pub half_m: [f32; 2],
    /// Velocity, m/s.
    pub vel_mps: [f32; 2],
}
