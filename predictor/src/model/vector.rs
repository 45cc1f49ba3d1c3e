//! The vector backbone: the scene as polylines (VectorNet, Gao et al. 2020), encoded by
//! PointNet-style max-pooling (Qi et al. 2017), with agents attending to agents and map
//! elements (as in Wayformer's or MTR's scene encoders, much smaller), and the paper's heads.
//!
//! - Frame: each example in its object's frame, unit-ish scales ([`super::input`]).
//! - Polyline encoders (`agents.*` for the agents' pasts, `map.*` for the map elements), each
//!   over the packed valid points: Linear(F -> P) + ReLU, Linear(P -> H) + ReLU, max over the
//!   polyline's points, Linear(H -> H): one token per agent and per map element.
//! - Attention (`attention.L.*`, [`VectorConfig::layers`] layers, pre-norm): the agent tokens
//!   are the queries; the keys and values are every present token (agents and map elements):
//!   `x += out(attn(q(norm_q(x)), kv(norm_kv([x; map]))))`, `x += ff2(relu(ff1(norm_ff(x))))`;
//!   then `norm`.
//! - Task encoder (planning, `task.*`): the plan in the frame, Linear(2 T_f -> H) + ReLU,
//!   Linear(H -> H) + ReLU.
//! - Decoder (`decoder.*`): the object's and the ego's tokens and the plan's encoding (planning)
//!   or every predicted agent's token (joint), dropout, two Linear + ReLU of
//!   [`VectorConfig::decoder_hidden`], then the paper's output blocks `decoder.traj` (K T_f A 2
//!   offsets in the frame) and `decoder.logits` (K); the offsets are turned back into the case
//!   frame in m ([`crate::nn::frame::rotate_scale`]), so the loss and the forecasts are those
//!   of the paper's model.
//!
//! Inputs it cannot use are masked, never guessed: agent steps that are invalid are not points,
//! agents and map elements that are absent are not keys; a case without a lane still has its
//! agents (the object is always a key).

use std::sync::Arc;

use candle_core::Tensor;
use candle_nn::VarBuilder;
use rand_chacha::ChaCha8Rng;

use super::ModelOutput;
use super::config::{Head, ModelConfig, VectorConfig};
use super::input::{AGENT_FEATURES, MAP_FEATURES, ModelInput, OUTPUT_SCALE_M, SceneInput};
use crate::error::PredictorError;
use crate::nn::attention::{AttentionMask, projected_attention};
use crate::nn::frame::rotate_scale;
use crate::nn::layers::{Linear, dropout};
use crate::nn::norm::LayerNorm;
use crate::nn::pointnet::PointNet;
use crate::nn::segment::Segments;

/// A PointNet encoder of polylines: per point two layers, max over the polyline (one fused
/// operation, [`PointNet`]), then one layer.
#[derive(Debug, Clone)]
pub(super) struct PolylineEncoder {
    pub(super) points: PointNet,
    pub(super) out: Linear,
}

impl PolylineEncoder {
    fn new(
        features: usize,
        point_hidden: usize,
        h: usize,
        vb: VarBuilder,
    ) -> candle_core::Result<Self> {
        Ok(Self {
            points: PointNet::new(features, point_hidden, h, vb.clone())?,
            out: Linear::new(h, h, vb.pp("out"))?,
        })
    }

    /// One token per slot [slots, H] from the packed points [N, F].
    fn forward(&self, points: &Tensor, segments: &Arc<Segments>) -> candle_core::Result<Tensor> {
        self.out.forward(&self.points.forward(points, segments)?)
    }
}

/// One pre-norm attention block: agents attend to every token, then a feed-forward layer.
#[derive(Debug, Clone)]
pub(super) struct AttentionLayer {
    pub(super) norm_q: LayerNorm,
    pub(super) norm_kv: LayerNorm,
    pub(super) q: Linear,
    pub(super) kv: Linear,
    pub(super) out: Linear,
    pub(super) norm_ff: LayerNorm,
    pub(super) ff1: Linear,
    pub(super) ff2: Linear,
}

impl AttentionLayer {
    fn new(h: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        Ok(Self {
            norm_q: LayerNorm::new(h, vb.pp("norm_q"))?,
            norm_kv: LayerNorm::new(h, vb.pp("norm_kv"))?,
            q: Linear::new(h, h, vb.pp("q"))?,
            kv: Linear::new(h, 2 * h, vb.pp("kv"))?,
            out: Linear::new(h, h, vb.pp("out"))?,
            norm_ff: LayerNorm::new(h, vb.pp("norm_ff"))?,
            ff1: Linear::new(h, 2 * h, vb.pp("ff1"))?,
            ff2: Linear::new(2 * h, h, vb.pp("ff2"))?,
        })
    }

    /// The agents `x` [B, A, H] after attending to themselves and `map` [B, M, H].
    fn forward(
        &self,
        x: &Tensor,
        map: &Tensor,
        mask: &AttentionMask,
        heads: usize,
    ) -> candle_core::Result<Tensor> {
        let tokens = Tensor::cat(&[x, map], 1)?;
        let q = self.q.forward(&self.norm_q.forward(x)?)?;
        let kv = (self.kv.weight(), self.kv.bias());
        let att = projected_attention(&q, &self.norm_kv.forward(&tokens)?, kv, mask, heads)?;
        let x = (x + self.out.forward(&att)?)?;
        let f = self.ff1.forward_relu(&self.norm_ff.forward(&x)?)?;
        &x + self.ff2.forward(&f)?
    }
}

/// The vector backbone with the paper's heads.
#[derive(Debug, Clone)]
pub(super) struct VectorNet {
    pub(super) cfg: ModelConfig,
    pub(super) v: VectorConfig,
    pub(super) agents: PolylineEncoder,
    pub(super) map: PolylineEncoder,
    pub(super) layers: Vec<AttentionLayer>,
    pub(super) norm: LayerNorm,
    pub(super) task: Option<(Linear, Linear)>,
    pub(super) decoder_hidden: Linear,
    pub(super) decoder_hidden2: Linear,
    pub(super) decoder_traj: Linear,
    pub(super) decoder_logits: Linear,
}

impl VectorNet {
    /// The network of `cfg` (checked by the caller) and sizes `v`, weights from `vb`.
    pub(super) fn new(
        cfg: &ModelConfig,
        v: &VectorConfig,
        vb: VarBuilder,
    ) -> Result<Self, PredictorError> {
        let h = cfg.hidden;
        let agents = PolylineEncoder::new(AGENT_FEATURES, v.point_hidden, h, vb.pp("agents"))?;
        let map = PolylineEncoder::new(MAP_FEATURES, v.point_hidden, h, vb.pp("map"))?;
        let layers = (0..v.layers)
            .map(|l| AttentionLayer::new(h, vb.pp("attention").pp(l)))
            .collect::<candle_core::Result<Vec<_>>>()?;
        let norm = LayerNorm::new(h, vb.pp("norm"))?;
        let (task, context) = match cfg.head {
            Head::Plan => {
                let task = vb.pp("task");
                let embed = Linear::new(2 * cfg.future_steps, h, task.pp("embed"))?;
                (Some((embed, Linear::new(h, h, task.pp("hidden"))?)), 3 * h)
            }
            Head::Joint { agents } => (None, agents * h),
        };
        let decoder = vb.pp("decoder");
        let dh = v.decoder_hidden;
        let traj = cfg.k * cfg.future_steps * cfg.agents() * 2;
        Ok(Self {
            cfg: cfg.clone(),
            v: *v,
            agents,
            map,
            layers,
            norm,
            task,
            decoder_hidden: Linear::new(context, dh, decoder.pp("hidden"))?,
            decoder_hidden2: Linear::new(dh, dh, decoder.pp("hidden2"))?,
            decoder_traj: Linear::new(dh, traj, decoder.pp("traj"))?,
            decoder_logits: Linear::new(dh, cfg.k, decoder.pp("logits"))?,
        })
    }

    /// The forward pass on `input` of `b` examples and `p` plans (its common shapes checked by
    /// the caller, its scene here); `rng` draws the dropout mask (training only).
    pub(super) fn forward(
        &self,
        input: &ModelInput,
        (b, p): (usize, usize),
        rng: Option<&mut ChaCha8Rng>,
    ) -> Result<ModelOutput, PredictorError> {
        let scene = self.check_scene(input, b, p)?;
        let cfg = &self.cfg;
        let (h, na, nm) = (cfg.hidden, scene.agents, scene.map_elements);
        let (k, tf, a) = (cfg.k, cfg.future_steps, cfg.agents());
        let agents = self
            .agents
            .forward(&scene.agent_points, &scene.agent_segments)?
            .reshape((b, na, h))?;
        let map = self
            .map
            .forward(&scene.map_points, &scene.map_segments)?
            .reshape((b, nm, h))?;
        let mut x = agents;
        for layer in &self.layers {
            x = layer.forward(&x, &map, &scene.mask, self.v.heads)?;
        }
        let x = self.norm.forward(&x)?;
        let context = match (&self.task, &scene.plans) {
            (Some((embed, hidden)), Some(plans)) => {
                let v = hidden.forward_relu(&embed.forward_relu(plans)?)?;
                // Agent 1 is the object, agent 0 the ego ([`crate::scene`]).
                let object = x.narrow(1, 1, 1)?.broadcast_as((b, p, h))?;
                let ego = x.narrow(1, 0, 1)?.broadcast_as((b, p, h))?;
                Tensor::cat(&[&object.contiguous()?, &ego.contiguous()?, &v], 2)?
            }
            _ => x.narrow(1, 0, a)?.reshape((b, 1, a * h))?,
        };
        let context = dropout(&context, cfg.dropout, rng)?;
        let d = self.decoder_hidden.forward_relu(&context)?;
        let d = self.decoder_hidden2.forward_relu(&d)?;
        let local = self.decoder_traj.forward_as(&d, (b, p, k, tf, a, 2))?;
        Ok(ModelOutput {
            offsets_m: rotate_scale(&local, &scene.rotations, OUTPUT_SCALE_M)?,
            start_xy_m: input.start_xy.clone(),
            logits: self.decoder_logits.forward(&d)?,
        })
    }

    /// The scene of `input`, checked against the sizes: B examples of the backbone's agents and
    /// map elements, and plans in the frame for a plan head.
    pub(super) fn check_scene<'a>(
        &self,
        input: &'a ModelInput,
        b: usize,
        p: usize,
    ) -> Result<&'a SceneInput, PredictorError> {
        let bad = |reason: String| PredictorError::Config {
            reason: format!("vector backbone input: {reason}"),
        };
        let Some(scene) = &input.scene else {
            return Err(bad(
                "no scene (the examples or cases were built without one)".into(),
            ));
        };
        let (na, nm) = (scene.agents, scene.map_elements);
        if na > self.v.agents.max(2)
            || na < self.cfg.encoded_agents()
            || nm > self.v.map_elements.max(1)
            || scene.agent_segments.slots() != b * na
            || scene.map_segments.slots() != b * nm
            || scene.mask.keys.len() != b * (na + nm)
            || scene.mask.queries.len() != b * na
            || scene.rotations.len() != b
        {
            return Err(bad(format!(
                "{na} agent and {nm} map slots per example ({} and {} in all), {} key and {} query flags and {} rotations for {b} examples; the backbone takes {} to {} agents and at most {} map elements",
                scene.agent_segments.slots(),
                scene.map_segments.slots(),
                scene.mask.keys.len(),
                scene.mask.queries.len(),
                scene.rotations.len(),
                self.cfg.encoded_agents(),
                self.v.agents,
                self.v.map_elements
            )));
        }
        let points = |t: &Tensor, s: &Segments, f: usize, what: &str| {
            if t.dims() != [s.rows(), f] {
                return Err(bad(format!(
                    "{what} points {:?} for {} rows of {f} features",
                    t.dims(),
                    s.rows()
                )));
            }
            Ok(())
        };
        points(
            &scene.agent_points,
            &scene.agent_segments,
            AGENT_FEATURES,
            "agent",
        )?;
        points(&scene.map_points, &scene.map_segments, MAP_FEATURES, "map")?;
        match (self.cfg.head, &scene.plans) {
            (Head::Plan, Some(plans)) if plans.dims() == [b, p, 2 * self.cfg.future_steps] => {}
            (Head::Joint { .. }, None) => {}
            (_, plans) => {
                return Err(bad(format!(
                    "plans {:?} for a {} head of {b} examples and {p} plans",
                    plans.as_ref().map(|t| t.dims().to_vec()),
                    self.cfg.head.name()
                )));
            }
        }
        Ok(scene)
    }
}
