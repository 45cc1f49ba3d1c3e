//! IDM parameters: one set per kind of road user ([`IdmParams`], with the BARK, Waymax and
//! nuPlan presets and our pedestrians and cyclists), the set per object type ([`IdmConfig`]),
//! the presets by name ([`IdmPreset`]), and the model's acceleration and lookahead.

use std::fmt;
use std::str::FromStr;

use scenarios::ObjectType;
use serde::{Deserialize, Serialize};

use crate::ReactorError;

/// Smallest gap the IDM interaction term divides by, m (Waymax's `_MINIMUM_LEAD_DISTANCE`):
/// a gap at or below it brakes as hard as the clip allows.
pub const MIN_GAP_M: f32 = 0.1;
/// The lookahead covers at least this many seconds of travel at the current speed, s.
pub const LOOKAHEAD_TIME_S: f32 = 3.0;
/// The lookahead is at least this long, m.
pub const MIN_LOOKAHEAD_M: f32 = 10.0;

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

    /// PDM-Closed's proposal policy (autonomousvision/tuplan_garage @ b51d5d0,
    /// `config/simulation/planner/pdm_closed_planner.yaml`, `idm_policies`):
    /// `min_gap_to_lead_agent` s0 = 1.0 m, `headway_time` T = 1.5 s, `accel_max` a = 1.5 m/s^2,
    /// `decel_max` b = 3.0 m/s^2; `acceleration_exponent` delta = 10 (`batch_idm_policy.py`),
    /// whose `propagate` clips the acceleration to [-decel_max, accel_max] = [-3, 1.5] m/s^2.
    /// The ego's proposals drive by it; the target speeds are the planner's, so the desired
    /// speed bounds are open.
    pub fn pdm() -> Self {
        Self {
            min_gap_m: 1.0,
            time_headway_s: 1.5,
            max_accel_mps2: 1.5,
            comfort_decel_mps2: 3.0,
            accel_exponent: 10.0,
            accel_clip_mps2: [-3.0, 1.5],
            min_desired_speed_mps: f32::MIN_POSITIVE,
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
    #[inline]
    pub fn accel_mps2(&self, v_mps: f32, v0_mps: f32, leader: Option<(f32, f32)>) -> f32 {
        self.accel_from_free_mps2(self.free_term(v_mps, v0_mps), v_mps, leader)
    }

    /// The free-road term `1 - (v / v0)^delta` at speed `v_mps` with desired speed `v0_mps`
    /// (dimensionless): a step with leaders computes its `powf` once for all of them.
    #[inline]
    pub(super) fn free_term(&self, v_mps: f32, v0_mps: f32) -> f32 {
        let ratio = v_mps / v0_mps;
        let power = if self.accel_exponent == 4.0 {
            fourth_power_as_powf(ratio).unwrap_or_else(|| powf_when_asked(ratio, 4.0))
        } else {
            ratio.powf(self.accel_exponent)
        };
        1.0 - power
    }

    /// [`IdmParams::accel_mps2`] from its free-road term `free` ([`IdmParams::free_term`]).
    #[inline]
    pub(super) fn accel_from_free_mps2(
        &self,
        free: f32,
        v_mps: f32,
        leader: Option<(f32, f32)>,
    ) -> f32 {
        let mut term = free;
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
    #[inline]
    pub(super) fn braking_distance_m(&self, v_mps: f32) -> f32 {
        let lo = self.accel_clip_mps2[0];
        if lo.is_finite() {
            v_mps * v_mps / (-2.0 * lo)
        } else {
            0.0
        }
    }

    /// Distance to stop from `v_mps` at the comfortable deceleration `b`, m: how far ahead an
    /// object must see a reason to yield to stop for it without braking harder than it likes.
    #[inline]
    pub(super) fn comfortable_stop_m(&self, v_mps: f32) -> f32 {
        v_mps * v_mps / (2.0 * self.comfort_decel_mps2)
    }

    /// The corridor's length ahead of the object's front bumper at speed `v_mps` with an ego
    /// `ego_length_m` long, m (see the module docs).
    #[inline]
    pub(super) fn lookahead_m(&self, v_mps: f32, ego_length_m: f32) -> f32 {
        let desired = self.min_gap_m + v_mps * self.time_headway_s + ego_length_m;
        let stopping = self.braking_distance_m(v_mps) + self.min_gap_m + ego_length_m;
        (v_mps * LOOKAHEAD_TIME_S)
            .max(desired)
            .max(stopping)
            .max(MIN_LOOKAHEAD_M)
    }
}

/// `x.powf(y)` out of line: LLVM takes its `powf` for free of side effects and would call it
/// ahead of the test that makes it needless.
#[cold]
#[inline(never)]
fn powf_when_asked(x: f32, y: f32) -> f32 {
    x.powf(y)
}

/// The fourth power of `x` rounded from f64, where that is what `x.powf(4.0)` gives: for 0 and
/// for `x` in [2^-30, 4] whose exact fourth power lies more than 1/64 of an f32 ulp from a rounding
/// midpoint (`None` otherwise, 1 in 32 of them, and beyond the range). The f64 product is
/// within 2^-29 ulp of exact, so it rounds correctly there; glibc's `powf` is not correctly
/// rounded, but its result differs from the correct one only within 1.7e-3 ulp of a midpoint,
/// and the test `the_fourth_power_is_powf_wherever_it_answers` checks every f32 of the range.
/// Four multiplications for BARK's `delta = 4` instead of a `powf` at every step.
#[inline]
fn fourth_power_as_powf(x: f32) -> Option<f32> {
    const FROM: f32 = 1.0 / (1u64 << 30) as f32;
    if x == 0.0 {
        // A standing object: `powf(±0, 4)` is +0.
        return Some(0.0);
    }
    if !(FROM..=4.0).contains(&x) {
        return None;
    }
    let square = f64::from(x) * f64::from(x);
    let exact = square * square;
    // The 29 low bits of the f64 significand are where `exact` lies between two f32s of its
    // binade (a normal f32: `x^4 >= 2^-120`), in 2^-29 of their spacing; the midpoint is at
    // 2^28 of them, 1/64 of the spacing is 2^23.
    let within = exact.to_bits() & ((1 << 29) - 1);
    (within.abs_diff(1 << 28) > 1 << 23).then_some(exact as f32)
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

#[cfg(test)]
mod tests {
    use super::*;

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
        // PDM's proposal policy at 5 m/s towards 10 m/s, free: 1.5 (1 - 0.5^10) = 1.49854.
        let pdm = IdmParams::pdm();
        assert!(pdm.validate("pdm").is_ok());
        assert!((pdm.accel_mps2(5.0, 10.0, None) - 1.498_535).abs() < 1e-5);
        // Over its target (12 m/s towards 10) it brakes at its clip, -3.
        assert_eq!(pdm.accel_mps2(12.0, 10.0, None), -3.0);
        // Closing at 10 m/s on a standing leader 20 m ahead: s* = 2 + 15 + 100 / (2 sqrt(1.7 *
        // 1.67)) = 46.69; the raw value is far below -5, so it is clipped to -5.
        assert_eq!(p.accel_mps2(10.0, 20.0, Some((20.0, 10.0))), -5.0);
    }

    #[test]
    fn the_fourth_power_is_powf_wherever_it_answers() {
        // Every f32 of [2^-30, 4] in a release build (every 97th in a debug one), and the
        // edges of the range; it answers for all but a few of them.
        let step = if cfg!(debug_assertions) { 97 } else { 1 };
        let (from, to) = ((1.0f32 / (1u64 << 30) as f32).to_bits(), 4.0f32.to_bits());
        let exponent = std::hint::black_box(4.0f32);
        let (mut answered, mut asked) = (0u64, 0u64);
        for bits in (from..=to).step_by(step) {
            let x = f32::from_bits(bits);
            asked += 1;
            if let Some(p) = fourth_power_as_powf(x) {
                answered += 1;
                assert_eq!(p.to_bits(), x.powf(exponent).to_bits(), "{x:e}");
            }
        }
        assert!(answered > asked / 100 * 96, "{answered} of {asked}");
        for x in [1e-10, 4.000_001, f32::INFINITY, f32::NAN, -1.0] {
            assert_eq!(fourth_power_as_powf(x), None, "{x}");
        }
        for zero in [0.0f32, -0.0] {
            let p = fourth_power_as_powf(zero).map(f32::to_bits);
            assert_eq!(p, Some(zero.powf(exponent).to_bits()));
        }
        assert_eq!(fourth_power_as_powf(0.5), Some(0.0625));
    }
}
