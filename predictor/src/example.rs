//! Training examples: what the model sees (the observed steps, the plans) and what it is scored
//! against (the object's true future under each plan and the optimal plan; or the true joint
//! future and the warning label). The caller (the engine) runs the reactors; the constructors
//! here take a [`Case`], its plans and the reactor's truths and check them once.
//!
//! All positions are f32 in the case frame, m. Observed trajectories have T_p =
//! `case.current + 1` steps (11 in WOMD), the current one last; futures have T_f =
//! `case.future_steps()` points (80 in WOMD), steps `current + 1 ..= end`.

use planner::{Plan, TaskUtility, WarningUtility};
use scenarios::case::{Case, CaseAgent, PlanKind};

use crate::error::PredictorError;
use crate::scene::Scene;

/// One further agent's observed positions, steps `0 ..= current`.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservedTrack {
    /// Observed positions (T_p), m; `[0, 0]` where `valid` is false.
    pub xy_m: Vec<[f32; 2]>,
    /// Whether each observed step is valid.
    pub valid: Vec<bool>,
}

/// The ego's and the object's observed positions, steps `0 ..= current`, and those of any
/// further agents of a joint (warning) model.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    /// The ego's observed positions (T_p), m; `[0, 0]` where `ego_valid` is false.
    pub ego_xy_m: Vec<[f32; 2]>,
    /// Whether each of the ego's observed steps is valid.
    pub ego_valid: Vec<bool>,
    /// The object's observed positions (T_p), m; `[0, 0]` where `object_valid` is false.
    pub object_xy_m: Vec<[f32; 2]>,
    /// Whether each of the object's observed steps is valid.
    pub object_valid: Vec<bool>,
    /// Further agents (the first of `case.others`), for a joint model of more than two.
    pub others: Vec<ObservedTrack>,
}

impl Observed {
    /// The observed steps of the ego and the object of `case`. Errors when an agent has fewer
    /// steps than `current + 1`, is invalid at the current step, or has a valid position that
    /// is not finite. Invalid positions are stored as `[0, 0]` (the model masks them).
    pub fn from_case(case: &Case) -> Result<Self, PredictorError> {
        Self::of_agents(case, 2)
    }

    /// The observed steps of `agents` agents of `case` (at least 2): the ego, the object and
    /// the first `agents - 2` of `case.others` (the nearest). Errors as
    /// [`Observed::from_case`], or when the case has fewer others.
    pub fn of_agents(case: &Case, agents: usize) -> Result<Self, PredictorError> {
        let (ego_xy_m, ego_valid) = observed_of(case, &case.ego, "ego")?;
        let (object_xy_m, object_valid) = observed_of(case, &case.object, "object")?;
        let wanted = agents.saturating_sub(2);
        if case.others.len() < wanted {
            return Err(PredictorError::Input {
                case: case.id.clone(),
                reason: format!(
                    "a joint model of {agents} agents needs {wanted} other agents; the case has {}",
                    case.others.len()
                ),
            });
        }
        let others = case.others[..wanted]
            .iter()
            .map(|a| {
                observed_of(case, a, "other agent")
                    .map(|(xy_m, valid)| ObservedTrack { xy_m, valid })
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            ego_xy_m,
            ego_valid,
            object_xy_m,
            object_valid,
            others,
        })
    }

    /// Number of agents: the ego, the object and the others.
    pub fn agents(&self) -> usize {
        2 + self.others.len()
    }

    /// Every agent's (positions, validity), the ego first, then the object and the others.
    pub fn tracks(&self) -> impl Iterator<Item = (&[[f32; 2]], &[bool])> {
        [
            (self.ego_xy_m.as_slice(), self.ego_valid.as_slice()),
            (self.object_xy_m.as_slice(), self.object_valid.as_slice()),
        ]
        .into_iter()
        .chain(
            self.others
                .iter()
                .map(|o| (o.xy_m.as_slice(), o.valid.as_slice())),
        )
    }

    /// Every agent's position at the current (last observed) step, m, in [`Observed::tracks`]
    /// order.
    pub fn current_xy_m(&self) -> Vec<[f32; 2]> {
        self.tracks()
            .map(|(xy, _)| xy.last().copied().unwrap_or([0.0; 2]))
            .collect()
    }

    /// Number of observed steps T_p.
    pub fn steps(&self) -> usize {
        self.ego_xy_m.len()
    }

    /// The ego's position at the current (last observed) step, m.
    pub fn ego_current_xy_m(&self) -> [f32; 2] {
        self.ego_xy_m.last().copied().unwrap_or([0.0; 2])
    }

    /// The object's position at the current (last observed) step, m.
    pub fn object_current_xy_m(&self) -> [f32; 2] {
        self.object_xy_m.last().copied().unwrap_or([0.0; 2])
    }
}

fn observed_of(
    case: &Case,
    agent: &CaseAgent,
    role: &str,
) -> Result<(Vec<[f32; 2]>, Vec<bool>), PredictorError> {
    let steps = case.current + 1;
    let bad = |reason: String| PredictorError::Input {
        case: case.id.clone(),
        reason: format!("{role} track {}: {reason}", agent.track_id),
    };
    if agent.xy_m.len() < steps || agent.valid.len() < steps {
        return Err(bad(format!(
            "{} positions and {} validity flags, fewer than the {steps} observed steps",
            agent.xy_m.len(),
            agent.valid.len()
        )));
    }
    if !agent.valid[case.current] {
        return Err(bad("invalid at the current step".into()));
    }
    let mut xy = Vec::with_capacity(steps);
    for t in 0..steps {
        let p = agent.xy_m[t];
        if agent.valid[t] {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(bad(format!("non-finite position at observed step {t}")));
            }
            xy.push(p);
        } else {
            xy.push([0.0; 2]);
        }
    }
    Ok((xy, agent.valid[..steps].to_vec()))
}

/// Checks that `xy` has `steps` finite points.
fn check_future(
    case_id: &str,
    what: &str,
    xy: &[[f32; 2]],
    steps: usize,
) -> Result<(), PredictorError> {
    let bad = |reason: String| PredictorError::Input {
        case: case_id.to_owned(),
        reason: format!("{what}: {reason}"),
    };
    if xy.len() != steps {
        return Err(bad(format!("{} points, expected {steps}", xy.len())));
    }
    match xy
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        Some(t) => Err(bad(format!("non-finite position at future step {t}"))),
        None => Ok(()),
    }
}

/// One planning example: the observed case, the three plans and the object's true future under
/// each (paper, Sec. V-A; DESIGN "The evaluation loop", steps 2-4).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanExample {
    /// Case id.
    pub case_id: String,
    /// The observed steps.
    pub observed: Observed,
    /// The ego's plans in class order (conservative, normal, aggressive), T_f points each, m.
    pub plans: [Vec<[f32; 2]>; 3],
    /// The ego's position at the current step, where every plan starts, m.
    pub plan_start_xy_m: [f32; 2],
    /// The object's position at the current step, m.
    pub object_start_xy_m: [f32; 2],
    /// The object's true future under each plan (the reactor's answer), T_f points each, m.
    pub truths: [Vec<[f32; 2]>; 3],
    /// The optimal plan's class index (0 conservative, 1 normal, 2 aggressive).
    pub optimal: usize,
    /// What the vector backbone reads of the case ([`PlanExample::with_scene`]); `None` for
    /// the paper backbone.
    pub scene: Option<Scene>,
}

impl PlanExample {
    /// An example of `case` with its `plans` (class order, as [`planner::plan_candidates`] gives
    /// them), the object's true futures `truths[i]` under `plans[i]`, and the `optimal` plan's
    /// index. Errors when the plans are out of class order, a plan or truth does not have
    /// `case.future_steps()` finite points, `optimal` is not 0, 1 or 2, or the observed steps
    /// are unusable ([`Observed::from_case`]).
    pub fn new(
        case: &Case,
        plans: &[Plan; 3],
        truths: [Vec<[f32; 2]>; 3],
        optimal: usize,
    ) -> Result<Self, PredictorError> {
        let observed = Observed::from_case(case)?;
        let steps = case.future_steps();
        for (i, (plan, kind)) in plans.iter().zip(PlanKind::ALL).enumerate() {
            if plan.kind != kind {
                return Err(PredictorError::Input {
                    case: case.id.clone(),
                    reason: format!("plan {i} is {:?}, out of class order", plan.kind),
                });
            }
            check_future(&case.id, &format!("plan {i}"), &plan.xy_m, steps)?;
            check_future(
                &case.id,
                &format!("truth under plan {i}"),
                &truths[i],
                steps,
            )?;
        }
        if optimal >= 3 {
            return Err(PredictorError::Input {
                case: case.id.clone(),
                reason: format!("optimal plan index {optimal} is not 0, 1 or 2"),
            });
        }
        let start = plans[0].start_xy_m;
        if !(start[0].is_finite() && start[1].is_finite()) {
            return Err(PredictorError::Input {
                case: case.id.clone(),
                reason: "plan start is not finite".into(),
            });
        }
        Ok(Self {
            case_id: case.id.clone(),
            object_start_xy_m: observed.object_current_xy_m(),
            observed,
            plans: [0, 1, 2].map(|i| plans[i].xy_m.clone()),
            plan_start_xy_m: start,
            truths,
            optimal,
            scene: None,
        })
    }

    /// The example with the scene of its case, for the vector backbone.
    pub fn with_scene(mut self, scene: Scene) -> Self {
        self.scene = Some(scene);
        self
    }

    /// [`PlanExample::new`] with the optimal plan found by `utility` on the truths
    /// ([`planner::optimal_plan`]: the argmax of the true utilities, ties to the lower class).
    pub fn labelled(
        case: &Case,
        plans: &[Plan; 3],
        truths: [Vec<[f32; 2]>; 3],
        utility: &dyn TaskUtility,
    ) -> Result<Self, PredictorError> {
        let observed = Observed::from_case(case)?;
        let optimal = planner::optimal_plan(
            utility,
            plans,
            observed.object_current_xy_m(),
            [&truths[0][..], &truths[1][..], &truths[2][..]],
        )?;
        Self::new(case, plans, truths, optimal.kind as usize)
    }
}

/// One warning example: the observed case, the true joint future and whether to warn (paper,
/// Sec. IV-B; the label is [`WarningUtility::near_collision_any`] of the true futures). With
/// more than two agents (the paper's appendix), the others are the case's nearest.
#[derive(Debug, Clone, PartialEq)]
pub struct WarningExample {
    /// Case id.
    pub case_id: String,
    /// The observed steps (every agent of the example).
    pub observed: Observed,
    /// The ego's true future, T_f points, m.
    pub ego_truth: Vec<[f32; 2]>,
    /// The object's true future, T_f points, m.
    pub object_truth: Vec<[f32; 2]>,
    /// The other agents' true futures (their logs), T_f points each, m.
    pub others_truth: Vec<Vec<[f32; 2]>>,
    /// Whether the ego's true future comes closer than d_warn to any other's (1 = warn).
    pub label: bool,
    /// What the vector backbone reads of the case ([`WarningExample::with_scene`]); `None`
    /// for the paper backbone.
    pub scene: Option<Scene>,
}

impl WarningExample {
    /// An example of `case` with the true futures of the ego, the object and the first
    /// `others_truth.len()` of `case.others`, and a given `label`. Errors when a future does
    /// not have `case.future_steps()` finite points or the observed steps are unusable.
    pub fn new(
        case: &Case,
        ego_truth: Vec<[f32; 2]>,
        object_truth: Vec<[f32; 2]>,
        others_truth: Vec<Vec<[f32; 2]>>,
        label: bool,
    ) -> Result<Self, PredictorError> {
        let observed = Observed::of_agents(case, 2 + others_truth.len())?;
        let steps = case.future_steps();
        check_future(&case.id, "ego truth", &ego_truth, steps)?;
        check_future(&case.id, "object truth", &object_truth, steps)?;
        for (i, t) in others_truth.iter().enumerate() {
            check_future(&case.id, &format!("other agent {i} truth"), t, steps)?;
        }
        Ok(Self {
            case_id: case.id.clone(),
            observed,
            ego_truth,
            object_truth,
            others_truth,
            label,
            scene: None,
        })
    }

    /// The example with the scene of its case, for the vector backbone.
    pub fn with_scene(mut self, scene: Scene) -> Self {
        self.scene = Some(scene);
        self
    }

    /// [`WarningExample::new`] of the pair alone, labelled by `utility`
    /// ([`WarningUtility::near_collision`]).
    pub fn labelled(
        case: &Case,
        ego_truth: Vec<[f32; 2]>,
        object_truth: Vec<[f32; 2]>,
        utility: &WarningUtility,
    ) -> Result<Self, PredictorError> {
        let label = utility.near_collision(&ego_truth, &object_truth)?;
        Self::new(case, ego_truth, object_truth, Vec::new(), label)
    }

    /// The example of the logged futures of `case` (the warning task's truth: the ego drives
    /// as logged and the object is not asked to react), labelled by `utility`. Errors when the
    /// case's agents are not valid at every future step, or as [`WarningExample::new`].
    pub fn from_log(case: &Case, utility: &WarningUtility) -> Result<Self, PredictorError> {
        let future = |agent: &CaseAgent, role: &str| {
            let start = case.current + 1;
            match (agent.xy_m.get(start..), agent.valid.get(start..)) {
                (Some(xy), Some(valid)) if valid.len() == xy.len() && valid.iter().all(|&v| v) => {
                    Ok(xy.to_vec())
                }
                _ => Err(PredictorError::Input {
                    case: case.id.clone(),
                    reason: format!("{role}: logged future not valid at every step"),
                }),
            }
        };
        let ego = future(&case.ego, "ego")?;
        let object = future(&case.object, "object")?;
        Self::labelled(case, ego, object, utility)
    }

    /// Every agent's true future, in [`Observed::tracks`] order.
    pub fn truths(&self) -> impl Iterator<Item = &[[f32; 2]]> {
        [self.ego_truth.as_slice(), self.object_truth.as_slice()]
            .into_iter()
            .chain(self.others_truth.iter().map(Vec::as_slice))
    }
}
