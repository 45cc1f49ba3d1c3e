//! The Intelligent Driver Model reactor: the object drives along its own logged path, its
//! speed set by IDM with the ego as its leader when the ego is on that path ahead, and yielding
//! at a crossing the ego reaches first (DESIGN.md, step 3, `idm`; the paper's "additional
//! simulation model based on IDM, as in BARK").
//!
//! # The model
//!
//! The object's path is the polyline of its logged positions from the current step to the end
//! ([`scenarios::path::Polyline`]), going on straight along its last heading past the end; its arc length 0 is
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
//! position. The desired speed `v0` is the object's own top speed along its log smoothed over
//! a centred 1 s window (every run of consecutive valid steps, observed and future; the raw
//! steps' position noise would inflate it), kept within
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
//! stopped leader is never missed. Overlap is decided by the four separating axes of the two
//! rectangles where they are clear by more than 1 cm, else by parry2d
//! ([`scenarios::geometry::OrientedBox::overlaps`]), after distance checks of the whole
//! corridor, of chunks of it and of each piece.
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
//! object's from its free-road IDM profile (both interpolated between steps), at the edges of
//! the conflict zone: the stretch of each path on which the two footprints can overlap, half
//! of it `l / 2 + (w_other / 2 + w / 2 |cos|) / sin` either side of the conflict point (own
//! length `l` and width `w`, the other's width, the angle between the paths). The object goes
//! first only when it clears the zone at least [`TIME_GAP_S`] (1 s, SUMO's `jmTimegapMinor`)
//! before the ego enters it, or when it is committed: it could not stop before the ego's
//! footprint at its comfortable deceleration `b` (`v^2 / (2 b)`). Otherwise it yields: the
//! ego's footprint at the conflict point acts as a stopped virtual leader whose rear sits at
//! the conflict point minus the ego's half extent along the object's path, so the object comes
//! to rest with its centre `l_obj / 2 + s0` before it. The virtual leader stays until the
//! ego's box has passed: the ego's progress beyond the conflict point reaches its half zone.
//! The decision is taken once per intent of the ego: at the current step for
//! [`Reactor::react`], at every replan in a closed loop ([`IdmDriver::set_intent`], from the
//! object's state then and the ego's new plan; only the lane ahead of the object counts; a
//! yield not yet released stays when the new path finds none, since the ego's centre can be
//! past the crossing while its body is still on it). When it goes, the ego is still its leader
//! wherever it ends up on the object's path ahead.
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

mod crossing;
pub(crate) mod driver;
mod lane;
mod leader;
mod params;
#[cfg(test)]
mod tests;

use scenarios::case::{Case, CaseAgent, PlanKind};

pub use driver::{IdmDriver, STATIONARY_RADIUS_M, TIME_GAP_S, integrate, top_logged_speed_mps};
pub use params::{IdmConfig, IdmParams, IdmPreset, LOOKAHEAD_TIME_S, MIN_GAP_M, MIN_LOOKAHEAD_M};

use crate::driver::{LogDriver, ObjectDriver, drive};
use crate::ego::EgoStart;
use crate::{Reactor, ReactorError, check_another_plan, check_inputs, logged_future};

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
        let (_, params) = self.config.for_type(case.object.object_type);
        Ok(match IdmDriver::new(params, case) {
            Some(driver) => ObjectDriver::Idm(Box::new(driver)),
            None => ObjectDriver::Log(LogDriver::new(case)),
        })
    }
}

impl Idm {
    /// Another agent of `case`, `case.others[index]`, as an IDM driver along its own logged
    /// path from the current step (reactive traffic, nuPlan's CLS-R), with this reactor's
    /// parameters for its type and the ego's box to yield to and follow. `None` when it cannot
    /// drive one, and keeps its log: an index out of range, a box that is not finite and
    /// non-negative, fewer than two valid observed steps or a gap in its future (its lane and
    /// speed need them), or a log that never leaves [`STATIONARY_RADIUS_M`].
    pub fn other_driver(&self, case: &Case, index: usize) -> Option<IdmDriver> {
        let agent = case.others.get(index)?;
        let ok = |x: f32| x.is_finite() && x >= 0.0;
        let now = case.current;
        let observed = agent.valid.get(..=now)?.iter().filter(|&&v| v).count();
        let complete = agent.valid.get(now..)?.iter().all(|&v| v)
            && agent.xy_m.len() == agent.valid.len()
            && agent.heading_rad.len() == agent.valid.len()
            && agent.xy_m[now..]
                .iter()
                .all(|p| p[0].is_finite() && p[1].is_finite());
        if !(ok(agent.length_m) && ok(agent.width_m)) || observed < 2 || !complete {
            return None;
        }
        let (_, params) = self.config.for_type(agent.object_type);
        IdmDriver::of_agent(params, agent, &case.ego, now, case.step_s)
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

    fn react_each(
        &self,
        case: &Case,
        plans: &[(PlanKind, &[[f32; 2]])],
        _case_seed: u64,
    ) -> Result<Vec<Vec<[f32; 2]>>, ReactorError> {
        // The driver depends on the case alone: built once, cloned for each plan; the case's
        // states are checked with the first plan.
        let mut built: Option<ObjectDriver> = None;
        plans
            .iter()
            .map(|&(_, plan_xy_m)| {
                if built.is_some() {
                    check_another_plan(case, plan_xy_m)?;
                } else {
                    check_inputs(case, plan_xy_m)?;
                    built = Some(self.driver_of(case)?);
                }
                let driver = built.as_ref().expect("built above");
                if plan_xy_m.is_empty() {
                    return Ok(logged_future(case));
                }
                let start = EgoStart::of_case(case, plan_xy_m);
                Ok(drive(&mut driver.clone(), &start, plan_xy_m, case.step_s))
            })
            .collect()
    }

    fn driver(&self, case: &Case, _case_seed: u64) -> Result<ObjectDriver, ReactorError> {
        check_inputs(case, &logged_future(case))?;
        self.driver_of(case)
    }

    fn name(&self) -> &'static str {
        "idm"
    }
}
