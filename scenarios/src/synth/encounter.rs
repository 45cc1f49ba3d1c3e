//! The encounter: two road users driving their routes with the IDM and settling by gap
//! acceptance who passes the conflict point first; plus background traffic that follows lanes.
//!
//! Each step every agent looks at the other as it was `reaction_steps` ago (extrapolated at its
//! speed then) and estimates both arrival times at the conflict point (same estimator for both:
//! accelerate at 1 m/s^2 towards a nominal speed for the kind). It starts to yield when the
//! other would arrive first, at a crossing only by less than its critical gap (a wider gap is
//! accepted: it just goes on), at a merge always (falling in behind costs nothing when the gap
//! is wide). Walkers and cyclists also yield to a car that would arrive just after them.
//!
//! A yielding agent at a crossing stops (IDM towards a standing obstacle) where its box stays
//! clear of the other's path, and creeps on once the other, at its speed, will have left before
//! it gets there; at a merge it follows the other's projection onto its own route, waiting
//! short of the merge while that projection is still behind it. It yields until the other has
//! passed, unless the other stands waiting for it (when both wait, the one nearer the conflict
//! point goes). Past the point where it can still stop, an agent goes on; in the merge zone the
//! order follows the projection. After a merge the follower keeps the IDM gap to the leader.

use crate::model::ObjectType;

use super::driver::{DT_S, Driver, NOMINAL_ACCEL_MPS2, cap_at, nominal_speed_mps, time_to_cover};
use super::route::{self, Conflict, ConflictKind, Route};

/// Steps of a WOMD scenario (9.1 s at 10 Hz).
pub(crate) const STEPS: usize = 91;

/// A yielding agent only anticipates that the other will have cleared the conflict when the
/// other moves at least this fast, m/s.
const ANTICIPATE_MPS: f64 = 0.5;

/// Margin on the other's time to clear the conflict when anticipating it (30% longer).
const ANTICIPATION_SAFETY: f64 = 1.3;

/// How far ahead along the merge a follower must be before it stops following, m (and how far
/// behind a non-follower must fall before it starts).
const MERGE_HYSTERESIS_M: f64 = 1.0;

/// Steps another must be seen yielding before it counts as waiting (0.5 s).
const WAIT_STEPS: usize = 5;

/// Speed under which an agent counts as waiting, m/s.
const WAITING_MPS: f64 = 0.3;

/// A road user on its route.
#[derive(Debug, Clone)]
pub(crate) struct Agent<'a> {
    /// The path it follows.
    pub(crate) route: &'a Route,
    /// Its driving style.
    pub(crate) driver: Driver,
    /// What it is.
    pub(crate) kind: ObjectType,
    /// Box length, m.
    pub(crate) length_m: f64,
    /// Box width, m.
    pub(crate) width_m: f64,
    /// Speed cap at each route point, m/s ([`Driver::speed_caps`]).
    pub(crate) caps: Vec<f64>,
}

impl<'a> Agent<'a> {
    /// An agent of `kind` with `driver` on `route`, with box `size_m` (length, width).
    pub(crate) fn new(
        route: &'a Route,
        driver: Driver,
        kind: ObjectType,
        size_m: [f64; 2],
    ) -> Self {
        Self {
            caps: driver.speed_caps(route),
            route,
            driver,
            kind,
            length_m: size_m[0],
            width_m: size_m[1],
        }
    }

    /// Gap to the end of its route treated as a standing obstacle, with the closing speed.
    fn route_end(&self, s_m: f64, v_mps: f64) -> (f64, f64) {
        let stop = self.route.len_m - 0.5 - 0.5 * self.length_m;
        (stop - s_m + self.driver.min_gap_m, v_mps)
    }

    /// Acceleration and the resulting next speed and position (trapezoid rule, speed >= 0).
    fn advance(&self, s_m: f64, v_mps: f64, constraints: &[(f64, f64)]) -> (f64, f64) {
        let a = self
            .driver
            .accel(v_mps, cap_at(&self.caps, s_m), constraints);
        let v_next = (v_mps + a * DT_S).max(0.0);
        (s_m + 0.5 * (v_mps + v_next) * DT_S, v_next)
    }
}

/// Arc length and speed at every step.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Profile {
    /// Position along the route, m.
    pub(crate) s_m: [f64; STEPS],
    /// Speed, m/s.
    pub(crate) v_mps: [f64; STEPS],
}

impl Profile {
    fn start(s_m: f64, v_mps: f64) -> Self {
        let mut p = Self {
            s_m: [0.0; STEPS],
            v_mps: [0.0; STEPS],
        };
        p.s_m[0] = s_m;
        p.v_mps[0] = v_mps;
        p
    }

    /// Where the agent was seen at step `t` by an observer with `delay` steps of reaction
    /// time, extrapolated at the speed seen: position and speed.
    fn observed(&self, t: usize, delay: usize) -> (f64, f64) {
        let seen = t.saturating_sub(delay);
        let v = self.v_mps[seen];
        (self.s_m[seen] + v * (t - seen) as f64 * DT_S, v)
    }
}

/// The conflict as the two agents see it, arc lengths of their centres along their routes, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Zone {
    /// Crossing or merge.
    pub(crate) kind: ConflictKind,
    /// The conflict point.
    pub(crate) c_m: [f64; 2],
    /// Where a yielding agent's centre stops (its box just clear of the other's path, less its
    /// stop margin).
    pub(crate) stop_m: [f64; 2],
    /// Past this an agent's box reaches into the other's path: it is committed.
    pub(crate) commit_m: [f64; 2],
    /// Past this an agent's rear has left the other's path.
    pub(crate) clear_m: [f64; 2],
}

/// How far back from the conflict point a stop is searched, m.
const STOP_REACH_M: f64 = 60.0;

impl Zone {
    /// The zone of `conflict` for two agents: an agent is clear of the other's path when its box
    /// keeps half the other's width plus [`room_m`] from the other's centre line.
    pub(crate) fn new(agents: &[Agent; 2], conflict: &Conflict) -> Self {
        let mut zone = Self {
            kind: conflict.kind,
            c_m: conflict.s_m,
            stop_m: [0.0; 2],
            commit_m: [0.0; 2],
            clear_m: [0.0; 2],
        };
        for i in 0..2 {
            let (me, other) = (&agents[i], &agents[1 - i]);
            let (c, c_other) = (conflict.s_m[i], conflict.s_m[1 - i]);
            let half = [0.5 * me.length_m, 0.5 * me.width_m];
            let clearance = 0.5 * other.width_m + room_m(me.kind);
            let last = route::clear_before(
                me.route,
                c,
                half,
                other.route,
                c_other,
                clearance,
                STOP_REACH_M,
            );
            zone.commit_m[i] = last + 0.5;
            zone.stop_m[i] = last - me.driver.stop_margin_m;
            let gone = match conflict.kind {
                ConflictKind::Crossing => {
                    route::clear_after(me.route, c, half, other.route, c_other, clearance, 20.0)
                }
                ConflictKind::Merge => None,
            };
            zone.clear_m[i] = gone.unwrap_or(c + half[0]);
        }
        zone
    }
}

/// Room a road user keeps beyond the other's half width when it waits for it or passes behind
/// it, m: pedestrians and cyclists wait at the very edge of a car's path (a model choice that
/// gives close calls), drivers keep a little more.
fn room_m(kind: ObjectType) -> f64 {
    match kind {
        ObjectType::Pedestrian => 0.2,
        ObjectType::Cyclist => 0.2,
        _ => 0.3,
    }
}

/// What happened in the encounter.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Encounter {
    /// The two agents' motion.
    pub(crate) profiles: [Profile; 2],
    /// Whether each agent was yielding at some step.
    pub(crate) yielded: [bool; 2],
}

/// Simulates the two agents from `starts` (arc length, speed) for [`STEPS`] steps.
pub(crate) fn simulate_pair(
    agents: &[Agent; 2],
    zone: &Zone,
    starts: [(f64, f64); 2],
) -> Encounter {
    let mut profiles = starts.map(|(s, v)| Profile::start(s, v));
    let mut phases = [Phase::Free; 2];
    let mut yield_log = [[false; STEPS]; 2];
    for t in 0..STEPS - 1 {
        let before = phases;
        for i in 0..2 {
            phases[i] = decide(agents, zone, &profiles, &yield_log, before[i], i, t);
            yield_log[i][t] = phases[i] == Phase::Yield;
        }
        let yielding = phases.map(|p| p == Phase::Yield);
        let next: [(f64, f64); 2] = std::array::from_fn(|i| {
            let constraints = constraints(agents, zone, &profiles, yielding[i], i, t);
            let (s, v) = (profiles[i].s_m[t], profiles[i].v_mps[t]);
            agents[i].advance(s, v, &constraints)
        });
        for (p, (s, v)) in profiles.iter_mut().zip(next) {
            p.s_m[t + 1] = s;
            p.v_mps[t + 1] = v;
        }
    }
    Encounter {
        profiles,
        yielded: [0, 1].map(|i| yield_log[i].iter().any(|&y| y)),
    }
}

/// Where an agent stands in deciding who goes first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Not yielding (yet): it judges the gap each step.
    Free,
    /// Letting the other go first.
    Yield,
    /// Done yielding because the other waits for it: it goes while the other keeps waiting
    /// (then it judges the gap again).
    Go,
}

/// Agent `i`'s phase at step `t` (see the module doc).
fn decide(
    agents: &[Agent; 2],
    zone: &Zone,
    profiles: &[Profile; 2],
    yield_log: &[[bool; STEPS]; 2],
    phase: Phase,
    i: usize,
    t: usize,
) -> Phase {
    let o = 1 - i;
    let (me, other) = (&agents[i], &agents[o]);
    let delay = me.driver.reaction_steps;
    let (s, v) = (profiles[i].s_m[t], profiles[i].v_mps[t]);
    let (s_o, v_o) = profiles[o].observed(t, delay);
    if s_o >= zone.clear_m[o] + me.driver.release_margin_m {
        return Phase::Go;
    }
    let merge = zone.kind == ConflictKind::Merge;
    let (committed, other_committed) = (s >= zone.commit_m[i], s_o >= zone.commit_m[o]);
    if merge && (committed || other_committed) {
        // In the merge zone the order follows the projection, with hysteresis: the one behind
        // falls in; a follower keeps following until it is clearly ahead; when neither yields
        // and they are level, agent 1 gives way.
        let ahead_m = s - (zone.c_m[i] - (zone.c_m[o] - s_o));
        let falls_in = match phase {
            Phase::Yield => ahead_m < MERGE_HYSTERESIS_M,
            _ => ahead_m < -MERGE_HYSTERESIS_M || (ahead_m < MERGE_HYSTERESIS_M && i == 1),
        };
        return if falls_in { Phase::Yield } else { Phase::Go };
    }
    if committed {
        return Phase::Go;
    }
    if other_committed {
        // Creep on when the other, at its speed, will have left before this one gets there.
        let leaves_s = (zone.clear_m[o] + me.driver.release_margin_m - s_o) / v_o.max(0.1);
        let enters_s = time_to_cover(
            zone.commit_m[i] - s,
            v,
            me.driver.max_accel_mps2,
            me.driver.desired_speed_mps,
        );
        let creep = v_o >= ANTICIPATE_MPS && ANTICIPATION_SAFETY * leaves_s <= enters_s;
        return if creep { Phase::Go } else { Phase::Yield };
    }
    let tta = time_to_cover(
        zone.c_m[i] - s,
        v,
        NOMINAL_ACCEL_MPS2,
        v.max(nominal_speed_mps(me.kind)),
    );
    let tta_o = time_to_cover(
        zone.c_m[o] - s_o,
        v_o,
        NOMINAL_ACCEL_MPS2,
        v_o.max(nominal_speed_mps(other.kind)),
    );
    let gap_s = tta - tta_o;
    // The other waits for this one: yielding for the last half second, and standing. Two road
    // users settle who goes by eye contact, so this reads the other's actual state.
    let other_waits = t >= WAIT_STEPS
        && yield_log[o][t - WAIT_STEPS..t].iter().all(|&y| y)
        && profiles[o].v_mps[t] < WAITING_MPS;
    match phase {
        Phase::Go if other_waits => Phase::Go,
        Phase::Yield => {
            // Yield until the other has passed, unless it waits for this one (when both wait,
            // the one nearer the conflict point goes).
            let (left, left_o) = (zone.c_m[i] - s, zone.c_m[o] - profiles[o].s_m[t]);
            let nearer = left < left_o || (left == left_o && i == 0);
            if other_waits && (v >= WAITING_MPS || nearer) {
                Phase::Go
            } else {
                Phase::Yield
            }
        }
        _ => {
            // At a merge the later one always falls in behind (which costs nothing when the
            // gap is wide); at a crossing it goes on when the gap is at least its critical gap.
            // Walkers and cyclists also let a car go that would come just after them.
            let later = gap_s + me.driver.lead_s > 0.0;
            if later && (merge || gap_s < me.driver.critical_gap_s) {
                Phase::Yield
            } else {
                Phase::Free
            }
        }
    }
}

/// The IDM constraints on agent `i` at step `t`: its route's end, the other agent when it is
/// ahead on a shared lane, and, when yielding, the stop point or the other's projection.
fn constraints(
    agents: &[Agent; 2],
    zone: &Zone,
    profiles: &[Profile; 2],
    yielding: bool,
    i: usize,
    t: usize,
) -> [(f64, f64); 3] {
    let o = 1 - i;
    let me = &agents[i];
    let (s, v) = (profiles[i].s_m[t], profiles[i].v_mps[t]);
    let (s_o, v_o) = profiles[o].observed(t, me.driver.reaction_steps);
    let none = (f64::INFINITY, 0.0);
    let half_lengths = 0.5 * (me.length_m + agents[o].length_m);
    let leader = me
        .route
        .locate_shared(agents[o].route, s_o)
        .filter(|&mapped| mapped > s)
        .map_or(none, |mapped| (mapped - s - half_lengths, v - v_o));
    let yield_to = match (yielding, zone.kind) {
        (false, _) => none,
        (true, ConflictKind::Crossing) => (zone.stop_m[i] - s + me.driver.min_gap_m, v),
        (true, ConflictKind::Merge) => {
            // Follow the other's projection onto this route; while that is still behind, wait
            // short of the merge.
            let projected = zone.c_m[i] - (zone.c_m[o] - s_o);
            if projected > s {
                (projected - s - half_lengths, v - v_o)
            } else {
                (zone.stop_m[i] - s + me.driver.min_gap_m, v)
            }
        }
    };
    [me.route_end(s, v), leader, yield_to]
}

/// Time a lone agent takes from (`s0_m`, `v0_mps`) to reach arc length `c_m`, s (`None` if
/// not within `max_s`).
pub(crate) fn free_arrival_s(
    agent: &Agent,
    s0_m: f64,
    v0_mps: f64,
    c_m: f64,
    max_s: f64,
) -> Option<f64> {
    let (mut s, mut v) = (s0_m, v0_mps);
    let steps = (max_s / DT_S).ceil() as usize;
    for step in 0..steps {
        if s >= c_m {
            return Some(step as f64 * DT_S);
        }
        let (s_next, v_next) = agent.advance(s, v, &[agent.route_end(s, v)]);
        if s_next >= c_m {
            let frac = (c_m - s) / (s_next - s).max(1e-9);
            return Some((step as f64 + frac) * DT_S).filter(|&t| t <= max_s);
        }
        (s, v) = (s_next, v_next);
    }
    None
}

/// The start (arc length, speed) from which a lone agent reaches `c_m` after about `t_s`: a
/// bisection on the start between `lo_m` and `hi_m`, with the start speed `speed_frac` of the
/// driver's cap there.
pub(crate) fn start_for_arrival(
    agent: &Agent,
    c_m: f64,
    t_s: f64,
    speed_frac: f64,
    (lo_m, hi_m): (f64, f64),
) -> (f64, f64) {
    let start = |s: f64| (s, speed_frac * cap_at(&agent.caps, s));
    let in_time = |s: f64| {
        let (s, v) = start(s);
        free_arrival_s(agent, s, v, c_m, t_s).is_some()
    };
    let (mut lo, mut hi) = (lo_m, hi_m.max(lo_m));
    if in_time(lo) {
        return start(lo);
    }
    // Ten halvings pin the start to 0.1% of the approach (under 0.2 m).
    for _ in 0..10 {
        let mid = 0.5 * (lo + hi);
        if in_time(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    start(0.5 * (lo + hi))
}

/// Simulates background vehicles from `starts`: each follows its route with the IDM, keeping
/// the gap to any background vehicle ahead on a shared lane and stopping at its route's end.
pub(crate) fn simulate_background(agents: &[&Agent], starts: &[(f64, f64)]) -> Vec<Profile> {
    let mut profiles: Vec<Profile> = starts.iter().map(|&(s, v)| Profile::start(s, v)).collect();
    let mut next = vec![(0.0, 0.0); agents.len()];
    for t in 0..STEPS - 1 {
        for (i, me) in agents.iter().enumerate() {
            let (s, v) = (profiles[i].s_m[t], profiles[i].v_mps[t]);
            let mut leader = (f64::INFINITY, 0.0);
            for (j, other) in agents.iter().enumerate().filter(|&(j, _)| j != i) {
                let (s_o, v_o) = profiles[j].observed(t, me.driver.reaction_steps);
                if let Some(mapped) = me.route.locate_shared(other.route, s_o).filter(|&m| m > s) {
                    let gap = mapped - s - 0.5 * (me.length_m + other.length_m);
                    if gap < leader.0 {
                        leader = (gap, v - v_o);
                    }
                }
            }
            next[i] = me.advance(s, v, &[me.route_end(s, v), leader]);
        }
        for (p, &(s, v)) in profiles.iter_mut().zip(&next) {
            p.s_m[t + 1] = s;
            p.v_mps[t + 1] = v;
        }
    }
    profiles
}
