//! Planar geometry shared by every crate: vectors, segment crossings, the first crossing of
//! two polylines, and oriented boxes (overlap, distance, time to collision through parry2d).
//!
//! One kernel per idea, generic over the float type ([`Real`]: f64 for world coordinates, f32
//! for the case frame), so each caller keeps its precision and the exact arithmetic it had.
//! Where callers really differ, the difference is a parameter: how parallel two segments may
//! be ([`Parallel`]), what counts as the first crossing (the `rank` of [`first_crossing`]), and
//! the two roundings of a length ([`norm`] by `hypot`, [`norm_sqrt`] written out).
//!
//! Coordinates are metres, angles radians.

mod float;
mod oriented_box;
mod polyline;
mod segment;
mod vector;

pub use float::Real;
pub use oriented_box::OrientedBox;
pub use polyline::{
    Aabb, SegmentHit, Untried, aabb, aabb_gap, aabb_point_gap, aabbs_touch, chunk_boxes,
    first_crossing, first_crossing_within,
};
pub use segment::{
    Parallel, PreparedSegment, nearest_fraction, point_segment_distance2, segment_crossing,
};
pub use vector::{
    Planar, Vec2, add, cross, dist, dist_cmp, dist_sqrt, dot, left, lerp, norm, norm_sqrt, scale,
    sub, unit, wrap_angle, xy,
};
