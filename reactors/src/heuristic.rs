//! The paper's reactor (Sec. V-A "Task details"): a rule on who passes the conflict first in
//! the log, with a seeded coin.
//!
//! - The object yields in the log ([`ObjectRelation::ObjectYields`]): under the conservative
//!   plan it speeds up to pass or slows down to keep yielding, with equal chance; under the
//!   normal and aggressive plans it keeps its log.
//! - The object leads ([`ObjectRelation::ObjectLeads`]): under the aggressive plan it slows
//!   down to yield or speeds up to keep the lead, with equal chance; otherwise its log.
//! - Following or no conflict: the log, whatever the plan.
//!
//! Speeding up and slowing down re-time the object along its own logged path
//! ([`scenarios::path::retime`]): its logged progress is scaled by [`SPEED_UP_SCALE`] (1.2) or
//! [`SLOW_DOWN_SCALE`] (0.8), the factors of the ego's aggressive and conservative plans (the
//! paper gives none for the object; we reuse the plans'), starting from the object's current
//! speed, with the plans' limits ([`MotionLimits::default`]: +2.87 / -4.05 m/s^2, speed
//! between 0 and 15 m/s). Past the end of the logged path it goes on along the last heading.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenarios::case::{Case, ObjectRelation, PlanKind};
use scenarios::path::{MotionLimits, Polyline, progress_m, retime};

use crate::{ObjectDriver, Reactor, ReactorError, check_inputs, logged_future};

/// Scale of the object's logged progress when it speeds up: the aggressive plan's 1.2.
pub const SPEED_UP_SCALE: f32 = 1.2;
/// Scale of the object's logged progress when it slows down: the conservative plan's 0.8.
pub const SLOW_DOWN_SCALE: f32 = 0.8;

/// What the object does under one plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HeuristicResponse {
    /// Its logged future.
    KeepLog,
    /// Progress scaled by [`SPEED_UP_SCALE`].
    SpeedUp,
    /// Progress scaled by [`SLOW_DOWN_SCALE`].
    SlowDown,
}

impl HeuristicResponse {
    /// The scale of the logged progress; `None` for the log itself.
    pub fn scale(self) -> Option<f32> {
        match self {
            HeuristicResponse::KeepLog => None,
            HeuristicResponse::SpeedUp => Some(SPEED_UP_SCALE),
            HeuristicResponse::SlowDown => Some(SLOW_DOWN_SCALE),
        }
    }
}

/// The paper's heuristic reactor.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Heuristic;

impl Heuristic {
    /// The case's coin: `true` (probability 1/2) when the object swaps roles, the yielding
    /// object passing first or the leading object yielding. The first draw of
    /// `ChaCha8Rng::seed_from_u64(case_seed)`, so one case has one coin for all its plans.
    pub fn coin(case_seed: u64) -> bool {
        ChaCha8Rng::seed_from_u64(case_seed).random_bool(0.5)
    }

    /// What the object with log relation `relation` does under `plan`, for the case seeded
    /// with `case_seed`.
    pub fn response(relation: ObjectRelation, plan: PlanKind, case_seed: u64) -> HeuristicResponse {
        use HeuristicResponse::{KeepLog, SlowDown, SpeedUp};
        match (relation, plan) {
            (ObjectRelation::ObjectYields, PlanKind::Conservative) => {
                if Self::coin(case_seed) {
                    SpeedUp
                } else {
                    SlowDown
                }
            }
            (ObjectRelation::ObjectLeads, PlanKind::Aggressive) => {
                if Self::coin(case_seed) {
                    SlowDown
                } else {
                    SpeedUp
                }
            }
            _ => KeepLog,
        }
    }
}

impl Reactor for Heuristic {
    fn react(
        &self,
        case: &Case,
        plan: PlanKind,
        plan_xy_m: &[[f32; 2]],
        case_seed: u64,
    ) -> Result<Vec<[f32; 2]>, ReactorError> {
        check_inputs(case, plan_xy_m)?;
        let Some(scale) = Self::response(case.relation, plan, case_seed).scale() else {
            return Ok(logged_future(case));
        };
        let from = case.object.from_current_m(case.current);
        // An object that never moves in the log has nothing to re-time (and no heading to
        // extrapolate along): it keeps its log.
        let Some(path) = Polyline::new(from.iter().copied()).filter(|p| p.points_m().len() >= 2)
        else {
            return Ok(logged_future(case));
        };
        let speed0_mps = case.object.current_speed_mps(case.current, case.step_s);
        let retimed = retime(
            &path,
            &progress_m(from),
            scale,
            case.step_s,
            speed0_mps,
            MotionLimits::default(),
        );
        Ok(retimed.into_iter().skip(1).collect())
    }

    /// Refused: the paper's rule answers a named plan (conservative, aggressive) over the
    /// whole horizon with one coin, and a closed-loop ego drives no single named plan (it
    /// replans and strings pieces of several together), so the rule has no step-by-step
    /// answer. Re-deciding it at every replan would flip the coin's meaning mid-rollout; use
    /// `idm` (reactive) or `log` (non-reactive) for rollouts.
    fn driver(&self, case: &Case, _case_seed: u64) -> Result<ObjectDriver, ReactorError> {
        Err(ReactorError::NoStepForm {
            case_id: case.id.clone(),
            reactor: "heuristic",
            reason: "it answers a named plan over the whole horizon; closed-loop rollouts \
                     need a reactor that answers the ego's actual motion step by step (idm, or \
                     log for a non-reactive object)",
        })
    }

    fn name(&self) -> &'static str {
        "heuristic"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{CURRENT, STEP_S, crossing_case, logged_plan, speeds_mps};

    fn seed_with_coin(wanted: bool) -> u64 {
        (0..).find(|&s| Heuristic::coin(s) == wanted).unwrap_or(0)
    }

    #[test]
    fn the_coin_is_seeded_and_fair() {
        for seed in 0..100 {
            assert_eq!(Heuristic::coin(seed), Heuristic::coin(seed));
        }
        // 4000 fair coins: the share of heads is 0.5 +- 0.0079 (one standard deviation,
        // sqrt(0.25 / 4000)); allow four.
        let heads = (0..4000u64).filter(|&s| Heuristic::coin(s)).count();
        let share = heads as f64 / 4000.0;
        assert!((share - 0.5).abs() < 4.0 * 0.0079, "share of heads {share}");
    }

    #[test]
    fn responses_follow_the_paper() {
        use HeuristicResponse::{KeepLog, SlowDown, SpeedUp};
        let (heads, tails) = (seed_with_coin(true), seed_with_coin(false));
        let r = Heuristic::response;
        assert_eq!(
            r(ObjectRelation::ObjectYields, PlanKind::Conservative, heads),
            SpeedUp
        );
        assert_eq!(
            r(ObjectRelation::ObjectYields, PlanKind::Conservative, tails),
            SlowDown
        );
        assert_eq!(
            r(ObjectRelation::ObjectLeads, PlanKind::Aggressive, heads),
            SlowDown
        );
        assert_eq!(
            r(ObjectRelation::ObjectLeads, PlanKind::Aggressive, tails),
            SpeedUp
        );
        for seed in [heads, tails] {
            for plan in [PlanKind::Normal, PlanKind::Aggressive] {
                assert_eq!(r(ObjectRelation::ObjectYields, plan, seed), KeepLog);
            }
            for plan in [PlanKind::Conservative, PlanKind::Normal] {
                assert_eq!(r(ObjectRelation::ObjectLeads, plan, seed), KeepLog);
            }
            for plan in PlanKind::ALL {
                assert_eq!(r(ObjectRelation::Following, plan, seed), KeepLog);
                assert_eq!(r(ObjectRelation::None, plan, seed), KeepLog);
            }
        }
    }

    #[test]
    fn other_plans_leave_the_log_unchanged() {
        let yields = crossing_case();
        let mut leads = crossing_case();
        leads.relation = ObjectRelation::ObjectLeads;
        let plan = logged_plan(&yields);
        let log = &yields.object.xy_m[CURRENT + 1..];
        for seed in 0..20 {
            for p in [PlanKind::Normal, PlanKind::Aggressive] {
                assert_eq!(Heuristic.react(&yields, p, &plan, seed).unwrap(), log);
            }
            for p in [PlanKind::Conservative, PlanKind::Normal] {
                assert_eq!(Heuristic.react(&leads, p, &plan, seed).unwrap(), log);
            }
            for relation in [ObjectRelation::Following, ObjectRelation::None] {
                let mut c = crossing_case();
                c.relation = relation;
                for p in PlanKind::ALL {
                    assert_eq!(Heuristic.react(&c, p, &plan, seed).unwrap(), log);
                }
            }
        }
    }

    /// Step (after the current one) at which the object first reaches x >= 0, the crossing.
    fn arrival_step(future: &[[f32; 2]]) -> usize {
        future
            .iter()
            .position(|p| p[0] >= 0.0)
            .unwrap_or(usize::MAX)
    }

    #[test]
    fn speeding_up_arrives_earlier_and_slowing_down_later_than_the_log() {
        let case = crossing_case();
        let plan = logged_plan(&case);
        let log = &case.object.xy_m[CURRENT + 1..];
        let up = Heuristic
            .react(&case, PlanKind::Conservative, &plan, seed_with_coin(true))
            .unwrap();
        let down = Heuristic
            .react(&case, PlanKind::Conservative, &plan, seed_with_coin(false))
            .unwrap();
        // The log reaches the crossing 40 m away at 10 m/s after 4 s: its 40th step (index 39).
        assert_eq!(arrival_step(log), 39);
        assert!(arrival_step(&up) < 39, "{}", arrival_step(&up));
        assert!(arrival_step(&down) > 39, "{}", arrival_step(&down));
        // Both stay on the logged path (y = 0), keep one point per future step and respect the
        // plans' acceleration limits, reaching 12 and 8 m/s.
        for out in [&up, &down] {
            assert_eq!(out.len(), 80);
            assert!(out.iter().all(|p| p[1].abs() < 1e-4));
            let v = speeds_mps(case.object.xy_m[CURRENT], out);
            assert!(
                v.windows(2).all(|w| (w[1] - w[0]) / STEP_S <= 2.87 + 1e-2
                    && (w[1] - w[0]) / STEP_S >= -4.05 - 1e-2)
            );
        }
        let v_up = speeds_mps(case.object.xy_m[CURRENT], &up);
        let v_down = speeds_mps(case.object.xy_m[CURRENT], &down);
        assert!((v_up[79] - 12.0).abs() < 1e-2 && (v_down[79] - 8.0).abs() < 1e-2);
    }

    #[test]
    fn one_coin_per_case_whatever_the_plan_order() {
        let case = crossing_case();
        let plan = logged_plan(&case);
        for seed in 0..50 {
            let first = Heuristic
                .react(&case, PlanKind::Conservative, &plan, seed)
                .unwrap();
            for p in PlanKind::ALL {
                Heuristic.react(&case, p, &plan, seed).unwrap();
            }
            let again = Heuristic
                .react(&case, PlanKind::Conservative, &plan, seed)
                .unwrap();
            assert_eq!(first, again);
        }
    }
}
