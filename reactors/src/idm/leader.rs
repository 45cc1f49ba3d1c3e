//! The ego (or another road user) as the object's leader: whether its box lies on the object's
//! corridor ahead, and if so the gap to it and its speed along the lane (see the module docs of [`crate::idm`]).

use scenarios::geometry::{OrientedBox, cross, dot, sub};

use super::lane::{FAR_SLACK_M, Lane};
use crate::ego::Heading;

/// The ego (or another road user) at one step.
pub(super) struct EgoBox {
    /// Box centre, m.
    centre_m: [f32; 2],
    /// Its heading, found only for a box near the corridor.
    heading: Heading,
    /// Half length and half width, m.
    half_m: [f32; 2],
    /// The footprint's radius ([`OrientedBox::radius_m`]), m.
    radius_m: f32,
    /// Velocity, m/s.
    pub(super) vel_mps: [f32; 2],
}

impl EgoBox {
    /// The box centred at `centre_m` along `heading` with half length and width and radius
    /// `(half_m, radius_m)` (the radius as [`OrientedBox::radius_m`] gives it, from the
    /// caller: the ego's halves never change, so its driver computes it once), moving at
    /// `vel_mps`.
    #[inline]
    pub(super) fn of(
        centre_m: [f32; 2],
        heading: Heading,
        (half_m, radius_m): ([f32; 2], f32),
        vel_mps: [f32; 2],
    ) -> Self {
        Self {
            centre_m,
            heading,
            half_m,
            radius_m,
            vel_mps,
        }
    }

    /// Unit heading (only a box found on the corridor needs it: most steps find none).
    #[inline]
    fn dir(&self) -> [f32; 2] {
        let (sin, cos) = self.heading.rad().sin_cos();
        [cos, sin]
    }

    /// The footprint, for parry2d.
    fn body(&self) -> OrientedBox<f32> {
        OrientedBox {
            centre_m: self.centre_m,
            heading_rad: self.heading.rad(),
            half_m: self.half_m,
        }
    }
}

/// Gap (or overlap) between the projections of a piece of the corridor and a box on one of
/// their axes beyond which they are apart (or overlap), m: far above the rounding of f32
/// case-frame coordinates (3e-5 m a few hundred metres out), so the cheap test never
/// disagrees with parry2d's.
const SEPARATED_M: f32 = 0.01;

/// Two boxes' projections on one axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Axis {
    /// Apart by more than [`SEPARATED_M`]: the boxes are apart.
    Apart,
    /// Overlapping by more than [`SEPARATED_M`].
    Overlap,
    /// Within [`SEPARATED_M`] of touching: parry2d decides.
    Edge,
}

/// The projections on an axis of two boxes whose centres are `distance_m` apart along it and
/// whose half extents along it sum to `extents_m` (NaN: [`Axis::Edge`], for parry2d).
#[inline]
fn on_axis(distance_m: f32, extents_m: f32) -> Axis {
    if distance_m > extents_m + SEPARATED_M {
        Axis::Apart
    } else if distance_m < extents_m - SEPARATED_M {
        Axis::Overlap
    } else {
        Axis::Edge
    }
}

/// Sizes of the object that the step needs.
#[derive(Debug, Clone, Copy)]
pub(super) struct ObjectBox {
    /// Half length, m.
    pub(super) half_length_m: f32,
    /// Half width, m.
    pub(super) half_width_m: f32,
}

/// The object's corridor at one step: its lane from its progress on, out to a lookahead.
pub(super) struct Corridor<'l> {
    pub(super) lane: &'l Lane,
    /// The object's progress along the lane, m.
    pub(super) s_m: f32,
    /// The lane's point at `s_m` (the object's centre), m.
    pub(super) here_m: [f32; 2],
    /// Where the corridor ends along the lane: `s_m` plus the object's half length plus the
    /// lookahead (past its front bumper), m.
    pub(super) to_m: f32,
    /// The lane's segment holding `s_m` (clamped to the first and last).
    pub(super) segment: usize,
}

/// A piece of the corridor: part of one lane segment, widened by the object's half width.
struct Piece {
    /// The lane's segment.
    seg: usize,
    /// Centre, m.
    centre_m: [f32; 2],
    /// The segment's unit direction.
    dir: [f32; 2],
    /// Half its length, m.
    half_m: f32,
    /// The object's half width, m.
    half_width_m: f32,
}

impl Piece {
    /// Whether the ego's box, heading along `ego_dir`, overlaps it: the four separating axes of
    /// two rectangles (the piece's two, the box's two) decide most pairs; parry2d only those
    /// on the edge.
    #[inline]
    fn overlaps(&self, lane: &Lane, ego: &EgoBox, ego_dir: [f32; 2]) -> bool {
        let (d, dir, half_m, half_width_m) = (self.dir, ego_dir, self.half_m, self.half_width_m);
        let rel = sub(ego.centre_m, self.centre_m);
        let (along, across) = (dot(dir, d).abs(), cross(d, dir).abs());
        let ego_along_m = ego.half_m[0] * along + ego.half_m[1] * across;
        let ego_across_m = ego.half_m[0] * across + ego.half_m[1] * along;
        let piece_along_m = half_m * along + half_width_m * across;
        let piece_across_m = half_m * across + half_width_m * along;
        let axes = [
            on_axis(dot(rel, d).abs(), half_m + ego_along_m),
            on_axis(cross(d, rel).abs(), half_width_m + ego_across_m),
            on_axis(dot(rel, dir).abs(), ego.half_m[0] + piece_along_m),
            on_axis(cross(dir, rel).abs(), ego.half_m[1] + piece_across_m),
        ];
        if axes.contains(&Axis::Apart) {
            false
        } else if axes.iter().all(|&a| a == Axis::Overlap) {
            true
        } else {
            let body = OrientedBox {
                centre_m: self.centre_m,
                heading_rad: lane.heading_rad(self.seg),
                half_m: [half_m, half_width_m],
            };
            body.overlaps(&ego.body())
        }
    }
}

/// The ego's box as a leader of the object on `corridor`: the gap from the object's front
/// bumper to the ego's rear along the path and the ego's speed along it, m and m/s.
#[inline]
pub(super) fn leader(corridor: &Corridor, object: &ObjectBox, ego: &EgoBox) -> Option<(f32, f32)> {
    let (lane, s_m) = (corridor.lane, corridor.s_m);
    let (from_m, to_m) = (s_m, corridor.to_m);
    let radius_m = ego.radius_m;
    // The whole corridor at once: a path is never shorter than its chord, so every point of
    // the corridor lies within its length plus the object's half width of its start, and a
    // box whose centre is farther than that plus its radius (and a slack far above the
    // rounding) touches none of its pieces.
    let window_m = (to_m - from_m) + object.half_width_m + radius_m + FAR_SLACK_M;
    let apart = sub(ego.centre_m, corridor.here_m);
    if dot(apart, apart) > window_m * window_m {
        return None;
    }
    let (points, arc_m, dirs) = (lane.line.points_m(), lane.arc_m(), lane.dir());
    let mut ego_dir: Option<[f32; 2]> = None;
    let reach_m = object.half_width_m + radius_m;
    let mut next = corridor.segment;
    while next < lane.segments() && arc_m[next] < to_m {
        // A chunk of the corridor at a time, skipped whole when far from the box: each of its
        // pieces would fail the distance test below.
        let (first, (end, far)) = (next, lane.chunk_from(next, ego.centre_m, reach_m));
        next = end;
        if far {
            continue;
        }
        let run = points[first..end].iter().zip(&dirs[first..end]);
        for (seg, (&p, &d)) in (first..end).zip(run) {
            // The corridor ends before this segment (a NaN end has no segments).
            if arc_m[seg].partial_cmp(&to_m) != Some(std::cmp::Ordering::Less) {
                return None;
            }
            let lo = from_m.max(arc_m[seg]);
            let hi = to_m.min(lane.segment_end_m(seg));
            if hi <= lo {
                continue;
            }
            let half_m = 0.5 * (hi - lo);
            let along_m = lo + half_m - arc_m[seg];
            let centre_m = [p[0] + d[0] * along_m, p[1] + d[1] * along_m];
            // Squared distances: this prefilter runs for every segment of the corridor at every
            // step, and hypot is slow.
            let (apart, piece_reach_m) = (
                sub(centre_m, ego.centre_m),
                half_m + object.half_width_m + radius_m,
            );
            if dot(apart, apart) > piece_reach_m * piece_reach_m {
                continue;
            }
            let ego_s_m = arc_m[seg] + dot(sub(ego.centre_m, p), d);
            if ego_s_m <= s_m {
                continue;
            }
            let dir = *ego_dir.get_or_insert_with(|| ego.dir());
            let piece = Piece {
                seg,
                centre_m,
                dir: d,
                half_m,
                half_width_m: object.half_width_m,
            };
            if !piece.overlaps(lane, ego, dir) {
                continue;
            }
            let extent_m =
                (ego.half_m[0] * dot(dir, d)).abs() + (ego.half_m[1] * cross(d, dir)).abs();
            let gap_m = ego_s_m - extent_m - (s_m + object.half_length_m);
            return Some((gap_m, dot(ego.vel_mps, d)));
        }
    }
    None
}
