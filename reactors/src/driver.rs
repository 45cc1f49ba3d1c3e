//! The object driven one step at a time: the closed-loop form of a reactor.
//!
//! [`crate::Reactor::react`] answers a whole planned future at once. A closed-loop simulator
//! needs the same behaviour one step at a time, reacting to what the ego actually does: an
//! [`ObjectDriver`] holds the object's explicit state (progress along its logged path and
//! speed for IDM, a step index for log replay) and advances it by one step given the ego as it
//! is now ([`EgoAtStep`]). [`drive`] steps a driver along a planned ego future; the IDM
//! reactor's `react` is exactly that, so the open-loop answer and the closed loop agree.
//!
//! The ego's intent ([`ObjectDriver::set_intent`]) is the path the ego is about to drive (its
//! current position, then its plan): IDM uses it to decide, once per intent, whether it yields
//! at a crossing (see [`crate::idm`]). A closed loop sets it at every replan.

use std::sync::Arc;

use scenarios::case::Case;

use crate::ego::{EgoAtStep, EgoPose, EgoStart, ego_poses};
use crate::idm::driver::IdmDriver;
use crate::traffic::Footprint;

/// Steps `driver` along the ego's planned future: the intent is the start and the plan, then
/// one step per plan point. Returns the object's positions, one per plan point, m.
pub fn drive(
    driver: &mut ObjectDriver,
    start: &EgoStart,
    plan_xy_m: &[[f32; 2]],
    dt_s: f32,
) -> Vec<[f32; 2]> {
    let mut intent = Vec::with_capacity(plan_xy_m.len() + 1);
    intent.push(start.xy_m);
    intent.extend_from_slice(plan_xy_m);
    driver.set_intent(&intent);
    ego_poses(start, plan_xy_m, dt_s)
        .map(|ego| driver.step_pose(&ego, &[]))
        .collect()
}

/// An object that replays its log, one step at a time; past the end of the log it goes on at
/// the velocity of its last logged step (a closed loop that replans near the end looks that far
/// ahead).
#[derive(Debug, Clone, PartialEq)]
pub struct LogDriver {
    /// Logged positions from the current step to the end, m.
    xy_m: Arc<[[f32; 2]]>,
    /// Logged headings from the current step to the end, rad.
    heading_rad: Arc<[f32]>,
    /// Steps taken.
    k: usize,
}

impl LogDriver {
    /// The log of `case`'s object from its current step (which must hold at least one point:
    /// call after [`crate::check_inputs`]).
    pub fn new(case: &Case) -> Self {
        let from = case.current;
        Self {
            xy_m: case.object.xy_m[from..].into(),
            heading_rad: case.object.heading_rad[from..].into(),
            k: 0,
        }
    }

    fn position_m(&self) -> [f32; 2] {
        let last = self.xy_m.len() - 1;
        if self.k <= last {
            return self.xy_m[self.k];
        }
        let before = self.xy_m[last.saturating_sub(1)];
        let (p, over) = (self.xy_m[last], (self.k - last) as f32);
        [
            p[0] + (p[0] - before[0]) * over,
            p[1] + (p[1] - before[1]) * over,
        ]
    }

    fn heading_rad(&self) -> f32 {
        self.heading_rad[self.k.min(self.heading_rad.len() - 1)]
    }
}

/// The object's explicit closed-loop state: cloned, it runs forward on its own (a closed-loop
/// oracle forecasts each plan from a clone).
#[derive(Debug, Clone)]
pub enum ObjectDriver {
    /// Log replay (the `log` reactor, and an IDM object that does not drive).
    Log(LogDriver),
    /// The Intelligent Driver Model along the object's logged path.
    Idm(Box<IdmDriver>),
}

impl ObjectDriver {
    /// Tells the object the path the ego is about to drive (its position now, then its plan),
    /// m; IDM decides from it whether it yields at a crossing. Log replay ignores it.
    pub fn set_intent(&mut self, ego_path_m: &[[f32; 2]]) {
        if let ObjectDriver::Idm(d) = self {
            d.set_intent(ego_path_m);
        }
    }

    /// Advances one step with the ego as it is now; returns the object's new position, m.
    pub fn step(&mut self, ego: &EgoAtStep) -> [f32; 2] {
        self.step_among(ego, &[])
    }

    /// [`ObjectDriver::step`] in traffic: an IDM object also follows any of `traffic` ahead
    /// on its path ([`IdmDriver::step_among`]); log replay ignores it.
    pub fn step_among(&mut self, ego: &EgoAtStep, traffic: &[Footprint]) -> [f32; 2] {
        self.step_pose(&EgoPose::from(ego), traffic)
    }

    /// [`ObjectDriver::step_among`] with the ego's heading found only if IDM needs it.
    #[inline]
    fn step_pose(&mut self, ego: &EgoPose, traffic: &[Footprint]) -> [f32; 2] {
        match self {
            ObjectDriver::Log(d) => {
                d.k += 1;
                d.position_m()
            }
            ObjectDriver::Idm(d) => d.step_pose(ego, traffic),
        }
    }

    /// The object's position now, m.
    pub fn position_m(&self) -> [f32; 2] {
        match self {
            ObjectDriver::Log(d) => d.position_m(),
            ObjectDriver::Idm(d) => d.position_m(),
        }
    }

    /// The object's heading now, rad.
    pub fn heading_rad(&self) -> f32 {
        match self {
            ObjectDriver::Log(d) => d.heading_rad(),
            ObjectDriver::Idm(d) => d.heading_rad(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ego::ego_along_plan;
    use crate::testing::{crossing_case, logged_plan};
    use crate::{Heuristic, Idm, LogReplay, Reactor, ReactorError};
    use scenarios::case::PlanKind;
    use scenarios::geometry::dist;

    #[test]
    fn idm_stepped_in_pieces_from_a_clone_agrees_with_react() {
        // The crossing case: the object yields to the ego (it reaches the crossing first).
        let case = crossing_case();
        let plan = logged_plan(&case);
        let idm = Idm::bark();
        let whole = idm.react(&case, PlanKind::Normal, &plan, 0).unwrap();
        let mut driver = Reactor::driver(&idm, &case, 0).unwrap();
        assert!(matches!(driver, ObjectDriver::Idm(_)));
        let start = EgoStart::of_case(&case, &plan);
        let mut intent = vec![start.xy_m];
        intent.extend_from_slice(&plan);
        driver.set_intent(&intent);
        let egos = ego_along_plan(&start, &plan, case.step_s);
        let first: Vec<_> = egos[..40].iter().map(|e| driver.step(e)).collect();
        let mut clone = driver.clone();
        let rest: Vec<_> = egos[40..].iter().map(|e| clone.step(e)).collect();
        assert_eq!([first, rest].concat(), whole);
        assert_eq!(driver.position_m(), whole[39]);
    }

    #[test]
    fn a_fresh_intent_with_the_same_plan_keeps_the_answer() {
        // Re-deciding the yield at step 10 from the state reached, with the rest of the same
        // plan, finds the same crossing and the same release: the same answer, up to f32
        // rounding of the shifted arc lengths.
        let case = crossing_case();
        let plan = logged_plan(&case);
        let idm = Idm::bark();
        let whole = idm.react(&case, PlanKind::Normal, &plan, 0).unwrap();
        let mut driver = Reactor::driver(&idm, &case, 0).unwrap();
        let start = EgoStart::of_case(&case, &plan);
        let mut intent = vec![start.xy_m];
        intent.extend_from_slice(&plan);
        driver.set_intent(&intent);
        let egos = ego_along_plan(&start, &plan, case.step_s);
        let mut out: Vec<_> = egos[..10].iter().map(|e| driver.step(e)).collect();
        // The ego is at plan[9] now (it was at plan[8] a step before); the rest of the plan
        // as its new intent, ahead of it as far as the open-loop plan looked.
        let restart = EgoStart {
            xy_m: plan[9],
            before_xy_m: plan[8],
            heading_rad: std::f32::consts::FRAC_PI_2,
        };
        let mut ahead = plan[10..].to_vec();
        ahead.extend((1..=10).map(|k| [0.0, plan[79][1] + k as f32]));
        let rest = drive(&mut driver, &restart, &ahead, case.step_s);
        out.extend_from_slice(&rest[..70]);
        assert_eq!(out.len(), whole.len());
        for (k, (p, q)) in out.iter().zip(&whole).enumerate() {
            assert!(dist(*p, *q) < 1e-3, "step {k}: {p:?} vs {q:?}");
        }
        // It did yield: it ends well short of its logged end (x = -40 + 80 = 40 m).
        assert!(whole[79][0] < 30.0, "{:?}", whole[79]);
    }

    #[test]
    fn log_replay_steps_through_the_log_and_beyond() {
        let case = crossing_case();
        let mut driver = LogReplay.driver(&case, 0).unwrap();
        let ego = EgoAtStep {
            centre_m: [0.0; 2],
            heading_rad: 0.0,
            vel_mps: [0.0; 2],
        };
        assert_eq!(driver.position_m(), case.object.xy_m[10]);
        let out: Vec<_> = (0..85).map(|_| driver.step(&ego)).collect();
        assert_eq!(&out[..80], &case.object.xy_m[11..]);
        // Past the log's end (x = 40 at 10 m/s): on at 1 m a step, x = 45 after 5 more.
        assert!(dist(out[84], [45.0, 0.0]) < 1e-4, "{:?}", out[84]);
        assert_eq!(driver.heading_rad(), 0.0);
    }

    #[test]
    fn the_heuristic_refuses_closed_loop() {
        let err = Heuristic.driver(&crossing_case(), 0).unwrap_err();
        assert!(matches!(
            err,
            ReactorError::NoStepForm {
                reactor: "heuristic",
                ..
            }
        ));
        assert!(
            err.to_string()
                .starts_with("the heuristic reactor cannot drive a closed-loop rollout"),
            "{err}"
        );
    }
}
