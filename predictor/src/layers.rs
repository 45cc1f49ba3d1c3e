//! The model's small layers: a fully connected layer with PyTorch's default initialisation, and
//! dropout whose masks come from a seeded generator.

use candle_core::{Result, Tensor};
use candle_nn::{Init, VarBuilder};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// PyTorch's default bound for a layer with `fan_in` inputs: `1 / sqrt(fan_in)`
/// (`torch.nn.Linear.reset_parameters`: kaiming_uniform with a = sqrt(5) for the weight and the
/// same uniform bound for the bias; `torch.nn.LSTM` uses `1 / sqrt(hidden_size)` for all).
pub fn pytorch_init(fan_in: usize) -> Init {
    let bound = 1.0 / (fan_in.max(1) as f64).sqrt();
    Init::Uniform {
        lo: -bound,
        up: bound,
    }
}

/// `y = x W^T + b` over the last dimension; weight `weight` [out, in], bias `bias` \[out\].
#[derive(Debug, Clone)]
pub struct Linear {
    weight: Tensor,
    bias: Tensor,
}

impl Linear {
    /// A layer from `in_dim` to `out_dim` features, weights `vb.weight` and `vb.bias` drawn
    /// uniformly in ±1/sqrt(in_dim) (PyTorch's default).
    pub fn new(in_dim: usize, out_dim: usize, vb: VarBuilder) -> Result<Self> {
        let init = pytorch_init(in_dim);
        Ok(Self {
            weight: vb.get_with_hints((out_dim, in_dim), "weight", init)?,
            bias: vb.get_with_hints(out_dim, "bias", init)?,
        })
    }

    /// The weight, [out, in].
    pub fn weight(&self) -> &Tensor {
        &self.weight
    }

    /// The layer applied to `x` of shape [..., in]: [..., out]. Leading dimensions are
    /// flattened into one matrix product ([`affine`]).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let dims = x.dims().to_vec();
        let (lead, in_dim) = dims.split_at(dims.len().saturating_sub(1));
        let rows: usize = lead.iter().product();
        let x2 = x.reshape((rows, in_dim.first().copied().unwrap_or(1)))?;
        let y = affine(&x2, &self.weight, &self.bias)?;
        let mut out = lead.to_vec();
        out.push(self.weight.dim(0)?);
        y.reshape(out)
    }
}

/// `x W^T + b` for `x` [rows, in], `weight` [out, in], `bias` \[out\], as one matrix product of
/// `[x, 1]` with `[W, b]^T`. The result is the same sum (the bias is one more term of each dot
/// product), but its gradient needs no broadcast node of the output's size, whose backward in
/// candle is a slow strided reduction over the rows.
pub fn affine(x: &Tensor, weight: &Tensor, bias: &Tensor) -> Result<Tensor> {
    let rows = x.dim(0)?;
    let ones = Tensor::ones((rows, 1), x.dtype(), x.device())?;
    let x_aug = Tensor::cat(&[x, &ones], 1)?;
    let w_aug = Tensor::cat(&[weight, &bias.unsqueeze(1)?], 1)?;
    x_aug.matmul(&w_aug.t()?)
}

/// Inverted dropout with probability `p` (PyTorch's `nn.Dropout`): at training time each
/// element is zeroed with probability p and the rest scaled by 1 / (1 - p); at evaluation time
/// it is the identity. The mask is drawn from `rng` (one `u < p` test per element, row-major).
pub fn dropout(x: &Tensor, p: f32, rng: Option<&mut ChaCha8Rng>) -> Result<Tensor> {
    let Some(rng) = rng else {
        return Ok(x.clone());
    };
    if p <= 0.0 {
        return Ok(x.clone());
    }
    let keep = 1.0 / (1.0 - p);
    let mask: Vec<f32> = (0..x.elem_count())
        .map(|_| if rng.random::<f32>() < p { 0.0 } else { keep })
        .collect();
    x.mul(&Tensor::from_vec(mask, x.shape(), x.device())?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};
    use rand::SeedableRng;

    #[test]
    fn linear_matches_a_hand_product() {
        let dev = Device::Cpu;
        let mut ts = std::collections::HashMap::new();
        ts.insert(
            "l.weight".to_string(),
            Tensor::new(&[[1f32, 2.0], [0.0, -1.0], [3.0, 0.5]], &dev).unwrap(),
        );
        ts.insert(
            "l.bias".to_string(),
            Tensor::new(&[0.5f32, 0.0, -1.0], &dev).unwrap(),
        );
        let vb = VarBuilder::from_tensors(ts, DType::F32, &dev);
        let l = Linear::new(2, 3, vb.pp("l")).unwrap();
        // x = (1, 2): (1 + 4 + 0.5, -2, 3 + 1 - 1) = (5.5, -2, 3), on a [1, 1, 2] input.
        let x = Tensor::new(&[[[1f32, 2.0]]], &dev).unwrap();
        let y = l.forward(&x).unwrap();
        assert_eq!(y.dims(), &[1, 1, 3]);
        assert_eq!(
            y.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            [5.5, -2.0, 3.0]
        );
    }

    #[test]
    fn dropout_zeroes_about_p_and_keeps_the_mean() {
        let x = Tensor::ones(10_000, DType::F32, &Device::Cpu).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let y = dropout(&x, 0.1, Some(&mut rng))
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let zeros = y.iter().filter(|&&v| v == 0.0).count();
        // Binomial(10000, 0.1): mean 1000, sd 30; 5 sd either side.
        assert!((850..1150).contains(&zeros), "{zeros}");
        let mean = y.iter().sum::<f32>() / y.len() as f32;
        assert!((mean - 1.0).abs() < 0.05, "{mean}");
        let same = dropout(&x, 0.1, None).unwrap().to_vec1::<f32>().unwrap();
        assert!(same.iter().all(|&v| v == 1.0));
    }
}
