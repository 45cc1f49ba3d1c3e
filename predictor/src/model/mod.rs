//! The TIP/TAP model (paper, Sec. IV "Approach" and Sec. V-A "Model details"): a state encoder,
//! a task-information encoder (planning tasks only) and a trajectory decoder.
//!
//! - State encoder, per agent (ego, object, and for a joint model of N > 2 agents the N - 2
//!   nearest others): each observed position goes through Linear(2 -> H) + ReLU + dropout, the
//!   encodings of invalid steps are set to zero (the paper's zero-masking), and an LSTM(H -> H)
//!   runs over the T_p steps; the final hidden states are concatenated (h_S, N H). One
//!   encoder's weights serve every agent (the paper's "for each agent i"; the concatenation
//!   order keeps who is who), so all run as one batch.
//! - Task encoder (planning): the plan, T_f x 2 positions flattened, through Linear(2 T_f -> H)
//!   + ReLU + dropout (h_V).
//! - Decoder: the paper's "two-layer MLP with 32 neurons": Linear(in -> H) + ReLU, then the
//!   output layer Linear(H -> K T_f A 2 + K), stored as two blocks (`decoder.traj`, K T_f A 2
//!   outputs, and `decoder.logits`, K outputs: one linear layer, split so that neither block
//!   needs slicing), read as K trajectories of A agents (A = 1, the object; A = N, every
//!   agent jointly, for warning) and K logits whose softmax gives the weights.
//!
//! Positions are predicted as offsets from each agent's current position: the decoder's output
//! for step t is `x_t - x_0` (m, case frame); [`ModelOutput::xy_m`] adds `x_0` back, so an
//! untrained model predicts that everyone stays put rather than sits at the frame's origin. The
//! loss works on the offsets directly (moving the small truths and plans instead of the big
//! sample tensor). Inputs are case-frame positions in m, as the paper normalises them (no
//! further scaling).
//!
//! H = 32 and dropout 0.1 are the paper's values ([`ModelConfig::paper`]).

use candle_core::{D, Tensor};
use candle_nn::VarBuilder;
use planner::Task;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::PredictorError;
use crate::nn::layers::{Linear, dropout, dropout_mask};
use crate::nn::lstm::Lstm;

/// What the decoder predicts, and from what.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Head {
    /// The object's future conditioned on a plan (planning tasks): the state encoder reads the
    /// ego and the object, the task encoder the plan.
    Plan,
    /// The joint future of the ego, the object and `agents - 2` others (the case's nearest),
    /// without a plan (warning).
    Joint {
        /// Agents N, the ego and the object included (paper: 2; its appendix: 4).
        agents: usize,
    },
}

impl Head {
    /// The paper's head for `task`: [`Head::Plan`] for the planning tasks, the pair's
    /// [`Head::Joint`] for warning.
    pub fn of_task(task: Task) -> Self {
        match task {
            Task::Planning | Task::Altruistic => Head::Plan,
            Task::Warning => Head::Joint { agents: 2 },
        }
    }

    /// Whether a model with this head serves `task` (plans for the planning tasks, joint
    /// samples for warning).
    pub fn serves(self, task: Task) -> bool {
        matches!(
            (self, task),
            (Head::Plan, Task::Planning | Task::Altruistic) | (Head::Joint { .. }, Task::Warning)
        )
    }

    /// Number of predicted agents A: 1 (the object) for [`Head::Plan`], N for [`Head::Joint`].
    pub fn predicted_agents(self) -> usize {
        match self {
            Head::Plan => 1,
            Head::Joint { agents } => agents,
        }
    }

    /// Number of agents the state encoder reads: 2 (ego, object) for [`Head::Plan`], N for
    /// [`Head::Joint`].
    pub fn encoded_agents(self) -> usize {
        match self {
            Head::Plan => 2,
            Head::Joint { agents } => agents,
        }
    }

    /// `planning` or `joint`, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Head::Plan => "planning",
            Head::Joint { .. } => "joint",
        }
    }
}

/// The model's shape. Serialised into every checkpoint's sidecar (in the sidecar's own form:
/// `joint` and `joint_agents` stand for the head).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "ModelConfigWire", into = "ModelConfigWire")]
pub struct ModelConfig {
    /// Number of trajectory samples K (paper: 6).
    pub k: usize,
    /// Width H of every hidden layer and of the LSTM (paper: 32).
    pub hidden: usize,
    /// Observed steps T_p, the current one included (WOMD: 11).
    pub observed_steps: usize,
    /// Future steps T_f (WOMD: 80).
    pub future_steps: usize,
    /// What the decoder predicts: the object under a plan, or several agents jointly.
    pub head: Head,
    /// Dropout probability after the per-step and plan encodings (paper: 0.1).
    pub dropout: f32,
}

/// [`ModelConfig`] as the sidecar stores it (the format of every checkpoint written so far):
/// `joint` for [`Head::Joint`], `joint_agents` its N (2 for [`Head::Plan`], which ignores it;
/// 2 when absent, in sidecars written before the field existed).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelConfigWire {
    k: usize,
    hidden: usize,
    observed_steps: usize,
    future_steps: usize,
    joint: bool,
    dropout: f32,
    #[serde(default = "two_agents")]
    joint_agents: usize,
}

fn two_agents() -> usize {
    2
}

impl From<ModelConfigWire> for ModelConfig {
    fn from(w: ModelConfigWire) -> Self {
        Self {
            k: w.k,
            hidden: w.hidden,
            observed_steps: w.observed_steps,
            future_steps: w.future_steps,
            head: if w.joint {
                Head::Joint {
                    agents: w.joint_agents,
                }
            } else {
                Head::Plan
            },
            dropout: w.dropout,
        }
    }
}

impl From<ModelConfig> for ModelConfigWire {
    fn from(c: ModelConfig) -> Self {
        let (joint, joint_agents) = match c.head {
            Head::Plan => (false, two_agents()),
            Head::Joint { agents } => (true, agents),
        };
        Self {
            k: c.k,
            hidden: c.hidden,
            observed_steps: c.observed_steps,
            future_steps: c.future_steps,
            joint,
            dropout: c.dropout,
            joint_agents,
        }
    }
}

impl ModelConfig {
    /// The paper's model for `task` ([`Head::of_task`]) with `k` samples: H = 32, dropout 0.1.
    pub fn paper(task: Task, k: usize, observed_steps: usize, future_steps: usize) -> Self {
        Self {
            k,
            hidden: 32,
            observed_steps,
            future_steps,
            head: Head::of_task(task),
            dropout: 0.1,
        }
    }

    /// Number of predicted agents A ([`Head::predicted_agents`]).
    pub fn agents(&self) -> usize {
        self.head.predicted_agents()
    }

    /// Number of agents the state encoder reads ([`Head::encoded_agents`]).
    pub fn encoded_agents(&self) -> usize {
        self.head.encoded_agents()
    }

    /// Checks that every size is at least 1, a joint head has at least 2 agents, and the
    /// dropout is in [0, 1).
    pub fn validate(&self) -> Result<(), PredictorError> {
        let bad = |reason: String| Err(PredictorError::Config { reason });
        if let Head::Joint { agents } = self.head
            && agents < 2
        {
            return bad(format!(
                "a joint model needs at least 2 agents, not {agents}"
            ));
        }
        if self.k == 0 || self.hidden == 0 || self.observed_steps == 0 || self.future_steps == 0 {
            return bad(format!(
                "model sizes must be >= 1: k {}, hidden {}, observed_steps {}, future_steps {}",
                self.k, self.hidden, self.observed_steps, self.future_steps
            ));
        }
        if !(self.dropout.is_finite() && (0.0..1.0).contains(&self.dropout)) {
            return bad(format!("dropout {} is not in [0, 1)", self.dropout));
        }
        Ok(())
    }
}

/// The model's input, as tensors (see [`crate::batch`] for how examples become these).
#[derive(Debug, Clone)]
pub struct ModelInput {
    /// Observed positions [B, N (ego, object, others), T_p, 2], m (N = 2 for planning).
    pub observed_xy: Tensor,
    /// Observed validity [B, N, T_p], 1 or 0 (f32).
    pub observed_valid: Tensor,
    /// Plans [B, P, T_f, 2], m (planning model); `None` for the joint model.
    pub plans: Option<Tensor>,
    /// Current positions of the predicted agents [B, A, 2], m: the origin of the offsets.
    pub start_xy: Tensor,
}

/// The model's output.
#[derive(Debug, Clone)]
pub struct ModelOutput {
    /// Predicted offsets from each agent's current position [B, P, K, T_f, A, 2], m (P = 1 for
    /// the joint model; agent 0 is the object for the planning model, agents 0 and 1 are ego
    /// and object for the joint model).
    pub offsets_m: Tensor,
    /// The agents' current positions [B, A, 2], m (the input's `start_xy`).
    pub start_xy_m: Tensor,
    /// Logits of the sample weights [B, P, K].
    pub logits: Tensor,
}

impl ModelOutput {
    /// Predicted positions [B, P, K, T_f, A, 2], m: the offsets plus the current positions.
    pub fn xy_m(&self) -> candle_core::Result<Tensor> {
        let (b, a) = (self.start_xy_m.dim(0)?, self.start_xy_m.dim(1)?);
        self.offsets_m
            .broadcast_add(&self.start_xy_m.reshape((b, 1, 1, 1, a, 2))?)
    }

    /// [`ModelOutput::xy_m`] flattened row-major, computed on the host (inference: a loop over
    /// the offsets costs less than candle's broadcast kernel and gives no graph).
    pub fn xy_m_vec(&self) -> candle_core::Result<Vec<f32>> {
        let mut xy = self.offsets_m.flatten_all()?.to_vec1::<f32>()?;
        let start = self.start_xy_m.flatten_all()?.to_vec1::<f32>()?;
        let (b, a) = (self.start_xy_m.dim(0)?, self.start_xy_m.dim(1)?);
        // Each example's block of P K T_f steps holds A points per step.
        let per_example = xy.len() / b.max(1);
        for (block, origin) in xy
            .chunks_exact_mut(per_example)
            .zip(start.chunks_exact(2 * a))
        {
            for step in block.chunks_exact_mut(2 * a) {
                for (v, o) in step.iter_mut().zip(origin) {
                    *v += o;
                }
            }
        }
        Ok(xy)
    }

    /// The weights, softmax of the logits over K [B, P, K].
    pub fn weights(&self) -> candle_core::Result<Tensor> {
        candle_nn::ops::softmax(&self.logits, D::Minus1)
    }

    /// Log-weights, log-softmax of the logits over K [B, P, K].
    pub fn log_weights(&self) -> candle_core::Result<Tensor> {
        candle_nn::ops::log_softmax(&self.logits, D::Minus1)
    }
}

/// The encoder-decoder model; weights named `state.embed`, `state.lstm`, `task.embed`,
/// `decoder.hidden`, `decoder.traj`, `decoder.logits` (each with `weight`/`bias`, the LSTM with PyTorch's
/// `weight_ih`, `weight_hh`, `bias_ih`, `bias_hh`).
#[derive(Debug, Clone)]
pub struct TipModel {
    cfg: ModelConfig,
    state_embed: Linear,
    state_lstm: Lstm,
    task_embed: Option<Linear>,
    decoder_hidden: Linear,
    decoder_traj: Linear,
    decoder_logits: Linear,
}

impl TipModel {
    /// The model of `cfg` with its weights from `vb` (a seeded initialiser for training,
    /// [`crate::nn::init::SeededInit`], or loaded tensors).
    pub fn new(cfg: &ModelConfig, vb: VarBuilder) -> Result<Self, PredictorError> {
        cfg.validate()?;
        let h = cfg.hidden;
        let state = vb.pp("state");
        let state_embed = Linear::new(2, h, state.pp("embed"))?;
        let state_lstm = Lstm::new(h, h, state.pp("lstm"))?;
        let task_embed = match cfg.head {
            Head::Plan => Some(Linear::new(
                2 * cfg.future_steps,
                h,
                vb.pp("task").pp("embed"),
            )?),
            Head::Joint { .. } => None,
        };
        // h_S of every encoded agent, and h_V of the plan for a plan head.
        let decoder_in = cfg.encoded_agents() * h
            + match cfg.head {
                Head::Plan => h,
                Head::Joint { .. } => 0,
            };
        let traj = cfg.k * cfg.future_steps * cfg.agents() * 2;
        let decoder = vb.pp("decoder");
        Ok(Self {
            cfg: cfg.clone(),
            state_embed,
            state_lstm,
            task_embed,
            decoder_hidden: Linear::new(decoder_in, h, decoder.pp("hidden"))?,
            decoder_traj: Linear::new(h, traj, decoder.pp("traj"))?,
            decoder_logits: Linear::new(h, cfg.k, decoder.pp("logits"))?,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ModelConfig {
        &self.cfg
    }

    /// Evaluation-mode forward pass (no dropout).
    pub fn forward(&self, input: &ModelInput) -> Result<ModelOutput, PredictorError> {
        self.forward_t(input, false, None)
    }

    /// Forward pass; with `train` the dropout layers are active and draw their masks from
    /// `dropout_rng` (a seeded per-batch generator; `None` turns dropout off as well).
    /// Errors when the input's shapes do not fit the configuration.
    pub fn forward_t(
        &self,
        input: &ModelInput,
        train: bool,
        dropout_rng: Option<&mut ChaCha8Rng>,
    ) -> Result<ModelOutput, PredictorError> {
        let cfg = &self.cfg;
        let (b, p) = self.check_input(input)?;
        let (h, tp, tf, a, k) = (
            cfg.hidden,
            cfg.observed_steps,
            cfg.future_steps,
            cfg.agents(),
            cfg.k,
        );
        let mut rng = if train { dropout_rng } else { None };
        // State encoder: [B, N, T_p, 2] -> [N B, T_p, H] -> masked -> LSTM -> [B, N H].
        let n = cfg.encoded_agents();
        let x = input.observed_xy.reshape((n * b, tp, 2))?;
        let e = self.state_embed.forward(&x)?.relu()?;
        let e = e.mul(&step_multipliers(
            input,
            h,
            cfg.dropout,
            rng.as_deref_mut(),
        )?)?;
        let hs = self.state_lstm.last_hidden(&e)?.reshape((b, 1, n * h))?;
        // Task encoder: [B, P, T_f, 2] -> [B, P, H]; concatenated with h_S for each plan.
        let joint_in = match (&self.task_embed, &input.plans) {
            (Some(embed), Some(plans)) => {
                let v = embed.forward(&plans.reshape((b, p, 2 * tf))?)?.relu()?;
                let v = dropout(&v, cfg.dropout, rng)?;
                Tensor::cat(&[&hs.broadcast_as((b, p, n * h))?.contiguous()?, &v], 2)?
            }
            _ => hs,
        };
        // Decoder: [B, P, in] -> [B, P, K T_f A 2] and [B, P, K].
        let d = self.decoder_hidden.forward(&joint_in)?.relu()?;
        Ok(ModelOutput {
            offsets_m: self.decoder_traj.forward_as(&d, (b, p, k, tf, a, 2))?,
            start_xy_m: input.start_xy.clone(),
            logits: self.decoder_logits.forward(&d)?,
        })
    }

    /// Checks the input's shapes against the configuration; returns (B, P).
    fn check_input(&self, input: &ModelInput) -> Result<(usize, usize), PredictorError> {
        let cfg = &self.cfg;
        let bad = |what: &str, dims: &[usize], expected: String| PredictorError::Config {
            reason: format!("model input {what} has shape {dims:?}, expected {expected}"),
        };
        let dims = input.observed_xy.dims();
        let n = cfg.encoded_agents();
        let b = match dims {
            [b, a, t, 2] if *a == n && *t == cfg.observed_steps && *b > 0 => *b,
            _ => {
                return Err(bad(
                    "observed_xy",
                    dims,
                    format!("[B, {n}, {}, 2]", cfg.observed_steps),
                ));
            }
        };
        if input.observed_valid.dims() != [b, n, cfg.observed_steps] {
            return Err(bad(
                "observed_valid",
                input.observed_valid.dims(),
                format!("[{b}, {n}, {}]", cfg.observed_steps),
            ));
        }
        if input.start_xy.dims() != [b, cfg.agents(), 2] {
            return Err(bad(
                "start_xy",
                input.start_xy.dims(),
                format!("[{b}, {}, 2]", cfg.agents()),
            ));
        }
        match (&input.plans, cfg.head) {
            (None, Head::Joint { .. }) => Ok((b, 1)),
            (Some(plans), Head::Plan) => match plans.dims() {
                [pb, p, t, 2] if *pb == b && *t == cfg.future_steps && *p > 0 => Ok((b, *p)),
                dims => Err(bad(
                    "plans",
                    dims,
                    format!("[{b}, P, {}, 2]", cfg.future_steps),
                )),
            },
            (Some(_), Head::Joint { .. }) => Err(PredictorError::Config {
                reason: "the joint (warning) model takes no plans".into(),
            }),
            (None, Head::Plan) => Err(PredictorError::Config {
                reason: "the planning model needs plans".into(),
            }),
        }
    }
}

/// The multipliers of the per-step encodings [2B, T_p, H]: the validity mask (0 for an
/// invalid step, the paper's zero-masking) times the dropout mask, built on the host as one
/// tensor, so that masking is one same-shape product in the graph (candle's broadcast
/// product walks the [.., 1] mask one element at a time, forward and backward). Dropout draws
/// one number per element in row-major order, as [`dropout`] does.
fn step_multipliers(
    input: &ModelInput,
    hidden: usize,
    p: f32,
    rng: Option<&mut ChaCha8Rng>,
) -> Result<Tensor, PredictorError> {
    let valid = input.observed_valid.flatten_all()?.to_vec1::<f32>()?;
    let n = valid.len() * hidden;
    let mut mult = dropout_mask(n, p, rng).unwrap_or_else(|| vec![1.0; n]);
    for (row, v) in mult.chunks_exact_mut(hidden).zip(&valid) {
        row.iter_mut().for_each(|m| *m *= v);
    }
    let (b, agents, tp) = input.observed_valid.dims3()?;
    Ok(Tensor::from_vec(
        mult,
        (agents * b, tp, hidden),
        input.observed_valid.device(),
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::init::{SeededInit, sorted_vars};
    use crate::nn::seed::{Stream, rng};
    use candle_core::Device;
    use candle_nn::VarMap;

    fn build(cfg: &ModelConfig) -> (VarMap, TipModel) {
        let vm = VarMap::new();
        let model = TipModel::new(cfg, SeededInit::var_builder(&vm, rng(5, Stream::Init))).unwrap();
        (vm, model)
    }

    #[test]
    fn shapes_names_and_offsets() {
        let cfg = ModelConfig::paper(Task::Planning, 6, 11, 80);
        let (vm, model) = build(&cfg);
        let names: Vec<String> = sorted_vars(&vm).unwrap().into_iter().map(|v| v.0).collect();
        assert_eq!(
            names,
            [
                "decoder.hidden.bias",
                "decoder.hidden.weight",
                "decoder.logits.bias",
                "decoder.logits.weight",
                "decoder.traj.bias",
                "decoder.traj.weight",
                "state.embed.bias",
                "state.embed.weight",
                "state.lstm.bias_hh",
                "state.lstm.bias_ih",
                "state.lstm.weight_hh",
                "state.lstm.weight_ih",
                "task.embed.bias",
                "task.embed.weight",
            ]
        );
        let dev = Device::Cpu;
        let input = ModelInput {
            observed_xy: Tensor::zeros((4, 2, 11, 2), candle_core::DType::F32, &dev).unwrap(),
            observed_valid: Tensor::ones((4, 2, 11), candle_core::DType::F32, &dev).unwrap(),
            plans: Some(Tensor::zeros((4, 3, 80, 2), candle_core::DType::F32, &dev).unwrap()),
            start_xy: Tensor::full(100f32, (4, 1, 2), &dev).unwrap(),
        };
        let out = model.forward(&input).unwrap();
        assert_eq!(out.xy_m().unwrap().dims(), &[4, 3, 6, 80, 1, 2]);
        assert_eq!(out.logits.dims(), &[4, 3, 6]);
        // Untrained offsets are small (weights within ±1/sqrt(32)): positions stay near the
        // start at (100, 100), not near the origin.
        let xy = out
            .xy_m()
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert!(xy.iter().all(|v| (v - 100.0).abs() < 10.0));
        assert_eq!(out.xy_m_vec().unwrap(), xy);
        let w = out.weights().unwrap().sum(D::Minus1).unwrap();
        for s in w.flatten_all().unwrap().to_vec1::<f32>().unwrap() {
            assert!((s - 1.0).abs() < 1e-5);
        }
        // A joint-model input is refused by the planning model.
        let joint = ModelInput {
            plans: None,
            ..input.clone()
        };
        assert!(matches!(
            model.forward(&joint),
            Err(PredictorError::Config { .. })
        ));
        let wrong_steps = ModelInput {
            plans: Some(Tensor::zeros((4, 3, 79, 2), candle_core::DType::F32, &dev).unwrap()),
            ..input
        };
        assert!(model.forward(&wrong_steps).is_err());
    }

    #[test]
    fn dropout_only_in_training_and_seeded() {
        let cfg = ModelConfig::paper(Task::Warning, 3, 5, 7);
        let (_, model) = build(&cfg);
        let dev = Device::Cpu;
        let xy: Vec<f32> = (0..2 * 2 * 5 * 2).map(|i| i as f32 * 0.3).collect();
        let input = ModelInput {
            observed_xy: Tensor::from_vec(xy, (2, 2, 5, 2), &dev).unwrap(),
            observed_valid: Tensor::ones((2, 2, 5), candle_core::DType::F32, &dev).unwrap(),
            plans: None,
            start_xy: Tensor::zeros((2, 2, 2), candle_core::DType::F32, &dev).unwrap(),
        };
        let run = |train, seed| {
            let mut r = rng(
                seed,
                Stream::Dropout {
                    epoch: 0,
                    batch: 0,
                    shard: 0,
                },
            );
            let out = model.forward_t(&input, train, Some(&mut r)).unwrap();
            assert_eq!(out.offsets_m.dims(), &[2, 1, 3, 7, 2, 2]);
            out.offsets_m
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        };
        let eval = model
            .forward(&input)
            .unwrap()
            .offsets_m
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_eq!(run(false, 1), eval);
        // Distinct starts per example and agent: the host positions equal the tensor ones.
        let shifted = ModelInput {
            start_xy: Tensor::from_vec((0..8).map(|i| i as f32 * 10.0).collect(), (2, 2, 2), &dev)
                .unwrap(),
            ..input.clone()
        };
        let out = model.forward(&shifted).unwrap();
        let tensor_xy = out
            .xy_m()
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_eq!(out.xy_m_vec().unwrap(), tensor_xy);
        assert_eq!(run(true, 1), run(true, 1));
        assert_ne!(run(true, 1), run(true, 2));
        assert_ne!(run(true, 1), eval);
    }

    #[test]
    fn a_joint_model_of_four_agents_encodes_and_predicts_all_four() {
        let cfg = ModelConfig {
            head: Head::Joint { agents: 4 },
            ..ModelConfig::paper(Task::Warning, 3, 5, 7)
        };
        let (_, model) = build(&cfg);
        let dev = Device::Cpu;
        let input = |agents: usize| ModelInput {
            observed_xy: Tensor::zeros((2, agents, 5, 2), candle_core::DType::F32, &dev).unwrap(),
            observed_valid: Tensor::ones((2, agents, 5), candle_core::DType::F32, &dev).unwrap(),
            plans: None,
            start_xy: Tensor::zeros((2, agents, 2), candle_core::DType::F32, &dev).unwrap(),
        };
        let out = model.forward(&input(4)).unwrap();
        assert_eq!(out.offsets_m.dims(), &[2, 1, 3, 7, 4, 2]);
        assert!(model.forward(&input(2)).is_err());
        let one = ModelConfig {
            head: Head::Joint { agents: 1 },
            ..cfg
        };
        assert!(one.validate().is_err());
        // Sidecars written before the field existed read as the pair.
        let mut json = serde_json::to_value(ModelConfig::paper(Task::Warning, 6, 11, 80)).unwrap();
        json.as_object_mut().unwrap().remove("joint_agents");
        let old: ModelConfig = serde_json::from_value(json).unwrap();
        assert_eq!(old.head, Head::Joint { agents: 2 });
    }

    #[test]
    fn the_sidecar_form_of_the_head_is_joint_and_joint_agents() {
        // Every sidecar written so far stores the head as `joint` plus `joint_agents` (2 for a
        // plan head, which ignores it); the typed config reads and writes exactly that.
        let plan = ModelConfig::paper(Task::Planning, 6, 11, 80);
        let plan_json = r#"{"k":6,"hidden":32,"observed_steps":11,"future_steps":80,"joint":false,"dropout":0.1,"joint_agents":2}"#;
        assert_eq!(serde_json::to_string(&plan).unwrap(), plan_json);
        assert_eq!(
            serde_json::from_str::<ModelConfig>(plan_json).unwrap(),
            plan
        );
        let joint = ModelConfig {
            head: Head::Joint { agents: 4 },
            ..ModelConfig::paper(Task::Warning, 6, 11, 80)
        };
        let joint_json = r#"{"k":6,"hidden":32,"observed_steps":11,"future_steps":80,"joint":true,"dropout":0.1,"joint_agents":4}"#;
        assert_eq!(serde_json::to_string(&joint).unwrap(), joint_json);
        assert_eq!(
            serde_json::from_str::<ModelConfig>(joint_json).unwrap(),
            joint
        );
        // Unknown fields are still refused.
        let extra = plan_json.replace(r#""k":6"#, r#""k":6,"heads":2"#);
        assert!(serde_json::from_str::<ModelConfig>(&extra).is_err());
    }
}
