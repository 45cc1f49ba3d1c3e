//! What a closed-loop run does, checked once: a planning task, a positive replan interval, the
//! planner and how the other agents move.

use std::fmt;
use std::str::FromStr;

use planner::{Task, TaskUtility};
use reactors::ReactorKind;
use scenarios::case_map::MapBudget;
use serde::{Deserialize, Serialize};

use crate::engine::evaluate::EvalSettings;
use crate::{Error, Result};

/// Default replan interval, s (the 1 s: 10 steps at 10 Hz).
pub const DEFAULT_REPLAN_S: f32 = 1.0;

/// Which planner drives the ego (`--planner`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlannerKind {
    /// The paper's: 0.8x / 1.0x / 1.2x the logged progress, the task utility's argmax.
    Paper,
    /// After PDM-Closed (Dauner et al. 2023): IDM proposals at several target speeds (a stop
    /// among them) and lateral offsets, scored by nuPlan's closed-loop score against the
    /// forecasts, with an emergency brake ([`super::policy::pdm`]).
    Pdm,
}

/// How the case's other agents move (`--others`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OthersMode {
    /// They replay their logs (non-reactive, nuPlan's CLS-NR); the object ignores them.
    Log,
    /// They drive IDM along their logged paths, following whoever is ahead of them and
    /// yielding to the ego as the object does (reactive, nuPlan's CLS-R); the object follows
    /// them too.
    Idm,
}

macro_rules! named_choice {
    ($ty:ident, $what:literal, $expected:literal, $($variant:ident => $name:literal),+) => {
        impl $ty {
            /// Every choice, in declaration order.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),+];

            /// The name on the command line and in results.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }

        impl FromStr for $ty {
            type Err = String;

            fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
                $ty::ALL
                    .iter()
                    .copied()
                    .find(|k| k.name() == s)
                    .ok_or_else(|| format!("unknown {} `{s}` (expected one of: {})", $what, $expected))
            }
        }
    };
}

named_choice!(PlannerKind, "planner", "paper, pdm", Paper => "paper", Pdm => "pdm");
named_choice!(OthersMode, "others mode", "log, idm", Log => "log", Idm => "idm");

/// What a closed-loop run does. It can only be made by [`RolloutSettings::new`], which checks
/// what every rollout needs, so a rollout never checks again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutSettings {
    task: Task,
    reactor: ReactorKind,
    seed: u64,
    replan_s: f32,
    planner: PlannerKind,
    others: OthersMode,
}

impl RolloutSettings {
    /// The settings of a run of `task` (planning or altruistic: the warning task chooses no
    /// plan to drive) against `reactor` with the run's `seed`, replanning every `replan_s`
    /// seconds (a positive number; rounded to whole steps, at least one), with the paper's
    /// planner and log-replaying others ([`RolloutSettings::with`] picks others).
    pub fn new(task: Task, reactor: ReactorKind, seed: u64, replan_s: f32) -> Result<Self> {
        if !task.is_planning() {
            return Err(Error::NotPlanning(task));
        }
        if !(replan_s.is_finite() && replan_s > 0.0) {
            return Err(Error::ReplanInterval(replan_s));
        }
        Ok(Self {
            task,
            reactor,
            seed,
            replan_s,
            planner: PlannerKind::Paper,
            others: OthersMode::Log,
        })
    }

    /// The same settings with `planner` driving the ego and the others moving as `others`
    /// says.
    pub fn with(self, planner: PlannerKind, others: OthersMode) -> Self {
        Self {
            planner,
            others,
            ..self
        }
    }

    /// The planning task whose utility picks the paper's plan (planning or altruistic).
    pub fn task(&self) -> Task {
        self.task
    }

    /// The object's reactor (IDM or log replay; the heuristic refuses each case).
    pub fn reactor(&self) -> ReactorKind {
        self.reactor
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Time between replans, s.
    pub fn replan_s(&self) -> f32 {
        self.replan_s
    }

    /// The planner.
    pub fn planner(&self) -> PlannerKind {
        self.planner
    }

    /// How the other agents move.
    pub fn others(&self) -> OthersMode {
        self.others
    }

    /// The budget the cases' maps are read within: the rollout score's drivable-area and
    /// driving-direction terms read the lanes (for either planner, so their scores compare),
    /// and so do the PDM planner's lateral offsets and its scorer.
    pub fn map_budget(&self) -> MapBudget {
        MapBudget::default()
    }

    /// The task's plan utility.
    pub fn utility(&self) -> Box<dyn TaskUtility + Send + Sync> {
        self.task
            .plan_utility()
            .expect("RolloutSettings::new admits planning tasks only")
    }

    /// The open-loop settings of the same task, reactor and seed (predictors are built from
    /// them).
    pub fn eval_settings(&self) -> EvalSettings {
        EvalSettings {
            task: self.task,
            reactor: self.reactor,
            seed: self.seed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choices_parse_and_print_their_names() {
        for &k in PlannerKind::ALL {
            assert_eq!(k.name().parse::<PlannerKind>(), Ok(k));
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{k}\""));
        }
        for &k in OthersMode::ALL {
            assert_eq!(k.to_string().parse::<OthersMode>(), Ok(k));
        }
        assert_eq!(
            "PDM".parse::<PlannerKind>().unwrap_err(),
            "unknown planner `PDM` (expected one of: paper, pdm)"
        );
    }
}
