//! Batches: examples stacked into f32 CPU tensors, each built from one host buffer (one copy per
//! tensor, none per step), and [`TrainExample`], the kinds of example a trainer batches.
//!
//! Shapes (B examples, T_p observed steps, T_f future steps, N agents in the order ego, object,
//! others; N = 2 for planning):
//! - `observed_xy` [B, N, T_p, 2] (m, `[0, 0]` where invalid), `observed_valid` [B, N, T_p]
//!   (1 valid, 0 invalid).
//! - planning: `plans` and `truths` [B, 3, T_f, 2] (m, class order), `plan_start` and
//!   `object_start` [B, 2] (m), `optimal` \[B\] (u32 class index).
//! - warning: `truths` [B, T_f, N, 2] (m; axis 2 is the agent: 0 ego, 1 object, then the
//!   others), `starts` [B, N, 2] (m), `label` \[B\] (u32: 1 warn, 0 not).
//! - the vector backbone's scenes, when the model has it ([`crate::scene::scene_input`]).

use candle_core::{Device, Tensor};
use planner::Plan;

use crate::error::PredictorError;
use crate::example::{Observed, PlanExample, WarningExample};
use crate::model::{BackboneConfig, ModelConfig, ModelInput, SceneInput};
use crate::pdm_score::{PdmChecks, proposal_checks};
use crate::proposal::ProposalExample;
use crate::scene::{Scene, scene_input};

/// Observed steps of several examples as tensors: ([B, N, T_p, 2] positions, [B, N, T_p]
/// mask), N the examples' agent count (one for all).
pub fn observed_tensors(
    observed: &[(&str, &Observed)],
) -> Result<(Tensor, Tensor), PredictorError> {
    let Some((_, first)) = observed.first() else {
        return Err(PredictorError::Config {
            reason: "an empty batch".into(),
        });
    };
    let steps = first.steps();
    let agents = first.agents();
    let b = observed.len();
    let mut xy = Vec::with_capacity(b * agents * steps * 2);
    let mut valid = Vec::with_capacity(b * agents * steps);
    for (id, o) in observed {
        if o.agents() != agents {
            return Err(PredictorError::Input {
                case: (*id).to_owned(),
                reason: format!("{} agents in a batch of {agents}", o.agents()),
            });
        }
        for (pos, ok) in o.tracks() {
            if pos.len() != steps || ok.len() != steps {
                return Err(PredictorError::Input {
                    case: (*id).to_owned(),
                    reason: format!(
                        "{} observed positions and {} flags in a batch of {steps} observed steps",
                        pos.len(),
                        ok.len()
                    ),
                });
            }
            for (p, &v) in pos.iter().zip(ok.iter()) {
                let p = if v { *p } else { [0.0; 2] };
                xy.extend_from_slice(&p);
                valid.push(if v { 1.0f32 } else { 0.0 });
            }
        }
    }
    let dev = Device::Cpu;
    Ok((
        Tensor::from_vec(xy, (b, agents, steps, 2), &dev)?,
        Tensor::from_vec(valid, (b, agents, steps), &dev)?,
    ))
}

/// Appends `xy` to `out`, checking it has `steps` points.
fn push_points(
    out: &mut Vec<f32>,
    id: &str,
    what: &str,
    xy: &[[f32; 2]],
    steps: usize,
) -> Result<(), PredictorError> {
    if xy.len() != steps {
        return Err(PredictorError::Input {
            case: id.to_owned(),
            reason: format!(
                "{what}: {} points in a batch of {steps} future steps",
                xy.len()
            ),
        });
    }
    out.extend(xy.iter().flatten());
    Ok(())
}

/// `[B, 2]` tensor of points.
fn points(xy: impl Iterator<Item = [f32; 2]>) -> Result<Tensor, PredictorError> {
    let v: Vec<f32> = xy.flatten().collect();
    let b = v.len() / 2;
    Ok(Tensor::from_vec(v, (b, 2), &Device::Cpu)?)
}

/// A batch of planning examples.
#[derive(Debug, Clone)]
pub struct PlanBatch {
    /// Observed positions [B, 2, T_p, 2], m.
    pub observed_xy: Tensor,
    /// Observed validity [B, 2, T_p], 1 or 0.
    pub observed_valid: Tensor,
    /// The plans [B, 3, T_f, 2], m.
    pub plans: Tensor,
    /// The ego's current position [B, 2], m.
    pub plan_start: Tensor,
    /// The object's current position [B, 2], m.
    pub object_start: Tensor,
    /// The object's true future under each plan [B, 3, T_f, 2], m.
    pub truths: Tensor,
    /// The optimal plan's class index \[B\], u32.
    pub optimal: Tensor,
    /// The vector backbone's scenes ([`PlanBatch::with_scenes`]); `None` for the paper's.
    pub scene: Option<SceneInput>,
}

impl PlanBatch {
    /// The examples as one batch. Errors when there are none or they differ in T_p or T_f.
    pub fn new(examples: &[&PlanExample]) -> Result<Self, PredictorError> {
        let obs: Vec<(&str, &Observed)> = examples
            .iter()
            .map(|e| (e.case_id.as_str(), &e.observed))
            .collect();
        let (observed_xy, observed_valid) = observed_tensors(&obs)?;
        let steps = examples[0].truths[0].len();
        let b = examples.len();
        let mut plans = Vec::with_capacity(b * 3 * steps * 2);
        let mut truths = Vec::with_capacity(b * 3 * steps * 2);
        for e in examples {
            for i in 0..3 {
                push_points(&mut plans, &e.case_id, "plan", &e.plans[i], steps)?;
                push_points(&mut truths, &e.case_id, "truth", &e.truths[i], steps)?;
            }
            if e.optimal >= 3 {
                return Err(PredictorError::Input {
                    case: e.case_id.clone(),
                    reason: format!("optimal plan index {} is not 0, 1 or 2", e.optimal),
                });
            }
        }
        let dev = Device::Cpu;
        let optimal: Vec<u32> = examples.iter().map(|e| e.optimal as u32).collect();
        Ok(Self {
            observed_xy,
            observed_valid,
            plans: Tensor::from_vec(plans, (b, 3, steps, 2), &dev)?,
            plan_start: points(examples.iter().map(|e| e.plan_start_xy_m))?,
            object_start: points(examples.iter().map(|e| e.object_start_xy_m))?,
            truths: Tensor::from_vec(truths, (b, 3, steps, 2), &dev)?,
            optimal: Tensor::from_vec(optimal, b, &dev)?,
            scene: None,
        })
    }

    /// The batch with the scenes of `examples` (the ones it was built from) when `model` has
    /// the vector backbone; unchanged for the paper's. Errors naming the first example without
    /// a scene.
    pub fn with_scenes(
        mut self,
        examples: &[&PlanExample],
        model: &ModelConfig,
    ) -> Result<Self, PredictorError> {
        if let BackboneConfig::Vector(v) = &model.backbone {
            let scenes = scenes_of(examples.iter().map(|e| (e.case_id.as_str(), &e.scene)))?;
            let plans: Vec<Vec<&[[f32; 2]]>> = examples
                .iter()
                .map(|e| e.plans.iter().map(Vec::as_slice).collect())
                .collect();
            self.scene = Some(scene_input(&scenes, Some(&plans), v, model.observed_steps)?);
        }
        Ok(self)
    }

    /// Number of examples B.
    pub fn len(&self) -> usize {
        self.optimal.dims().first().copied().unwrap_or(0)
    }

    /// Whether the batch has no examples (never true for a built batch).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The model's input: observed steps, plans, and the object's start for the offsets.
    pub fn input(&self) -> Result<ModelInput, PredictorError> {
        planned_input(
            &self.observed_xy,
            &self.observed_valid,
            &self.plans,
            &self.object_start,
            &self.scene,
        )
    }
}

/// The model input of a batch of one object under plans: observed steps [B, 2, T_p, 2] and
/// validity, plans [B, P, T_f, 2], the object's start [B, 2] (as [B, 1, 2] for the offsets) and
/// the scenes; shared by the planning and the proposal batches.
fn planned_input(
    observed_xy: &Tensor,
    observed_valid: &Tensor,
    plans: &Tensor,
    object_start: &Tensor,
    scene: &Option<SceneInput>,
) -> Result<ModelInput, PredictorError> {
    let b = object_start.dim(0)?;
    Ok(ModelInput {
        observed_xy: observed_xy.clone(),
        observed_valid: observed_valid.clone(),
        plans: Some(plans.clone()),
        start_xy: object_start.reshape((b, 1, 2))?,
        scene: scene.clone(),
    })
}

/// The scenes of examples given as (case id, scene), or an error naming the first without.
fn scenes_of<'a>(
    examples: impl Iterator<Item = (&'a str, &'a Option<Scene>)>,
) -> Result<Vec<&'a Scene>, PredictorError> {
    examples
        .map(|(id, scene)| {
            scene.as_ref().ok_or_else(|| PredictorError::Input {
                case: id.to_owned(),
                reason: "the example has no scene, and the vector backbone reads one".into(),
            })
        })
        .collect()
}

/// The model input for one case's plans at inference: [1, P, T_f, 2] plans (P = `plans.len()`,
/// at least one, all of one length).
pub fn plan_input(
    case_id: &str,
    observed: &Observed,
    plans: &[Plan],
) -> Result<ModelInput, PredictorError> {
    let Some(first) = plans.first() else {
        return Err(PredictorError::Input {
            case: case_id.to_owned(),
            reason: "no plan to forecast under".into(),
        });
    };
    let (observed_xy, observed_valid) = observed_tensors(&[(case_id, observed)])?;
    let steps = first.xy_m.len();
    let mut xy = Vec::with_capacity(plans.len() * steps * 2);
    for (i, plan) in plans.iter().enumerate() {
        push_points(&mut xy, case_id, &format!("plan {i}"), &plan.xy_m, steps)?;
    }
    if let Some(t) = xy.iter().position(|v| !v.is_finite()) {
        return Err(PredictorError::Input {
            case: case_id.to_owned(),
            reason: format!("plan {} has a non-finite position", t / (steps * 2)),
        });
    }
    let dev = Device::Cpu;
    Ok(ModelInput {
        observed_xy,
        observed_valid,
        plans: Some(Tensor::from_vec(xy, (1, plans.len(), steps, 2), &dev)?),
        start_xy: Tensor::from_vec(observed.object_current_xy_m().to_vec(), (1, 1, 2), &dev)?,
        scene: None,
    })
}

/// The model input for one case's joint forecast at inference (every agent of `observed`).
pub fn joint_input(case_id: &str, observed: &Observed) -> Result<ModelInput, PredictorError> {
    let (observed_xy, observed_valid) = observed_tensors(&[(case_id, observed)])?;
    let starts = observed.current_xy_m();
    let n = starts.len();
    Ok(ModelInput {
        observed_xy,
        observed_valid,
        plans: None,
        start_xy: Tensor::from_vec(starts.concat(), (1, n, 2), &Device::Cpu)?,
        scene: None,
    })
}

/// A batch of warning examples.
#[derive(Debug, Clone)]
pub struct WarningBatch {
    /// Observed positions [B, N, T_p, 2], m.
    pub observed_xy: Tensor,
    /// Observed validity [B, N, T_p], 1 or 0.
    pub observed_valid: Tensor,
    /// Every agent's current position [B, N, 2], m (agent 0 the ego, 1 the object).
    pub starts: Tensor,
    /// The true futures [B, T_f, N, 2], m.
    pub truths: Tensor,
    /// The labels \[B\], u32 (1 warn).
    pub label: Tensor,
    /// The vector backbone's scenes ([`WarningBatch::with_scenes`]); `None` for the paper's.
    pub scene: Option<SceneInput>,
}

impl WarningBatch {
    /// The examples as one batch. Errors when there are none or they differ in T_p, T_f or N.
    pub fn new(examples: &[&WarningExample]) -> Result<Self, PredictorError> {
        let obs: Vec<(&str, &Observed)> = examples
            .iter()
            .map(|e| (e.case_id.as_str(), &e.observed))
            .collect();
        let (observed_xy, observed_valid) = observed_tensors(&obs)?;
        let steps = examples[0].ego_truth.len();
        let agents = examples[0].observed.agents();
        let b = examples.len();
        let mut truths = Vec::with_capacity(b * steps * agents * 2);
        let mut starts: Vec<f32> = Vec::with_capacity(b * agents * 2);
        for e in examples {
            let futures: Vec<&[[f32; 2]]> = e.truths().collect();
            if futures.len() != agents || futures.iter().any(|f| f.len() != steps) {
                return Err(PredictorError::Input {
                    case: e.case_id.clone(),
                    reason: format!(
                        "truths of {} agents with {:?} points in a batch of {agents} agents and {steps} future steps",
                        futures.len(),
                        futures.iter().map(|f| f.len()).collect::<Vec<_>>()
                    ),
                });
            }
            for t in 0..steps {
                for f in &futures {
                    truths.extend_from_slice(&f[t]);
                }
            }
            starts.extend(e.observed.current_xy_m().iter().flatten());
        }
        let dev = Device::Cpu;
        let label: Vec<u32> = examples.iter().map(|e| u32::from(e.label)).collect();
        Ok(Self {
            observed_xy,
            observed_valid,
            starts: Tensor::from_vec(starts, (b, agents, 2), &dev)?,
            truths: Tensor::from_vec(truths, (b, steps, agents, 2), &dev)?,
            label: Tensor::from_vec(label, b, &dev)?,
            scene: None,
        })
    }

    /// The batch with the scenes of `examples` (the ones it was built from) when `model` has
    /// the vector backbone; unchanged for the paper's. Errors naming the first example without
    /// a scene.
    pub fn with_scenes(
        mut self,
        examples: &[&WarningExample],
        model: &ModelConfig,
    ) -> Result<Self, PredictorError> {
        if let BackboneConfig::Vector(v) = &model.backbone {
            let scenes = scenes_of(examples.iter().map(|e| (e.case_id.as_str(), &e.scene)))?;
            self.scene = Some(scene_input(&scenes, None, v, model.observed_steps)?);
        }
        Ok(self)
    }

    /// Number of examples B.
    pub fn len(&self) -> usize {
        self.label.dims().first().copied().unwrap_or(0)
    }

    /// Whether the batch has no examples (never true for a built batch).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The model's input: observed steps and every agent's start for the offsets.
    pub fn input(&self) -> Result<ModelInput, PredictorError> {
        Ok(ModelInput {
            observed_xy: self.observed_xy.clone(),
            observed_valid: self.observed_valid.clone(),
            plans: None,
            start_xy: self.starts.clone(),
            scene: self.scene.clone(),
        })
    }
}

/// A batch of proposal examples ([`ProposalExample`]), padded to P proposals each: a case's
/// proposal count differs (6 on the route alone, 18 where the lanes cover the ego), so each
/// example is padded to the batch's largest count by repeating its last proposal, and the
/// padding counts in neither loss term.
#[derive(Debug, Clone)]
pub struct ProposalBatch {
    /// Observed positions [B, 2, T_p, 2], m.
    pub observed_xy: Tensor,
    /// Observed validity [B, 2, T_p].
    pub observed_valid: Tensor,
    /// The proposals [B, P, T_f, 2], m (padded with each example's last).
    pub plans: Tensor,
    /// The object's current position [B, 2], m.
    pub object_start: Tensor,
    /// The object's true futures under the real proposals, relative to its start, [R, T_f, 2],
    /// m (R real proposals in all, in example then proposal order).
    pub truths: Tensor,
    /// Row of each real proposal in the flattened [B P] proposals \[R\], u32.
    pub real_rows: Tensor,
    /// 0 for a real proposal, -1e4 for padding [B, P] (added to the scores in L_task).
    pub padding: Tensor,
    /// The scorer's checks, relative to the object's start.
    pub checks: PdmChecks,
    /// The best proposal \[B\], u32.
    pub best: Tensor,
    /// The vector backbone's scenes; `None` for the paper's.
    pub scene: Option<SceneInput>,
}

impl ProposalBatch {
    /// The examples as one batch. Errors when there are none or they differ in T_p or T_f.
    pub fn new(examples: &[&ProposalExample]) -> Result<Self, PredictorError> {
        let obs: Vec<(&str, &Observed)> = examples
            .iter()
            .map(|e| (e.case_id.as_str(), &e.observed))
            .collect();
        let (observed_xy, observed_valid) = observed_tensors(&obs)?;
        let b = examples.len();
        let p = examples
            .iter()
            .map(|e| e.proposals.len())
            .max()
            .unwrap_or(1);
        let steps = examples[0].truths[0].len();
        let (mut plans, mut truths): (Vec<f32>, Vec<f32>) = (vec![], vec![]);
        let (mut rows, mut padding): (Vec<u32>, Vec<f32>) = (vec![], vec![]);
        let mut per_example = Vec::with_capacity(b);
        for (i, e) in examples.iter().enumerate() {
            if e.truths[0].len() != steps {
                return Err(PredictorError::Input {
                    case: e.case_id.clone(),
                    reason: format!("{} future steps in a batch of {steps}", e.truths[0].len()),
                });
            }
            let o = e.object_start_xy_m;
            let mut checks = Vec::with_capacity(p);
            for j in 0..p {
                let real = j < e.proposals.len();
                let q = j.min(e.proposals.len() - 1);
                plans.extend(e.proposals[q].iter().flatten());
                padding.push(if real { 0.0f32 } else { -1e4 });
                let g = &e.geometry[q];
                let fixed = if real {
                    [g.multiplier, g.progress_m, g.comfort]
                } else {
                    [0.0; 3]
                };
                checks.push((proposal_checks(g, o, e.step_s, e.passed), fixed));
                if real {
                    rows.push((i * p + j) as u32);
                    truths.extend(e.truths[j].iter().flat_map(|x| [x[0] - o[0], x[1] - o[1]]));
                }
            }
            per_example.push(checks);
        }
        let half: Vec<[f32; 2]> = examples.iter().map(|e| e.half_sum_m).collect();
        let dev = Device::Cpu;
        let r = rows.len();
        Ok(Self {
            observed_xy,
            observed_valid,
            plans: Tensor::from_vec(plans, (b, p, steps, 2), &dev)?,
            object_start: points(examples.iter().map(|e| e.object_start_xy_m))?,
            truths: Tensor::from_vec(truths, (r, steps, 2), &dev)?,
            real_rows: Tensor::from_vec(rows, r, &dev)?,
            padding: Tensor::from_vec(padding, (b, p), &dev)?,
            checks: PdmChecks::new(&per_example, &half)?,
            best: Tensor::from_vec(
                examples.iter().map(|e| e.best as u32).collect::<Vec<u32>>(),
                b,
                &dev,
            )?,
            scene: None,
        })
    }

    /// The batch with the scenes of `examples` when `model` has the vector backbone.
    pub fn with_scenes(
        mut self,
        examples: &[&ProposalExample],
        model: &ModelConfig,
    ) -> Result<Self, PredictorError> {
        if let BackboneConfig::Vector(v) = &model.backbone {
            let p = self.plans.dim(1)?;
            let scenes = scenes_of(examples.iter().map(|e| (e.case_id.as_str(), &e.scene)))?;
            let plans: Vec<Vec<&[[f32; 2]]>> = examples
                .iter()
                .map(|e| {
                    (0..p)
                        .map(|j| e.proposals[j.min(e.proposals.len() - 1)].as_slice())
                        .collect()
                })
                .collect();
            self.scene = Some(scene_input(&scenes, Some(&plans), v, model.observed_steps)?);
        }
        Ok(self)
    }

    /// Number of examples B.
    pub fn len(&self) -> usize {
        self.best.dims().first().copied().unwrap_or(0)
    }

    /// Whether the batch has no examples (never true for a built batch).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The model's input: observed steps, proposals, and the object's start.
    pub fn input(&self) -> Result<ModelInput, PredictorError> {
        planned_input(
            &self.observed_xy,
            &self.observed_valid,
            &self.plans,
            &self.object_start,
            &self.scene,
        )
    }
}

/// A batch of either kind.
#[derive(Debug, Clone)]
pub enum Batch {
    /// Planning examples.
    Plan(PlanBatch),
    /// Warning examples.
    Warning(WarningBatch),
    /// Examples for the `pdm` planner's proposals.
    Proposal(Box<ProposalBatch>),
}

impl Batch {
    /// Number of examples B.
    pub fn len(&self) -> usize {
        match self {
            Batch::Plan(b) => b.len(),
            Batch::Warning(b) => b.len(),
            Batch::Proposal(b) => b.len(),
        }
    }

    /// Whether the batch has no examples (never true for a built batch).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The model's input.
    pub fn input(&self) -> Result<ModelInput, PredictorError> {
        match self {
            Batch::Plan(b) => b.input(),
            Batch::Warning(b) => b.input(),
            Batch::Proposal(b) => b.input(),
        }
    }
}

/// An example the trainer can batch: [`PlanExample`] (planning tasks) or [`WarningExample`]
/// (warning).
pub trait TrainExample: Sync {
    /// Whether the example is for the joint (warning) model.
    const JOINT: bool;

    /// Case id.
    fn case_id(&self) -> &str;

    /// Number of observed steps T_p.
    fn observed_steps(&self) -> usize;

    /// Number of future steps T_f.
    fn future_steps(&self) -> usize;

    /// Number of agents the model encodes (2 for planning; all of a joint example's).
    fn agents(&self) -> usize {
        2
    }

    /// Whether the example carries the vector backbone's scene.
    fn has_scene(&self) -> bool;

    /// The examples as one batch of tensors for `model` (with their scenes for the vector
    /// backbone). Errors when they are empty, differ in T_p or T_f, or lack a scene the model
    /// reads.
    fn batch(examples: &[&Self], model: &ModelConfig) -> Result<Batch, PredictorError>;
}

impl TrainExample for PlanExample {
    const JOINT: bool = false;

    fn case_id(&self) -> &str {
        &self.case_id
    }

    fn observed_steps(&self) -> usize {
        self.observed.steps()
    }

    fn future_steps(&self) -> usize {
        self.truths[0].len()
    }

    fn has_scene(&self) -> bool {
        self.scene.is_some()
    }

    fn batch(examples: &[&Self], model: &ModelConfig) -> Result<Batch, PredictorError> {
        Ok(Batch::Plan(
            PlanBatch::new(examples)?.with_scenes(examples, model)?,
        ))
    }
}

impl TrainExample for WarningExample {
    const JOINT: bool = true;

    fn case_id(&self) -> &str {
        &self.case_id
    }

    fn observed_steps(&self) -> usize {
        self.observed.steps()
    }

    fn future_steps(&self) -> usize {
        self.ego_truth.len()
    }

    fn agents(&self) -> usize {
        self.observed.agents()
    }

    fn has_scene(&self) -> bool {
        self.scene.is_some()
    }

    fn batch(examples: &[&Self], model: &ModelConfig) -> Result<Batch, PredictorError> {
        Ok(Batch::Warning(
            WarningBatch::new(examples)?.with_scenes(examples, model)?,
        ))
    }
}

impl TrainExample for ProposalExample {
    const JOINT: bool = false;

    fn case_id(&self) -> &str {
        &self.case_id
    }

    fn observed_steps(&self) -> usize {
        self.observed.steps()
    }

    fn future_steps(&self) -> usize {
        self.truths[0].len()
    }

    fn has_scene(&self) -> bool {
        self.scene.is_some()
    }

    fn batch(examples: &[&Self], model: &ModelConfig) -> Result<Batch, PredictorError> {
        Ok(Batch::Proposal(Box::new(
            ProposalBatch::new(examples)?.with_scenes(examples, model)?,
        )))
    }
}
