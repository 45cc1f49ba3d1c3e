//! The vector backbone on host buffers ([`super`]): the evaluation-mode pass of
//! [`crate::model::vector`], step for step, through the same kernels.

use crate::error::PredictorError;
use crate::model::config::ModelConfig;
use crate::model::input::{ModelInput, OUTPUT_SCALE_M};
use crate::model::vector::{AttentionLayer, PolylineEncoder, VectorNet};
use crate::nn::attention::HostKv;
use crate::nn::frame::rotate_scale_host;
use crate::nn::host::host_vec;
use crate::nn::layers::HostLinear;
use crate::nn::norm::HostLayerNorm;
use crate::nn::pointnet::HostPointNet;
use crate::nn::segment::Segments;

/// A polyline encoder's weights on the host.
#[derive(Debug, Clone)]
struct HostPolylines {
    points: HostPointNet,
    out: HostLinear,
}

impl HostPolylines {
    fn of(e: &PolylineEncoder) -> candle_core::Result<Self> {
        Ok(Self {
            points: HostPointNet::of(&e.points)?,
            out: HostLinear::of(&e.out)?,
        })
    }

    /// One token per slot [slots, H] from the packed points.
    fn forward(
        &self,
        points: &[f32],
        segments: &std::sync::Arc<Segments>,
    ) -> candle_core::Result<Vec<f32>> {
        self.out
            .forward(&self.points.forward(points, segments)?, false)
    }
}

/// An attention block's weights on the host.
#[derive(Debug, Clone)]
struct HostAttention {
    norm_q: HostLayerNorm,
    norm_kv: HostLayerNorm,
    q: HostLinear,
    kv: HostKv,
    out: HostLinear,
    norm_ff: HostLayerNorm,
    ff1: HostLinear,
    ff2: HostLinear,
}

impl HostAttention {
    fn of(l: &AttentionLayer) -> candle_core::Result<Self> {
        Ok(Self {
            norm_q: HostLayerNorm::of(&l.norm_q)?,
            norm_kv: HostLayerNorm::of(&l.norm_kv)?,
            q: HostLinear::of(&l.q)?,
            kv: HostKv::of(l.kv.weight(), l.kv.bias())?,
            out: HostLinear::of(&l.out)?,
            norm_ff: HostLayerNorm::of(&l.norm_ff)?,
            ff1: HostLinear::of(&l.ff1)?,
            ff2: HostLinear::of(&l.ff2)?,
        })
    }
}

/// [`VectorNet`]'s weights on the host (and the net itself, for its input checks).
#[derive(Debug, Clone)]
pub(super) struct HostVector {
    net: VectorNet,
    agents: HostPolylines,
    map: HostPolylines,
    layers: Vec<HostAttention>,
    norm: HostLayerNorm,
    task: Option<(HostLinear, HostLinear)>,
    decoder_hidden: HostLinear,
    decoder_hidden2: HostLinear,
    decoder_traj: HostLinear,
    decoder_logits: HostLinear,
}

/// `a[i] += b[i]`: the residual connections.
fn add_assign(a: &mut [f32], b: &[f32]) {
    a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
}

impl HostVector {
    /// The weights of `net`.
    pub(super) fn of(net: &VectorNet) -> Result<Self, PredictorError> {
        let task = match &net.task {
            Some((embed, hidden)) => Some((HostLinear::of(embed)?, HostLinear::of(hidden)?)),
            None => None,
        };
        Ok(Self {
            net: net.clone(),
            agents: HostPolylines::of(&net.agents)?,
            map: HostPolylines::of(&net.map)?,
            layers: net
                .layers
                .iter()
                .map(HostAttention::of)
                .collect::<candle_core::Result<_>>()?,
            norm: HostLayerNorm::of(&net.norm)?,
            task,
            decoder_hidden: HostLinear::of(&net.decoder_hidden)?,
            decoder_hidden2: HostLinear::of(&net.decoder_hidden2)?,
            decoder_traj: HostLinear::of(&net.decoder_traj)?,
            decoder_logits: HostLinear::of(&net.decoder_logits)?,
        })
    }

    /// The offsets [B, P, K, T_f, A, 2] (case frame, m) and logits [B, P, K] of `input` (`b`
    /// examples, `p` plans; the common shapes checked by the caller, the scene here).
    pub(super) fn forward(
        &self,
        cfg: &ModelConfig,
        input: &ModelInput,
        (b, p): (usize, usize),
    ) -> Result<(Vec<f32>, Vec<f32>), PredictorError> {
        let scene = self.net.check_scene(input, b, p)?;
        let (h, na, nm, a) = (cfg.hidden, scene.agents, scene.map_elements, cfg.agents());
        let mut x = self
            .agents
            .forward(&host_vec(&scene.agent_points)?, &scene.agent_segments)?;
        let map = self
            .map
            .forward(&host_vec(&scene.map_points)?, &scene.map_segments)?;
        let nk = na + nm;
        let mut tokens = Vec::with_capacity(b * nk * h);
        for l in &self.layers {
            tokens.clear();
            for bi in 0..b {
                tokens.extend_from_slice(&x[bi * na * h..(bi + 1) * na * h]);
                tokens.extend_from_slice(&map[bi * nm * h..(bi + 1) * nm * h]);
            }
            let q = l.q.forward(&l.norm_q.forward(&x)?, false)?;
            let kv_in = l.norm_kv.forward(&tokens)?;
            let att =
                l.kv.attend(&q, &kv_in, (b, na, nk, h), &scene.mask, self.net.v.heads)?;
            add_assign(&mut x, &l.out.forward(&att, false)?);
            let f = l.ff1.forward(&l.norm_ff.forward(&x)?, true)?;
            add_assign(&mut x, &l.ff2.forward(&f, false)?);
        }
        let x = self.norm.forward(&x)?;
        let context = match (&self.task, &scene.plans) {
            (Some((embed, hidden)), Some(plans)) => {
                let v = hidden.forward(&embed.forward(&host_vec(plans)?, true)?, true)?;
                // Per plan [object; ego; plan]: agent 1 is the object, agent 0 the ego.
                let mut c = Vec::with_capacity(b * p * 3 * h);
                for bi in 0..b {
                    let agent = |i: usize| &x[(bi * na + i) * h..(bi * na + i + 1) * h];
                    for v in v[bi * p * h..(bi + 1) * p * h].chunks_exact(h) {
                        c.extend_from_slice(agent(1));
                        c.extend_from_slice(agent(0));
                        c.extend_from_slice(v);
                    }
                }
                c
            }
            _ => {
                let mut c = Vec::with_capacity(b * a * h);
                for bi in 0..b {
                    c.extend_from_slice(&x[bi * na * h..(bi * na + a) * h]);
                }
                c
            }
        };
        let d = self.decoder_hidden.forward(&context, true)?;
        let d = self.decoder_hidden2.forward(&d, true)?;
        let local = self.decoder_traj.forward(&d, false)?;
        let offsets = rotate_scale_host(&local, &scene.rotations, OUTPUT_SCALE_M)?;
        let logits = self.decoder_logits.forward(&d, false)?;
        Ok((offsets, logits))
    }
}
