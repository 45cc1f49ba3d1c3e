//! The TIP/TAP model (paper, Sec. IV "Approach" and Sec. V-A "Model details"): a scene encoder
//! (the backbone), a task-information encoder (planning tasks only) and a trajectory decoder
//! to K weighted samples of offsets.
//!
//! Two backbones ([`Backbone`], chosen by [`ModelConfig::backbone`]):
//! - the paper's ([`paper`]): per-agent MLP and LSTM over the pair's past positions, case
//!   frame, metres;
//! - the vector backbone ([`vector`]): the object's frame, every agent's full state and the map
//!   as polylines, PointNet encoders and attention between agents and map elements.
//!
//! Both predict positions as offsets from each agent's current position: the decoder's output
//! for step t is `x_t - x_0` (m, case frame); [`ModelOutput::xy_m`] adds `x_0` back, so an
//! untrained model predicts that everyone stays put rather than sits at the frame's origin. The
//! loss works on the offsets directly (moving the small truths and plans instead of the big
//! sample tensor), whatever the backbone.
//!
//! Files: [`config`] (the shape), [`input`] (what the model reads), `paper`, `vector`.

pub mod config;
pub mod host;
pub mod input;
mod paper;
mod vector;

use candle_core::{D, Tensor};
use candle_nn::VarBuilder;
use rand_chacha::ChaCha8Rng;

pub use config::{Backbone, BackboneConfig, Head, ModelConfig, VectorConfig};
pub use input::{ModelInput, SceneInput};

use crate::error::PredictorError;
use paper::PaperNet;
use vector::VectorNet;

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
        add_starts(&mut xy, &start, b, a);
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

/// Adds each example's current positions `start` [B, A, 2] to its offsets `xy` [B, .., A, 2]
/// (row-major): each example's block of P K T_f steps holds A points per step.
fn add_starts(xy: &mut [f32], start: &[f32], b: usize, a: usize) {
    let per_example = xy.len() / b.max(1);
    if per_example == 0 || a == 0 {
        return;
    }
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
}

/// The model: its configuration and the network of its backbone. Weights are named per
/// backbone (the paper's `state.embed`, `state.lstm`, `task.embed`, `decoder.*`; the vector
/// backbone's in [`vector`]).
#[derive(Debug, Clone)]
pub struct TipModel {
    cfg: ModelConfig,
    net: Net,
}

#[derive(Debug, Clone)]
enum Net {
    Paper(Box<PaperNet>),
    Vector(Box<VectorNet>),
}

impl TipModel {
    /// The model of `cfg` with its weights from `vb` (a seeded initialiser for training,
    /// [`crate::nn::init::SeededInit`], or loaded tensors).
    pub fn new(cfg: &ModelConfig, vb: VarBuilder) -> Result<Self, PredictorError> {
        cfg.validate()?;
        let net = match &cfg.backbone {
            BackboneConfig::Paper => Net::Paper(Box::new(PaperNet::new(cfg, vb)?)),
            BackboneConfig::Vector(v) => Net::Vector(Box::new(VectorNet::new(cfg, v, vb)?)),
        };
        Ok(Self {
            cfg: cfg.clone(),
            net,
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
    /// Errors when the input's shapes do not fit the configuration (or, for the vector
    /// backbone, when it has no scene).
    pub fn forward_t(
        &self,
        input: &ModelInput,
        train: bool,
        dropout_rng: Option<&mut ChaCha8Rng>,
    ) -> Result<ModelOutput, PredictorError> {
        let dims = check_input(&self.cfg, input)?;
        let rng = if train { dropout_rng } else { None };
        match &self.net {
            Net::Paper(net) => net.forward(input, dims, rng),
            Net::Vector(net) => net.forward(input, dims, rng),
        }
    }
}

/// Checks the input's shapes against `cfg` (the parts both backbones read); returns (B, P).
fn check_input(cfg: &ModelConfig, input: &ModelInput) -> Result<(usize, usize), PredictorError> {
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
