//! Polylines: axis-aligned bounds, and the first crossing of two polylines, searched chunk by
//! chunk so that long polylines cost close to linear time.

use super::float::Real;
use super::segment::{Parallel, segment_crossing};
use super::vector::{Planar, Vec2, cross, dot, sub};

/// An axis-aligned box, m: `[min x, min y, max x, max y]`.
pub type Aabb<F> = [F; 4];

/// The bounds of `points` (inverted infinite bounds for none).
pub fn aabb<'a, P: Planar + 'a>(points: impl IntoIterator<Item = &'a P>) -> Aabb<P::Real> {
    let mut b = [
        P::Real::INFINITY,
        P::Real::INFINITY,
        P::Real::NEG_INFINITY,
        P::Real::NEG_INFINITY,
    ];
    for p in points {
        let p = p.xy();
        b = [
            b[0].min(p[0]),
            b[1].min(p[1]),
            b[2].max(p[0]),
            b[3].max(p[1]),
        ];
    }
    b
}

/// Whether two boxes overlap or touch.
pub fn aabbs_touch<F: Real>(a: &Aabb<F>, b: &Aabb<F>) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// Distance between two boxes, m (0 when they overlap).
pub fn aabb_gap<F: Real>(a: &Aabb<F>, b: &Aabb<F>) -> F {
    let dx = (b[0] - a[2]).max(a[0] - b[2]).max(F::ZERO);
    let dy = (b[1] - a[3]).max(a[1] - b[3]).max(F::ZERO);
    (dx * dx + dy * dy).sqrt()
}

/// Distance from a point to a box, m.
pub fn aabb_point_gap<F: Real>(a: &Aabb<F>, p: Vec2<F>) -> F {
    aabb_gap(a, &[p[0], p[1], p[0], p[1]])
}

/// The bounds of consecutive chunks of `size` segments of polyline `points` (`size + 1`
/// points each, the last chunk shorter), with the index of each chunk's first point.
pub fn chunk_boxes<P: Planar>(points: &[P], size: usize) -> Vec<(usize, Aabb<P::Real>)> {
    (0..points.len().saturating_sub(1))
        .step_by(size)
        .map(|i| (i, aabb(&points[i..(i + size + 1).min(points.len())])))
        .collect()
}

/// Where segment `a.0` of one polyline crosses segment `b.0` of another, at fractions `a.1` and
/// `b.1` along them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentHit<F> {
    /// The segment (its first point's index) and the fraction along it, on the first polyline.
    pub a: (usize, F),
    /// The same on the second polyline.
    pub b: (usize, F),
}

/// The first crossing of polyline `a` with polyline `b` along `a`, as `rank` orders them.
///
/// Both are cut into chunks of `chunk` segments ([`chunk_boxes`]). For each chunk of `a` in
/// order, every chunk of `b` whose box touches it is searched, segment pairs in order (`a`'s
/// segment, then `b`'s), each crossing ([`segment_crossing`] under `parallel`) given to `rank`:
/// `None` rejects it, `Some((key, value))` offers `value`; the smallest key wins (the earliest
/// on ties). The first chunk of `a` with any offer returns its winner, so `rank`'s keys must
/// increase along `a` across chunks (the segment and fraction along `a`, or the arc length).
pub fn first_crossing<P: Planar, K: PartialOrd, H>(
    a: &[P],
    b: &[P],
    chunk: usize,
    parallel: Parallel<P::Real>,
    rank: impl FnMut(SegmentHit<P::Real>) -> Option<(K, H)>,
) -> Option<H> {
    first_crossing_within(a, b, chunk, parallel, Untried::none(), rank)
}

/// The segment pairs that [`first_crossing_within`] leaves untried, for a `rank` that offers
/// only crossings at an angle: its sine from lengths within rounding of the segments'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Untried<F> {
    /// Pairs whose bounds are more than this apart, m; a segment of `a` that spans less than
    /// this along both axes is tried against every segment.
    pub near_m: F,
    /// Pairs of segments both at least [`Untried::long_m`] long whose directions make a sine
    /// below this, found from the squares of their cross product and lengths before any
    /// division (two paths running side by side give dozens of such pairs).
    pub sine_below: F,
    /// The length from which a segment's pairs may be shallow, m.
    pub long_m: F,
}

impl<F: Real> Untried<F> {
    /// Every pair is tried: [`first_crossing`].
    pub fn none() -> Self {
        Self {
            near_m: F::INFINITY,
            sine_below: F::ZERO,
            long_m: F::INFINITY,
        }
    }
}

/// [`first_crossing`] that leaves `untried` pairs out: the segments of `a` whose bounds are
/// more than `near_m` from those of a chunk of `b`, the pairs of segments whose bounds are more
/// than `near_m` apart, and the long shallow pairs. The same answer wherever `rank` rejects
/// every crossing that rounding could compute for such pairs.
///
/// Far pairs: a computed crossing of segments at an angle lies within a few roundings of the
/// coordinates (`|t - t*| |q - p|` is at most about `6 eps (|p - u| + |q - p|) / sin`) of
/// both; only near-parallel segments, where the fractions divide by a small cross product,
/// can be found crossing from far apart. So a `rank` that asks for an angle (`a`'s segments
/// shorter than `near_m` are never pruned), with `near_m` far above the rounding, prunes
/// nothing that it would offer. Shallow pairs: a `rank` that asks for a sine of at least
/// `sine_below` times `1 + e` prunes nothing when its lengths are within a fraction `e / 2`
/// of the segments' from `long_m` on.
pub fn first_crossing_within<P: Planar, K: PartialOrd, H>(
    a: &[P],
    b: &[P],
    chunk: usize,
    parallel: Parallel<P::Real>,
    untried: Untried<P::Real>,
    mut rank: impl FnMut(SegmentHit<P::Real>) -> Option<(K, H)>,
) -> Option<H> {
    let (boxes_a, boxes_b) = (chunk_boxes(a, chunk), chunk_boxes(b, chunk));
    let shallow = untried.sine_below > P::Real::ZERO;
    let long2 = untried.long_m * untried.long_m;
    let sine2 = untried.sine_below * untried.sine_below;
    let near_m = untried.near_m;
    for &(ia, box_a) in &boxes_a {
        let mut best: Option<(K, H)> = None;
        for &(ib, box_b) in &boxes_b {
            if !aabbs_touch(&box_a, &box_b) {
                continue;
            }
            for i in ia..(ia + chunk).min(a.len() - 1) {
                let (p, q) = (a[i].xy(), a[i + 1].xy());
                let box_p = segment_box(p, q);
                let short = box_p[2] - box_p[0] < near_m && box_p[3] - box_p[1] < near_m;
                // A short segment of `a` is tried against every segment.
                let apart_m = if short { P::Real::INFINITY } else { near_m };
                if aabbs_apart(&box_p, &box_b, apart_m) {
                    continue;
                }
                let r = sub(q, p);
                let r2 = dot(r, r);
                for j in ib..(ib + chunk).min(b.len() - 1) {
                    let (u, v) = (b[j].xy(), b[j + 1].xy());
                    if aabbs_apart(&box_p, &segment_box(u, v), apart_m) {
                        continue;
                    }
                    if shallow {
                        let s = sub(v, u);
                        let (s2, c) = (dot(s, s), cross(r, s));
                        if r2 >= long2 && s2 >= long2 && c * c < sine2 * r2 * s2 {
                            continue;
                        }
                    }
                    let Some((t, k)) = segment_crossing(p, q, u, v, parallel) else {
                        continue;
                    };
                    let hit = SegmentHit {
                        a: (i, t),
                        b: (j, k),
                    };
                    if let Some((key, value)) = rank(hit)
                        && best.as_ref().is_none_or(|(k, _)| key < *k)
                    {
                        best = Some((key, value));
                    }
                }
            }
        }
        if let Some((_, value)) = best {
            return Some(value);
        }
    }
    None
}

/// The bounds of segment `p-q`.
fn segment_box<F: Real>(p: Vec2<F>, q: Vec2<F>) -> Aabb<F> {
    [
        p[0].min(q[0]),
        p[1].min(q[1]),
        p[0].max(q[0]),
        p[1].max(q[1]),
    ]
}

/// Whether two boxes are more than `near_m` apart along x or y (never for an infinite
/// `near_m`, nor where a bound is NaN).
fn aabbs_apart<F: Real>(a: &Aabb<F>, b: &Aabb<F>, near_m: F) -> bool {
    a[0] > b[2] + near_m || b[0] > a[2] + near_m || a[1] > b[3] + near_m || b[1] > a[3] + near_m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_gaps_and_touching_by_hand() {
        let a = aabb(&[[0.0f64, 0.0, 9.0], [2.0, -1.0, 9.0], [1.0, 3.0, 9.0]]);
        assert_eq!(a, [0.0, -1.0, 2.0, 3.0]);
        // 3 m right of and 4 m above a's corner (2, 3): 5 m.
        let b = [5.0, 7.0, 6.0, 8.0];
        assert_eq!(aabb_gap(&a, &b), 5.0);
        assert!(!aabbs_touch(&a, &b));
        // Sharing an edge: touching, no gap.
        let c = [2.0, 0.0, 4.0, 1.0];
        assert_eq!(aabb_gap(&a, &c), 0.0);
        assert!(aabbs_touch(&a, &c) && aabbs_touch(&c, &a));
        assert_eq!(aabb_point_gap(&a, [2.0, 7.0]), 4.0);
    }

    #[test]
    fn chunks_share_their_end_points() {
        // 6 points, 5 segments, chunks of 2 segments: points 0-2, 2-4 and 4-5.
        let p: Vec<[f32; 2]> = (0..6).map(|i| [i as f32, (i * i) as f32]).collect();
        let boxes = chunk_boxes(&p, 2);
        assert_eq!(
            boxes,
            [
                (0, [0.0, 0.0, 2.0, 4.0]),
                (2, [2.0, 4.0, 4.0, 16.0]),
                (4, [4.0, 16.0, 5.0, 25.0])
            ]
        );
        assert!(chunk_boxes(&p[..1], 2).is_empty());
    }

    /// The segment and fraction along the first polyline: the key of "first along `a`".
    fn along_a(hit: SegmentHit<f64>) -> Option<((usize, f64), SegmentHit<f64>)> {
        Some((hit.a, hit))
    }

    #[test]
    fn the_first_crossing_along_the_first_polyline() {
        // `a` runs along y = 0 from x = 0 to 40 in 1 m steps; `b` zigzags across it at x = 30.5
        // (going down) and then at x = 10.5 (coming back up): the first along `a` is at x =
        // 10.5, segment 10 at fraction 0.5, although `b` meets it there second.
        let a: Vec<[f64; 2]> = (0..=40).map(|i| [i as f64, 0.0]).collect();
        let b = [[30.0, 1.0], [31.0, -1.0], [11.0, -1.0], [10.0, 1.0]];
        let hit = first_crossing(&a, &b, 4, Parallel::WORLD, along_a).unwrap();
        assert_eq!(hit.a, (10, 0.5));
        assert_eq!(hit.b, (2, 0.5));
        // With every chunk of one size or another, the answer is the same.
        for chunk in [1, 2, 3, 8, 16, 64] {
            assert_eq!(
                first_crossing(&a, &b, chunk, Parallel::WORLD, along_a),
                Some(hit)
            );
        }
        // `rank` can reject crossings: without the one at x = 10.5, the one at 30.5.
        let later = first_crossing(&a, &b, 4, Parallel::WORLD, |h| {
            (h.b.0 == 0).then_some((h.a, h))
        });
        assert_eq!(later.map(|h| h.a), Some((30, 0.5)));
        // Apart: none.
        let far = [[0.0, 5.0], [40.0, 5.0]];
        assert_eq!(first_crossing(&a, &far, 4, Parallel::WORLD, along_a), None);
    }

    #[test]
    fn within_a_chunk_the_smallest_key_wins() {
        // One segment of `a` from (0, 0) to (10, 0); `b` crosses it at x = 8 first, then
        // comes back across at x = 2: the crossing nearer `a`'s start wins.
        let a = [[0.0f64, 0.0], [10.0, 0.0]];
        let b = [[8.0, 1.0], [8.0, -1.0], [2.0, -1.0], [2.0, 1.0]];
        let hit = first_crossing(&a, &b, 16, Parallel::WORLD, along_a).unwrap();
        assert_eq!((hit.a, hit.b), ((0, 0.2), (2, 0.5)));
    }
}
