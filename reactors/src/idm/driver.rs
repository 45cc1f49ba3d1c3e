//! The IDM object one step at a time: its state (progress along its lane, speed, the yield
//! it owes), the step against the ego as it is now, and the decision to yield at each intent.

use std::sync::{Arc, OnceLock};

use scenarios::case::{Case, CaseAgent};
use scenarios::geometry::{norm, sub};
use scenarios::path::{
    HeadedPath, LOG_SMOOTHING_HALF_STEPS, heading_between_vertices, smooth_path,
};

use super::crossing::{arrival_s, first_crossing};
use super::lane::Lane;
use super::leader::{Corridor, EgoBox, ObjectBox, leader};
use super::params::IdmParams;
use crate::ego::{EgoAtStep, EgoPose, Heading};
use crate::traffic::Footprint;

/// An object whose logged future stays within this distance of its current position does not
/// drive (it keeps its log), m.
pub const STATIONARY_RADIUS_M: f32 = 1.0;

/// The time gap an object keeps when it passes ahead of the ego at a crossing, s: it goes
/// first only when it clears the conflict zone this long before the ego enters it. SUMO's
/// junction model: `jmTimegapMinor`, "the minimum time gap when passing ahead of a
/// prioritized vehicle", default 1 s (sumo.dlr.de, Definition of Vehicles, Vehicle Types, and
/// Routes: junction model parameters).
pub const TIME_GAP_S: f32 = 1.0;

/// The stopped virtual leader of a crossing the ego reaches first.
#[derive(Debug, Clone, Copy)]
struct Yield {
    /// Arc length of its rear on the object's path, m.
    rear_m: f32,
    /// It goes once the ego's progress along its path reaches this, m.
    release_progress_m: f32,
}

/// The IDM object, one step at a time (see the module docs): its explicit state is its
/// progress along its logged path and its speed, plus the yield it owes the ego's current
/// intent. [`crate::Idm::driver_of`] builds it; [`crate::Reactor::react`] is [`crate::drive`]
/// over it.
#[derive(Debug, Clone)]
pub struct IdmDriver {
    params: IdmParams,
    lane: Arc<Lane>,
    /// The logged heading at each vertex of the lane, rad.
    vertex_heading_rad: Arc<[f32]>,
    v0_mps: f32,
    dt_s: f32,
    object: ObjectBox,
    ego_half_m: [f32; 2],
    /// The radius of the ego's box (`hypot` of its halves), m.
    ego_radius_m: f32,
    ego_length_m: f32,
    /// Progress along the lane, m.
    s_m: f32,
    /// The position at `s_m`, m.
    here_m: [f32; 2],
    /// The free-road progress profile of the first intent, shared by the clones of one
    /// driver (an open-loop case steps a clone along each of its plans, all from the same
    /// state).
    free_road: Arc<OnceLock<FreeRoad>>,
    /// The lane's segment of `s_m` ([`scenarios::path::Polyline::point_at_from`]'s cursor: progress never
    /// decreases, so each step walks on from the last).
    segment: usize,
    /// Speed, m/s.
    v_mps: f32,
    yielding: Option<Yield>,
    /// The ego's distance travelled since the intent was set, m (summed only while a yield is
    /// owed).
    ego_travelled_m: f32,
    /// The ego's centre at the last step, m (`None` right after an intent).
    last_ego_m: Option<[f32; 2]>,
}

impl IdmDriver {
    /// The object of `case` driving with `params` from its current state: position and speed
    /// now (the last observed displacement), desired speed from its log. `None` when it does not
    /// drive: its logged future stays within [`STATIONARY_RADIUS_M`], or gives no lane.
    pub(super) fn new(params: &IdmParams, case: &Case) -> Option<Self> {
        Self::of_agent(params, &case.object, &case.ego, case.current, case.step_s)
    }

    /// `agent` driving with `params` along its logged path from step `current` (its state
    /// then), towards the ego `ego` (whose box it yields to and follows), at steps of `dt_s`.
    /// `None` as [`IdmDriver::new`]; `agent` must be valid from `current` on.
    pub(super) fn of_agent(
        params: &IdmParams,
        agent: &CaseAgent,
        ego: &CaseAgent,
        current: usize,
        dt_s: f32,
    ) -> Option<Self> {
        let from = agent.from_current_m(current);
        let here = from[0];
        if from
            .iter()
            .all(|&p| norm(sub(p, here)) < STATIONARY_RADIUS_M)
        {
            return None;
        }
        let (line, vertex_heading_rad) =
            HeadedPath::new(from, &agent.heading_rad[current..]).map(HeadedPath::into_parts)?;
        let lane = Lane::new(line)?;
        let v0_mps = top_logged_speed_mps(agent, dt_s)
            .max(params.min_desired_speed_mps)
            .min(params.max_desired_speed_mps);
        let v_mps = Some(agent.current_speed_mps(current, dt_s))
            .filter(|v| v.is_finite())
            .unwrap_or(0.0);
        let mut segment = usize::MAX;
        let here_m = lane.line.point_at_from(0.0, &mut segment);
        Some(IdmDriver {
            params: *params,
            lane: Arc::new(lane),
            vertex_heading_rad: vertex_heading_rad.into(),
            v0_mps,
            dt_s,
            object: ObjectBox {
                half_length_m: 0.5 * agent.length_m,
                half_width_m: 0.5 * agent.width_m,
            },
            ego_half_m: [0.5 * ego.length_m, 0.5 * ego.width_m],
            ego_radius_m: (0.5 * ego.length_m).hypot(0.5 * ego.width_m),
            ego_length_m: ego.length_m,
            s_m: 0.0,
            here_m,
            free_road: Arc::default(),
            segment,
            v_mps,
            yielding: None,
            ego_travelled_m: 0.0,
            last_ego_m: None,
        })
    }
}

impl IdmDriver {
    /// The object's position now, m.
    pub fn position_m(&self) -> [f32; 2] {
        self.here_m
    }

    /// The object's heading now: its logged heading interpolated along its lane
    /// ([`HeadedPath`]: the direction of a noisy logged path is not a heading), rad.
    pub fn heading_rad(&self) -> f32 {
        heading_between_vertices(&self.lane.line, &self.vertex_heading_rad, self.s_m)
    }

    /// Whether it owes the ego a yield now (tests read the decision itself).
    #[cfg(test)]
    pub(super) fn is_yielding(&self) -> bool {
        self.yielding.is_some()
    }

    /// The object's speed now, m/s.
    pub fn speed_mps(&self) -> f32 {
        self.v_mps
    }

    /// Decides, from the ego's path (its position now, then its plan), whether the object
    /// yields at the first crossing ahead of it (a yield not yet released stays when the new
    /// path finds none); resets the ego's travelled distance.
    pub fn set_intent(&mut self, ego_path_m: &[[f32; 2]]) {
        let mut progress_m = Vec::with_capacity(ego_path_m.len());
        let mut total_m = 0.0f32;
        progress_m.push(total_m);
        for w in ego_path_m.windows(2) {
            total_m += norm(sub(w[1], w[0]));
            progress_m.push(total_m);
        }
        let steps = ego_path_m.len().saturating_sub(1);
        // A yield still pending stays (its release counted from here) when the new path finds
        // none: the ego's centre may be past the crossing while its body is still on it.
        let pending = self.yielding.map(|y| Yield {
            release_progress_m: y.release_progress_m - self.ego_travelled_m,
            ..y
        });
        self.yielding = self.find_yield(ego_path_m, &progress_m, steps).or(pending);
        self.ego_travelled_m = 0.0;
        self.last_ego_m = None;
    }

    /// One step with the ego as it is now: IDM against the ego as leader and the virtual
    /// leader of a yield, then the ballistic update. Returns the new position, m.
    pub fn step(&mut self, ego: &EgoAtStep) -> [f32; 2] {
        self.step_among(ego, &[])
    }

    /// [`IdmDriver::step`] in traffic: every one of `traffic` (the other road users at this
    /// step) that lies on the corridor ahead is a leader too, and the smallest acceleration
    /// wins.
    pub fn step_among(&mut self, ego: &EgoAtStep, traffic: &[Footprint]) -> [f32; 2] {
        self.step_pose(&EgoPose::from(ego), traffic)
    }

    /// [`IdmDriver::step_among`] with the ego's heading found only if a leader test needs it.
    pub(crate) fn step_pose(&mut self, ego: &EgoPose, traffic: &[Footprint]) -> [f32; 2] {
        // The distance travelled is read only while a yield is owed, and a yield is owed only
        // from an intent on (which resets it): without one it need not be summed.
        if self.yielding.is_some()
            && let Some(prev) = self.last_ego_m
        {
            self.ego_travelled_m += norm(sub(ego.centre_m, prev));
        }
        self.last_ego_m = Some(ego.centre_m);
        let (p, v) = (&self.params, self.v_mps);
        let free = p.free_term(v, self.v0_mps);
        let mut a_mps2 = p.accel_from_free_mps2(free, v, None);
        let lookahead_m = p.lookahead_m(v, self.ego_length_m);
        let ego_box = EgoBox::of(
            ego.centre_m,
            ego.heading,
            (self.ego_half_m, self.ego_radius_m),
            ego.vel_mps,
        );
        let reach_m = self.object.half_length_m + lookahead_m;
        let here = self.here_m;
        let others = traffic.iter().filter_map(|f| {
            let radius_m = f.half_m[0].hypot(f.half_m[1]);
            let r = reach_m + radius_m;
            let d = sub(f.centre_m, here);
            (d[0] * d[0] + d[1] * d[1] <= r * r).then(|| {
                let heading = Heading::Rad(f.heading_rad);
                EgoBox::of(f.centre_m, heading, (f.half_m, radius_m), f.vel_mps)
            })
        });
        let to_m = self.s_m + self.object.half_length_m + lookahead_m;
        let corridor = Corridor {
            lane: &self.lane,
            s_m: self.s_m,
            here_m: here,
            to_m,
            segment: self.segment,
        };
        for leading in std::iter::once(ego_box).chain(others) {
            if let Some((gap_m, lead_mps)) = leader(&corridor, &self.object, &leading) {
                a_mps2 = a_mps2.min(p.accel_from_free_mps2(free, v, Some((gap_m, v - lead_mps))));
            }
        }
        if let Some(y) = &self.yielding {
            if self.ego_travelled_m >= y.release_progress_m {
                self.yielding = None;
            } else {
                let gap_m = y.rear_m - (self.s_m + self.object.half_length_m);
                a_mps2 = a_mps2.min(p.accel_from_free_mps2(free, v, Some((gap_m, v))));
            }
        }
        integrate(&mut self.s_m, &mut self.v_mps, a_mps2, self.dt_s);
        self.here_m = self.lane.line.point_at_from(self.s_m, &mut self.segment);
        self.here_m
    }

    /// The object's progress on the free road from speed `v_mps`, after each step, m.
    fn free_progress_m(&self, v_mps: f32) -> impl Iterator<Item = f32> + '_ {
        let (mut s, mut v) = (0.0f32, v_mps);
        std::iter::from_fn(move || {
            let a = self.params.accel_mps2(v, self.v0_mps, None);
            integrate(&mut s, &mut v, a, self.dt_s);
            Some(s)
        })
    }

    /// When the object, on the free road from speed `v_mps`, reaches `at_m` further along its
    /// lane, s (interpolated between steps; infinite if not within `steps`). The first intent's
    /// profile is kept for the driver's clones ([`FreeRoad`]).
    fn free_arrival_s(&self, v_mps: f32, at_m: f32, steps: usize) -> f32 {
        let kept = self.free_road.get_or_init(|| FreeRoad {
            v_mps,
            progress_m: self.free_progress_m(v_mps).take(steps).collect(),
        });
        if kept.v_mps.to_bits() == v_mps.to_bits() && kept.progress_m.len() >= steps {
            arrival_along(kept.progress_m.iter().copied(), at_m, steps, self.dt_s)
        } else {
            arrival_along(self.free_progress_m(v_mps), at_m, steps, self.dt_s)
        }
    }

    /// The object's lane ahead of it, out to the farthest it could get in `steps`: points and
    /// arc lengths from its position now (arc 0).
    fn lane_ahead(&self, steps: usize) -> (Vec<[f32; 2]>, Vec<f32>) {
        let lane = &self.lane;
        let reach_m = self.v_mps.max(self.v0_mps) * self.dt_s * steps as f32
            + 2.0 * self.object.half_length_m;
        let points = lane.line.points_m();
        let mut object_points = Vec::with_capacity(points.len() + 2);
        let mut object_arc_m = Vec::with_capacity(points.len() + 2);
        object_points.push(self.position_m());
        object_arc_m.push(0.0);
        for (p, &a) in points.iter().zip(lane.arc_m()) {
            if a > self.s_m {
                object_points.push(*p);
                object_arc_m.push(a - self.s_m);
            }
        }
        let end_m = object_arc_m.last().copied().unwrap_or(0.0);
        if reach_m > end_m {
            let last = lane.segments() - 1;
            let d = lane.dir()[last];
            let p = object_points.last().copied().unwrap_or(points[last + 1]);
            let more_m = reach_m - end_m;
            object_points.push([p[0] + d[0] * more_m, p[1] + d[1] * more_m]);
            object_arc_m.push(reach_m);
        }
        (object_points, object_arc_m)
    }

    /// The yield the object owes the ego at the first crossing of their paths ahead of it, if
    /// any (arc lengths of the returned yield are the lane's). The object goes first only when,
    /// on the free road, it clears the conflict zone at least [`TIME_GAP_S`] before the ego
    /// enters it, or when it could not stop before the zone at its comfortable deceleration
    /// `b` (it is committed); otherwise it yields.
    fn find_yield(
        &self,
        ego_points: &[[f32; 2]],
        ego_progress_m: &[f32],
        steps: usize,
    ) -> Option<Yield> {
        let (object_points, object_arc_m) = self.lane_ahead(steps);
        let c = first_crossing(&object_points, &object_arc_m, ego_points, ego_progress_m)?;
        // Half the conflict zone along each path: where the two footprints can overlap.
        let ego_zone_m =
            self.ego_half_m[0] + (self.object.half_width_m + self.ego_half_m[1] * c.cos) / c.sin;
        let object_zone_m = self.object.half_length_m
            + (self.ego_half_m[1] + self.object.half_width_m * c.cos) / c.sin;
        let ego_enters_s = arrival_s(ego_progress_m, c.ego_arc_m - ego_zone_m, self.dt_s);
        let object_clears_s =
            self.free_arrival_s(self.v_mps, c.object_arc_m + object_zone_m, steps);
        if object_clears_s + TIME_GAP_S <= ego_enters_s {
            return None;
        }
        let extent_m = self.ego_half_m[0] * c.cos + self.ego_half_m[1] * c.sin;
        let rear_m = c.object_arc_m - extent_m;
        if self.object.half_length_m + self.params.comfortable_stop_m(self.v_mps) > rear_m {
            return None;
        }
        Some(Yield {
            rear_m: rear_m + self.s_m,
            release_progress_m: c.ego_arc_m + ego_zone_m,
        })
    }
}

/// The free-road progress of an IDM object from one speed: what its arrival at a crossing is
/// read from.
#[derive(Debug)]
struct FreeRoad {
    /// The speed it starts from, m/s.
    v_mps: f32,
    /// Progress after each step, m.
    progress_m: Vec<f32>,
}

/// When `progress_m` (after each step of `dt_s`, from 0 at time 0) first reaches `at_m`
/// within `steps` steps, s (interpolated within the step; infinite if it does not).
fn arrival_along(progress_m: impl Iterator<Item = f32>, at_m: f32, steps: usize, dt_s: f32) -> f32 {
    let mut s_before = 0.0f32;
    for (k, s) in progress_m.take(steps).enumerate() {
        if s >= at_m {
            let f = if s > s_before {
                (at_m - s_before) / (s - s_before)
            } else {
                1.0
            };
            return (k as f32 + f) * dt_s;
        }
        s_before = s;
    }
    f32::INFINITY
}

/// The object's top speed along its smoothed log, m/s: each run of consecutive valid steps
/// (observed and future) is smoothed over a centred 1 s window
/// ([`LOG_SMOOTHING_HALF_STEPS`], as the closed loop's ego route is), and the largest step
/// length over `dt_s` of any run is the top. Raw steps would carry the log's position noise,
/// which inflates the top speed (by about 1.4 m/s on the default set).
pub fn top_logged_speed_mps(agent: &CaseAgent, dt_s: f32) -> f32 {
    let n = agent.xy_m.len().min(agent.valid.len());
    let mut top = 0.0f32;
    let mut start = 0;
    while start < n {
        if !agent.valid[start] {
            start += 1;
            continue;
        }
        let end = (start..n).find(|&i| !agent.valid[i]).unwrap_or(n);
        let run = smooth_path(&agent.xy_m[start..end], LOG_SMOOTHING_HALF_STEPS);
        for w in run.windows(2) {
            let v = norm(sub(w[1], w[0])) / dt_s;
            if v.is_finite() {
                top = top.max(v);
            }
        }
        start = end;
    }
    top
}

/// Integrates one step of the ballistic update from `(s_m, v_mps)` with `a_mps2` over `dt_s`
/// (see the module docs of [`crate::idm`]).
#[inline]
pub fn integrate(s_m: &mut f32, v_mps: &mut f32, a_mps2: f32, dt_s: f32) {
    let v_next = *v_mps + a_mps2 * dt_s;
    if v_next < 0.0 {
        // Stops within the step, after v^2 / (2 |a|).
        if a_mps2 < 0.0 {
            *s_m += *v_mps * *v_mps / (-2.0 * a_mps2);
        }
        *v_mps = 0.0;
    } else {
        *s_m += 0.5 * (*v_mps + v_next) * dt_s;
        *v_mps = v_next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::crossing_case;

    #[test]
    fn the_kept_free_road_profile_gives_the_stepped_arrivals() {
        // The object drives at 10 m/s towards its desired speed; arrivals within the 80 steps
        // and past them, at every speed the cache is asked for or not.
        let case = crossing_case();
        let driver = IdmDriver::new(&IdmParams::bark(), &case).unwrap();
        let v = driver.v_mps;
        let stepped = |v_mps: f32, at_m: f32| {
            arrival_along(driver.free_progress_m(v_mps), at_m, 80, driver.dt_s)
        };
        let at_m = [0.5f32, 3.0, 10.0, 42.25, 79.9, 200.0, 1e4];
        let (first, again) = (driver.clone(), driver.clone());
        for &at in &at_m {
            // The first clone fills the shared profile, the second reads it.
            for d in [&first, &again] {
                assert_eq!(
                    d.free_arrival_s(v, at, 80).to_bits(),
                    stepped(v, at).to_bits()
                );
            }
            // Another speed, or more steps than were kept: stepped afresh.
            assert_eq!(again.free_arrival_s(3.0, at, 80), stepped(3.0, at));
            let longer = arrival_along(driver.free_progress_m(v), at, 90, driver.dt_s);
            assert_eq!(again.free_arrival_s(v, at, 90), longer);
        }
        assert!(
            again
                .free_road
                .get()
                .is_some_and(|k| k.progress_m.len() == 80)
        );
        assert_eq!(stepped(v, 1e4), f32::INFINITY);
    }
}
