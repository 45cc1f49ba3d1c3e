//! The ego (or another road user) as the object's leader: whether its box lies on the object's
//! corridor ahead, and if so the gap to it and its speed along the lane (see the module docs of [`crate::idm`]).

use scenarios::geometry::{OrientedBox, cross, dot, sub};

use super::lane::Lane;

/// The ego at one step.
pub(super) struct EgoBox {
    /// Its footprint.
    pub(super) body: OrientedBox<f32>,
    /// Velocity, m/s.
    pub(super) vel_mps: [f32; 2],
}

impl EgoBox {
    /// The box centred at `centre_m` along `heading_rad` with half length and width `half_m`,
    /// moving at `vel_mps`.
    pub(super) fn of(
        centre_m: [f32; 2],
        heading_rad: f32,
        half_m: [f32; 2],
        vel_mps: [f32; 2],
    ) -> Self {
        Self {
            body: OrientedBox {
                centre_m,
                heading_rad,
                half_m,
            },
            vel_mps,
        }
    }

    /// Unit heading (only a box found on the corridor needs it: most steps find none).
    fn dir(&self) -> [f32; 2] {
        let (sin, cos) = self.body.heading_rad.sin_cos();
        [cos, sin]
    }
}

/// Gap between the projections of a piece of the corridor and a box on one of the piece's
/// axes beyond which they are apart, m: far above the rounding of f32 case-frame coordinates
/// (3e-5 m a few hundred metres out), so the cheap test never disagrees with parry2d's.
const SEPARATED_M: f32 = 0.01;

/// Sizes of the object that the step needs.
#[derive(Debug, Clone, Copy)]
pub(super) struct ObjectBox {
    /// Half length, m.
    pub(super) half_length_m: f32,
    /// Half width, m.
    pub(super) half_width_m: f32,
}

/// The ego's box as a leader of the object at progress `s_m`: the gap from the object's front
/// bumper to the ego's rear along the path and the ego's speed along it, m and m/s.
pub(super) fn leader(
    lane: &Lane,
    s_m: f32,
    lookahead_m: f32,
    object: &ObjectBox,
    ego: &EgoBox,
) -> Option<(f32, f32)> {
    let (from_m, to_m) = (s_m, s_m + object.half_length_m + lookahead_m);
    let body = &ego.body;
    let radius_m = body.radius_m();
    let points = lane.line.points_m();
    let mut i = lane.segment_at(from_m);
    let mut ego_dir: Option<[f32; 2]> = None;
    while i < lane.segments() && lane.arc_m[i] < to_m {
        // Whole chunks of the corridor far from the box go at once: each of their pieces
        // would fail the distance test below.
        if let Some(next) = lane.skip_far(i, body.centre_m, object.half_width_m + radius_m) {
            i = next;
            continue;
        }
        let lo = from_m.max(lane.arc_m[i]);
        let hi = to_m.min(lane.segment_end_m(i));
        let (p, d) = (points[i], lane.dir[i]);
        let seg = i;
        i += 1;
        if hi <= lo {
            continue;
        }
        let half_m = 0.5 * (hi - lo);
        let along_m = lo + half_m - lane.arc_m[seg];
        let centre_m = [p[0] + d[0] * along_m, p[1] + d[1] * along_m];
        // Squared distances: this prefilter runs for every segment of the corridor at every
        // step, and hypot is slow.
        let (apart, reach_m) = (
            sub(centre_m, body.centre_m),
            half_m + object.half_width_m + radius_m,
        );
        if dot(apart, apart) > reach_m * reach_m {
            continue;
        }
        // The two axes of the piece separate most boxes near the corridor but not on it; a
        // gap over SEPARATED_M on either means parry2d's test below would find none.
        let dir = *ego_dir.get_or_insert_with(|| ego.dir());
        let rel = sub(body.centre_m, centre_m);
        let (along, across) = (dot(dir, d).abs(), cross(d, dir).abs());
        let ego_along_m = body.half_m[0] * along + body.half_m[1] * across;
        let ego_across_m = body.half_m[0] * across + body.half_m[1] * along;
        if dot(rel, d).abs() > half_m + ego_along_m + SEPARATED_M
            || cross(d, rel).abs() > object.half_width_m + ego_across_m + SEPARATED_M
        {
            continue;
        }
        let piece = OrientedBox {
            centre_m,
            heading_rad: lane.heading_rad[seg],
            half_m: [half_m, object.half_width_m],
        };
        if !piece.overlaps(body) {
            continue;
        }
        let ego_s_m = lane.arc_m[seg] + dot(sub(body.centre_m, p), d);
        if ego_s_m <= s_m {
            continue;
        }
        let extent_m =
            (body.half_m[0] * dot(dir, d)).abs() + (body.half_m[1] * cross(d, dir)).abs();
        let gap_m = ego_s_m - extent_m - (s_m + object.half_length_m);
        return Some((gap_m, dot(ego.vel_mps, d)));
    }
    None
}
