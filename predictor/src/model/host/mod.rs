//! Inference on host buffers: both backbones' evaluation-mode forward pass with the weights
//! copied out of the graph once ([`HostModel::of`]), through the same kernels as the fused
//! candle operations ([`crate::nn`]'s `Host*` types), so that the forecasts are the graph's,
//! bit for bit (tested against [`TipModel::forward`]). What it saves per call: candle's graph
//! (a tensor, its storage and its op record per node), packing the weights of the LSTM,
//! PointNet and attention operations on every call, and the few-row products' horizontal sums
//! ([`crate::nn::matmul::PackedWeight`]).
//!
//! Files: `paper` and `vector`, one per backbone.

mod paper;
mod vector;

use super::{Net, TipModel, add_starts, check_input};
use crate::error::PredictorError;
use crate::model::config::ModelConfig;
use crate::model::input::ModelInput;
use crate::nn::host::host_vec;
use paper::HostPaper;
use vector::HostVector;

/// What [`HostModel::forward`] gives: [`super::ModelOutput`]'s positions and weights, flat.
#[derive(Debug, Clone, PartialEq)]
pub struct HostOutput {
    /// Predicted positions [B, P, K, T_f, A, 2] row-major, m (case frame): as
    /// [`super::ModelOutput::xy_m_vec`].
    pub xy_m: Vec<f32>,
    /// Sample weights [B, P, K] row-major (softmax of the logits over K): as
    /// [`super::ModelOutput::weights`].
    pub weights: Vec<f32>,
}

/// A [`TipModel`]'s evaluation-mode forward pass on host buffers.
#[derive(Clone)]
pub struct HostModel {
    cfg: ModelConfig,
    net: HostNet,
}

impl std::fmt::Debug for HostModel {
    /// The shape only (the weights are hundreds of thousands of numbers).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HostModel")
            .field("cfg", &self.cfg)
            .finish_non_exhaustive()
    }
}

#[derive(Debug, Clone)]
enum HostNet {
    Paper(Box<HostPaper>),
    Vector(Box<HostVector>),
}

impl HostModel {
    /// The weights of `model`, copied out of the graph.
    pub fn of(model: &TipModel) -> Result<Self, PredictorError> {
        let net = match &model.net {
            Net::Paper(net) => HostNet::Paper(Box::new(HostPaper::of(net)?)),
            Net::Vector(net) => HostNet::Vector(Box::new(HostVector::of(net)?)),
        };
        Ok(Self {
            cfg: model.config().clone(),
            net,
        })
    }

    /// The forward pass without dropout, as [`TipModel::forward`] followed by
    /// [`super::ModelOutput::xy_m_vec`] and [`super::ModelOutput::weights`]. Errors as
    /// [`TipModel::forward`] does.
    pub fn forward(&self, input: &ModelInput) -> Result<HostOutput, PredictorError> {
        let (b, p) = check_input(&self.cfg, input)?;
        let (mut xy_m, logits) = match &self.net {
            HostNet::Paper(net) => net.forward(&self.cfg, input, (b, p))?,
            HostNet::Vector(net) => net.forward(&self.cfg, input, (b, p))?,
        };
        add_starts(&mut xy_m, &host_vec(&input.start_xy)?, b, self.cfg.agents());
        Ok(HostOutput {
            xy_m,
            weights: softmax_rows(&logits, self.cfg.k),
        })
    }
}

/// The softmax of each row of `k` logits, in candle's arithmetic
/// (`candle_nn::ops::softmax` on the CPU: the row's maximum, `exp(x - max)`, their sum from
/// 0 in order, each divided by it), so that the weights are its bits.
fn softmax_rows(logits: &[f32], k: usize) -> Vec<f32> {
    let mut w = Vec::with_capacity(logits.len());
    for row in logits.chunks_exact(k.max(1)) {
        let max = row.iter().copied().fold(row[0], f32::max);
        let start = w.len();
        w.extend(row.iter().map(|v| (v - max).exp()));
        let mut sum = 0f32;
        for e in &w[start..] {
            sum += e;
        }
        w[start..].iter_mut().for_each(|e| *e /= sum);
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Head;
    use crate::nn::init::SeededInit;
    use crate::nn::seed::{Stream, rng};
    use candle_core::{D, Device, Tensor};
    use candle_nn::VarMap;
    use planner::Task;

    #[test]
    fn softmax_rows_gives_candles_bits() {
        let logits: Vec<f32> = (0..24)
            .map(|i| ((i * 37 % 17) as f32 - 8.0) * 0.77)
            .collect();
        let t = Tensor::from_vec(logits.clone(), (4, 6), &Device::Cpu).unwrap();
        let candle = candle_nn::ops::softmax(&t, D::Minus1)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_eq!(softmax_rows(&logits, 6), candle);
    }

    #[test]
    fn a_paper_model_on_the_host_gives_the_graphs_bits() {
        // Two examples of three plans (a batch the predictor never builds, so that the
        // example order of every step is exercised), half the steps of one agent invalid; and
        // a joint model of three agents.
        let dev = Device::Cpu;
        for (cfg, plans) in [
            (ModelConfig::paper(Task::Planning, 6, 11, 80), true),
            (
                ModelConfig {
                    head: Head::Joint { agents: 3 },
                    ..ModelConfig::paper(Task::Warning, 4, 11, 30)
                },
                false,
            ),
        ] {
            let vm = VarMap::new();
            let model =
                TipModel::new(&cfg, SeededInit::var_builder(&vm, rng(9, Stream::Init))).unwrap();
            let (n, b) = (cfg.encoded_agents(), 2);
            let xy: Vec<f32> = (0..b * n * 11 * 2)
                .map(|i| (i as f32 * 0.37).sin() * 20.0)
                .collect();
            let valid: Vec<f32> = (0..b * n * 11).map(|i| f32::from(i % 7 != 3)).collect();
            let plan_xy: Vec<f32> = (0..b * 3 * 80 * 2)
                .map(|i| (i as f32 * 0.11).cos() * 30.0)
                .collect();
            let input = ModelInput {
                observed_xy: Tensor::from_vec(xy, (b, n, 11, 2), &dev).unwrap(),
                observed_valid: Tensor::from_vec(valid, (b, n, 11), &dev).unwrap(),
                plans: plans.then(|| Tensor::from_vec(plan_xy, (b, 3, 80, 2), &dev).unwrap()),
                start_xy: Tensor::from_vec(
                    (0..b * cfg.agents() * 2).map(|i| i as f32 * 3.5).collect(),
                    (b, cfg.agents(), 2),
                    &dev,
                )
                .unwrap(),
                scene: None,
            };
            let graph = model.forward(&input).unwrap();
            let host = HostModel::of(&model).unwrap().forward(&input).unwrap();
            assert_eq!(host.xy_m, graph.xy_m_vec().unwrap());
            let w = graph.weights().unwrap().flatten_all().unwrap();
            assert_eq!(host.weights, w.to_vec1::<f32>().unwrap());
        }
    }
}
