//! The object's lane: its logged path from the current step, with the arc length and
//! direction of every segment (the heading on demand).

use scenarios::geometry::sub;
use scenarios::path::Polyline;

/// The object's path with per-segment geometry.
#[derive(Debug)]
pub(super) struct Lane {
    /// The path, with the arc length of each point and the unit direction of each segment.
    pub(super) line: Polyline,
    /// Bounds of every [`CHUNK_SEGMENTS`] segments but the last, which goes on forever: what the leader
    /// test skips the ego's far pieces of the corridor by.
    pub(super) chunks: Vec<Chunk>,
}

/// Segments per [`Chunk`].
pub(super) const CHUNK_SEGMENTS: usize = 8;

/// Slack of the far test, m: far more than the rounding of f32 coordinates of a case frame
/// (a few hundred metres across, 3e-5 m apart), so a skipped piece is one the exact test
/// would have rejected.
pub(super) const FAR_SLACK_M: f32 = 0.05;

/// The bounding box of some consecutive segments and their longest length.
#[derive(Debug, Clone, Copy)]
pub(super) struct Chunk {
    lo_m: [f32; 2],
    hi_m: [f32; 2],
    longest_m: f32,
}

impl Lane {
    /// `None` for a path of fewer than two points.
    pub(super) fn new(line: Polyline) -> Option<Self> {
        let points = line.points_m();
        if points.len() < 2 {
            return None;
        }
        let arc_m = line.arc_m();
        let bounded = points.len() - 2;
        let chunks = (0..bounded)
            .step_by(CHUNK_SEGMENTS)
            .map(|first| {
                let end = (first + CHUNK_SEGMENTS).min(bounded);
                let mut chunk = Chunk {
                    lo_m: points[first],
                    hi_m: points[first],
                    longest_m: 0.0,
                };
                for k in first..end {
                    let q = points[k + 1];
                    chunk.lo_m = [chunk.lo_m[0].min(q[0]), chunk.lo_m[1].min(q[1])];
                    chunk.hi_m = [chunk.hi_m[0].max(q[0]), chunk.hi_m[1].max(q[1])];
                    chunk.longest_m = chunk.longest_m.max(arc_m[k + 1] - arc_m[k]);
                }
                chunk
            })
            .collect();
        Some(Self { line, chunks })
    }

    /// Where the run of segments from `i` to the end of its chunk ends, and whether no piece
    /// of them (a piece is at most half its segment long around a point of it) comes
    /// within `reach_m` plus its half length of `centre_m`. The last segment goes on forever:
    /// a run of its own, never far.
    #[inline]
    pub(super) fn chunk_from(&self, i: usize, centre_m: [f32; 2], reach_m: f32) -> (usize, bool) {
        let last = self.segments() - 1;
        let Some(chunk) = self.chunks.get(i / CHUNK_SEGMENTS).filter(|_| i < last) else {
            return (i + 1, false);
        };
        let end = ((i / CHUNK_SEGMENTS + 1) * CHUNK_SEGMENTS).min(last);
        let dx = (chunk.lo_m[0] - centre_m[0])
            .max(centre_m[0] - chunk.hi_m[0])
            .max(0.0);
        let dy = (chunk.lo_m[1] - centre_m[1])
            .max(centre_m[1] - chunk.hi_m[1])
            .max(0.0);
        let near_m = reach_m + 0.5 * chunk.longest_m + FAR_SLACK_M;
        (end, dx * dx + dy * dy > near_m * near_m)
    }

    /// Heading of segment `i`, rad (only a piece on the edge of the ego's box needs it).
    pub(super) fn heading_rad(&self, i: usize) -> f32 {
        let points = self.line.points_m();
        let d = sub(points[i + 1], points[i]);
        d[1].atan2(d[0])
    }

    #[inline]
    pub(super) fn segments(&self) -> usize {
        self.line.points_m().len() - 1
    }

    /// Arc length of each point, m: the line's own ([`Polyline::arc_m`]), so that a segment
    /// the line finds for an arc length ([`Polyline::point_at_from`]) is the lane's.
    #[inline]
    pub(super) fn arc_m(&self) -> &[f32] {
        self.line.arc_m()
    }

    /// Unit direction of each segment.
    #[inline]
    pub(super) fn dir(&self) -> &[[f32; 2]] {
        self.line.directions()
    }

    /// Arc length where segment `i` ends: the last one goes on forever.
    #[inline]
    pub(super) fn segment_end_m(&self, i: usize) -> f32 {
        if i + 1 >= self.segments() {
            f32::INFINITY
        } else {
            self.arc_m()[i + 1]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_chunks_are_skipped_and_the_last_segment_never() {
        // 21 points 1 m apart along y = 0: 20 segments, the first 19 in chunks of 8 (x 0-8,
        // 8-16, 16-19) and the last one going on forever.
        let line = Polyline::new((0..=20).map(|i| [i as f32, 0.0])).unwrap();
        let lane = Lane::new(line).unwrap();
        assert_eq!(lane.chunks.len(), 3);
        // On the first chunk: searched.
        assert_eq!(lane.chunk_from(0, [4.0, 0.0], 1.0), (8, false));
        // 1.5 m off it: within 1 m + half a 1 m segment + the slack (1.55 m), searched; 1.6 m
        // off, skipped to the next chunk, from any of its segments.
        assert_eq!(lane.chunk_from(0, [4.0, 1.5], 1.0), (8, false));
        assert_eq!(lane.chunk_from(0, [4.0, 1.6], 1.0), (8, true));
        assert_eq!(lane.chunk_from(5, [4.0, 10.0], 1.0), (8, true));
        // The third chunk (x 16-19) is 10 m above and 12 m beside (4, 10): skipped to its end,
        // the last segment, which is searched.
        assert_eq!(lane.chunk_from(17, [4.0, 10.0], 1.0), (19, true));
        // The last segment is unbounded: never skipped.
        assert_eq!(lane.chunk_from(19, [100.0, 100.0], 1.0), (20, false));
    }
}
