//! Training examples for the `pdm` planner: a case with the planner's proposals at its start,
//! the object's true future under each (the reactor's answer, as the planner's oracle runs the
//! world), what the scorer knows of each proposal ([`ProposalGeometry`]) and the best proposal
//! under the true futures; their batches and loss terms (L_acc over every real proposal, L_task
//! the softmax of [`soft_pdm_scores`] over the proposals at the best one).
//!
//! A case's proposal count differs (6 on the route alone, 18 where the lanes cover the ego):
//! a batch pads each example to its largest count by repeating its last proposal, and the
//! padding counts in neither loss term.

use candle_core::{Device, Tensor};
use rand_chacha::ChaCha8Rng;
use scenarios::case::Case;

use crate::batch::{Batch, TrainExample, observed_tensors};
use crate::error::PredictorError;
use crate::example::Observed;
use crate::loss::{LossConfig, accuracy_loss, perturb_utilities, task_loss};
use crate::model::{BackboneConfig, ModelConfig, ModelInput, ModelOutput, SceneInput};
use crate::pdm_score::{
    PDM_SIGMOID_WIDTH_M, PDM_TEMPERATURE, PdmChecks, ProposalGeometry, overlaps_now,
    proposal_checks, soft_pdm_scores, soft_pdm_scores_of,
};
use crate::scene::{Scene, scene_input};

/// One example for the `pdm` planner (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct ProposalExample {
    /// Case id.
    pub case_id: String,
    /// The observed steps.
    pub observed: Observed,
    /// The proposals, T_f points each (case frame), m.
    pub proposals: Vec<Vec<[f32; 2]>>,
    /// What the scorer knows of each proposal.
    pub geometry: Vec<ProposalGeometry>,
    /// The object's position at the current step, m.
    pub object_start_xy_m: [f32; 2],
    /// The object's true future under each proposal, T_f points each, m.
    pub truths: Vec<Vec<[f32; 2]>>,
    /// Half extents of the ego's and the object's boxes, summed, m.
    pub half_sum_m: [f32; 2],
    /// Whether the object overlaps the ego now (the scorer passes it over).
    pub passed: bool,
    /// The step, s.
    pub step_s: f32,
    /// The best proposal under the true futures (the planner's choice with the oracle).
    pub best: usize,
    /// What the vector backbone reads of the case; `None` for the paper backbone.
    pub scene: Option<Scene>,
}

impl ProposalExample {
    /// An example of `case` with its `proposals` (T_f points each), their `geometry`, the
    /// object's true future under each and the `best` proposal's index. Errors naming the case
    /// when the counts differ, there is no proposal, a point is not finite or `best` is out of
    /// range.
    pub fn new(
        case: &Case,
        proposals: Vec<Vec<[f32; 2]>>,
        geometry: Vec<ProposalGeometry>,
        truths: Vec<Vec<[f32; 2]>>,
        best: usize,
    ) -> Result<Self, PredictorError> {
        let observed = Observed::from_case(case)?;
        let bad = |reason: String| PredictorError::Input {
            case: case.id.clone(),
            reason,
        };
        let n = proposals.len();
        if n == 0 || geometry.len() != n || truths.len() != n || best >= n {
            return Err(bad(format!(
                "{n} proposals, {} geometries, {} truths, best {best}",
                geometry.len(),
                truths.len()
            )));
        }
        let steps = case.future_steps();
        for (i, (p, t)) in proposals.iter().zip(&truths).enumerate() {
            let finite = |v: &[[f32; 2]]| v.iter().flatten().all(|x| x.is_finite());
            if p.len() != steps || t.len() != steps || !finite(p) || !finite(t) {
                return Err(bad(format!(
                    "proposal {i} or its truth is not {steps} finite points"
                )));
            }
        }
        let object_start = observed.object_current_xy_m();
        let ego_half = [0.5 * case.ego.length_m, 0.5 * case.ego.width_m];
        let object_half = [0.5 * case.object.length_m, 0.5 * case.object.width_m];
        Ok(Self {
            case_id: case.id.clone(),
            passed: overlaps_now(&geometry[0], ego_half, object_start, object_half),
            observed,
            proposals,
            geometry,
            object_start_xy_m: object_start,
            truths,
            half_sum_m: [ego_half[0] + object_half[0], ego_half[1] + object_half[1]],
            step_s: case.step_s,
            best,
            scene: None,
        })
    }

    /// The example with the scene of its case, for the vector backbone.
    pub fn with_scene(mut self, scene: Scene) -> Self {
        self.scene = Some(scene);
        self
    }
}

/// A batch of proposal examples, padded to P proposals each.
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
        let starts: Vec<f32> = examples.iter().flat_map(|e| e.object_start_xy_m).collect();
        Ok(Self {
            observed_xy,
            observed_valid,
            plans: Tensor::from_vec(plans, (b, p, steps, 2), &dev)?,
            object_start: Tensor::from_vec(starts, (b, 2), &dev)?,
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
            let mut scenes = Vec::with_capacity(examples.len());
            for e in examples {
                scenes.push(e.scene.as_ref().ok_or_else(|| PredictorError::Input {
                    case: e.case_id.clone(),
                    reason: "the example has no scene, and the vector backbone reads one".into(),
                })?);
            }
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
        let b = self.len();
        Ok(ModelInput {
            observed_xy: self.observed_xy.clone(),
            observed_valid: self.observed_valid.clone(),
            plans: Some(self.plans.clone()),
            start_xy: self.object_start.reshape((b, 1, 2))?,
            scene: self.scene.clone(),
        })
    }
}

/// L_acc (winner takes all over the real proposals) and L_task (`-softmax(score /
/// `[`PDM_TEMPERATURE`]`)[best]`, the surrogate's scores at [`PDM_SIGMOID_WIDTH_M`], the
/// utility noise of `cfg` added) of `output` on `batch`.
pub fn proposal_terms(
    cfg: &LossConfig,
    output: &ModelOutput,
    batch: &ProposalBatch,
    noise: Option<&mut ChaCha8Rng>,
) -> Result<(Tensor, Tensor), PredictorError> {
    let dims = output.offsets_m.dims().to_vec();
    let [b, p, k, t, a, _] =
        <[usize; 6]>::try_from(dims.as_slice()).map_err(|_| PredictorError::Config {
            reason: format!("model offsets have shape {dims:?}, expected 6 dimensions"),
        })?;
    if a != 1 || p != batch.plans.dim(1)? {
        return Err(PredictorError::Config {
            reason: format!(
                "proposal loss needs the object under each of the batch's proposals, got {p} x {a}"
            ),
        });
    }
    let log_w = output.log_weights()?.reshape((b * p, k))?;
    let offsets = output.offsets_m.reshape((b * p, k, t, 2))?;
    let acc = accuracy_loss(
        &offsets.index_select(&batch.real_rows, 0)?,
        &log_w.index_select(&batch.real_rows, 0)?,
        &batch.truths,
        t,
        cfg.acc_norm,
    )?;
    let scores = soft_pdm_scores(
        &batch.checks,
        &output.offsets_m,
        &output.weights()?,
        PDM_SIGMOID_WIDTH_M,
    )?;
    let scores = perturb_utilities(&scores, cfg.utility_noise, noise)?;
    let task = task_loss(&(scores + &batch.padding)?, &batch.best, PDM_TEMPERATURE)?;
    Ok((acc, task))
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

/// The index of the largest of `scores` (the first of equals, as the planner's argmax).
pub fn argmax(scores: &[f64]) -> usize {
    let mut best = 0;
    for (i, s) in scores.iter().enumerate() {
        if *s > scores[best] {
            best = i;
        }
    }
    best
}

/// The surrogate's scores of one example's proposals under its true futures (one sample each,
/// weight 1) at a sigmoid of `width_m`.
pub fn true_soft_scores(e: &ProposalExample, width_m: f64) -> Result<Vec<f64>, PredictorError> {
    let batch = ProposalBatch::new(&[e])?;
    let o = e.object_start_xy_m;
    let samples: Vec<Vec<Vec<[f32; 2]>>> = e
        .truths
        .iter()
        .map(|t| vec![t.iter().map(|x| [x[0] - o[0], x[1] - o[1]]).collect()])
        .collect();
    let weights = vec![vec![1.0]; e.truths.len()];
    Ok(soft_pdm_scores_of(
        &batch.checks,
        &samples,
        &weights,
        width_m,
    )?)
}
