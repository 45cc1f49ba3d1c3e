//! The paper's backbone on host buffers ([`super`]): the evaluation-mode pass of
//! [`crate::model::paper`], step for step, through the same kernels.

use crate::error::PredictorError;
use crate::model::config::ModelConfig;
use crate::model::input::ModelInput;
use crate::model::paper::PaperNet;
use crate::nn::host::host_vec;
use crate::nn::layers::HostLinear;
use crate::nn::lstm::HostLstm;

/// [`PaperNet`]'s weights on the host.
#[derive(Debug, Clone)]
pub(super) struct HostPaper {
    state_embed: HostLinear,
    state_lstm: HostLstm,
    task_embed: Option<HostLinear>,
    decoder_hidden: HostLinear,
    decoder_traj: HostLinear,
    decoder_logits: HostLinear,
}

impl HostPaper {
    /// The weights of `net`.
    pub(super) fn of(net: &PaperNet) -> Result<Self, PredictorError> {
        Ok(Self {
            state_embed: HostLinear::of(&net.state_embed)?,
            state_lstm: HostLstm::of(&net.state_lstm)?,
            task_embed: net.task_embed.as_ref().map(HostLinear::of).transpose()?,
            decoder_hidden: HostLinear::of(&net.decoder_hidden)?,
            decoder_traj: HostLinear::of(&net.decoder_traj)?,
            decoder_logits: HostLinear::of(&net.decoder_logits)?,
        })
    }

    /// The offsets [B, P, K, T_f, A, 2] and logits [B, P, K] of `input` (`b` examples, `p`
    /// plans, checked by the caller).
    pub(super) fn forward(
        &self,
        cfg: &ModelConfig,
        input: &ModelInput,
        (b, p): (usize, usize),
    ) -> Result<(Vec<f32>, Vec<f32>), PredictorError> {
        let (h, tp, n) = (cfg.hidden, cfg.observed_steps, cfg.encoded_agents());
        // State encoder: [B N T_p, 2] -> relu -> zero-masked -> LSTM -> [B, N H].
        let x = host_vec(&input.observed_xy)?;
        let valid = host_vec(&input.observed_valid)?;
        let mut e = self.state_embed.forward(&x, true)?;
        for (row, v) in e.chunks_exact_mut(h).zip(&valid) {
            row.iter_mut().for_each(|e| *e *= v);
        }
        let hs = self.state_lstm.last_hidden(&e, n * b, tp)?;
        // Task encoder: [B P, 2 T_f] -> [B P, H]; each plan's row is [h_S; h_V].
        let joint_in = match (&self.task_embed, &input.plans) {
            (Some(embed), Some(plans)) => {
                let v = embed.forward(&host_vec(plans)?, true)?;
                let mut joint = Vec::with_capacity(b * p * (n + 1) * h);
                for (bi, hs) in hs.chunks_exact(n * h).enumerate() {
                    for v in v[bi * p * h..(bi + 1) * p * h].chunks_exact(h) {
                        joint.extend_from_slice(hs);
                        joint.extend_from_slice(v);
                    }
                }
                joint
            }
            _ => hs,
        };
        let d = self.decoder_hidden.forward(&joint_in, true)?;
        let offsets = self.decoder_traj.forward(&d, false)?;
        let logits = self.decoder_logits.forward(&d, false)?;
        Ok((offsets, logits))
    }
}
