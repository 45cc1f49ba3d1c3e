//! Segments: where two cross, and the point of one nearest to a point.

use super::float::Real;
use super::vector::{Vec2, cross, dot, lerp, norm, sub};

/// When two segments count as parallel, so that they do not cross.
///
/// The callers differ in scale: world coordinates in f64 take a fixed bound on the cross
/// product; the case frame in f32 (where a cross product of two 1 m segments rounds at 1e-7)
/// takes the sine of the angle between them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Parallel<F> {
    /// `|r x s| < eps`, m^2, for segment directions `r` and `s`.
    CrossBelow(F),
    /// `|r x s| <= eps |r| |s|`: the sine of the angle between them at most `eps`.
    SineAtMost(F),
}

impl Parallel<f64> {
    /// `|r x s| < 1e-12` m^2: the scenario generator's and the pair analysis' bound (world
    /// coordinates; for 1 m segments an angle under 1e-12 rad).
    pub const WORLD: Self = Parallel::CrossBelow(1e-12);
}

/// Where segments `p-q` and `u-v` cross: the fractions `(t, k)` along each, both in [0, 1]
/// (ends included), with `p + t (q - p) = u + k (v - u)`. `None` when they do not meet or are
/// `parallel`.
pub fn segment_crossing<F: Real>(
    p: Vec2<F>,
    q: Vec2<F>,
    u: Vec2<F>,
    v: Vec2<F>,
    parallel: Parallel<F>,
) -> Option<(F, F)> {
    let (r, s) = (sub(q, p), sub(v, u));
    let denom = cross(r, s);
    // The fractions first: most pairs of a search miss, and the parallel test's norms (two
    // `hypot`s) are then not needed. Either order gives the same answer (a zero `denom` makes
    // the fractions infinite or NaN: no crossing, as the parallel test says).
    let w = sub(u, p);
    let t = cross(w, s) / denom;
    let k = cross(w, r) / denom;
    let unit = F::ZERO..=F::ONE;
    if !(unit.contains(&t) && unit.contains(&k)) {
        return None;
    }
    let is_parallel = match parallel {
        Parallel::CrossBelow(eps) => denom.abs() < eps,
        Parallel::SineAtMost(eps) => denom.abs() <= eps * norm(r) * norm(s),
    };
    (!is_parallel).then_some((t, k))
}

/// The fraction along segment `a-b` of its point nearest to `p`, in [0, 1] (0 for a segment of
/// no length).
pub fn nearest_fraction<F: Real>(p: Vec2<F>, a: Vec2<F>, b: Vec2<F>) -> F {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    if len2 == F::ZERO {
        return F::ZERO;
    }
    (dot(sub(p, a), ab) / len2).clamp(F::ZERO, F::ONE)
}

/// Squared distance from `p` to segment `a-b`, m^2.
pub fn point_segment_distance2<F: Real>(p: Vec2<F>, a: Vec2<F>, b: Vec2<F>) -> F {
    let d = sub(p, lerp(a, b, nearest_fraction(p, a, b)));
    dot(d, d)
}

/// A segment prepared for many distance queries (a map's lane pieces, queried at every pose
/// of every proposal): its start, direction and inverse squared length kept, so a query is
/// [`point_segment_distance2`] without its division.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreparedSegment<F> {
    a: Vec2<F>,
    ab: Vec2<F>,
    inv_len2: F,
}

impl<F: Real> PreparedSegment<F> {
    /// The segment from `a` to `b`.
    pub fn new(a: Vec2<F>, b: Vec2<F>) -> Self {
        let ab = sub(b, a);
        let len2 = dot(ab, ab);
        let inv_len2 = if len2 == F::ZERO {
            F::ZERO
        } else {
            F::ONE / len2
        };
        Self { a, ab, inv_len2 }
    }

    /// Its direction, `b - a`.
    pub fn direction(&self) -> Vec2<F> {
        self.ab
    }

    /// Squared distance from `p` to the segment, m^2.
    pub fn distance2(&self, p: Vec2<F>) -> F {
        let ap = sub(p, self.a);
        let t = (dot(ap, self.ab) * self.inv_len2).clamp(F::ZERO, F::ONE);
        let d = [ap[0] - self.ab[0] * t, ap[1] - self.ab[1] * t];
        dot(d, d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prepared_segments_measure_as_the_plain_kernel() {
        let (a, b) = ([1.0f32, 1.0], [4.0, 5.0]);
        let s = PreparedSegment::new(a, b);
        for p in [[0.0, 0.0], [2.0, 4.0], [6.0, 6.0], [2.5, 3.0]] {
            let (x, y) = (s.distance2(p), point_segment_distance2(p, a, b));
            assert!((x - y).abs() < 1e-5, "{p:?}: {x} vs {y}");
        }
        // Perpendicular from (5, 0) onto the 3-4-5 segment lands inside: 3 * 4 + ... by hand,
        // (5, 0) - (1, 1) = (4, -1), along (3, 4)/5: 8/5; distance^2 = 17 - 64/25 = 14.44.
        assert!((s.distance2([5.0, 0.0]) - 14.44).abs() < 1e-4);
        let point = PreparedSegment::new(a, a);
        assert_eq!(point.distance2([4.0, 5.0]), 25.0);
    }

    #[test]
    fn perpendicular_segments_cross_in_the_middle() {
        let hit = segment_crossing(
            [-1.0, 0.0],
            [1.0, 0.0],
            [0.0, -1.0],
            [0.0, 1.0],
            Parallel::WORLD,
        );
        assert_eq!(hit, Some((0.5, 0.5)));
    }

    #[test]
    fn crossings_by_hand() {
        // p-q from (0, 0) to (4, 0); u-v from (1, -1) to (3, 3) crosses y = 0 at x = 1.5:
        // t = 1.5 / 4 = 0.375 along p-q, k = 1 / 4 = 0.25 along u-v.
        let (p, q, u, v) = ([0.0f32, 0.0], [4.0, 0.0], [1.0, -1.0], [3.0, 3.0]);
        assert_eq!(
            segment_crossing(p, q, u, v, Parallel::SineAtMost(1e-6)),
            Some((0.375, 0.25))
        );
        // Ends count: u-v starting on p-q.
        let hit = segment_crossing(p, q, [2.0, 0.0], [2.0, 5.0], Parallel::SineAtMost(1e-6));
        assert_eq!(hit, Some((0.5, 0.0)));
        // Short of each other: u-v stops at y = -0.5.
        assert_eq!(
            segment_crossing(p, q, u, [1.25, -0.5], Parallel::SineAtMost(1e-6)),
            None
        );
    }

    #[test]
    fn the_parallel_rules_differ_by_scale() {
        // Two 1000 m segments 1e-9 rad apart: r x s = 1e6 * 1e-9 = 1e-3 m^2. The absolute bound
        // sees them cross (1e-3 >= 1e-12); the sine bound calls them parallel (1e-9 <= 1e-6).
        let (p, q) = ([0.0f64, 0.0], [1000.0, 0.0]);
        let (u, v) = ([0.0, -0.5e-6], [1000.0, 0.5e-6]);
        assert!(segment_crossing(p, q, u, v, Parallel::WORLD).is_some());
        assert_eq!(
            segment_crossing(p, q, u, v, Parallel::SineAtMost(1e-6)),
            None
        );
        // Truly parallel: neither.
        let w = ([0.0, 1.0], [1000.0, 1.0]);
        assert_eq!(segment_crossing(p, q, w.0, w.1, Parallel::WORLD), None);
    }

    #[test]
    fn nearest_points_by_hand() {
        let (a, b) = ([0.0f64, 0.0], [10.0, 0.0]);
        // Above the segment at x = 3: fraction 0.3, 2 m away.
        assert_eq!(nearest_fraction([3.0, 2.0], a, b), 0.3);
        assert_eq!(point_segment_distance2([3.0, 2.0], a, b), 4.0);
        // Beyond either end: clamped to the end; 3-4-5 from (13, 4) to b.
        assert_eq!(nearest_fraction([-2.0, 1.0], a, b), 0.0);
        assert_eq!(nearest_fraction([13.0, 4.0], a, b), 1.0);
        assert_eq!(point_segment_distance2([13.0, 4.0], a, b), 25.0);
        // A segment of no length: its one point.
        assert_eq!(nearest_fraction([1.0, 1.0], a, a), 0.0);
        assert_eq!(point_segment_distance2([1.0, 1.0], a, a), 2.0);
    }
}
