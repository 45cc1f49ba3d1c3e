//! Layer normalisation (Ba et al. 2016; PyTorch's `nn.LayerNorm` over the last dimension, eps
//! 1e-5, weight 1 and bias 0 at initialisation) as one fused operation with a hand-written
//! gradient. candle's own `layer_norm` kernel has no backward pass, and the same expression in
//! elementary operations is eight nodes (mean, subtract, square, mean, add, square root,
//! divide, affine), each a result and a gradient of the input's size.
//!
//! ```text
//! y = (x - mean(x)) / sqrt(var(x) + eps) * weight + bias      (var: the biased variance)
//! ```

use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
use candle_nn::{Init, VarBuilder};

use crate::nn::host::{cpu_slice, host_vec, with_host};

/// PyTorch's `nn.LayerNorm` epsilon.
pub const EPS: f32 = 1e-5;

/// Layer normalisation over the last dimension, with a learned `weight` and `bias`.
#[derive(Debug, Clone)]
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
}

impl LayerNorm {
    /// A normalisation of `dim` features: `vb.weight` (1) and `vb.bias` (0).
    pub fn new(dim: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            weight: vb.get_with_hints(dim, "weight", Init::Const(1.0))?,
            bias: vb.get_with_hints(dim, "bias", Init::Const(0.0))?,
        })
    }

    /// `x` [..., dim] normalised over its last dimension, as one fused operation.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        x.contiguous()?.apply_op3(
            &self.weight.contiguous()?,
            &self.bias.contiguous()?,
            LayerNormOp,
        )
    }

    /// [`LayerNorm::forward`] in candle's elementary operations: the reference the fused
    /// operation is tested against.
    pub fn forward_unfused(&self, x: &Tensor) -> Result<Tensor> {
        let last = x.rank() - 1;
        let mean = x.mean_keepdim(last)?;
        let centred = x.broadcast_sub(&mean)?;
        let var = centred.sqr()?.mean_keepdim(last)?;
        let normed = centred.broadcast_div(&(var + f64::from(EPS))?.sqrt()?)?;
        normed
            .broadcast_mul(&self.weight)?
            .broadcast_add(&self.bias)
    }
}

struct LayerNormOp;

/// The mean and `1 / sqrt(var + eps)` of one row.
fn moments(row: &[f32]) -> (f32, f32) {
    let n = row.len() as f32;
    let mean = row.iter().sum::<f32>() / n;
    let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    (mean, 1.0 / (var + EPS).sqrt())
}

/// The rows of `x` (of `w.len()` columns, checked by the caller) normalised, times `w`, plus
/// `b`: the one forward pass of the graph's operation and of [`HostLayerNorm`].
fn normalise(x: &[f32], w: &[f32], b: &[f32]) -> Vec<f32> {
    let c = w.len();
    let mut y = vec![0f32; x.len()];
    for (row, out) in x.chunks_exact(c).zip(y.chunks_exact_mut(c)) {
        let (mean, rstd) = moments(row);
        for (((o, &v), &w), &b) in out.iter_mut().zip(row).zip(w).zip(b) {
            *o = (v - mean) * rstd * w + b;
        }
    }
    y
}

/// A [`LayerNorm`]'s weights copied to the host once, for inference without a graph.
#[derive(Debug, Clone)]
pub struct HostLayerNorm {
    weight: Vec<f32>,
    bias: Vec<f32>,
}

impl HostLayerNorm {
    /// The weights of `norm`.
    pub fn of(norm: &LayerNorm) -> Result<Self> {
        Ok(Self {
            weight: host_vec(&norm.weight)?,
            bias: host_vec(&norm.bias)?,
        })
    }

    /// The rows of `x` [.., dim] normalised. Errors when `x` is not whole rows.
    pub fn forward(&self, x: &[f32]) -> Result<Vec<f32>> {
        let c = self.weight.len();
        if c == 0 || !x.len().is_multiple_of(c) {
            candle_core::bail!("layer norm: {} elements for rows of {c}", x.len());
        }
        Ok(normalise(x, &self.weight, &self.bias))
    }
}

impl CustomOp3 for LayerNormOp {
    fn name(&self) -> &'static str {
        "tip-layer-norm"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (x, w, b) = (cpu_slice(s1, l1)?, cpu_slice(s2, l2)?, cpu_slice(s3, l3)?);
        let c = w.len();
        if c == 0 || b.len() != c || !x.len().is_multiple_of(c) {
            candle_core::bail!(
                "layer norm: {} elements for weight {c} and bias {}",
                x.len(),
                b.len()
            );
        }
        Ok((CpuStorage::F32(normalise(x, w, b)), l1.shape().clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        b: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let c = w.elem_count();
        let (gx, gw, gb) = with_host(x, |xs| {
            with_host(w, |ws| {
                with_host(grad, |g| {
                    let mut gx = vec![0f32; xs.len()];
                    let mut gw = vec![0f32; c];
                    let mut gb = vec![0f32; c];
                    let mut xhat = vec![0f32; c];
                    let mut dyhat = vec![0f32; c];
                    for ((row, gr), gxr) in xs
                        .chunks_exact(c)
                        .zip(g.chunks_exact(c))
                        .zip(gx.chunks_exact_mut(c))
                    {
                        let (mean, rstd) = moments(row);
                        let (mut sum_d, mut sum_dx) = (0f32, 0f32);
                        for j in 0..c {
                            xhat[j] = (row[j] - mean) * rstd;
                            dyhat[j] = gr[j] * ws[j];
                            sum_d += dyhat[j];
                            sum_dx += dyhat[j] * xhat[j];
                            gw[j] += gr[j] * xhat[j];
                            gb[j] += gr[j];
                        }
                        let (mean_d, mean_dx) = (sum_d / c as f32, sum_dx / c as f32);
                        for j in 0..c {
                            gxr[j] = rstd * (dyhat[j] - mean_d - xhat[j] * mean_dx);
                        }
                    }
                    Ok((gx, gw, gb))
                })
            })
        })?;
        let dev = x.device();
        Ok((
            x.track_op()
                .then(|| Tensor::from_vec(gx, x.shape(), dev))
                .transpose()?,
            w.track_op()
                .then(|| Tensor::from_vec(gw, c, dev))
                .transpose()?,
            b.track_op()
                .then(|| Tensor::from_vec(gb, c, dev))
                .transpose()?,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::test_support::{assert_all_close, host, random_var};
    use candle_core::{DType, Device};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn fused_layer_norm_matches_candle_values_and_gradients() {
        let dev = Device::Cpu;
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut var = |dims: &[usize], spread: f32| random_var(&mut rng, dims, spread);
        let (x, w, b) = (var(&[3, 5, 8], 3.0), var(&[8], 1.0), var(&[8], 1.0));
        let norm = LayerNorm {
            weight: w.as_tensor().clone(),
            bias: b.as_tensor().clone(),
        };
        let weights = Tensor::arange(0f32, 120.0, &dev)
            .unwrap()
            .reshape((3, 5, 8))
            .unwrap()
            .sin()
            .unwrap();
        let run = |fused: bool| {
            let y = if fused {
                norm.forward(x.as_tensor()).unwrap()
            } else {
                norm.forward_unfused(x.as_tensor()).unwrap()
            };
            let g = (&y * &weights)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            [
                host(&y),
                host(g.get(x.as_tensor()).unwrap()),
                host(g.get(w.as_tensor()).unwrap()),
                host(g.get(b.as_tensor()).unwrap()),
            ]
        };
        assert_all_close(&run(true), &run(false), 1e-4);
    }

    #[test]
    fn initialised_norm_standardises_rows() {
        // Row (1, 2, 3, 4): mean 2.5, biased variance 1.25, so y = (x - 2.5) / sqrt(1.25 + eps).
        let vm = candle_nn::VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        let norm = LayerNorm::new(4, vb).unwrap();
        let x = Tensor::new(&[[1f32, 2.0, 3.0, 4.0]], &Device::Cpu).unwrap();
        let y = norm.forward(&x).unwrap().to_vec2::<f32>().unwrap();
        let s = (1.25f32 + EPS).sqrt();
        for (v, e) in y[0].iter().zip([-1.5 / s, -0.5 / s, 0.5 / s, 1.5 / s]) {
            assert!((v - e).abs() < 1e-6, "{v} vs {e}");
        }
    }
}
