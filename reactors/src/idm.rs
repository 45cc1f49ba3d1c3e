//! The Intelligent Driver Model reactor: the object drives along its own logged path, its
//! speed set by IDM with the ego as its leader when the ego is on that path ahead, and yielding
//! at a crossing the ego reaches first (DESIGN.md, step 3, `idm`; the paper's "additional
//! simulation model based on IDM, as in BARK").
//!
//! # The model
//!
//! The object's path is the polyline of its logged positions from the current step to the end
//! ([`Polyline`]), going on straight along its last heading past the end; its arc length 0 is
//! the object's current position. Along it, progress `s` and speed `v` follow IDM (Treiber,
//! Hennecke & Helbing 2000):
//!
//! ```text
//! free road:   a_free = a (1 - (v / v0)^delta)
//! with leader: a_idm  = a (1 - (v / v0)^delta - (s* / s)^2),
//!              s*     = s0 + max(0, v T + v dv / (2 sqrt(a b)))
//! ```
//!
//! with `s` the gap to the leader (m; floored at [`MIN_GAP_M`]) and `dv = v - v_leader` the
//! approach rate (m/s). The `max(0, ...)` is Treiber & Kesting's ("Traffic Flow Dynamics",
//! 2013, eq. 11.3; Waymax does the same): without it a leader pulling away fast would make
//! `s*` negative and `(s*/s)^2` brake. With several leaders (the ego, a virtual one at a
//! crossing) the object takes the smallest acceleration. The acceleration is clipped to
//! [`IdmParams::accel_clip_mps2`] (BARK: [-5, 8] m/s^2) and integrated at the case's step
//! period `dt` with the ballistic update (Treiber & Kanagaraj 2015):
//!
//! ```text
//! v' = v + a dt,  s' = s + (v + v') dt / 2;   if v' < 0: v' = 0, s' = s + v^2 / (2 |a|)
//! ```
//!
//! starting from the object's current speed (the last observed displacement over `dt`) and
//! position. The desired speed `v0` is the object's own top logged speed (over every pair of
//! consecutive valid steps of the log, observed and future), kept within
//! [`IdmParams::min_desired_speed_mps`] (1 m/s) and [`IdmParams::max_desired_speed_mps`].
//!
//! # The ego as leader
//!
//! At each step the ego's box (its length and width, centred on the plan point, heading along
//! the plan: the direction to the next plan point, kept while the ego stands) is the leader
//! when it overlaps the object's corridor ahead: oriented boxes of the object's width along its
//! path, one per path segment, from the object's centre to its front bumper plus a lookahead
//!
//! ```text
//! L = max(v * 3 s, s0 + v T + l_ego, v^2 / (2 |a_min|) + s0 + l_ego, 10 m)
//! ```
//!
//! (`a_min` the lower clip; `l_ego` the ego's length): at least the desired gap plus a car
//! length and always past the distance the object needs to stop at its hardest braking, so a
//! stopped leader is never missed. Overlap is tested with parry2d
//! ([`parry2d::query::intersection_test`] on two [`Cuboid`]s), after a bounding-circle check.
//! The ego counts only when its centre projects ahead of the object's centre. The gap is the
//! arc length from the object's front bumper to the ego's box rear: the projection of the ego's
//! centre on the overlapped segment minus the ego's half extent along that segment
//! (`|l/2 cos| + |w/2 sin|` of the heading difference: half its length when aligned, half its
//! width across) minus the object's half length; `v_leader` is the ego's velocity (its last
//! displacement over `dt`) along that segment.
//!
//! # Yielding at a crossing
//!
//! If the ego's planned path (its current position, then the plan) crosses the object's path at
//! an angle between 30 and 150 degrees ([`scenarios::interaction::MERGE_ANGLE_RAD`]; smaller
//! angles are the same lane, where the leader rule applies), the first such crossing along the
//! object's path is the conflict point. The ego's arrival time there comes from its plan, the
//! object's from its free-road IDM profile (both centres, interpolated between steps). When the
//! ego arrives first, the ego's footprint at the conflict point acts as a stopped virtual
//! leader: its rear sits at the conflict point minus the ego's half extent along the object's
//! path, so the object comes to rest with its centre `l_obj / 2 + s0` before it. The virtual
//! leader stays until the ego's box has passed: the ego's progress along its path beyond the
//! conflict point by `l_ego / 2 + w_obj / (2 sin) + w_ego / (2 |tan|)` (angle between the
//! paths; at a right angle: its rear beyond the conflict point plus half the object's width).
//! The decision is taken once per intent of the ego: at the current step for
//! [`Reactor::react`], at every replan in a closed loop ([`IdmDriver::set_intent`], from the
//! object's state then and the ego's new plan; only the lane ahead of the object counts; a
//! yield not yet released stays when the new path finds none, since the ego's centre can be
//! past the crossing while its body is still on it). Otherwise, or when the object could not
//! stop before the ego's footprint even at its hardest braking (`v^2 / (2 |a_min|)`), it goes;
//! the ego is still its leader wherever it ends up on the object's path ahead.
//!
//! An object whose logged future never leaves [`STATIONARY_RADIUS_M`] of its current position
//! has no path to drive along: it keeps its log (parked or waiting for the whole horizon).
//!
//! # One step at a time
//!
//! [`IdmDriver`] holds the state (progress, speed, the pending yield) and advances it one step
//! given the ego as it is now ([`crate::EgoAtStep`]); `react` builds one ([`Idm::driver_of`])
//! and steps it along the plan ([`crate::drive`]), so the open-loop answer and a closed-loop
//! rollout that executes the same plan agree exactly.
//!
//! # Parameters
//!
//! Presets, vehicles: [`IdmParams::bark`] (the default), [`IdmParams::waymax`],
//! [`IdmParams::nuplan`], each with its source. Pedestrians and cyclists get their own
//! parameters ([`IdmParams::pedestrian`], [`IdmParams::cyclist`]) whatever the preset; see
//! [`IdmConfig`]. Every preset keeps the desired-speed rule above: the sources' own fixed
//! desired speeds (BARK 15, Waymax 30, nuPlan 10 m/s) are not used.

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use parry2d::math::{Pose, Vector};
use parry2d::query::intersection_test;
use parry2d::shape::Cuboid;
use scenarios::ObjectType;
use scenarios::case::{Case, CaseAgent, PlanKind};
use scenarios::interaction::MERGE_ANGLE_RAD;
use scenarios::path::{HeadedPath, Polyline, heading_between_vertices};
use serde::{Deserialize, Serialize};

use crate::driver::{EgoAtStep, EgoStart, LogDriver, ObjectDriver, STILL_M, drive};
use crate::{Reactor, ReactorError, check_inputs, logged_future};

/// Smallest gap the IDM interaction term divides by, m (Waymax's `_MINIMUM_LEAD_DISTANCE`):
/// a gap at or below it brakes as hard as the clip allows.
pub const MIN_GAP_M: f32 = 0.1;
/// The lookahead covers at least this many seconds of travel at the current speed, s.
pub const LOOKAHEAD_TIME_S: f32 = 3.0;
/// The lookahead is at least this long, m.
pub const MIN_LOOKAHEAD_M: f32 = 10.0;
/// An object whose logged future stays within this distance of its current position does not
/// drive (it keeps its log), m.
pub const STATIONARY_RADIUS_M: f32 = 1.0;

/// Segments per bounding box in the search for a crossing.
const CHUNK: usize = 8;

/// IDM parameters of one kind of road user.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdmParams {
    /// `s0`: the gap kept to a stopped leader, m.
    pub min_gap_m: f32,
    /// `T`: desired time headway, s.
    pub time_headway_s: f32,
    /// `a`: maximum acceleration, m/s^2.
    pub max_accel_mps2: f32,
    /// `b`: comfortable deceleration (positive), m/s^2.
    pub comfort_decel_mps2: f32,
    /// `delta`: acceleration exponent.
    pub accel_exponent: f32,
    /// Clip of the model's acceleration, `[lowest (< 0), highest (> 0)]`, m/s^2; infinite
    /// bounds clip nothing.
    pub accel_clip_mps2: [f32; 2],
    /// Floor of the desired speed `v0`, m/s.
    pub min_desired_speed_mps: f32,
    /// Cap of the desired speed `v0`, m/s (infinite: none).
    pub max_desired_speed_mps: f32,
}

impl IdmParams {
    /// BARK's defaults (bark-simulator/bark, `bark/models/behavior/idm/base_idm.cpp`,
    /// `BaseIDM::BaseIDM`, as DESIGN.md lists them): `MinimumSpacing` s0 = 2.0 m,
    /// `DesiredTimeHeadway` T = 1.5 s, `MaxAcceleration` a = 1.7 m/s^2,
    /// `ComfortableBrakingAcceleration` b = 1.67 m/s^2, `Exponent` delta = 4,
    /// `AccelerationLowerBound` / `UpperBound` = -5 / 8 m/s^2. (BARK's `DesiredVelocity` of
    /// 15 m/s is replaced by the object's own top speed.)
    pub fn bark() -> Self {
        Self {
            min_gap_m: 2.0,
            time_headway_s: 1.5,
            max_accel_mps2: 1.7,
            comfort_decel_mps2: 1.67,
            accel_exponent: 4.0,
            accel_clip_mps2: [-5.0, 8.0],
            min_desired_speed_mps: 1.0,
            max_desired_speed_mps: f32::INFINITY,
        }
    }

    /// Waymax's defaults (waymo-research/waymax, `waymax/agents/waypoint_following_agent.py`,
    /// `IDMRoutePolicy.__init__`, commit 20e3b11e): `min_spacing` s0 = 2.0 m,
    /// `safe_time_headway` T = 2.0 s, `max_accel` a = 2.0 m/s^2, `max_decel` b = 4.0 m/s^2,
    /// `delta` = 4.0. Waymax does not clip the acceleration (it only keeps the speed >= 0), so
    /// neither does this preset. (Its `desired_vel` of 30 m/s is replaced by the object's own
    /// top speed; its lookahead settings are not used, the corridor above is.)
    pub fn waymax() -> Self {
        Self {
            min_gap_m: 2.0,
            time_headway_s: 2.0,
            max_accel_mps2: 2.0,
            comfort_decel_mps2: 4.0,
            accel_exponent: 4.0,
            accel_clip_mps2: [f32::NEG_INFINITY, f32::INFINITY],
            min_desired_speed_mps: 1.0,
            max_desired_speed_mps: f32::INFINITY,
        }
    }

    /// nuPlan's defaults (motional/nuplan-devkit,
    /// `nuplan/planning/script/config/simulation/observation/idm_agents_observation.yaml`):
    /// `min_gap_to_lead_agent` s0 = 1.0 m, `headway_time` T = 1.5 s, `accel_max` a = 1.0 m/s^2,
    /// `decel_max` b = 2.0 m/s^2; delta = 4 is fixed in
    /// `nuplan/planning/simulation/observation/idm/idm_policy.py` (`acceleration_exponent`),
    /// whose forward-Euler solver clips the acceleration to [-decel_max, accel_max] =
    /// [-2, 1] m/s^2, as this preset does. (Its `target_velocity` of 10 m/s is replaced by the
    /// object's own top speed.)
    pub fn nuplan() -> Self {
        Self {
            min_gap_m: 1.0,
            time_headway_s: 1.5,
            max_accel_mps2: 1.0,
            comfort_decel_mps2: 2.0,
            accel_exponent: 4.0,
            accel_clip_mps2: [-2.0, 1.0],
            min_desired_speed_mps: 1.0,
            max_desired_speed_mps: f32::INFINITY,
        }
    }

    /// Pedestrians, our choice (none of BARK, Waymax or nuPlan drives pedestrians with IDM):
    /// desired speed capped at 3 m/s (brisk walking is about 2 m/s, so a jogger keeps going
    /// but noisy logged positions do not make a sprinter), a = 1.0 m/s^2 (gentler than a car:
    /// walking pace of 1.4 m/s in about 1.5 s), b = 1.5 m/s^2, s0 = 1.0 m (personal space in
    /// front of a car), T = 1.0 s, delta = 4, BARK's clip [-5, 8] m/s^2 (a walker can stop
    /// within a step or two).
    pub fn pedestrian() -> Self {
        Self {
            min_gap_m: 1.0,
            time_headway_s: 1.0,
            max_accel_mps2: 1.0,
            comfort_decel_mps2: 1.5,
            accel_exponent: 4.0,
            accel_clip_mps2: [-5.0, 8.0],
            min_desired_speed_mps: 1.0,
            max_desired_speed_mps: 3.0,
        }
    }

    /// Cyclists, our choice (none of the three sources drives cyclists with IDM): desired
    /// speed capped at 10 m/s (36 km/h, a fast urban cyclist), a = 1.2 m/s^2 (gentler than a
    /// car), b = 1.5 m/s^2, s0 = 1.5 m, T = 1.0 s, delta = 4, BARK's clip [-5, 8] m/s^2.
    pub fn cyclist() -> Self {
        Self {
            min_gap_m: 1.5,
            time_headway_s: 1.0,
            max_accel_mps2: 1.2,
            comfort_decel_mps2: 1.5,
            accel_exponent: 4.0,
            accel_clip_mps2: [-5.0, 8.0],
            min_desired_speed_mps: 1.0,
            max_desired_speed_mps: 10.0,
        }
    }

    /// Checks the parameters' domains; `object` names the set in the error.
    pub fn validate(&self, object: &'static str) -> Result<(), ReactorError> {
        let fail = |problem: String| Err(ReactorError::IdmParams { object, problem });
        let nonneg = [
            ("min_gap_m", self.min_gap_m),
            ("time_headway_s", self.time_headway_s),
        ];
        for (name, x) in nonneg {
            if !(x.is_finite() && x >= 0.0) {
                return fail(format!("{name} = {x} must be finite and >= 0"));
            }
        }
        let positive = [
            ("max_accel_mps2", self.max_accel_mps2),
            ("comfort_decel_mps2", self.comfort_decel_mps2),
            ("accel_exponent", self.accel_exponent),
            ("min_desired_speed_mps", self.min_desired_speed_mps),
        ];
        for (name, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return fail(format!("{name} = {x} must be finite and > 0"));
            }
        }
        let [lo, hi] = self.accel_clip_mps2;
        if !(lo < 0.0 && hi > 0.0) {
            return fail(format!(
                "accel_clip_mps2 = [{lo}, {hi}] must hold a negative and a positive bound"
            ));
        }
        if self.max_desired_speed_mps.is_nan()
            || self.max_desired_speed_mps < self.min_desired_speed_mps
        {
            return fail(format!(
                "max_desired_speed_mps = {} must be >= min_desired_speed_mps = {}",
                self.max_desired_speed_mps, self.min_desired_speed_mps
            ));
        }
        Ok(())
    }

    /// The IDM acceleration at speed `v_mps` with desired speed `v0_mps`, with a leader at gap
    /// `gap_m` approached at `dv_mps` when `leader` is `Some((gap_m, dv_mps))`, clipped; m/s^2.
    pub fn accel_mps2(&self, v_mps: f32, v0_mps: f32, leader: Option<(f32, f32)>) -> f32 {
        let mut term = 1.0 - (v_mps / v0_mps).powf(self.accel_exponent);
        if let Some((gap_m, dv_mps)) = leader {
            let braking = 2.0 * (self.max_accel_mps2 * self.comfort_decel_mps2).sqrt();
            let s_star =
                self.min_gap_m + (v_mps * self.time_headway_s + v_mps * dv_mps / braking).max(0.0);
            let ratio = s_star / gap_m.max(MIN_GAP_M);
            term -= ratio * ratio;
        }
        let [lo, hi] = self.accel_clip_mps2;
        (self.max_accel_mps2 * term).max(lo).min(hi)
    }

    /// Distance to stop from `v_mps` at the lower acceleration clip, m (0 without a clip).
    fn braking_distance_m(&self, v_mps: f32) -> f32 {
        let lo = self.accel_clip_mps2[0];
        if lo.is_finite() {
            v_mps * v_mps / (-2.0 * lo)
        } else {
            0.0
        }
    }

    /// The corridor's length ahead of the object's front bumper at speed `v_mps` with an ego
    /// `ego_length_m` long, m (see the module docs).
    fn lookahead_m(&self, v_mps: f32, ego_length_m: f32) -> f32 {
        let desired = self.min_gap_m + v_mps * self.time_headway_s + ego_length_m;
        let stopping = self.braking_distance_m(v_mps) + self.min_gap_m + ego_length_m;
        (v_mps * LOOKAHEAD_TIME_S)
            .max(desired)
            .max(stopping)
            .max(MIN_LOOKAHEAD_M)
    }
}

/// Integrates one step of the ballistic update from `(s_m, v_mps)` with `a_mps2` over `dt_s`.
fn integrate(s_m: &mut f32, v_mps: &mut f32, a_mps2: f32, dt_s: f32) {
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

/// IDM parameters per kind of object: pedestrians and cyclists get their own, every other type
/// (vehicles, unset, other) the vehicle set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdmConfig {
    /// Vehicles (and any type that is not a pedestrian or a cyclist).
    pub vehicle: IdmParams,
    /// Pedestrians.
    pub pedestrian: IdmParams,
    /// Cyclists.
    pub cyclist: IdmParams,
}

impl IdmConfig {
    /// `vehicle` for vehicles, [`IdmParams::pedestrian`] and [`IdmParams::cyclist`] for the
    /// others.
    pub fn with_vehicle(vehicle: IdmParams) -> Self {
        Self {
            vehicle,
            pedestrian: IdmParams::pedestrian(),
            cyclist: IdmParams::cyclist(),
        }
    }

    /// BARK's vehicles ([`IdmParams::bark`]): the default.
    pub fn bark() -> Self {
        Self::with_vehicle(IdmParams::bark())
    }

    /// The parameters for an object of type `object_type`, with the set's name.
    pub fn for_type(&self, object_type: ObjectType) -> (&'static str, &IdmParams) {
        match object_type {
            ObjectType::Pedestrian => ("pedestrian", &self.pedestrian),
            ObjectType::Cyclist => ("cyclist", &self.cyclist),
            _ => ("vehicle", &self.vehicle),
        }
    }

    /// Checks every set.
    pub fn validate(&self) -> Result<(), ReactorError> {
        self.vehicle.validate("vehicle")?;
        self.pedestrian.validate("pedestrian")?;
        self.cyclist.validate("cyclist")
    }
}

impl Default for IdmConfig {
    /// [`IdmConfig::bark`].
    fn default() -> Self {
        Self::bark()
    }
}

/// The vehicle presets, by name (serde and [`FromStr`]: `bark`, `waymax`, `nuplan`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IdmPreset {
    /// [`IdmParams::bark`].
    Bark,
    /// [`IdmParams::waymax`].
    Waymax,
    /// [`IdmParams::nuplan`].
    Nuplan,
}

impl IdmPreset {
    /// All of them, in declaration order.
    pub const ALL: [IdmPreset; 3] = [IdmPreset::Bark, IdmPreset::Waymax, IdmPreset::Nuplan];

    /// The name serde and [`FromStr`] use.
    pub fn name(self) -> &'static str {
        match self {
            IdmPreset::Bark => "bark",
            IdmPreset::Waymax => "waymax",
            IdmPreset::Nuplan => "nuplan",
        }
    }

    /// The vehicle parameters.
    pub fn params(self) -> IdmParams {
        match self {
            IdmPreset::Bark => IdmParams::bark(),
            IdmPreset::Waymax => IdmParams::waymax(),
            IdmPreset::Nuplan => IdmParams::nuplan(),
        }
    }

    /// The configuration: these vehicles, our pedestrians and cyclists.
    pub fn config(self) -> IdmConfig {
        IdmConfig::with_vehicle(self.params())
    }
}

impl fmt::Display for IdmPreset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for IdmPreset {
    type Err = ReactorError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        IdmPreset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| ReactorError::UnknownName {
                what: "IDM preset",
                name: s.to_owned(),
                expected: "bark, waymax, nuplan",
            })
    }
}

/// The IDM reactor (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Idm {
    config: IdmConfig,
}

impl Idm {
    /// An IDM reactor with `config`, checked.
    pub fn new(config: IdmConfig) -> Result<Self, ReactorError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// With BARK's parameters ([`IdmConfig::bark`]).
    pub fn bark() -> Self {
        Self {
            config: IdmConfig::bark(),
        }
    }

    /// With a preset's parameters.
    pub fn preset(preset: IdmPreset) -> Self {
        Self {
            config: preset.config(),
        }
    }

    /// The parameters.
    pub fn config(&self) -> &IdmConfig {
        &self.config
    }
}

impl Default for Idm {
    /// [`Idm::bark`].
    fn default() -> Self {
        Self::bark()
    }
}

fn sub(a: [f32; 2], b: [f32; 2]) -> [f32; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn dot(a: [f32; 2], b: [f32; 2]) -> f32 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: [f32; 2], b: [f32; 2]) -> f32 {
    a[0] * b[1] - a[1] * b[0]
}

fn norm(a: [f32; 2]) -> f32 {
    a[0].hypot(a[1])
}

/// The object's path with per-segment geometry.
#[derive(Debug)]
struct Lane {
    line: Polyline,
    /// Arc length of each point, m.
    arc_m: Vec<f32>,
    /// Unit direction of each segment.
    dir: Vec<[f32; 2]>,
    /// Heading of each segment, rad.
    heading_rad: Vec<f32>,
}

impl Lane {
    /// `None` for a path of fewer than two points.
    fn new(line: Polyline) -> Option<Self> {
        let points = line.points_m();
        if points.len() < 2 {
            return None;
        }
        let mut arc_m = Vec::with_capacity(points.len());
        let mut dir = Vec::with_capacity(points.len() - 1);
        let mut heading_rad = Vec::with_capacity(points.len() - 1);
        arc_m.push(0.0);
        for w in points.windows(2) {
            let d = sub(w[1], w[0]);
            let len = norm(d);
            arc_m.push(arc_m.last().copied().unwrap_or(0.0) + len);
            dir.push([d[0] / len, d[1] / len]);
            heading_rad.push(d[1].atan2(d[0]));
        }
        Some(Self {
            line,
            arc_m,
            dir,
            heading_rad,
        })
    }

    fn segments(&self) -> usize {
        self.dir.len()
    }

    /// Segment holding arc length `s_m`, clamped to the first and last.
    fn segment_at(&self, s_m: f32) -> usize {
        self.arc_m
            .partition_point(|&a| a <= s_m)
            .saturating_sub(1)
            .min(self.segments() - 1)
    }

    /// Arc length where segment `i` ends: the last one goes on forever.
    fn segment_end_m(&self, i: usize) -> f32 {
        if i + 1 >= self.segments() {
            f32::INFINITY
        } else {
            self.arc_m[i + 1]
        }
    }
}

/// The ego at one step.
struct EgoBox {
    centre_m: [f32; 2],
    heading_rad: f32,
    /// Unit heading.
    dir: [f32; 2],
    half_m: [f32; 2],
    /// Radius of its bounding circle, m.
    radius_m: f32,
    /// Velocity, m/s.
    vel_mps: [f32; 2],
}

/// Sizes of the object that the step needs.
#[derive(Debug, Clone, Copy)]
struct ObjectBox {
    half_length_m: f32,
    half_width_m: f32,
}

/// The ego's box as a leader of the object at progress `s_m`: the gap from the object's front
/// bumper to the ego's rear along the path and the ego's speed along it, m and m/s.
fn leader(
    lane: &Lane,
    s_m: f32,
    lookahead_m: f32,
    object: &ObjectBox,
    ego: &EgoBox,
) -> Option<(f32, f32)> {
    let (from_m, to_m) = (s_m, s_m + object.half_length_m + lookahead_m);
    let ego_shape = Cuboid::new(Vector::new(ego.half_m[0], ego.half_m[1]));
    let ego_pose = Pose::new(
        Vector::new(ego.centre_m[0], ego.centre_m[1]),
        ego.heading_rad,
    );
    let points = lane.line.points_m();
    let mut i = lane.segment_at(from_m);
    while i < lane.segments() && lane.arc_m[i] < to_m {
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
            sub(centre_m, ego.centre_m),
            half_m + object.half_width_m + ego.radius_m,
        );
        if dot(apart, apart) > reach_m * reach_m {
            continue;
        }
        let piece = Cuboid::new(Vector::new(half_m, object.half_width_m));
        let piece_pose = Pose::new(Vector::new(centre_m[0], centre_m[1]), lane.heading_rad[seg]);
        let hit = intersection_test(&piece_pose, &piece, &ego_pose, &ego_shape)
            .map(|r| r.intersecting)
            .unwrap_or(false);
        if !hit {
            continue;
        }
        let ego_s_m = lane.arc_m[seg] + dot(sub(ego.centre_m, p), d);
        if ego_s_m <= s_m {
            continue;
        }
        let extent_m =
            (ego.half_m[0] * dot(ego.dir, d)).abs() + (ego.half_m[1] * cross(d, ego.dir)).abs();
        let gap_m = ego_s_m - extent_m - (s_m + object.half_length_m);
        return Some((gap_m, dot(ego.vel_mps, d)));
    }
    None
}

/// Axis-aligned bounds `[min x, min y, max x, max y]` of each run of [`CHUNK`] segments.
fn chunk_bounds(points: &[[f32; 2]]) -> Vec<[f32; 4]> {
    let segments = points.len().saturating_sub(1);
    (0..segments.div_ceil(CHUNK))
        .map(|c| {
            let run = &points[c * CHUNK..=((c + 1) * CHUNK).min(segments)];
            run.iter().fold(
                [
                    f32::INFINITY,
                    f32::INFINITY,
                    f32::NEG_INFINITY,
                    f32::NEG_INFINITY,
                ],
                |b, p| {
                    [
                        b[0].min(p[0]),
                        b[1].min(p[1]),
                        b[2].max(p[0]),
                        b[3].max(p[1]),
                    ]
                },
            )
        })
        .collect()
}

fn overlaps(a: &[f32; 4], b: &[f32; 4]) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// Fractions along segments pq and uw where they cross, if they do.
fn intersect(p: [f32; 2], q: [f32; 2], u: [f32; 2], w: [f32; 2]) -> Option<(f32, f32)> {
    let (r, s) = (sub(q, p), sub(w, u));
    let denom = cross(r, s);
    if denom.abs() <= 1e-6 * norm(r) * norm(s) {
        return None;
    }
    let pu = sub(u, p);
    let t = cross(pu, s) / denom;
    let k = cross(pu, r) / denom;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&k)).then_some((t, k))
}

/// Where the ego's path first crosses the object's along the object's path.
struct Crossing {
    /// Arc length on the object's path, m.
    object_arc_m: f32,
    /// Progress on the ego's path, m.
    ego_arc_m: f32,
    /// |sin| and |cos| of the angle between the paths.
    sin: f32,
    cos: f32,
}

/// The first crossing, along `object_points` (arc lengths `object_arc_m`), of the ego's path
/// `ego_points` (progress `ego_arc_m`), at an angle between 30 and 150 degrees.
fn first_crossing(
    object_points: &[[f32; 2]],
    object_arc_m: &[f32],
    ego_points: &[[f32; 2]],
    ego_arc_m: &[f32],
) -> Option<Crossing> {
    let min_sin = (MERGE_ANGLE_RAD as f32).sin();
    let object_bounds = chunk_bounds(object_points);
    let ego_bounds = chunk_bounds(ego_points);
    let segments = |n: usize, c: usize| c * CHUNK..((c + 1) * CHUNK).min(n.saturating_sub(1));
    for (co, bo) in object_bounds.iter().enumerate() {
        let mut best: Option<Crossing> = None;
        for (ce, be) in ego_bounds.iter().enumerate() {
            if !overlaps(bo, be) {
                continue;
            }
            for i in segments(object_points.len(), co) {
                let (p, q) = (object_points[i], object_points[i + 1]);
                let len_o = object_arc_m[i + 1] - object_arc_m[i];
                for j in segments(ego_points.len(), ce) {
                    let (u, w) = (ego_points[j], ego_points[j + 1]);
                    let len_e = ego_arc_m[j + 1] - ego_arc_m[j];
                    if len_o <= 0.0 || len_e <= STILL_M {
                        continue;
                    }
                    let Some((t, k)) = intersect(p, q, u, w) else {
                        continue;
                    };
                    let (dp, du) = (sub(q, p), sub(w, u));
                    let sin = (cross(dp, du) / (len_o * len_e)).abs();
                    if sin < min_sin {
                        continue;
                    }
                    let object_at_m = object_arc_m[i] + t * len_o;
                    if best.as_ref().is_none_or(|b| object_at_m < b.object_arc_m) {
                        best = Some(Crossing {
                            object_arc_m: object_at_m,
                            ego_arc_m: ego_arc_m[j] + k * len_e,
                            sin,
                            cos: (dot(dp, du) / (len_o * len_e)).abs(),
                        });
                    }
                }
            }
        }
        if best.is_some() {
            return best;
        }
    }
    None
}

/// Time at which `progress_m` (one value per step from 0) first reaches `at_m`, interpolated
/// between steps, s; infinite if it never does.
fn arrival_s(progress_m: &[f32], at_m: f32, dt_s: f32) -> f32 {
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
/// intent. [`Idm::driver`] builds it; [`Reactor::react`] is [`crate::drive`] over it.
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
    ego_length_m: f32,
    /// Progress along the lane, m.
    s_m: f32,
    /// Speed, m/s.
    v_mps: f32,
    yielding: Option<Yield>,
    /// The ego's distance travelled since the intent was set, m.
    ego_travelled_m: f32,
    /// The ego's centre at the last step, m (`None` right after an intent).
    last_ego_m: Option<[f32; 2]>,
}

impl IdmDriver {
    /// The object's position now, m.
    pub fn position_m(&self) -> [f32; 2] {
        self.lane.line.point_at(self.s_m)
    }

    /// The object's heading now: its logged heading interpolated along its lane
    /// ([`HeadedPath`]: the direction of a noisy logged path is not a heading), rad.
    pub fn heading_rad(&self) -> f32 {
        heading_between_vertices(&self.lane.line, &self.vertex_heading_rad, self.s_m)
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
        if let Some(prev) = self.last_ego_m {
            self.ego_travelled_m += norm(sub(ego.centre_m, prev));
        }
        self.last_ego_m = Some(ego.centre_m);
        let (sin, cos) = ego.heading_rad.sin_cos();
        let ego_box = EgoBox {
            centre_m: ego.centre_m,
            heading_rad: ego.heading_rad,
            dir: [cos, sin],
            half_m: self.ego_half_m,
            radius_m: norm(self.ego_half_m),
            vel_mps: ego.vel_mps,
        };
        let (p, v) = (&self.params, self.v_mps);
        let mut a_mps2 = p.accel_mps2(v, self.v0_mps, None);
        let lookahead_m = p.lookahead_m(v, self.ego_length_m);
        if let Some((gap_m, lead_mps)) =
            leader(&self.lane, self.s_m, lookahead_m, &self.object, &ego_box)
        {
            a_mps2 = a_mps2.min(p.accel_mps2(v, self.v0_mps, Some((gap_m, v - lead_mps))));
        }
        if let Some(y) = &self.yielding {
            if self.ego_travelled_m >= y.release_progress_m {
                self.yielding = None;
            } else {
                let gap_m = y.rear_m - (self.s_m + self.object.half_length_m);
                a_mps2 = a_mps2.min(p.accel_mps2(v, self.v0_mps, Some((gap_m, v))));
            }
        }
        integrate(&mut self.s_m, &mut self.v_mps, a_mps2, self.dt_s);
        self.position_m()
    }

    /// When the object, on the free road from speed `v_mps`, reaches `at_m` further along its
    /// lane, s (interpolated between steps; infinite if not within `steps`).
    fn free_arrival_s(&self, v_mps: f32, at_m: f32, steps: usize) -> f32 {
        let (mut s, mut v) = (0.0f32, v_mps);
        for k in 0..steps {
            let (s_before, a) = (s, self.params.accel_mps2(v, self.v0_mps, None));
            integrate(&mut s, &mut v, a, self.dt_s);
            if s >= at_m {
                let f = if s > s_before {
                    (at_m - s_before) / (s - s_before)
                } else {
                    1.0
                };
                return (k as f32 + f) * self.dt_s;
            }
        }
        f32::INFINITY
    }

    /// The object's lane ahead of it, out to the farthest it could get in `steps`: points and
    /// arc lengths from its position now (arc 0).
    fn lane_ahead(&self, steps: usize) -> (Vec<[f32; 2]>, Vec<f32>) {
        let lane = &self.lane;
        let reach_m = self.v_mps.max(self.v0_mps) * self.dt_s * steps as f32
            + 2.0 * self.object.half_length_m;
        let points = lane.line.points_m();
        let mut object_points = vec![self.position_m()];
        let mut object_arc_m = vec![0.0];
        for (p, &a) in points.iter().zip(&lane.arc_m) {
            if a > self.s_m {
                object_points.push(*p);
                object_arc_m.push(a - self.s_m);
            }
        }
        let end_m = object_arc_m.last().copied().unwrap_or(0.0);
        if reach_m > end_m {
            let last = lane.segments() - 1;
            let d = lane.dir[last];
            let p = object_points.last().copied().unwrap_or(points[last + 1]);
            let more_m = reach_m - end_m;
            object_points.push([p[0] + d[0] * more_m, p[1] + d[1] * more_m]);
            object_arc_m.push(reach_m);
        }
        (object_points, object_arc_m)
    }

    /// The yield the object owes the ego at the first crossing of their paths ahead of it, if
    /// any (arc lengths of the returned yield are the lane's).
    fn find_yield(
        &self,
        ego_points: &[[f32; 2]],
        ego_progress_m: &[f32],
        steps: usize,
    ) -> Option<Yield> {
        let (object_points, object_arc_m) = self.lane_ahead(steps);
        let c = first_crossing(&object_points, &object_arc_m, ego_points, ego_progress_m)?;
        let ego_first_s = arrival_s(ego_progress_m, c.ego_arc_m, self.dt_s);
        let object_first_s = self.free_arrival_s(self.v_mps, c.object_arc_m, steps);
        if ego_first_s.partial_cmp(&object_first_s) != Some(std::cmp::Ordering::Less) {
            return None;
        }
        let extent_m = self.ego_half_m[0] * c.cos + self.ego_half_m[1] * c.sin;
        let rear_m = c.object_arc_m - extent_m;
        if self.object.half_length_m + self.params.braking_distance_m(self.v_mps) > rear_m {
            return None;
        }
        let release_progress_m = c.ego_arc_m
            + self.ego_half_m[0]
            + (self.object.half_width_m + self.ego_half_m[1] * c.cos) / c.sin;
        Some(Yield {
            rear_m: rear_m + self.s_m,
            release_progress_m,
        })
    }
}

/// The object's top speed over consecutive valid steps of its log, m/s.
fn top_logged_speed_mps(agent: &CaseAgent, dt_s: f32) -> f32 {
    let n = agent.xy_m.len().min(agent.valid.len());
    (1..n)
        .filter(|&i| agent.valid[i - 1] && agent.valid[i])
        .map(|i| norm(sub(agent.xy_m[i], agent.xy_m[i - 1])) / dt_s)
        .filter(|v| v.is_finite())
        .fold(0.0, f32::max)
}

fn check_box(case: &Case, agent: &CaseAgent, name: &'static str) -> Result<(), ReactorError> {
    let ok = |x: f32| x.is_finite() && x >= 0.0;
    if ok(agent.length_m) && ok(agent.width_m) {
        Ok(())
    } else {
        Err(ReactorError::BoxSize {
            case_id: case.id.clone(),
            agent: name,
            length_m: agent.length_m,
            width_m: agent.width_m,
        })
    }
}

impl Idm {
    /// The object of `case` as a closed-loop driver, from its current state: position and
    /// speed now (the last observed displacement), desired speed from its log. An object whose
    /// logged future stays within [`STATIONARY_RADIUS_M`] replays its log. Errors when a box
    /// size is not valid.
    pub fn driver_of(&self, case: &Case) -> Result<ObjectDriver, ReactorError> {
        check_box(case, &case.ego, "ego")?;
        check_box(case, &case.object, "object")?;
        let (ego, object, current, dt_s) = (&case.ego, &case.object, case.current, case.step_s);
        let from = object.from_current_m(current);
        let here = from[0];
        let log = || Ok(ObjectDriver::Log(LogDriver::new(case)));
        if from
            .iter()
            .all(|&p| norm(sub(p, here)) < STATIONARY_RADIUS_M)
        {
            return log();
        }
        let Some((line, vertex_heading_rad)) =
            HeadedPath::new(from, &object.heading_rad[current..]).map(HeadedPath::into_parts)
        else {
            return log();
        };
        let Some(lane) = Lane::new(line) else {
            return log();
        };
        let (_, params) = self.config.for_type(object.object_type);
        let v0_mps = top_logged_speed_mps(object, dt_s)
            .max(params.min_desired_speed_mps)
            .min(params.max_desired_speed_mps);
        let v_mps = Some(object.current_speed_mps(current, dt_s))
            .filter(|v| v.is_finite())
            .unwrap_or(0.0);
        Ok(ObjectDriver::Idm(Box::new(IdmDriver {
            params: *params,
            lane: Arc::new(lane),
            vertex_heading_rad: vertex_heading_rad.into(),
            v0_mps,
            dt_s,
            object: ObjectBox {
                half_length_m: 0.5 * object.length_m,
                half_width_m: 0.5 * object.width_m,
            },
            ego_half_m: [0.5 * ego.length_m, 0.5 * ego.width_m],
            ego_length_m: ego.length_m,
            s_m: 0.0,
            v_mps,
            yielding: None,
            ego_travelled_m: 0.0,
            last_ego_m: None,
        })))
    }
}

impl Reactor for Idm {
    /// [`crate::drive`] of [`Idm::driver`] along the plan: the closed loop's step, over the
    /// whole planned future.
    fn react(
        &self,
        case: &Case,
        _plan: PlanKind,
        plan_xy_m: &[[f32; 2]],
        _case_seed: u64,
    ) -> Result<Vec<[f32; 2]>, ReactorError> {
        check_inputs(case, plan_xy_m)?;
        let mut driver = self.driver_of(case)?;
        if plan_xy_m.is_empty() {
            return Ok(logged_future(case));
        }
        let start = EgoStart::of_case(case, plan_xy_m);
        Ok(drive(&mut driver, &start, plan_xy_m, case.step_s))
    }

    fn driver(&self, case: &Case, _case_seed: u64) -> Result<ObjectDriver, ReactorError> {
        check_inputs(case, &logged_future(case))?;
        self.driver_of(case)
    }

    fn name(&self) -> &'static str {
        "idm"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{
        CAR_M, CURRENT, STEP_S, agent, case, crossing_case, logged_plan, speeds_mps, straight,
        track,
    };
    use parry2d::query::distance;
    use scenarios::case::ObjectRelation;

    /// Box-to-box distance between the object at `object_m` heading `object_rad` and the ego
    /// at `ego_m` heading `ego_rad`, m (0 when they touch or overlap).
    fn box_distance_m(
        c: &Case,
        object_m: [f32; 2],
        object_rad: f32,
        ego_m: [f32; 2],
        ego_rad: f32,
    ) -> f32 {
        let ob = Cuboid::new(Vector::new(0.5 * c.object.length_m, 0.5 * c.object.width_m));
        let eb = Cuboid::new(Vector::new(0.5 * c.ego.length_m, 0.5 * c.ego.width_m));
        let op = Pose::new(Vector::new(object_m[0], object_m[1]), object_rad);
        let ep = Pose::new(Vector::new(ego_m[0], ego_m[1]), ego_rad);
        distance(&op, &ob, &ep, &eb)
            .map(|d| d.distance)
            .unwrap_or(0.0)
    }

    /// Headings of the object along `out` (the direction of its last motion).
    fn headings_rad(start_m: [f32; 2], start_rad: f32, out: &[[f32; 2]]) -> Vec<f32> {
        let mut h = start_rad;
        let mut prev = start_m;
        out.iter()
            .map(|&p| {
                let d = sub(p, prev);
                if norm(d) > 1e-4 {
                    h = d[1].atan2(d[0]);
                }
                prev = p;
                h
            })
            .collect()
    }

    /// A car driving +x from the origin at `speed_mps` (the whole log), and an ego standing at
    /// `ego_m` with heading `ego_rad`.
    fn standing_ego_case(speed_mps: f32, ego_m: [f32; 2], ego_rad: f32) -> Case {
        let object = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(straight([0.0, 0.0], 0.0, speed_mps)),
            0.0,
        );
        let ego = agent(ObjectType::Vehicle, CAR_M, track(|_| ego_m), ego_rad);
        case("standing", ego, object, ObjectRelation::Following)
    }

    #[test]
    fn a_stopped_leader_is_never_hit() {
        for speed_mps in [5.0f32, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0] {
            // Centre distances: just past the stopping distance at BARK's -5 m/s^2 (v^2 / 10)
            // plus both half lengths and 5 m, and two farther ones.
            let near_m = speed_mps * speed_mps / 10.0 + CAR_M[0] + 5.0;
            for ego_at_m in [near_m, 60.0, 100.0] {
                // On the lane's axis, aligned; and off-centre and turned, still in the lane.
                for (lateral_m, ego_rad) in [(0.0, 0.0), (0.6, 0.3), (-0.8, -1.2)] {
                    let c = standing_ego_case(speed_mps, [ego_at_m, lateral_m], ego_rad);
                    let plan = logged_plan(&c);
                    let out = Idm::bark().react(&c, PlanKind::Normal, &plan, 0).unwrap();
                    assert_eq!(out.len(), 80);
                    for (k, &p) in out.iter().enumerate() {
                        let d = box_distance_m(&c, p, 0.0, plan[k], ego_rad);
                        assert!(
                            d > 0.0,
                            "v {speed_mps} ego at {ego_at_m} ({lateral_m}, {ego_rad}): \
                             touched at step {k}"
                        );
                        assert!(p[1].abs() < 1e-4);
                    }
                    let v = speeds_mps(c.object.xy_m[CURRENT], &out);
                    assert!(v.iter().all(|&x| x >= 0.0));
                    // Reachable within the horizon: it comes to rest, creeping (IDM approaches
                    // the standstill gap s0 = 2 m from above) at under 0.2 m/s after 8 s.
                    if ego_at_m == near_m {
                        assert!(v[79] < 0.2, "v {speed_mps}: still at {} m/s", v[79]);
                        let d = box_distance_m(&c, out[79], 0.0, plan[79], ego_rad);
                        assert!(d > 1.5, "v {speed_mps}: rests {d} m away");
                    }
                }
            }
        }
    }

    #[test]
    fn a_stopped_leader_on_a_curve_is_never_hit() {
        // A left-hand arc of radius 30 m at 10 m/s; the ego stands on it 1 rad (30 m) ahead,
        // along the tangent.
        let radius_m = 30.0f32;
        let on_arc = move |arc_m: f32| {
            let th = arc_m / radius_m;
            [radius_m * th.sin(), radius_m * (1.0 - th.cos())]
        };
        let object = agent(ObjectType::Vehicle, CAR_M, track(|t| on_arc(10.0 * t)), 0.0);
        let ego_m = on_arc(30.0);
        let ego = agent(ObjectType::Vehicle, CAR_M, track(|_| ego_m), 1.0);
        let c = case("curve", ego, object, ObjectRelation::Following);
        let plan = logged_plan(&c);
        let out = Idm::bark().react(&c, PlanKind::Normal, &plan, 0).unwrap();
        let h = headings_rad(c.object.xy_m[CURRENT], 0.0, &out);
        for (k, (&p, &heading_rad)) in out.iter().zip(&h).enumerate() {
            let d = box_distance_m(&c, p, heading_rad, ego_m, 1.0);
            assert!(d > 0.0, "touched at step {k}");
        }
        let v = speeds_mps(c.object.xy_m[CURRENT], &out);
        assert!(v[79] < 0.2, "still at {} m/s", v[79]);
    }

    #[test]
    fn an_ego_in_the_next_lane_is_no_leader() {
        // 3.7 m to the side (a lane width): the object keeps its 10 m/s, its desired speed, and
        // so its log.
        let c = standing_ego_case(10.0, [30.0, 3.7], 0.0);
        let out = Idm::bark()
            .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
            .unwrap();
        for (p, q) in out.iter().zip(&c.object.xy_m[CURRENT + 1..]) {
            assert!(norm(sub(*p, *q)) < 1e-3, "{p:?} vs {q:?}");
        }
    }

    /// Speed after `t_s` of dv/dt = a (1 - (v / v0)^4) from `v_mps`: RK4 at 1 ms, a reference
    /// independent of the reactor's ballistic steps.
    fn free_road_reference_mps(p: &IdmParams, v_mps: f32, v0_mps: f32, t_s: f32) -> f32 {
        let f = |v: f64| p.max_accel_mps2 as f64 * (1.0 - (v / v0_mps as f64).powi(4));
        let (mut v, h) = (v_mps as f64, 1e-3);
        for _ in 0..(t_s as f64 / h).round() as usize {
            let k1 = f(v);
            let k2 = f(v + 0.5 * h * k1);
            let k3 = f(v + 0.5 * h * k2);
            let k4 = f(v + h * k3);
            v += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        v as f32
    }

    /// An object of `object_type` whose log speeds up from 5 m/s now to `top_mps` at the end,
    /// with the ego far away on a parallel road.
    fn free_road_case(object_type: ObjectType, top_mps: f32) -> Case {
        let accel = (top_mps - 5.0) / 8.0;
        let object = agent(
            object_type,
            CAR_M,
            track(|t| {
                let t_pos = t.max(0.0);
                [5.0 * t + 0.5 * accel * t_pos * t_pos, 0.0]
            }),
            0.0,
        );
        let ego = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(straight([0.0, 200.0], 0.0, 10.0)),
            0.0,
        );
        case("free", ego, object, ObjectRelation::None)
    }

    #[test]
    fn on_a_free_road_the_speed_converges_to_the_desired_speed() {
        let c = free_road_case(ObjectType::Vehicle, 12.0);
        let out = Idm::bark()
            .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
            .unwrap();
        let v = speeds_mps(c.object.xy_m[CURRENT], &out);
        // The log's fastest step is its last, 5 + (7 / 8) 7.95 = 11.956 m/s (mean over it).
        let v0 = top_logged_speed_mps(&c.object, STEP_S);
        assert!((v0 - 11.956).abs() < 0.01, "{v0}");
        // Step speeds are means over a step: compare the last with the reference at 7.95 s.
        let reference = free_road_reference_mps(&IdmParams::bark(), 5.0, v0, 7.95);
        assert!((v[79] - reference).abs() < 0.05, "{} vs {reference}", v[79]);
        assert!(v.windows(2).all(|w| w[1] >= w[0] - 1e-4));
        assert!(v.iter().all(|&x| x <= v0 + 1e-3));
        // The reference itself gets within 0.7 m/s of the desired speed in 8 s.
        assert!(v0 - reference < 0.7, "{reference}");
    }

    #[test]
    fn pedestrians_are_capped_at_their_desired_speed() {
        // Logged at 5 -> 8 m/s, a pedestrian wants at most 3 m/s: it slows from 5 m/s towards
        // 3 m/s and never below.
        let c = free_road_case(ObjectType::Pedestrian, 8.0);
        let out = Idm::bark()
            .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
            .unwrap();
        let v = speeds_mps(c.object.xy_m[CURRENT], &out);
        assert!(v.windows(2).all(|w| w[1] <= w[0] + 1e-4));
        assert!(v.iter().all(|&x| x >= 3.0 - 1e-3));
        assert!(v[79] < 3.5, "{}", v[79]);
        // A cyclist's cap (10 m/s) is above the log's 8 m/s: it speeds up like a vehicle.
        let c = free_road_case(ObjectType::Cyclist, 8.0);
        let out = Idm::bark()
            .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
            .unwrap();
        let v = speeds_mps(c.object.xy_m[CURRENT], &out);
        assert!(v[79] > 7.0 && v[79] <= 8.0 + 1e-3, "{}", v[79]);
    }

    /// A right-angle crossing at the origin: the object drives +x from (-12, 0) at 4 m/s
    /// (reaching the origin after 3 s), the ego +y from (0, -2.5) at 1 m/s (reaching it after
    /// 2.5 s and clearing the object's lane, its rear 1 m past the origin, after
    /// 2.5 + 2.25 + 1 = 5.75 s).
    fn yield_case() -> Case {
        let object = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(straight([-12.0, 0.0], 0.0, 4.0)),
            0.0,
        );
        let ego = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(straight([0.0, -2.5], std::f32::consts::FRAC_PI_2, 1.0)),
            0.0,
        );
        case("yield", ego, object, ObjectRelation::ObjectYields)
    }

    #[test]
    fn an_object_that_must_yield_stops_before_the_crossing_and_then_goes() {
        let c = yield_case();
        let plan = logged_plan(&c);
        let out = Idm::bark().react(&c, PlanKind::Normal, &plan, 0).unwrap();
        let v = speeds_mps(c.object.xy_m[CURRENT], &out);
        // The ego clears the lane at 5.75 s: step index 57 of the future.
        let released = 57;
        let (stop_k, _) = v[..released]
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        // At rest: creeping at under 0.1 m/s towards its standstill point (IDM approaches the
        // gap s0 from above).
        assert!(v[stop_k] < 0.1, "never stopped: {}", v[stop_k]);
        // Until then its front stays short of the ego's side (x = -1): it rests with its
        // centre l/2 + s0 = 4.25 m before the ego's footprint, x = -5.25.
        for (k, p) in out[..released].iter().enumerate() {
            assert!(p[0] + 2.25 < -1.0, "step {k}: front at {}", p[0] + 2.25);
        }
        assert!(
            (out[stop_k][0] + 5.25).abs() < 0.5,
            "rests at {}",
            out[stop_k][0]
        );
        // Then it goes (it had not moved before the release: speed up only after), and the
        // boxes never touch.
        assert!(v[stop_k..=released].windows(2).all(|w| w[1] <= w[0] + 1e-4));
        assert!(
            v[79] > 1.0 && out[79][0] > out[released][0] + 1.0,
            "{:?}",
            out[79]
        );
        let h = headings_rad(c.object.xy_m[CURRENT], 0.0, &out);
        for (k, ((&p, &heading_rad), &e)) in out.iter().zip(&h).zip(&plan).enumerate() {
            let d = box_distance_m(&c, p, heading_rad, e, std::f32::consts::FRAC_PI_2);
            assert!(d > 0.0, "touched at step {k}");
        }
    }

    #[test]
    fn an_object_that_arrives_first_goes() {
        // The object reaches the crossing after 2 s, the ego (from (0, -30) at 10 m/s) after 3
        // s: the object keeps its desired speed, its log.
        let object = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(straight([-20.0, 0.0], 0.0, 10.0)),
            0.0,
        );
        let ego = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(straight([0.0, -30.0], std::f32::consts::FRAC_PI_2, 10.0)),
            0.0,
        );
        let c = case("goes", ego, object, ObjectRelation::ObjectLeads);
        let out = Idm::bark()
            .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
            .unwrap();
        for (p, q) in out.iter().zip(&c.object.xy_m[CURRENT + 1..]) {
            assert!(norm(sub(*p, *q)) < 1e-3, "{p:?} vs {q:?}");
        }
    }

    #[test]
    fn the_answer_depends_on_the_plan() {
        // The crossing case: under the ego's logged plan (10 m/s) it reaches the crossing after
        // 2 s, before the object (4 s), so the object yields; under a plan at 4 m/s it gets
        // there after 5 s, so the object goes first, keeping its 10 m/s, its log.
        let c = crossing_case();
        let idm = Idm::bark();
        let yielding = idm
            .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
            .unwrap();
        let slow: Vec<[f32; 2]> = (1..=80).map(|k| [0.0, -20.0 + 0.4 * k as f32]).collect();
        let free = idm.react(&c, PlanKind::Conservative, &slow, 0).unwrap();
        assert!(yielding[79][0] < free[79][0] - 1.0);
        for (p, q) in free.iter().zip(&c.object.xy_m[CURRENT + 1..]) {
            assert!(norm(sub(*p, *q)) < 1e-3, "{p:?} vs {q:?}");
        }
    }

    #[test]
    fn the_answer_is_deterministic() {
        let c = yield_case();
        let plan = logged_plan(&c);
        let idm = Idm::bark();
        let first = idm.react(&c, PlanKind::Normal, &plan, 0).unwrap();
        for seed in [0, 7, u64::MAX] {
            for kind in PlanKind::ALL {
                assert_eq!(idm.react(&c, kind, &plan, seed).unwrap(), first);
            }
        }
    }

    #[test]
    fn a_parked_object_keeps_its_log() {
        // Jitter of a few centimetres around one point: no path to drive along.
        let object = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(|t| [0.03 * (7.0 * t).sin(), 0.02 * (5.0 * t).cos()]),
            0.0,
        );
        let ego = agent(
            ObjectType::Vehicle,
            CAR_M,
            track(straight([-30.0, 5.0], 0.0, 8.0)),
            0.0,
        );
        let c = case("parked", ego, object, ObjectRelation::None);
        let out = Idm::bark()
            .react(&c, PlanKind::Normal, &logged_plan(&c), 0)
            .unwrap();
        assert_eq!(out, &c.object.xy_m[CURRENT + 1..]);
    }

    #[test]
    fn every_preset_runs_and_sees_stopped_leaders() {
        for preset in IdmPreset::ALL {
            let config = preset.config();
            config.validate().unwrap();
            assert_eq!(preset.name().parse::<IdmPreset>(), Ok(preset));
            let p = config.vehicle;
            for v in [0.0f32, 5.0, 10.0, 20.0, 30.0, 40.0] {
                assert!(p.lookahead_m(v, 4.5) >= p.braking_distance_m(v) + p.min_gap_m);
                assert!(p.lookahead_m(v, 4.5) >= MIN_LOOKAHEAD_M);
            }
            let c = standing_ego_case(10.0, [40.0, 0.0], 0.0);
            let plan = logged_plan(&c);
            let out = Idm::preset(preset)
                .react(&c, PlanKind::Normal, &plan, 0)
                .unwrap();
            for (k, &q) in out.iter().enumerate() {
                assert!(
                    box_distance_m(&c, q, 0.0, plan[k], 0.0) > 0.0,
                    "{preset} step {k}"
                );
            }
        }
        assert!("carla".parse::<IdmPreset>().is_err());
    }

    #[test]
    fn bad_parameters_and_boxes_are_errors() {
        let mut config = IdmConfig::bark();
        config.cyclist.comfort_decel_mps2 = 0.0;
        let err = Idm::new(config).unwrap_err();
        assert!(
            matches!(
                err,
                ReactorError::IdmParams {
                    object: "cyclist",
                    ..
                }
            ),
            "{err}"
        );
        let mut config = IdmConfig::bark();
        config.vehicle.accel_clip_mps2 = [1.0, 8.0];
        assert!(Idm::new(config).is_err());
        let mut config = IdmConfig::bark();
        config.pedestrian.max_desired_speed_mps = f32::NAN;
        assert!(Idm::new(config).is_err());
        assert!(Idm::new(IdmConfig::bark()).is_ok());

        let mut c = crossing_case();
        c.object.width_m = f32::NAN;
        let plan = logged_plan(&c);
        assert!(matches!(
            Idm::bark().react(&c, PlanKind::Normal, &plan, 0),
            Err(ReactorError::BoxSize {
                agent: "object",
                ..
            })
        ));
    }

    #[test]
    fn idm_accel_matches_a_hand_calculation() {
        let p = IdmParams::bark();
        // Free road at the desired speed: 0.
        assert_eq!(p.accel_mps2(10.0, 10.0, None), 0.0);
        // Standing, free: a = 1.7.
        assert_eq!(p.accel_mps2(0.0, 10.0, None), 1.7);
        // 10 m/s behind a leader at the same speed 30 m ahead, v0 = 20:
        // s* = 2 + 15 = 17; a = 1.7 (1 - 0.5^4 - (17/30)^2) = 1.7 (0.9375 - 0.32111) = 1.04789.
        assert!((p.accel_mps2(10.0, 20.0, Some((30.0, 0.0))) - 1.047_89).abs() < 1e-4);
        // Closing at 10 m/s on a standing leader 20 m ahead: s* = 2 + 15 + 100 / (2 sqrt(1.7 *
        // 1.67)) = 46.69; the raw value is far below -5, so it is clipped to -5.
        assert_eq!(p.accel_mps2(10.0, 20.0, Some((20.0, 10.0))), -5.0);
    }
}
