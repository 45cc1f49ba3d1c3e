//! The training loss (paper, Eqs. for L, L_acc and L_task): `L = L_acc + alpha L_task`.
//!
//! - `L_acc = -log w_k* + ||x^(k*) - x||` (m), with k* the sample whose distance from the
//!   truth is smallest by the same norm (winner takes all; k* is an index, so no gradient
//!   flows through the choice). The norm is [`AccNorm`]: by default the paper's, over the whole
//!   trajectory, `||x^(k) - x||_2 = sqrt(sum_t ||x_t^(k) - x_t||^2)` (for the joint warning
//!   model the sum runs over every step of every agent); or, as a documented option, the mean
//!   per-step distance `mean_t ||x_t^(k) - x_t||` that earlier versions used, about
//!   `1/sqrt(T_f)` of the paper's scale (1/9 at T_f = 80), which makes a given alpha weigh the
//!   task loss about 9 times more. For planning tasks each plan's forecast is scored against
//!   the object's true future under that plan, and the loss is averaged over examples and
//!   plans.
//! - Planning tasks: `L_task = -softmax(u / tau)[optimal]`, the softmax over the three plans'
//!   predicted utilities ([`crate::soft_utility::plan_utilities`]).
//! - Warning: `L_task = -softmax([u_W(not warn), u_W(warn)] / tau)[label]` with the smooth
//!   `u_W(warn) = sum_k w_k sigmoid(d_warn - min_t ||x_ego,t - x_obj,t||)` and `u_W(not warn)
//!   = 1 - u_W(warn)`; class 1 is "warn".
//!
//! Both terms are averaged over the batch. The temperature tau is an extension (DESIGN
//! "Pitfalls": utilities in metres saturate the softmax); tau = 1 is the paper's loss.
//!
//! Utility noise (the paper's robustness study, Sec. V-B "Robustness to noisy utilities"):
//! with [`LossConfig::utility_noise`] F > 0 and a noise generator, every estimated utility u
//! in L_task becomes `u + F |u| z` with z ~ N(0, 1) drawn per example and class (and |u| held
//! constant for the gradient), so its standard deviation is F times its magnitude. Validation
//! losses are computed without noise.

use std::fmt;
use std::str::FromStr;

use candle_core::{D, Tensor};
use planner::Task;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::batch::{Batch, PlanBatch, ProposalBatch, WarningBatch};
use crate::error::PredictorError;
use crate::model::ModelOutput;
use crate::nn::distance_ops::{Reduce, reduced_distance};
use crate::pdm_score::{PDM_SIGMOID_WIDTH_M, PDM_TEMPERATURE, soft_pdm_scores};
use crate::soft_utility::{UtilityParams, plan_utilities, warn_utility};

/// The norm of L_acc's displacement term (and of the winner-takes-all choice of k*); its name
/// (`trajectory`, `mean`) is the same in serde, [`FromStr`] and [`fmt::Display`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccNorm {
    /// The paper's `||x^(k) - x||_2` over the whole trajectory: the square root of the sum over
    /// steps (and agents) of squared distances, m.
    #[default]
    Trajectory,
    /// The mean over steps (and agents) of the per-step distance, m: about 1/sqrt(T) of the
    /// paper's scale. Checkpoints written before the norm was recorded used it.
    Mean,
}

impl AccNorm {
    /// Both norms, the default first.
    pub const ALL: [AccNorm; 2] = [AccNorm::Trajectory, AccNorm::Mean];

    /// `trajectory` or `mean`.
    pub fn name(self) -> &'static str {
        match self {
            AccNorm::Trajectory => "trajectory",
            AccNorm::Mean => "mean",
        }
    }

    /// The norm of sidecars that do not record one: they were trained with the mean.
    pub fn legacy() -> Self {
        AccNorm::Mean
    }

    fn reduce(self) -> Reduce {
        match self {
            AccNorm::Trajectory => Reduce::Trajectory,
            AccNorm::Mean => Reduce::Mean,
        }
    }
}

impl fmt::Display for AccNorm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for AccNorm {
    type Err = PredictorError;

    /// Parses `trajectory` or `mean` (exactly).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        AccNorm::ALL
            .into_iter()
            .find(|n| n.name() == s)
            .ok_or_else(|| PredictorError::Config {
                reason: format!("unknown L_acc norm {s:?}: expected trajectory or mean"),
            })
    }
}

/// The loss's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossConfig {
    /// The task whose utility L_task uses.
    pub task: Task,
    /// The norm of L_acc (paper: [`AccNorm::Trajectory`]).
    pub acc_norm: AccNorm,
    /// Weight alpha of L_task (paper: 20; 0 gives TAP, the task-agnostic baseline).
    pub alpha: f64,
    /// Softmax temperature tau over the utilities (paper: 1).
    pub temperature: f64,
    /// The utilities' parameters (paper: d_safe = d_warn = 3.64 m, beta = 5).
    pub params: UtilityParams,
    /// Standard deviation of the Gaussian noise added to each estimated utility in L_task, as a
    /// fraction of the utility's magnitude (paper's robustness study: up to 0.25; 0: none).
    pub utility_noise: f64,
}

/// The loss terms of a batch as scalar tensors (`total` carries the gradient).
#[derive(Debug, Clone)]
pub struct LossTerms {
    /// L = L_acc + alpha L_task.
    pub total: Tensor,
    /// L_acc, m (plus the -log w term).
    pub acc: Tensor,
    /// L_task, in [-1, 0].
    pub task: Tensor,
}

impl LossTerms {
    /// The terms as numbers.
    pub fn values(&self) -> Result<LossValues, PredictorError> {
        let v = |t: &Tensor| -> Result<f64, PredictorError> {
            Ok(f64::from(
                t.to_dtype(candle_core::DType::F32)?.to_scalar::<f32>()?,
            ))
        };
        Ok(LossValues {
            total: v(&self.total)?,
            acc: v(&self.acc)?,
            task: v(&self.task)?,
        })
    }
}

/// Loss terms as numbers: one batch's, or a mean over examples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LossValues {
    /// L = L_acc + alpha L_task.
    pub total: f64,
    /// L_acc.
    pub acc: f64,
    /// L_task.
    pub task: f64,
}

/// Winner-takes-all L_acc over N forecasts of K samples with M points each (M = T A: every
/// step of every predicted agent): samples N K M points (read row-major as [N, K, M, 2]),
/// log-weights [N, K], truths N M points -> scalar (mean over N). Each sample's distance from
/// the truth, and so the choice of k*, is by `norm`.
pub fn accuracy_loss(
    samples: &Tensor,
    log_weights: &Tensor,
    truths: &Tensor,
    points: usize,
    norm: AccNorm,
) -> candle_core::Result<Tensor> {
    let (n, k) = log_weights.dims2()?;
    // Each sample's distance from the truth over its steps and agents: [N, K].
    let distance = reduced_distance(samples, truths, [n, k, points], norm.reduce())?;
    let best = distance.detach().argmin_keepdim(D::Minus1)?;
    let distance_best = distance.gather(&best, D::Minus1)?;
    let log_w_best = log_weights.gather(&best, D::Minus1)?;
    (distance_best - log_w_best)?.mean_all()
}

/// `u + fraction |u| z` with z ~ N(0, 1) from `rng`, one draw per element of `utilities`
/// (row-major); |u| carries no gradient. Without a generator or with fraction 0, `u` itself.
pub fn perturb_utilities(
    utilities: &Tensor,
    fraction: f64,
    rng: Option<&mut ChaCha8Rng>,
) -> candle_core::Result<Tensor> {
    let Some(rng) = rng.filter(|_| fraction > 0.0) else {
        return Ok(utilities.clone());
    };
    let z: Vec<f32> = (0..utilities.elem_count())
        .map(|_| rng.sample::<f32, _>(StandardNormal))
        .collect();
    let z = Tensor::from_vec(z, utilities.shape(), utilities.device())?;
    let scale = (utilities.detach().abs()? * fraction)?;
    utilities + (scale * z)?
}

/// `-mean_b softmax(utilities_b / tau)[label_b]`: utilities [B, C], labels \[B\] (u32).
pub fn task_loss(
    utilities: &Tensor,
    labels: &Tensor,
    temperature: f64,
) -> candle_core::Result<Tensor> {
    let r = candle_nn::ops::softmax(&(utilities / temperature)?, D::Minus1)?;
    r.gather(&labels.unsqueeze(1)?, D::Minus1)?
        .mean_all()?
        .neg()
}

/// L, L_acc and L_task of the model's `output` on `batch`; `noise` draws the utility noise
/// (training with [`LossConfig::utility_noise`] > 0; `None` for none). Errors when the batch's
/// kind does not match the task (warning examples for a planning task, or the reverse) or
/// shapes differ.
pub fn loss(
    cfg: &LossConfig,
    output: &ModelOutput,
    batch: &Batch,
    noise: Option<&mut ChaCha8Rng>,
) -> Result<LossTerms, PredictorError> {
    let (acc, task) = match (batch, cfg.task) {
        (Batch::Plan(b), Task::Planning | Task::Altruistic) => plan_terms(cfg, output, b, noise)?,
        (Batch::Warning(b), Task::Warning) => warning_terms(cfg, output, b, noise)?,
        (Batch::Proposal(b), Task::Planning) => proposal_terms(cfg, output, b, noise)?,
        (_, task) => {
            return Err(PredictorError::Config {
                reason: format!("the {task} task cannot be trained on this kind of example"),
            });
        }
    };
    let total = if cfg.alpha == 0.0 {
        acc.clone()
    } else {
        (&acc + (&task * cfg.alpha)?)?
    };
    let task = if cfg.alpha == 0.0 {
        task.detach()
    } else {
        task
    };
    Ok(LossTerms { total, acc, task })
}

/// The six dimensions of the model's offsets [B, P, K, T, A, 2].
fn dims6(xy: &Tensor) -> Result<[usize; 6], PredictorError> {
    <[usize; 6]>::try_from(xy.dims()).map_err(|_| PredictorError::Config {
        reason: format!(
            "model offsets have shape {:?}, expected 6 dimensions",
            xy.dims()
        ),
    })
}

/// `points` (B examples of any number of [x, y] points) minus each example's `origin`
/// [B, 2], on the host: these are data without a gradient, and candle's broadcast kernel
/// walks such two-element rows one at a time.
fn minus_origin(points: &Tensor, origin: &Tensor) -> Result<Tensor, PredictorError> {
    let mut v = points.flatten_all()?.to_vec1::<f32>()?;
    let o = origin.flatten_all()?.to_vec1::<f32>()?;
    let per_example = v.len() / (o.len() / 2).max(1);
    for (block, o) in v.chunks_exact_mut(per_example).zip(o.chunks_exact(2)) {
        for p in block.chunks_exact_mut(2) {
            p[0] -= o[0];
            p[1] -= o[1];
        }
    }
    Ok(Tensor::from_vec(v, points.shape(), points.device())?)
}

fn plan_terms(
    cfg: &LossConfig,
    output: &ModelOutput,
    batch: &PlanBatch,
    noise: Option<&mut ChaCha8Rng>,
) -> Result<(Tensor, Tensor), PredictorError> {
    // Offsets [B, P, K, T, 1, 2] from the object's start; the truths and plans are moved into
    // that frame (the utilities and distances are translation-invariant).
    let [b, p, k, t, a, _] = dims6(&output.offsets_m)?;
    if a != 1 || p != 3 {
        return Err(PredictorError::Config {
            reason: format!(
                "planning loss needs 3 plans of the object alone, got {p} plans of {a} agents"
            ),
        });
    }
    let truths = minus_origin(&batch.truths, &batch.object_start)?;
    let plans = minus_origin(&batch.plans, &batch.object_start)?;
    let plan_start = (&batch.plan_start - &batch.object_start)?;
    let object_start = batch.object_start.zeros_like()?;
    let log_w = output.log_weights()?;
    let acc = accuracy_loss(
        &output.offsets_m,
        &log_w.reshape((b * p, k))?,
        &truths,
        t,
        cfg.acc_norm,
    )?;
    let u = plan_utilities(
        cfg.task,
        &cfg.params,
        &plans,
        &plan_start,
        &object_start,
        &output.offsets_m,
        &output.weights()?,
    )?;
    let u = perturb_utilities(&u, cfg.utility_noise, noise)?;
    let task = task_loss(&u, &batch.optimal, cfg.temperature)?;
    Ok((acc, task))
}

fn warning_terms(
    cfg: &LossConfig,
    output: &ModelOutput,
    batch: &WarningBatch,
    noise: Option<&mut ChaCha8Rng>,
) -> Result<(Tensor, Tensor), PredictorError> {
    // Offsets [B, 1, K, T, A (ego, object, others), 2] from each agent's own start.
    let [b, p, k, t, a, _] = dims6(&output.offsets_m)?;
    if a < 2 || p != 1 {
        return Err(PredictorError::Config {
            reason: format!("warning loss needs joint samples of 2 or more agents, got {p} x {a}"),
        });
    }
    let offsets = output.offsets_m.reshape((b, k, t, a, 2))?;
    let truths = batch
        .truths
        .broadcast_sub(&batch.starts.reshape((b, 1, a, 2))?)?;
    let log_w = output.log_weights()?.squeeze(1)?;
    let acc = accuracy_loss(&offsets, &log_w, &truths, t * a, cfg.acc_norm)?;
    // Every agent's offsets are from its own start: the ego's position relative to object j's
    // start is its offset plus the gap between the starts.
    let ego_start = batch.starts.narrow(1, 0, 1)?;
    let gaps = ego_start.broadcast_sub(&batch.starts.narrow(1, 1, a - 1)?)?;
    let w = output.weights()?.squeeze(1)?;
    let warn = warn_utility(&offsets, &gaps, &w, cfg.params.d_warn_m, true)?;
    let not_warn = (warn.ones_like()? - &warn)?;
    let u = Tensor::stack(&[&not_warn, &warn], 1)?;
    let u = perturb_utilities(&u, cfg.utility_noise, noise)?;
    let task = task_loss(&u, &batch.label, cfg.temperature)?;
    Ok((acc, task))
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

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn winner_takes_all_by_hand() {
        // N = 1, K = 2, T = 2, A = 1. Truth (0,0), (1,0). Sample 0 off by (0,1) at both steps:
        // ADE 1. Sample 1 off by (0,3) and (0,4): ADE 3.5. k* = 0 with w = (0.25, 0.75):
        // L_acc = -ln 0.25 + 1 = 1.3862944 + 1 = 2.3862944.
        let dev = Device::Cpu;
        let samples = Tensor::new(&[[[0f32, 1.0], [1.0, 1.0]], [[0.0, 3.0], [1.0, 4.0]]], &dev)
            .unwrap()
            .reshape((1, 2, 2, 1, 2))
            .unwrap();
        let log_w = Tensor::new(&[[0.25f32.ln(), 0.75f32.ln()]], &dev).unwrap();
        let truth = Tensor::new(&[[0f32, 0.0], [1.0, 0.0]], &dev)
            .unwrap()
            .reshape((1, 2, 1, 2))
            .unwrap();
        let l = |norm| {
            accuracy_loss(&samples, &log_w, &truth, 2, norm)
                .unwrap()
                .to_scalar::<f32>()
                .unwrap()
        };
        assert!((l(AccNorm::Mean) - 2.386_294_4).abs() < 1e-5);
        // The paper's norm: sample 0 is sqrt(1 + 1) = 1.4142136 from the truth, sample 1
        // sqrt(9 + 16) = 5; k* = 0 again: -ln 0.25 + 1.4142136 = 2.8005080.
        assert!((l(AccNorm::Trajectory) - 2.800_508).abs() < 1e-5);
    }

    #[test]
    fn the_norm_also_picks_the_winner() {
        // T = 2. Sample 0 off by 0 then 4 (mean 2, norm 4); sample 1 off by 2.5 and 2.5 (mean
        // 2.5, norm 3.5355339). The mean picks sample 0, the paper's norm sample 1; equal
        // weights 0.5: L = ln 2 + 2 = 2.6931472 (mean), ln 2 + 3.5355339 = 4.2286811 (norm).
        let dev = Device::Cpu;
        let samples = Tensor::new(&[[[0f32, 0.0], [0.0, 4.0]], [[0.0, 2.5], [0.0, 2.5]]], &dev)
            .unwrap()
            .reshape((1, 2, 2, 1, 2))
            .unwrap();
        let log_w = Tensor::new(&[[0.5f32.ln(), 0.5f32.ln()]], &dev).unwrap();
        let truth = Tensor::zeros((1, 2, 1, 2), candle_core::DType::F32, &dev).unwrap();
        let l = |norm| {
            accuracy_loss(&samples, &log_w, &truth, 2, norm)
                .unwrap()
                .to_scalar::<f32>()
                .unwrap()
        };
        assert!((l(AccNorm::Mean) - 2.693_147_2).abs() < 1e-5);
        assert!((l(AccNorm::Trajectory) - 4.228_681).abs() < 1e-5);
    }

    #[test]
    fn norm_names_round_trip() {
        for n in AccNorm::ALL {
            assert_eq!(n.to_string().parse::<AccNorm>().unwrap(), n);
            assert_eq!(serde_json::to_string(&n).unwrap(), format!("\"{n}\""));
        }
        assert_eq!(AccNorm::default(), AccNorm::Trajectory);
        assert!("Mean".parse::<AccNorm>().is_err());
    }

    #[test]
    fn task_loss_by_hand() {
        // Utilities (0, 1, 2), optimal 2: softmax = e^2 / (1 + e + e^2) = 0.6652410;
        // with tau = 2: e^1 / (1 + e^0.5 + e^1) = 0.5064804. L_task is the negative.
        let dev = Device::Cpu;
        let u = Tensor::new(&[[0f32, 1.0, 2.0]], &dev).unwrap();
        let label = Tensor::new(&[2u32], &dev).unwrap();
        let l1 = task_loss(&u, &label, 1.0)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        let l2 = task_loss(&u, &label, 2.0)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert!((l1 + 0.665_241).abs() < 1e-6, "{l1}");
        assert!((l2 + 0.506_480_4).abs() < 1e-6, "{l2}");
    }

    #[test]
    fn utility_noise_has_the_asked_spread() {
        use rand::SeedableRng;
        // 30,000 utilities of 2.0 with F = 0.25: the noisy values have mean 2 and standard
        // deviation 0.25 * 2 = 0.5; the sample mean's standard error is 0.5 / sqrt(30000) =
        // 0.003, so 0.02 is more than 6 standard errors.
        let dev = Device::Cpu;
        let u = Tensor::full(2f32, (10_000, 3), &dev).unwrap();
        let draw = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            perturb_utilities(&u, 0.25, Some(&mut rng))
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        };
        let v = draw(3);
        let mean = v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64;
        let var = v
            .iter()
            .map(|&x| (f64::from(x) - mean).powi(2))
            .sum::<f64>()
            / v.len() as f64;
        assert!((mean - 2.0).abs() < 0.02, "{mean}");
        assert!((var.sqrt() - 0.5).abs() < 0.01, "{}", var.sqrt());
        assert_eq!(v, draw(3));
        assert_ne!(v, draw(4));
        // No generator, or F = 0: the utilities themselves.
        let same = perturb_utilities(&u, 0.0, Some(&mut ChaCha8Rng::seed_from_u64(3))).unwrap();
        assert_eq!(same.to_vec2::<f32>().unwrap(), u.to_vec2::<f32>().unwrap());
        let same = perturb_utilities(&u, 0.25, None).unwrap();
        assert_eq!(same.to_vec2::<f32>().unwrap(), u.to_vec2::<f32>().unwrap());
    }
}
