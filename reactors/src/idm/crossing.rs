//! Where the ego's planned path first crosses the object's lane ahead, and when each of them
//! gets there: what the object's decision to yield is made of (see the module docs of
//! [`crate::idm`]).

use scenarios::geometry::{self, Parallel, Untried, cross, dot, sub};
use scenarios::interaction::MERGE_ANGLE_RAD;

use crate::ego::STILL_M;

/// Segments per bounding box in the search for a crossing.
const CHUNK: usize = 8;

/// Segments whose directions make a sine of at most this are parallel: they do not cross.
const PARALLEL: Parallel<f32> = Parallel::SineAtMost(1e-6);

/// The segment pairs not tried ([`geometry::first_crossing_within`]). Far: bounds more than 1
/// cm apart; a crossing counts only at 30 degrees or more, where a computed crossing lies
/// within about 1e-5 m of both segments (f32 case-frame coordinates a few hundred metres out,
/// pairs within a few tens of metres), far below that. Shallow: segments both at least 10 cm
/// long at a sine below 0.45; a crossing counts from a sine of 0.5 (11% more), computed from
/// the paths' arc lengths, which are the segments' lengths within a few roundings of arc
/// lengths of at most a few kilometres (1e-3 m), 1% of 10 cm.
const UNTRIED: Untried<f32> = Untried {
    near_m: 0.01,
    sine_below: 0.45,
    long_m: 0.1,
};

/// Where the ego's path first crosses the object's along the object's path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Crossing {
    /// Arc length on the object's path, m.
    pub(super) object_arc_m: f32,
    /// Progress on the ego's path, m.
    pub(super) ego_arc_m: f32,
    /// |sin| of the angle between the paths.
    pub(super) sin: f32,
    /// |cos| of the angle between the paths.
    pub(super) cos: f32,
}

/// The first crossing, along `object_points` (arc lengths `object_arc_m`), of the ego's path
/// `ego_points` (progress `ego_arc_m`), at an angle between 30 and 150 degrees; segments of the
/// ego's path shorter than [`STILL_M`] (the ego standing) do not count.
pub(super) fn first_crossing(
    object_points: &[[f32; 2]],
    object_arc_m: &[f32],
    ego_points: &[[f32; 2]],
    ego_arc_m: &[f32],
) -> Option<Crossing> {
    crossing_within(object_points, object_arc_m, ego_points, ego_arc_m, UNTRIED)
}

/// [`first_crossing`] leaving the `untried` pairs out ([`Untried::none`]: trying all).
fn crossing_within(
    object_points: &[[f32; 2]],
    object_arc_m: &[f32],
    ego_points: &[[f32; 2]],
    ego_arc_m: &[f32],
    untried: Untried<f32>,
) -> Option<Crossing> {
    let min_sin = (MERGE_ANGLE_RAD as f32).sin();
    let (a, b) = (object_points, ego_points);
    geometry::first_crossing_within(a, b, CHUNK, PARALLEL, untried, |hit| {
        let ((i, t), (j, k)) = (hit.a, hit.b);
        let len_o = object_arc_m[i + 1] - object_arc_m[i];
        let len_e = ego_arc_m[j + 1] - ego_arc_m[j];
        if len_o <= 0.0 || len_e <= STILL_M {
            return None;
        }
        let dp = sub(object_points[i + 1], object_points[i]);
        let du = sub(ego_points[j + 1], ego_points[j]);
        let sin = (cross(dp, du) / (len_o * len_e)).abs();
        if sin < min_sin {
            return None;
        }
        let object_at_m = object_arc_m[i] + t * len_o;
        let crossing = Crossing {
            object_arc_m: object_at_m,
            ego_arc_m: ego_arc_m[j] + k * len_e,
            sin,
            cos: (dot(dp, du) / (len_o * len_e)).abs(),
        };
        Some((object_at_m, crossing))
    })
}

/// Time at which `progress_m` (one value per step from 0) first reaches `at_m`, interpolated
/// between steps, s; infinite if it never does.
pub(super) fn arrival_s(progress_m: &[f32], at_m: f32, dt_s: f32) -> f32 {
    match progress_m.iter().position(|&p| p >= at_m) {
        None => f32::INFINITY,
        Some(0) => 0.0,
        Some(k) => {
            let (a, b) = (progress_m[k - 1], progress_m[k]);
            let f = if b > a { (at_m - a) / (b - a) } else { 1.0 };
            (k as f32 - 1.0 + f) * dt_s
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Arc lengths of a polyline from its first point, m.
    fn arcs(points: &[[f32; 2]]) -> Vec<f32> {
        let mut total = 0.0;
        std::iter::once(0.0)
            .chain(points.windows(2).map(|w| {
                total += geometry::dist(w[0], w[1]);
                total
            }))
            .collect()
    }

    #[test]
    fn a_right_angle_crossing_by_hand() {
        // The object drives +x along y = 0 in 1 m steps from x = -10; the ego drives +y along
        // x = 2.5 from y = -5: they cross at (2.5, 0), 12.5 m along the object's lane and 5 m
        // along the ego's path, at a right angle (sin 1, cos 0).
        let object: Vec<[f32; 2]> = (0..=30).map(|i| [-10.0 + i as f32, 0.0]).collect();
        let ego: Vec<[f32; 2]> = (0..=20).map(|i| [2.5, -5.0 + i as f32]).collect();
        let c = first_crossing(&object, &arcs(&object), &ego, &arcs(&ego)).unwrap();
        assert_eq!(
            c,
            Crossing {
                object_arc_m: 12.5,
                ego_arc_m: 5.0,
                sin: 1.0,
                cos: 0.0
            }
        );
    }

    #[test]
    fn shallow_crossings_and_a_standing_ego_do_not_count() {
        let object: Vec<[f32; 2]> = (0..=30).map(|i| [i as f32, 0.0]).collect();
        // 20 degrees across the lane: a merge, under the 30 degrees of a crossing.
        let (s, c) = 20f32.to_radians().sin_cos();
        let shallow: Vec<[f32; 2]> = (0..=20)
            .map(|i| [5.0 + c * i as f32, -3.0 + s * i as f32])
            .collect();
        let found = first_crossing(&object, &arcs(&object), &shallow, &arcs(&shallow));
        assert_eq!(found, None);
        // The ego standing across the lane: its path's segments are shorter than 1 mm.
        let standing = [[3.0, -0.0002], [3.0, 0.0002]];
        let found = first_crossing(&object, &arcs(&object), &standing, &arcs(&standing));
        assert_eq!(found, None);
    }

    /// A random walk of `n` steps from `start`: step lengths from 0 to `step_m` (some under a
    /// millimetre), headings turning by up to `turn_rad` a step, on a 1 cm grid now and then
    /// (collinear and touching segments), m.
    fn walk(rng: &mut u64, start: [f32; 2], n: usize, step_m: f32, turn_rad: f32) -> Vec<[f32; 2]> {
        let mut uniform = || {
            *rng ^= *rng << 13;
            *rng ^= *rng >> 7;
            *rng ^= *rng << 17;
            (*rng >> 40) as f32 / (1u64 << 24) as f32
        };
        let (mut p, mut h) = (start, uniform() * std::f32::consts::TAU);
        let mut out = vec![p];
        for _ in 0..n {
            h += (2.0 * uniform() - 1.0) * turn_rad;
            let len = match (uniform() * 10.0) as u32 {
                0 => uniform() * 2e-3,
                _ => uniform() * step_m,
            };
            p = [p[0] + len * h.cos(), p[1] + len * h.sin()];
            if uniform() < 0.2 {
                p = p.map(|x| (x * 100.0).round() / 100.0);
            }
            out.push(p);
        }
        out
    }

    #[test]
    fn the_pruned_search_finds_what_the_full_one_finds() {
        // Random walks around a point a few hundred metres out, crossing and running along each
        // other: the search that leaves the UNTRIED pairs out returns the very crossing (bits
        // included) of the one that tries every pair.
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let (mut found, mut cases) = (0, 0);
        for round in 0..3000 {
            let centre = [300.0 + (round % 7) as f32, -200.0];
            let turn = [0.02f32, 0.3, 1.5][round % 3];
            let object = walk(&mut rng, centre, 60, 2.0, turn);
            let ego_start = [centre[0] + 10.0, centre[1] - 10.0];
            let ego = if round % 5 == 0 {
                // Along the object's own path, a little off it.
                object
                    .iter()
                    .map(|p| [p[0] + 0.005, p[1] - 0.003])
                    .collect()
            } else {
                walk(&mut rng, ego_start, 80, 1.5, turn)
            };
            let (oa, ea) = (arcs(&object), arcs(&ego));
            let full = crossing_within(&object, &oa, &ego, &ea, Untried::none());
            let pruned = first_crossing(&object, &oa, &ego, &ea);
            let bits = |c: Option<Crossing>| {
                c.map(|c| [c.object_arc_m, c.ego_arc_m, c.sin, c.cos].map(f32::to_bits))
            };
            assert_eq!(bits(pruned), bits(full), "round {round}");
            cases += 1;
            found += usize::from(full.is_some());
        }
        // Both kinds of answer were asked for.
        assert!(
            found > cases / 10 && found < cases * 9 / 10,
            "{found} of {cases}"
        );
    }

    #[test]
    fn arrival_times_by_hand() {
        // 1 m a step at 0.1 s: 2.5 m is reached half way through the third step, 0.25 s.
        let progress = [0.0f32, 1.0, 2.0, 3.0];
        assert_eq!(arrival_s(&progress, 2.5, 0.1), 0.25);
        assert_eq!(arrival_s(&progress, 0.0, 0.1), 0.0);
        assert_eq!(arrival_s(&progress, 3.5, 0.1), f32::INFINITY);
    }
}
