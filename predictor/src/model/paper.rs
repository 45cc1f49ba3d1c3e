//! The paper's backbone (Sec. IV "Approach", Sec. V-A "Model details"): a state encoder per
//! agent, the task encoder of the plan, and the trajectory decoder.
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
//! Inputs are case-frame positions in m, as the paper normalises them (no further scaling).
//! H = 32 and dropout 0.1 are the paper's values ([`ModelConfig::paper`]).

use candle_core::Tensor;
use candle_nn::VarBuilder;
use rand_chacha::ChaCha8Rng;

use super::ModelOutput;
use super::config::{Head, ModelConfig};
use super::input::ModelInput;
use crate::error::PredictorError;
use crate::nn::layers::{Linear, dropout, dropout_mask};
use crate::nn::lstm::Lstm;

/// The paper's encoder-decoder; weights named `state.embed`, `state.lstm`, `task.embed`,
/// `decoder.hidden`, `decoder.traj`, `decoder.logits` (each with `weight`/`bias`, the LSTM
/// with PyTorch's `weight_ih`, `weight_hh`, `bias_ih`, `bias_hh`).
#[derive(Debug, Clone)]
pub(super) struct PaperNet {
    pub(super) cfg: ModelConfig,
    pub(super) state_embed: Linear,
    pub(super) state_lstm: Lstm,
    pub(super) task_embed: Option<Linear>,
    pub(super) decoder_hidden: Linear,
    pub(super) decoder_traj: Linear,
    pub(super) decoder_logits: Linear,
}

impl PaperNet {
    /// The network of `cfg` (checked by the caller) with its weights from `vb`.
    pub(super) fn new(cfg: &ModelConfig, vb: VarBuilder) -> Result<Self, PredictorError> {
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

    /// The forward pass on `input` of `b` examples and `p` plans (checked by the caller);
    /// `rng` draws the dropout masks (training only).
    pub(super) fn forward(
        &self,
        input: &ModelInput,
        (b, p): (usize, usize),
        rng: Option<&mut ChaCha8Rng>,
    ) -> Result<ModelOutput, PredictorError> {
        let cfg = &self.cfg;
        let (h, tp, tf, a, k) = (
            cfg.hidden,
            cfg.observed_steps,
            cfg.future_steps,
            cfg.agents(),
            cfg.k,
        );
        let mut rng = rng;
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
    use super::super::{ModelInput, TipModel};
    use super::*;
    use crate::nn::init::{SeededInit, sorted_vars};
    use crate::nn::seed::{Stream, rng};
    use candle_core::D;
    use candle_core::Device;
    use candle_nn::VarMap;
    use planner::Task;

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
            scene: None,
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
            scene: None,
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
            scene: None,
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
}
