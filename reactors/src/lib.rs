//! How the object agent answers an ego plan: log replay, the paper's heuristic, IDM.
//!
//! A [`Reactor`] takes a [`Case`] and one of the ego's planned futures and returns the object's
//! future under that plan: the ground truth the planning utilities score (DESIGN.md, "The
//! evaluation loop", step 3). Three implementations, one per file, picked with [`ReactorKind`]:
//!
//! - [`LogReplay`] (`log`): the logged future, whatever the plan (non-reactive).
//! - [`Heuristic`] (`heuristic`): the paper's rule (Sec. V-A "Task details"): a yielding object
//!   answers the conservative plan, a leading object the aggressive plan, by speeding up or
//!   slowing down along its own logged path, on a seeded coin.
//! - [`Idm`] (`idm`): the object follows its own logged path with the Intelligent Driver Model,
//!   treating the ego's box as its leader when it lies on that path ahead, and yielding at a
//!   crossing the ego reaches first.
//!
//! Closed-loop rollouts drive the object one step at a time instead ([`Reactor::driver`],
//! [`ObjectDriver`], module [`driver`]): log replay steps through its log, IDM is the same
//! model as its `react`, and the heuristic refuses (its rule answers a named plan over the
//! whole horizon). What a driver sees of the ego at each step is module [`ego`] ([`EgoStart`],
//! [`EgoAtStep`]), below both [`driver`] and [`idm`]; what it sees of the other road users, module
//! [`traffic`] ([`Footprint`]): an IDM driver follows any of them that is ahead on its path.
//!
//! [`idm`] is a folder by concept: `params` (IDM parameters and presets), `lane` (the
//! object's path), `leader` (the ego as leader), `crossing` (where the paths cross, who
//! arrives first), `driver` (the object one step at a time) and the reactor in its `mod.rs`.
//! Geometry (vectors, segment crossings, oriented boxes through parry2d) comes from
//! [`scenarios::geometry`].
//!
//! Every output is in the case frame, one position per future step (steps `current + 1` to the
//! end). Randomness enters only through the `case_seed` argument.

pub mod driver;
pub mod ego;
mod error;
pub mod heuristic;
pub mod idm;
pub mod log;
#[cfg(test)]
mod testing;
pub mod traffic;

use std::fmt;
use std::str::FromStr;

use scenarios::case::{Case, PlanKind};
use serde::{Deserialize, Serialize};

pub use driver::{LogDriver, ObjectDriver, drive};
pub use ego::{EgoAtStep, EgoStart, ego_along_plan};
pub use error::ReactorError;
pub use heuristic::{Heuristic, HeuristicResponse};
pub use idm::{Idm, IdmConfig, IdmParams, IdmPreset};
pub use log::LogReplay;
pub use traffic::Footprint;

/// How the object answers an ego plan.
pub trait Reactor: Send + Sync {
    /// The object's future positions under the ego plan `plan_xy_m`, case frame, m: one per
    /// future step (`case.future_steps()` points, steps `case.current + 1` to the end).
    ///
    /// `plan` names the plan (the heuristic answers by name), `plan_xy_m` is the ego's planned
    /// future (the same length as the output), and `case_seed` seeds every random choice for
    /// this case: the same seed gives the same answer, and a reactor draws the same numbers for
    /// every plan of a case.
    fn react(
        &self,
        case: &Case,
        plan: PlanKind,
        plan_xy_m: &[[f32; 2]],
        case_seed: u64,
    ) -> Result<Vec<[f32; 2]>, ReactorError>;

    /// [`Reactor::react`] to each of `plans` (kind and planned future) in order: the same
    /// answers and the same first error; a reactor may share its per-case work between the
    /// plans (IDM builds its driver once).
    fn react_each(
        &self,
        case: &Case,
        plans: &[(PlanKind, &[[f32; 2]])],
        case_seed: u64,
    ) -> Result<Vec<Vec<[f32; 2]>>, ReactorError> {
        plans
            .iter()
            .map(|&(kind, plan_xy_m)| self.react(case, kind, plan_xy_m, case_seed))
            .collect()
    }

    /// The object of `case` as a closed-loop driver ([`ObjectDriver`]), from its current step:
    /// the same behaviour as [`Reactor::react`], one step at a time against the ego's actual
    /// motion. Errors like `react`, or when the reactor has no step-by-step form.
    fn driver(&self, case: &Case, case_seed: u64) -> Result<ObjectDriver, ReactorError>;

    /// The reactor's name, as [`ReactorKind`] parses it.
    fn name(&self) -> &'static str;
}

/// The reactors, by name (serde and [`FromStr`]: `log`, `heuristic`, `idm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReactorKind {
    /// [`LogReplay`].
    Log,
    /// [`Heuristic`].
    Heuristic,
    /// [`Idm`] with BARK's parameters ([`IdmConfig::bark`]).
    Idm,
}

impl ReactorKind {
    /// All of them, in declaration order.
    pub const ALL: [ReactorKind; 3] = [ReactorKind::Log, ReactorKind::Heuristic, ReactorKind::Idm];

    /// The name serde and [`FromStr`] use.
    pub fn name(self) -> &'static str {
        match self {
            ReactorKind::Log => "log",
            ReactorKind::Heuristic => "heuristic",
            ReactorKind::Idm => "idm",
        }
    }

    /// A reactor of this kind with its default parameters.
    pub fn reactor(self) -> Box<dyn Reactor> {
        match self {
            ReactorKind::Log => Box::new(LogReplay),
            ReactorKind::Heuristic => Box::new(Heuristic),
            ReactorKind::Idm => Box::new(Idm::bark()),
        }
    }
}

impl fmt::Display for ReactorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ReactorKind {
    type Err = ReactorError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ReactorKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| ReactorError::UnknownName {
                what: "reactor",
                name: s.to_owned(),
                expected: "log, heuristic, idm",
            })
    }
}

/// Checks what every reactor relies on: a positive step period, per-step vectors of one length
/// with the current step inside them, a plan of one finite point per future step, the ego valid
/// and finite at the current step, the object valid and finite from the current step to the end.
pub fn check_inputs(case: &Case, plan_xy_m: &[[f32; 2]]) -> Result<(), ReactorError> {
    let longest = check_layout(case)?;
    check_plan(case, plan_xy_m, longest)?;
    check_states(case, longest)
}

/// [`check_inputs`] of another plan of a case that passed it with one: only what depends on the
/// plan (the case's states are checked once per case, not once per plan).
pub(crate) fn check_another_plan(case: &Case, plan_xy_m: &[[f32; 2]]) -> Result<(), ReactorError> {
    let longest = check_layout(case)?;
    check_plan(case, plan_xy_m, longest)
}

/// The step period and the layout of the per-step vectors; their length.
fn check_layout(case: &Case) -> Result<usize, ReactorError> {
    let case_id = || case.id.clone();
    if !(case.step_s.is_finite() && case.step_s > 0.0) {
        return Err(ReactorError::StepPeriod {
            case_id: case_id(),
            step_s: case.step_s,
        });
    }
    let (ego, object) = (&case.ego, &case.object);
    let ego_steps = ego
        .xy_m
        .len()
        .min(ego.valid.len())
        .min(ego.heading_rad.len());
    let object_steps = object
        .xy_m
        .len()
        .min(object.valid.len())
        .min(object.heading_rad.len());
    let longest = [&ego.valid, &object.valid]
        .iter()
        .map(|v| v.len())
        .chain([ego.xy_m.len(), object.xy_m.len()])
        .chain([ego.heading_rad.len(), object.heading_rad.len()])
        .max()
        .unwrap_or(0);
    if ego_steps != longest || object_steps != longest || case.current >= longest {
        return Err(ReactorError::Layout {
            case_id: case_id(),
            ego_steps,
            object_steps,
            current: case.current,
        });
    }
    Ok(longest)
}

/// A plan of one finite point per future step of a case `longest` steps long.
fn check_plan(case: &Case, plan_xy_m: &[[f32; 2]], longest: usize) -> Result<(), ReactorError> {
    let case_id = || case.id.clone();
    let expected = longest - case.current - 1;
    if plan_xy_m.len() != expected {
        return Err(ReactorError::PlanLength {
            case_id: case_id(),
            expected,
            got: plan_xy_m.len(),
        });
    }
    if let Some(step) = plan_xy_m.iter().position(|p| !finite(p)) {
        return Err(ReactorError::NonFinite {
            case_id: case_id(),
            what: "plan",
            step,
        });
    }
    Ok(())
}

/// The ego valid and finite at the current step, the object from the current step to the end.
fn check_states(case: &Case, longest: usize) -> Result<(), ReactorError> {
    let case_id = || case.id.clone();
    let (ego, object) = (&case.ego, &case.object);
    if !ego.valid[case.current] {
        return Err(ReactorError::InvalidStep {
            case_id: case_id(),
            agent: "ego",
            step: case.current,
        });
    }
    if !finite(&ego.xy_m[case.current]) {
        return Err(ReactorError::NonFinite {
            case_id: case_id(),
            what: "ego",
            step: case.current,
        });
    }
    for step in case.current..longest {
        if !object.valid[step] {
            return Err(ReactorError::InvalidStep {
                case_id: case_id(),
                agent: "object",
                step,
            });
        }
        if !finite(&object.xy_m[step]) {
            return Err(ReactorError::NonFinite {
                case_id: case_id(),
                what: "object",
                step,
            });
        }
    }
    Ok(())
}

/// Whether both coordinates are finite.
fn finite(p: &[f32; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// The object's logged future (steps `current + 1` to the end); call after [`check_inputs`].
fn logged_future(case: &Case) -> Vec<[f32; 2]> {
    case.object.xy_m[case.current + 1..].to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::crossing_case;

    #[test]
    fn kinds_parse_and_print_their_names() {
        for kind in ReactorKind::ALL {
            assert_eq!(kind.name().parse::<ReactorKind>(), Ok(kind));
            assert_eq!(kind.to_string(), kind.name());
            assert_eq!(kind.reactor().name(), kind.name());
            let json = serde_json::to_string(&kind).unwrap();
            assert_eq!(json, format!("\"{}\"", kind.name()));
            assert_eq!(serde_json::from_str::<ReactorKind>(&json).unwrap(), kind);
        }
        let err = "IDM".parse::<ReactorKind>().unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown reactor `IDM` (expected one of: log, heuristic, idm)"
        );
    }

    #[test]
    fn bad_inputs_are_errors_for_every_reactor() {
        let case = crossing_case();
        let plan = case.ego.xy_m[case.current + 1..].to_vec();
        for kind in ReactorKind::ALL {
            let r = kind.reactor();
            let short = r.react(&case, PlanKind::Normal, &plan[1..], 0);
            assert!(matches!(
                short,
                Err(ReactorError::PlanLength {
                    expected: 80,
                    got: 79,
                    ..
                })
            ));
            let mut nan = plan.clone();
            nan[5][1] = f32::NAN;
            assert!(matches!(
                r.react(&case, PlanKind::Normal, &nan, 0),
                Err(ReactorError::NonFinite {
                    what: "plan",
                    step: 5,
                    ..
                })
            ));
            let mut past_end = case.clone();
            past_end.current = 91;
            assert!(matches!(
                r.react(&past_end, PlanKind::Normal, &plan, 0),
                Err(ReactorError::Layout { .. })
            ));
            let mut ragged = case.clone();
            ragged.object.valid.pop();
            assert!(matches!(
                r.react(&ragged, PlanKind::Normal, &plan, 0),
                Err(ReactorError::Layout { .. })
            ));
            let mut invalid = case.clone();
            invalid.object.valid[40] = false;
            assert!(matches!(
                r.react(&invalid, PlanKind::Normal, &plan, 0),
                Err(ReactorError::InvalidStep {
                    agent: "object",
                    step: 40,
                    ..
                })
            ));
            let mut step = case.clone();
            step.step_s = 0.0;
            assert!(matches!(
                r.react(&step, PlanKind::Normal, &plan, 0),
                Err(ReactorError::StepPeriod { .. })
            ));
        }
        // The error names the case last.
        let err = LogReplay
            .react(&case, PlanKind::Normal, &plan[..3], 0)
            .unwrap_err();
        assert!(err.to_string().ends_with("(case crossing)"), "{err}");
    }

    #[test]
    fn a_case_with_no_future_gives_an_empty_answer() {
        // 11 observed steps and nothing after them: every reactor answers with no points.
        let mut case = crossing_case();
        case.current = 90;
        for kind in ReactorKind::ALL {
            let out = kind.reactor().react(&case, PlanKind::Normal, &[], 0);
            assert_eq!(out, Ok(Vec::new()), "{kind}");
        }
    }
}
