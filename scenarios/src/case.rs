//! An evaluation case: one interactive pair as ego and object, normalised around the pair.
//!
//! A case is what every later stage reads: the planner builds plans from the ego's logged
//! future, reactors answer them with the object's future, predictors read the observed steps.

use std::sync::Arc;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::case_map::{CaseMap, MapBudget};
use crate::geometry::dist;
use crate::interaction::{Relation, analyse_pair};
use crate::model::{ObjectType, RoadMap, Scenario, Track};

/// WOMD's steps per scenario (91 at 10 Hz).
pub const WOMD_STEPS: usize = 91;
/// WOMD's current step index (11 observed steps, the current one included).
pub const WOMD_CURRENT: usize = 10;
/// Fewest valid observed steps (the current one included) an agent needs: two give a speed.
pub const MIN_OBSERVED_STEPS: usize = 2;

/// The ego's three plans, in class order (the optimal-plan label is this index).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanKind {
    /// 0.8x progress along the logged path.
    Conservative = 0,
    /// 1.0x: the logged path and timing.
    Normal = 1,
    /// 1.2x progress.
    Aggressive = 2,
}

impl PlanKind {
    /// All three, in class order.
    pub const ALL: [PlanKind; 3] = [
        PlanKind::Conservative,
        PlanKind::Normal,
        PlanKind::Aggressive,
    ];

    /// Scale of the progress along the logged path (paper, Sec. V-A "Task details").
    pub fn scale(self) -> f32 {
        match self {
            PlanKind::Conservative => 0.8,
            PlanKind::Normal => 1.0,
            PlanKind::Aggressive => 1.2,
        }
    }

    /// The snake-case name, as serialised: `conservative`, `normal` or `aggressive`.
    pub fn name(self) -> &'static str {
        match self {
            PlanKind::Conservative => "conservative",
            PlanKind::Normal => "normal",
            PlanKind::Aggressive => "aggressive",
        }
    }
}

/// Who passes the pair's conflict point first in the log, seen from the ego.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectRelation {
    /// The ego passes first; the object yields.
    ObjectYields,
    /// The object passes first; the ego yields.
    ObjectLeads,
    /// One follows the other.
    Following,
    /// The paths do not meet.
    None,
}

/// Why a scenario gives no case.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    thiserror::Error,
)]
#[serde(rename_all = "snake_case")]
pub enum SkipReason {
    /// `objects_of_interest` does not name two tracks that are valid together.
    #[error("no interactive pair")]
    NoInteractivePair,
    /// Neither agent of the pair is a vehicle, so neither can be the ego.
    #[error("no vehicle in the pair")]
    NoVehicle,
    /// Not WOMD's 91 steps with current index 10.
    #[error("not WOMD's step layout")]
    WrongLayout,
    /// An agent has fewer than [`MIN_OBSERVED_STEPS`] valid observed steps or is invalid now.
    #[error("too few valid observed steps")]
    TooFewObservedSteps,
    /// An agent's future is not valid at every step (the plans and truths need all of it).
    #[error("future not valid at every step")]
    IncompleteFuture,
    /// The ego's plans are less than 1 m apart at the end: it is parked.
    #[error("parked ego")]
    ParkedEgo,
    /// Fewer other agents valid from the current step to the end than a joint model of more
    /// agents needs (the paper's 4-agent warning).
    #[error("too few other agents valid throughout")]
    TooFewAgents,
    /// The ego's logged route ends before the horizon: its positions stop (or turn invalid)
    /// before the case's last step, so a closed loop has no route to drive.
    #[error("route too short for the horizon")]
    RouteTooShort,
    /// An agent misses states a closed loop needs: per-step vectors of different lengths, or
    /// the object invalid or not finite at a step from the current one on.
    #[error("agent states missing")]
    MissingStates,
}

/// One agent of a case, in the case frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseAgent {
    /// Index of the track in the scenario.
    pub track_index: usize,
    /// Track id.
    pub track_id: i32,
    /// Object type.
    pub object_type: ObjectType,
    /// Box length, m (at the current step).
    pub length_m: f32,
    /// Box width, m (at the current step).
    pub width_m: f32,
    /// Box centre at every step, case frame, m; `[0, 0]` where `valid` is false (mask it).
    pub xy_m: Vec<[f32; 2]>,
    /// Heading at every step, rad, normalised to (-pi, pi]; 0 where invalid.
    pub heading_rad: Vec<f32>,
    /// Validity at every step.
    pub valid: Vec<bool>,
}

impl CaseAgent {
    fn of(track_index: usize, track: &Track, origin_m: [f64; 2], current: usize) -> Self {
        let now = &track.states[current];
        let xy_m = track
            .states
            .iter()
            .map(|s| {
                if s.valid {
                    [
                        (s.center_m[0] - origin_m[0]) as f32,
                        (s.center_m[1] - origin_m[1]) as f32,
                    ]
                } else {
                    [0.0; 2]
                }
            })
            .collect();
        let heading_rad = track
            .states
            .iter()
            .map(|s| {
                if s.valid {
                    normalise_angle(s.heading_rad)
                } else {
                    0.0
                }
            })
            .collect();
        Self {
            track_index,
            track_id: track.id,
            object_type: track.object_type,
            length_m: now.length_m,
            width_m: now.width_m,
            xy_m,
            heading_rad,
            valid: track.states.iter().map(|s| s.valid).collect(),
        }
    }

    /// Positions from the current step to the end (the current one first), m.
    pub fn from_current_m(&self, current: usize) -> &[[f32; 2]] {
        &self.xy_m[current..]
    }

    /// Speed at the current step from the last observed displacement, m/s (0 if the step
    /// before is invalid).
    pub fn current_speed_mps(&self, current: usize, step_s: f32) -> f32 {
        if current == 0 || !self.valid[current - 1] || !self.valid[current] {
            return 0.0;
        }
        let (a, b) = (self.xy_m[current - 1], self.xy_m[current]);
        dist(b, a) / step_s
    }
}

/// Angle in (-pi, pi], rad (real WOMD headings reach about 10.2 rad).
pub fn normalise_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let r = a.rem_euclid(tau);
    if r > std::f32::consts::PI { r - tau } else { r }
}

/// One evaluation case.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Case id: the scenario id (unique per pair for mined and synthetic sets).
    pub id: String,
    /// Step period, s (0.1 in WOMD, from the timestamps).
    pub step_s: f32,
    /// Index of the current step.
    pub current: usize,
    /// The ego (always a vehicle).
    pub ego: CaseAgent,
    /// The object that reacts to the ego's plans.
    pub object: CaseAgent,
    /// Every other track valid at the current step, nearest to the ego first (by current
    /// centre distance; ties by track index). They replay their logs: closed-loop obstacles and
    /// the extra agents of the multi-agent warning task.
    pub others: Vec<CaseAgent>,
    /// Who passes first in the log.
    pub relation: ObjectRelation,
    /// World position of the case frame's origin: the centre of the pair's current positions, m.
    pub origin_m: [f64; 2],
    /// The road map around the pair in a fixed budget, when the case set was built with maps
    /// ([`Case::with_map`]); `None` otherwise (the paper's model and planner read no map).
    pub map: Option<Arc<CaseMap>>,
}

impl Case {
    /// Number of future steps (80 in WOMD).
    pub fn future_steps(&self) -> usize {
        self.ego.xy_m.len() - self.current - 1
    }

    /// The case with exactly `count` others: the nearest that are valid from the current step
    /// to the end and at [`MIN_OBSERVED_STEPS`] observed steps (whose futures can be scored).
    /// [`SkipReason::TooFewAgents`] when there are fewer.
    pub fn with_others(mut self, count: usize) -> Result<Case, SkipReason> {
        let current = self.current;
        let usable = |a: &CaseAgent| {
            a.valid[current..].iter().all(|&v| v)
                && a.valid[..=current].iter().filter(|&&v| v).count() >= MIN_OBSERVED_STEPS
        };
        let kept: Vec<CaseAgent> = std::mem::take(&mut self.others)
            .into_iter()
            .filter(usable)
            .take(count)
            .collect();
        if kept.len() < count {
            return Err(SkipReason::TooFewAgents);
        }
        self.others = kept;
        Ok(self)
    }

    /// The map of the case's scenario around the pair in the case frame ([`CaseMap::near`],
    /// anchored at the ego's and the object's current positions).
    pub fn map_around(&self, map: &RoadMap, budget: &MapBudget) -> CaseMap {
        let anchors = [self.ego.xy_m[self.current], self.object.xy_m[self.current]];
        CaseMap::near(map, self.origin_m, &anchors, budget)
    }

    /// The case carrying [`Case::map_around`].
    pub fn with_map(mut self, map: &RoadMap, budget: &MapBudget) -> Case {
        self.map = Some(Arc::new(self.map_around(map, budget)));
        self
    }

    /// The logged futures of `others`, steps `current + 1 ..= end`, m; `None` when one is not
    /// valid at every future step.
    pub fn others_futures(&self) -> Option<Vec<Vec<[f32; 2]>>> {
        self.others
            .iter()
            .map(|a| {
                let start = self.current + 1;
                a.valid[start..]
                    .iter()
                    .all(|&v| v)
                    .then(|| a.xy_m[start..].to_vec())
            })
            .collect()
    }
}

/// Builds the case of a scenario's `objects_of_interest` pair. When both are vehicles the ego is
/// picked with `rng` (as in the paper); otherwise the vehicle is the ego. The frame is
/// translated to the centre of the two agents' current positions (the paper's normalisation).
pub fn build_case(s: &Scenario, rng: &mut impl Rng) -> Result<Case, SkipReason> {
    CasePair::of(s)?.into_case(rng)
}

/// Which agent of a [`CasePair`] can be the ego.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EgoChoice {
    /// Both are vehicles: a seeded coin picks (heads: the first).
    Coin,
    /// Only the first is a vehicle.
    First,
    /// Only the second is a vehicle.
    Second,
}

/// A scenario's interactive pair before the ego is picked: everything its [`Case`] needs, for
/// either ego the pair allows, so that a case set can be kept without its scenarios and turned
/// into the cases of any run seed ([`CasePair::into_case`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CasePair {
    /// The scenario id.
    pub id: String,
    /// Mean step period over the log, s.
    pub step_s: f32,
    /// Index of the current step.
    pub current: usize,
    /// Centre of the pair's current positions, world frame, m (the case frame's origin).
    pub origin_m: [f64; 2],
    /// The pair in `objects_of_interest` order, case frame.
    pub agents: [CaseAgent; 2],
    /// Which of them can be the ego.
    pub choice: EgoChoice,
    /// With agent `i` as the ego: who passes first, or why there is no case (`None` where
    /// [`CasePair::choice`] rules agent `i` out).
    pub outcome: [Option<Result<ObjectRelation, SkipReason>>; 2],
    /// The other tracks valid at the current step, in track order, case frame.
    pub others: Vec<CaseAgent>,
    /// Current centre distance of each other track to agent 0 and to agent 1, m (the order in
    /// which a case keeps them: nearest to its ego first).
    pub others_distance_m: [Vec<f64>; 2],
}

impl CasePair {
    /// The pair of `s`, with the outcome of every ego it allows. Skip reasons that hold for
    /// every ego (layout, no pair, no vehicle) are errors here.
    pub fn of(s: &Scenario) -> Result<CasePair, SkipReason> {
        s.expect_layout(WOMD_STEPS, WOMD_CURRENT)
            .map_err(|_| SkipReason::WrongLayout)?;
        let pair = objects_of_interest_tracks(s).ok_or(SkipReason::NoInteractivePair)?;
        let is_vehicle = |i: usize| s.tracks[i].object_type == ObjectType::Vehicle;
        let choice = match (is_vehicle(pair[0]), is_vehicle(pair[1])) {
            (true, true) => EgoChoice::Coin,
            (true, false) => EgoChoice::First,
            (false, true) => EgoChoice::Second,
            (false, false) => return Err(SkipReason::NoVehicle),
        };
        let current = s.current_time_index;
        let allowed = [choice != EgoChoice::Second, choice != EgoChoice::First];
        let mut outcome = [None, None];
        for (i, slot) in outcome.iter_mut().enumerate() {
            if allowed[i] {
                *slot = Some(relation_of(s, pair[i], pair[1 - i]));
            }
        }
        let (pa, pb) = (
            s.tracks[pair[0]].states[current].xy_m(),
            s.tracks[pair[1]].states[current].xy_m(),
        );
        // Any ego gives the same origin: IEEE addition commutes.
        let origin_m = [(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0];
        let (others, others_distance_m) = others_of(s, pair, origin_m);
        Ok(CasePair {
            id: s.id.clone(),
            // The mean step over the log: real timestamps jitter around 0.1 s.
            step_s: ((s.timestamps_s[WOMD_STEPS - 1] - s.timestamps_s[0]) / (WOMD_STEPS - 1) as f64)
                as f32,
            current,
            origin_m,
            agents: pair.map(|i| CaseAgent::of(i, &s.tracks[i], origin_m, current)),
            choice,
            outcome,
            others,
            others_distance_m,
        })
    }

    /// The case with the ego this pair allows, drawn with `rng` when both are vehicles (one
    /// draw, as [`build_case`] always did).
    pub fn into_case(self, rng: &mut impl Rng) -> Result<Case, SkipReason> {
        let ego = match self.choice {
            EgoChoice::Coin => usize::from(!rng.random_bool(0.5)),
            EgoChoice::First => 0,
            EgoChoice::Second => 1,
        };
        let Some(outcome) = self.outcome[ego] else {
            unreachable!("CasePair::of fills the outcome of every ego its choice allows")
        };
        let relation = outcome?;
        let mut order: Vec<usize> = (0..self.others.len()).collect();
        let distance = &self.others_distance_m[ego];
        order.sort_by(|&a, &b| distance[a].total_cmp(&distance[b]).then(a.cmp(&b)));
        let mut others: Vec<Option<CaseAgent>> = self.others.into_iter().map(Some).collect();
        let [a, b] = self.agents;
        let (ego, object) = if ego == 0 { (a, b) } else { (b, a) };
        Ok(Case {
            id: self.id,
            step_s: self.step_s,
            current: self.current,
            ego,
            object,
            others: order.into_iter().filter_map(|i| others[i].take()).collect(),
            relation,
            origin_m: self.origin_m,
            map: None,
        })
    }
}

/// The track indices of `objects_of_interest`, when they name two tracks valid together at some
/// step from the current one on (the pairs [`analyse_pair`] analyses).
fn objects_of_interest_tracks(s: &Scenario) -> Option<[usize; 2]> {
    let [a, b] = s.objects_of_interest[..] else {
        return None;
    };
    let tracks = [s.track_index(a)?, s.track_index(b)?];
    let (sa, sb) = (&s.tracks[tracks[0]].states, &s.tracks[tracks[1]].states);
    (s.current_time_index..s.timestamps_s.len())
        .any(|t| sa[t].valid && sb[t].valid)
        .then_some(tracks)
}

/// The relation with `ego` as the ego, or why the pair gives no case.
fn relation_of(s: &Scenario, ego: usize, object: usize) -> Result<ObjectRelation, SkipReason> {
    let current = s.current_time_index;
    for &i in &[ego, object] {
        let states = &s.tracks[i].states;
        let observed = states[..=current].iter().filter(|st| st.valid).count();
        if !states[current].valid || observed < MIN_OBSERVED_STEPS {
            return Err(SkipReason::TooFewObservedSteps);
        }
        if !states[current..].iter().all(|st| st.valid) {
            return Err(SkipReason::IncompleteFuture);
        }
    }
    Ok(match analyse_pair(s, ego, object).map(|a| a.relation) {
        Some(Relation::FirstPassesFirst) => ObjectRelation::ObjectYields,
        Some(Relation::SecondPassesFirst) => ObjectRelation::ObjectLeads,
        Some(Relation::Following) => ObjectRelation::Following,
        Some(Relation::None) | None => ObjectRelation::None,
    })
}

/// The tracks other than `pair` that are valid at the current step, in track order, case
/// frame, with their current centre distances to each agent of the pair, m.
fn others_of(
    s: &Scenario,
    pair: [usize; 2],
    origin_m: [f64; 2],
) -> (Vec<CaseAgent>, [Vec<f64>; 2]) {
    let current = s.current_time_index;
    let pair_m = pair.map(|i| s.tracks[i].states[current].xy_m());
    let mut others = Vec::new();
    let mut distance_m = [Vec::new(), Vec::new()];
    for (i, t) in s.tracks.iter().enumerate() {
        if pair.contains(&i) || !t.states[current].valid {
            continue;
        }
        let p = t.states[current].xy_m();
        for (d, q) in distance_m.iter_mut().zip(pair_m) {
            d.push(dist(p, q));
        }
        others.push(CaseAgent::of(i, t, origin_m, current));
    }
    (others, distance_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_are_normalised() {
        assert!((normalise_angle(10.2) - (10.2 - 2.0 * std::f32::consts::TAU)).abs() < 1e-5);
        assert!((normalise_angle(-3.5) - (-3.5 + std::f32::consts::TAU)).abs() < 1e-5);
        assert_eq!(normalise_angle(1.0), 1.0);
    }
}
