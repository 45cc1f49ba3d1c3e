//! Motion along a path: arc length, positions past either end, and re-timing a trajectory
//! along its own path with progress scaled under acceleration limits.
//!
//! One piece of code serves the ego's plans (0.8x / 1.0x / 1.2x along its logged path) and the
//! heuristic reactor's object (sped up or slowed down along its logged path). Everything here is
//! in the case frame, f32.

use crate::geometry::{dist, dot, sub};

/// Largest longitudinal acceleration of a re-timed trajectory, m/s^2: Bokare & Maurya's
/// maximum for petrol cars (2017), as the paper's plans use.
pub const MAX_ACCEL_MPS2: f32 = 2.87;
/// Largest longitudinal deceleration of a re-timed trajectory, m/s^2: nuPlan's comfort bound.
pub const MAX_DECEL_MPS2: f32 = 4.05;
/// Largest speed of a re-timed trajectory, m/s (54 km/h).
///
/// The paper limits its plans' speed "following Bokare & Maurya (2017)" but states no figure,
/// and no stored copy of that paper gives one (only its abstract and first page could be
/// found). So this is a fallback with its own source: PDM-Closed's `fallback_target_velocity`
/// of 15 m/s, the free-traffic speed that planner drives when the map gives no speed limit
/// (`tuplan_garage`, `config/simulation/planner/pdm_closed_planner.yaml`, Dauner et al. 2023).
/// Our cases carry no lane speed limit either. It binds only on the fastest plans: the default
/// set's logged speeds have a 90th percentile of 9.8 m/s and a maximum of 15.7 m/s.
pub const MAX_SPEED_MPS: f32 = 15.0;

/// Points closer than this are one point of a path, m.
const SAME_POINT_M: f32 = 1e-3;

/// Limits on the longitudinal motion of a re-timed trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    /// Largest acceleration, m/s^2 (positive).
    pub max_accel_mps2: f32,
    /// Largest deceleration, m/s^2 (positive).
    pub max_decel_mps2: f32,
    /// Largest speed, m/s (positive; infinite: none).
    pub max_speed_mps: f32,
}

impl Default for MotionLimits {
    /// [`MAX_ACCEL_MPS2`], [`MAX_DECEL_MPS2`] and [`MAX_SPEED_MPS`].
    fn default() -> Self {
        Self {
            max_accel_mps2: MAX_ACCEL_MPS2,
            max_decel_mps2: MAX_DECEL_MPS2,
            max_speed_mps: MAX_SPEED_MPS,
        }
    }
}

/// A polyline with its cumulative arc length and the unit direction of each segment (cached:
/// `point_at` runs in every step of a rollout).
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    points_m: Vec<[f32; 2]>,
    arc_m: Vec<f32>,
    /// Unit direction of each segment; one `[1, 0]` (+x) for a one-point polyline.
    dir: Vec<[f32; 2]>,
}

impl Polyline {
    /// A polyline through `points` (consecutive duplicates dropped). `None` without points.
    pub fn new(points: impl IntoIterator<Item = [f32; 2]>) -> Option<Self> {
        let points = points.into_iter();
        let n = points.size_hint().0;
        let mut points_m: Vec<[f32; 2]> = Vec::with_capacity(n);
        let (mut arc_m, mut dir) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for p in points {
            let Some(&q) = points_m.last() else {
                arc_m.push(0.0);
                points_m.push(p);
                continue;
            };
            let d = dist(p, q);
            if d < SAME_POINT_M {
                continue;
            }
            arc_m.push(arc_m.last().copied().unwrap_or(0.0) + d);
            dir.push([(p[0] - q[0]) / d, (p[1] - q[1]) / d]);
            points_m.push(p);
        }
        if points_m.is_empty() {
            return None;
        }
        if dir.is_empty() {
            dir.push([1.0, 0.0]);
        }
        Some(Self {
            points_m,
            arc_m,
            dir,
        })
    }

    /// The points.
    #[inline]
    pub fn points_m(&self) -> &[[f32; 2]] {
        &self.points_m
    }

    /// Arc length of each point from the first, m.
    #[inline]
    pub fn arc_m(&self) -> &[f32] {
        &self.arc_m
    }

    /// Total length, m.
    pub fn length_m(&self) -> f32 {
        self.arc_m.last().copied().unwrap_or(0.0)
    }

    /// Unit direction of each segment (one, +x, for a one-point polyline).
    #[inline]
    pub fn directions(&self) -> &[[f32; 2]] {
        &self.dir
    }

    /// Unit direction of segment `i` (clamped to the last; +x for a one-point polyline).
    fn direction(&self, i: usize) -> [f32; 2] {
        self.dir[i.min(self.dir.len() - 1)]
    }

    /// Segment index holding arc length `s_m` (clamped to the first and last segment).
    #[inline]
    fn segment(&self, s_m: f32) -> usize {
        let upper = self.arc_m.partition_point(|&a| a <= s_m);
        upper
            .saturating_sub(1)
            .min(self.points_m.len().saturating_sub(2))
    }

    /// [`Polyline::segment`] of `s_m`, walking forward from segment `from` when `s_m` is not
    /// before it (successive arc lengths that do not decrease: no search per point), searching
    /// otherwise (`from` past the last segment: always).
    #[inline]
    fn segment_from(&self, s_m: f32, from: usize) -> usize {
        let last = self.points_m.len().saturating_sub(2);
        if from > last
            || matches!(
                s_m.partial_cmp(&self.arc_m[from]),
                None | Some(std::cmp::Ordering::Less)
            )
        {
            return self.segment(s_m);
        }
        let mut i = from;
        while i < last && self.arc_m[i + 1] <= s_m {
            i += 1;
        }
        i
    }

    /// The point of segment `i` at arc length `s_m` (on its line, past its ends too).
    #[inline]
    fn point_in(&self, i: usize, s_m: f32) -> [f32; 2] {
        let (a, d) = (self.points_m[i], self.direction(i));
        let along = s_m - self.arc_m[i];
        [a[0] + d[0] * along, a[1] + d[1] * along]
    }

    /// Position at arc length `s_m`; before the start and past the end the path goes on
    /// straight along its first and last heading.
    pub fn point_at(&self, s_m: f32) -> [f32; 2] {
        self.point_in(self.segment(s_m), s_m)
    }

    /// [`Polyline::point_at`] of each arc length, walking the segments forward while the arc
    /// lengths do not decrease (a search where one does): the same points, without a search per
    /// point (plans and rollouts place dozens of points per step).
    pub fn points_along(&self, s_m: &[f32]) -> Vec<[f32; 2]> {
        let mut i = usize::MAX;
        s_m.iter().map(|&s| self.point_at_from(s, &mut i)).collect()
    }

    /// [`Polyline::point_at`] of `s_m`, the segment found from `segment` on (the one of the
    /// query before; `usize::MAX` for none) and left there: the same point, without a search
    /// per query along arc lengths that do not decrease (an IDM object's progress, each step).
    #[inline]
    pub fn point_at_from(&self, s_m: f32, segment: &mut usize) -> [f32; 2] {
        *segment = self.segment_from(s_m, *segment);
        self.point_in(*segment, s_m)
    }

    /// Heading at arc length `s_m`, rad.
    pub fn heading_at(&self, s_m: f32) -> f32 {
        let d = self.direction(self.segment(s_m));
        d[1].atan2(d[0])
    }

    /// Arc length of the point of the path nearest to `p` (on the straight extensions too,
    /// so a point behind the start has a negative arc length), with its distance, m.
    pub fn project(&self, p: [f32; 2]) -> (f32, f32) {
        if self.points_m.len() < 2 {
            let a = self.points_m[0];
            let d = self.direction(0);
            let along = dot(sub(p, a), d);
            return (along, dist(p, self.point_at(along)));
        }
        let last = self.points_m.len() - 2;
        let mut best = (0.0f32, f32::INFINITY);
        for i in 0..=last {
            let a = self.points_m[i];
            let d = self.direction(i);
            let seg = self.arc_m[i + 1] - self.arc_m[i];
            let mut along = dot(sub(p, a), d);
            let lo = if i == 0 { f32::NEG_INFINITY } else { 0.0 };
            let hi = if i == last { f32::INFINITY } else { seg };
            along = along.clamp(lo, hi);
            let q = [a[0] + d[0] * along, a[1] + d[1] * along];
            let distance = dist(p, q);
            if distance < best.1 {
                best = (self.arc_m[i] + along, distance);
            }
        }
        best
    }
}

/// A path with a heading at each vertex: logged positions and their logged headings. Logged
/// headings are the tracker's box orientation; the direction between consecutive noisy
/// positions is not (a slow agent's 4 cm of position noise turns it at random), so agents moved
/// along a logged path take their heading from here.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadedPath {
    line: Polyline,
    /// Heading at each vertex of `line`, rad.
    heading_rad: Vec<f32>,
}

impl HeadedPath {
    /// The path through `points` with `headings` (one per point, rad); points that
    /// [`Polyline::new`] drops as duplicates drop their heading too. `None` without points or
    /// when the lengths differ.
    pub fn new(points: &[[f32; 2]], headings_rad: &[f32]) -> Option<Self> {
        if points.len() != headings_rad.len() {
            return None;
        }
        let line = Polyline::new(points.iter().copied())?;
        let mut heading_rad = Vec::with_capacity(line.points_m.len());
        let bits = |p: &[f32; 2]| p.map(f32::to_bits);
        let mut j = 0;
        for v in &line.points_m {
            // The polyline keeps input points unchanged (bit for bit), in order.
            while bits(&points[j]) != bits(v) {
                j += 1;
                if j == points.len() {
                    return None;
                }
            }
            heading_rad.push(headings_rad[j]);
        }
        Some(Self { line, heading_rad })
    }

    /// The polyline.
    pub fn line(&self) -> &Polyline {
        &self.line
    }

    /// The polyline and the heading of each vertex, rad.
    pub fn into_parts(self) -> (Polyline, Vec<f32>) {
        (self.line, self.heading_rad)
    }

    /// The heading at arc length `s_m`, rad: interpolated the shorter way round between the
    /// vertices around it; before the start and past the end, the first and last vertex's.
    pub fn heading_at(&self, s_m: f32) -> f32 {
        heading_between_vertices(&self.line, &self.heading_rad, s_m)
    }

    /// [`Polyline::point_at`] and [`HeadedPath::heading_at`] of `s_m`, the segment found from
    /// `segment` on (the one of the query before; `usize::MAX` for none) and left there: the
    /// same answers, without a search per point along arc lengths that do not decrease.
    pub fn point_and_heading_at(&self, s_m: f32, segment: &mut usize) -> ([f32; 2], f32) {
        let line = &self.line;
        let point = line.point_at_from(s_m, segment);
        (
            point,
            heading_in_segment(line, &self.heading_rad, s_m, *segment),
        )
    }
}

/// The heading at arc length `s_m` of `line` whose vertices have headings `heading_rad` (see
/// [`HeadedPath::heading_at`]), rad.
pub fn heading_between_vertices(line: &Polyline, heading_rad: &[f32], s_m: f32) -> f32 {
    heading_in_segment(line, heading_rad, s_m, line.segment(s_m))
}

/// [`heading_between_vertices`] with `i`, the segment of `s_m` ([`Polyline::segment`]).
fn heading_in_segment(line: &Polyline, heading_rad: &[f32], s_m: f32, i: usize) -> f32 {
    let last = heading_rad.len() - 1;
    if s_m <= 0.0 || last == 0 {
        return heading_rad[0];
    }
    if s_m >= line.length_m() {
        return heading_rad[last];
    }
    let (a0, a1) = (line.arc_m[i], line.arc_m[i + 1]);
    let f = ((s_m - a0) / (a1 - a0)).clamp(0.0, 1.0);
    let (h0, h1) = (heading_rad[i], heading_rad[i + 1]);
    let tau = std::f32::consts::TAU;
    let mut d = (h1 - h0).rem_euclid(tau);
    if d > std::f32::consts::PI {
        d -= tau;
    }
    h0 + f * d
}

/// Half width of the window that smooths a logged path, steps: 5, a centred window of 1 s at
/// 10 Hz (position noise of a few centimetres per step would otherwise become a speed that
/// jumps by metres per second from one step to the next). The closed loop's ego route and the
/// IDM object's desired speed both use it.
pub const LOG_SMOOTHING_HALF_STEPS: usize = 5;

/// Positions averaged over a centred window of `2 * half + 1` points, shrunk symmetrically at
/// the ends (the first and last points stay where they are), m: takes position noise out of a
/// logged path while keeping where it starts.
pub fn smooth_path(points: &[[f32; 2]], half: usize) -> Vec<[f32; 2]> {
    let n = points.len();
    let mean = |i: usize| {
        let h = half.min(i).min(n - 1 - i);
        let window = &points[i - h..=i + h];
        let k = window.len() as f32;
        let sum = window
            .iter()
            .fold([0.0f32; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
        [sum[0] / k, sum[1] / k]
    };
    let mut out = Vec::with_capacity(n);
    let interior = half..n.saturating_sub(half);
    if interior.is_empty() {
        out.extend((0..n).map(mean));
        return out;
    }
    out.extend((0..half).map(mean));
    // Full windows, LANES points side by side: each point's sum in the same order as `mean`'s
    // (the same bits), the points independent of each other (no chain of dependent adds).
    const LANES: usize = 8;
    let k = (2 * half + 1) as f32;
    let mut i = interior.start;
    while i + LANES <= interior.end {
        let mut sum = [[0.0f32; 2]; LANES];
        for j in 0..=2 * half {
            for (lane, s) in sum.iter_mut().enumerate() {
                let p = points[i + lane - half + j];
                *s = [s[0] + p[0], s[1] + p[1]];
            }
        }
        out.extend(sum.map(|s| [s[0] / k, s[1] / k]));
        i += LANES;
    }
    out.extend((i..n).map(mean));
    out
}

/// Distance travelled at each step: 0 at the first point, then cumulative step lengths, m.
pub fn progress_m(xy_m: &[[f32; 2]]) -> Vec<f32> {
    let mut total = 0.0;
    let mut out = Vec::with_capacity(xy_m.len());
    for (i, &p) in xy_m.iter().enumerate() {
        if i > 0 {
            total += dist(xy_m[i - 1], p);
        }
        out.push(total);
    }
    out
}

/// Re-times a trajectory along its own path: progress `progress_m` (one value per step,
/// starting at 0 at the current step) is scaled by `scale`; the speed each step wants is that
/// scaled speed held at or below `limits.max_speed_mps`, and the speed it gets changes by at
/// most the acceleration limits per step from the last one (starting from `speed0_mps`, the
/// speed at the current step), never below 0. So a trajectory that starts above the speed
/// limit slows down to it at the largest deceleration, not at once. Returns the new progress
/// at every step, m.
pub fn retimed_progress_m(
    progress_m: &[f32],
    scale: f32,
    step_s: f32,
    speed0_mps: f32,
    limits: MotionLimits,
) -> Vec<f32> {
    let [out] = retimed_progress_each(progress_m, [scale], step_s, speed0_mps, limits);
    out
}

/// [`retimed_progress_m`] at each of `scales`, in one pass: each step's speed hangs on the
/// last, so one trajectory is a chain of dependent operations, and several side by side keep
/// the processor busy (the same operations per trajectory, so the same bits).
pub fn retimed_progress_each<const N: usize>(
    progress_m: &[f32],
    scales: [f32; N],
    step_s: f32,
    speed0_mps: f32,
    limits: MotionLimits,
) -> [Vec<f32>; N] {
    let mut out = [(); N].map(|()| Vec::with_capacity(progress_m.len()));
    let (mut s, mut v) = ([0.0f32; N], [speed0_mps.max(0.0); N]);
    for o in &mut out {
        o.push(0.0);
    }
    for w in progress_m.windows(2) {
        for k in 0..N {
            let wanted = (scales[k] * (w[1] - w[0]) / step_s).min(limits.max_speed_mps);
            v[k] = wanted
                .clamp(
                    v[k] - limits.max_decel_mps2 * step_s,
                    v[k] + limits.max_accel_mps2 * step_s,
                )
                .max(0.0);
            s[k] += v[k] * step_s;
            out[k].push(s[k]);
        }
    }
    out
}

/// The positions of a re-timed trajectory (see [`retimed_progress_m`]) along `path`, whose arc
/// length 0 is the current position.
pub fn retime(
    path: &Polyline,
    progress_m: &[f32],
    scale: f32,
    step_s: f32,
    speed0_mps: f32,
    limits: MotionLimits,
) -> Vec<[f32; 2]> {
    path.points_along(&retimed_progress_m(
        progress_m, scale, step_s, speed0_mps, limits,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f32; 2], b: [f32; 2]) -> bool {
        dist(a, b) < 1e-4
    }

    #[test]
    fn point_at_walks_and_extrapolates() {
        // An L: (0,0) -> (10,0) -> (10,10); 20 m long.
        let p = Polyline::new([[0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [10.0, 10.0]]).unwrap();
        assert_eq!(p.points_m().len(), 3);
        assert_eq!(p.length_m(), 20.0);
        assert!(close(p.point_at(5.0), [5.0, 0.0]));
        assert!(close(p.point_at(15.0), [10.0, 5.0]));
        assert!(close(p.point_at(25.0), [10.0, 15.0]));
        assert!(close(p.point_at(-3.0), [-3.0, 0.0]));
        assert!((p.heading_at(15.0) - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        let (s, d) = p.project([12.0, 4.0]);
        assert!((s - 14.0).abs() < 1e-5 && (d - 2.0).abs() < 1e-5);
        assert!((p.project([-2.0, 1.0]).0 + 2.0).abs() < 1e-5);
    }

    #[test]
    fn points_along_are_point_at_whatever_the_order() {
        let p = Polyline::new([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [3.0, 12.0]]).unwrap();
        let s = [
            -2.0,
            0.0,
            4.0,
            10.0,
            10.0,
            13.5,
            25.0,
            7.0,
            31.0,
            f32::NAN,
            1.0,
            40.0,
        ];
        let along = p.points_along(&s);
        for (&s, q) in s.iter().zip(&along) {
            let r = p.point_at(s);
            assert!(
                r.map(f32::to_bits) == q.map(f32::to_bits),
                "{s}: {r:?} vs {q:?}"
            );
        }
        let one = Polyline::new([[1.0, 2.0]]).unwrap();
        assert_eq!(one.points_along(&[0.5, -1.0]), vec![[1.5, 2.0], [0.0, 2.0]]);
    }

    #[test]
    fn the_cursor_point_is_the_searched_one_on_random_paths() {
        use rand::{Rng, SeedableRng};
        // Random walks of 2-40 points and random queries, mostly increasing (an IDM object's
        // progress), at times backwards or past either end: the same bits as point_at.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        for _ in 0..200 {
            let n = rng.random_range(2..40);
            let mut at = [0.0f32, 0.0];
            let path = Polyline::new((0..n).map(|_| {
                at = [
                    at[0] + rng.random_range(-3.0..3.0f32),
                    at[1] + rng.random_range(-3.0..3.0f32),
                ];
                at
            }))
            .unwrap();
            let (mut s, mut cursor) = (-1.0f32, usize::MAX);
            for _ in 0..60 {
                s += if rng.random_bool(0.1) {
                    rng.random_range(-20.0..0.0f32)
                } else {
                    rng.random_range(0.0..2.0f32)
                };
                let walked = path.point_at_from(s, &mut cursor);
                let searched = path.point_at(s);
                assert_eq!(walked.map(f32::to_bits), searched.map(f32::to_bits), "{s}");
            }
        }
    }

    #[test]
    fn the_walking_pose_is_the_searched_one_whatever_the_order() {
        // Arc lengths forward, repeated, backwards, past both ends and NaN, each from the
        // segment the query before left: the same bits as point_at and heading_at.
        let points = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [3.0, 12.0]];
        let path = HeadedPath::new(&points, &[0.0, 1.5, 2.9, 3.0]).unwrap();
        let s = [
            -2.0,
            0.0,
            4.0,
            10.0,
            10.0,
            13.5,
            25.0,
            7.0,
            31.0,
            f32::NAN,
            1.0,
            40.0,
        ];
        let mut segment = usize::MAX;
        for &s in &s {
            let (q, h) = path.point_and_heading_at(s, &mut segment);
            let r = path.line().point_at(s);
            assert_eq!(r.map(f32::to_bits), q.map(f32::to_bits), "{s}");
            assert_eq!(path.heading_at(s).to_bits(), h.to_bits(), "{s}");
        }
    }

    #[test]
    fn headed_paths_interpolate_logged_headings() {
        // Vertices at arc 0, 10 and 20 m (a duplicate point dropped with its heading) with
        // headings 0.1, 3.1 and -3.1 rad: halfway along the first segment 1.6; a quarter along
        // the second, the short way across +-pi: 3.1 + 0.25 * 0.0832 = 3.1208.
        let p = HeadedPath::new(
            &[[0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [20.0, 0.0]],
            &[0.1, 3.1, 9.0, -3.1],
        )
        .unwrap();
        assert_eq!(p.line().points_m().len(), 3);
        assert!((p.heading_at(5.0) - 1.6).abs() < 1e-5);
        let short = 2.0 * std::f32::consts::PI - 6.2;
        assert!((p.heading_at(12.5) - (3.1 + 0.25 * short)).abs() < 1e-4);
        assert_eq!(p.heading_at(-1.0), 0.1);
        assert_eq!(p.heading_at(25.0), -3.1);
        assert!(HeadedPath::new(&[[0.0, 0.0]], &[]).is_none());
    }

    #[test]
    fn smoothing_side_by_side_gives_each_window_mean_bit_for_bit() {
        // Each point's window summed alone, in order: what the lanes must give.
        let alone = |points: &[[f32; 2]], half: usize| -> Vec<[f32; 2]> {
            let n = points.len();
            (0..n)
                .map(|i| {
                    let h = half.min(i).min(n - 1 - i);
                    let w = &points[i - h..=i + h];
                    let s = w
                        .iter()
                        .fold([0.0f32; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
                    [s[0] / w.len() as f32, s[1] / w.len() as f32]
                })
                .collect()
        };
        let mut x = 0x2545_f491_u32;
        let mut noise = || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x as f32 / u32::MAX as f32 - 0.5) * 300.0
        };
        for n in [0, 1, 2, 9, 10, 11, 12, 18, 19, 20, 27, 91, 200] {
            let points: Vec<[f32; 2]> = (0..n).map(|_| [noise(), noise()]).collect();
            for half in [0, 1, 2, 5, 9] {
                let bits =
                    |v: Vec<[f32; 2]>| v.concat().into_iter().map(f32::to_bits).collect::<Vec<_>>();
                assert_eq!(
                    bits(smooth_path(&points, half)),
                    bits(alone(&points, half)),
                    "n {n} half {half}"
                );
            }
        }
    }

    #[test]
    fn smoothing_averages_a_centred_window_and_keeps_the_ends() {
        // Zig-zag y = +0.04 m at even points, -0.04 m at odd ones: a window of 3 averages
        // (-0.04 + 0.04 - 0.04) / 3 = -0.0133 m around point 2, +0.0133 m around point 1.
        let zig: Vec<[f32; 2]> = (0..6)
            .map(|i| [i as f32, if i % 2 == 0 { 0.04 } else { -0.04 }])
            .collect();
        let s = smooth_path(&zig, 1);
        assert_eq!(s[0], zig[0]);
        assert_eq!(s[5], zig[5]);
        assert!((s[2][1] + 0.04 / 3.0).abs() < 1e-6 && (s[2][0] - 2.0).abs() < 1e-6);
        assert!((s[1][1] - 0.04 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn scale_one_at_constant_speed_reproduces_the_log() {
        // 10 m/s for 8 s at 10 Hz: 1 m a step.
        let progress: Vec<f32> = (0..81).map(|i| i as f32).collect();
        let out = retimed_progress_m(&progress, 1.0, 0.1, 10.0, MotionLimits::default());
        assert!(out.iter().zip(&progress).all(|(a, b)| (a - b).abs() < 1e-3));
    }

    #[test]
    fn acceleration_is_clamped() {
        // From 10 m/s, 1.2x wants 12 m/s at once; +2.87 m/s^2 reaches it after 0.7 s.
        let progress: Vec<f32> = (0..81).map(|i| i as f32).collect();
        let out = retimed_progress_m(&progress, 1.2, 0.1, 10.0, MotionLimits::default());
        let speeds: Vec<f32> = out.windows(2).map(|w| (w[1] - w[0]) / 0.1).collect();
        assert!((speeds[0] - 10.287).abs() < 1e-3);
        assert!(
            speeds
                .windows(2)
                .all(|w| (w[1] - w[0]) / 0.1 <= MAX_ACCEL_MPS2 + 1e-3)
        );
        assert!((speeds[79] - 12.0).abs() < 1e-3);
        // Slowing from 10 m/s to 8 m/s: -4.05 m/s^2 at most, never below zero.
        let slow = retimed_progress_m(&progress, 0.0, 0.1, 10.0, MotionLimits::default());
        let v: Vec<f32> = slow.windows(2).map(|w| (w[1] - w[0]) / 0.1).collect();
        assert!((v[0] - 9.595).abs() < 1e-3 && v.iter().all(|&x| x >= 0.0));
        assert_eq!(v[79], 0.0);
    }

    #[test]
    fn speed_is_capped_and_approached_within_the_deceleration_limit() {
        // 14 m/s for 8 s (1.4 m a step): 1.2x wants 16.8 m/s, the cap holds it at 15 m/s
        // (reached after 0.4 s at +2.87 m/s^2: 14.287, 14.574, 14.861, then 15).
        let progress: Vec<f32> = (0..81).map(|i| 1.4 * i as f32).collect();
        let out = retimed_progress_m(&progress, 1.2, 0.1, 14.0, MotionLimits::default());
        let v: Vec<f32> = out.windows(2).map(|w| (w[1] - w[0]) / 0.1).collect();
        assert!(
            (v[2] - 14.861).abs() < 1e-3 && (v[3] - 15.0).abs() < 1e-3,
            "{v:?}"
        );
        assert!(v.iter().all(|&x| x <= MAX_SPEED_MPS + 1e-3));
        // Starting at 20 m/s above the cap, at 1.0x: down by 4.05 m/s^2 (0.405 a step) to 15.
        let progress: Vec<f32> = (0..81).map(|i| 2.0 * i as f32).collect();
        let out = retimed_progress_m(&progress, 1.0, 0.1, 20.0, MotionLimits::default());
        let v: Vec<f32> = out.windows(2).map(|w| (w[1] - w[0]) / 0.1).collect();
        assert!((v[0] - 19.595).abs() < 1e-3, "{}", v[0]);
        assert!((v[12] - 15.0).abs() < 1e-3 && (v[79] - 15.0).abs() < 1e-3);
        // Without a cap, 1.2x of 14 m/s reaches 16.8 m/s.
        let free = MotionLimits {
            max_speed_mps: f32::INFINITY,
            ..MotionLimits::default()
        };
        let progress: Vec<f32> = (0..81).map(|i| 1.4 * i as f32).collect();
        let out = retimed_progress_m(&progress, 1.2, 0.1, 14.0, free);
        assert!(((out[80] - out[79]) / 0.1 - 16.8).abs() < 1e-3);
    }
}
