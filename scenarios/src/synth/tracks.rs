//! Tracks from motion along routes: WOMD object states with real box sizes, small position and
//! heading noise, headings from the path tangent and velocities from the noise-free motion.

use rand::Rng;
use rand_distr::StandardNormal;

use crate::model::{ObjectState, ObjectType, Track};

use super::driver::uniform;
use super::encounter::{Profile, STEPS};
use super::route::Route;

/// Standard deviation of the position noise per axis, m (about 5 cm in the plane).
pub(crate) const POSITION_NOISE_M: f64 = 0.04;

/// Standard deviation of the heading noise, rad.
pub(crate) const HEADING_NOISE_RAD: f64 = 0.01;

/// A random box (length, width, height) for `kind`, m: cars to vans 4-5.5 x 1.8-2.2, bicycles
/// about 1.8 x 0.7, pedestrians about 0.6 x 0.6.
pub(crate) fn sample_size(kind: ObjectType, rng: &mut impl Rng) -> [f64; 3] {
    match kind {
        ObjectType::Pedestrian => [
            uniform(rng, 0.5, 0.7),
            uniform(rng, 0.5, 0.7),
            uniform(rng, 1.5, 1.9),
        ],
        ObjectType::Cyclist => [
            uniform(rng, 1.6, 2.0),
            uniform(rng, 0.6, 0.8),
            uniform(rng, 1.6, 1.9),
        ],
        _ => [
            uniform(rng, 4.0, 5.5),
            uniform(rng, 1.8, 2.2),
            uniform(rng, 1.4, 1.9),
        ],
    }
}

/// The track of an agent `kind` with box `size_m` moving by `profile` along `route`.
pub(crate) fn track(
    id: i32,
    kind: ObjectType,
    route: &Route,
    profile: &Profile,
    size_m: [f64; 3],
    rng: &mut impl Rng,
) -> Track {
    let states = (0..STEPS)
        .map(|t| {
            let (s, v) = (profile.s_m[t], profile.v_mps[t]);
            let p = route.position(s);
            let h = route.heading(s);
            let nx: f64 = rng.sample(StandardNormal);
            let ny: f64 = rng.sample(StandardNormal);
            let nh: f64 = rng.sample(StandardNormal);
            ObjectState {
                center_m: [
                    p[0] + POSITION_NOISE_M * nx,
                    p[1] + POSITION_NOISE_M * ny,
                    p[2] + 0.5 * size_m[2],
                ],
                length_m: size_m[0] as f32,
                width_m: size_m[1] as f32,
                height_m: size_m[2] as f32,
                heading_rad: (h + HEADING_NOISE_RAD * nh) as f32,
                velocity_mps: [(v * h.cos()) as f32, (v * h.sin()) as f32],
                valid: true,
            }
        })
        .collect();
    Track {
        id,
        object_type: kind,
        states,
    }
}
