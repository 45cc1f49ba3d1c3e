//! The model's small layers: a fully connected layer with PyTorch's default initialisation, and
//! dropout whose masks come from a seeded generator.

use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
use candle_nn::{Init, VarBuilder};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::nn::host::{cpu_slice, host_vec, with_host};
use crate::nn::matmul::{Mat, PackedWeight, matmul, matmul_few_rows, matmul_few_rows_packed};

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

    /// The bias, \[out\].
    pub fn bias(&self) -> &Tensor {
        &self.bias
    }

    /// The layer applied to `x` of shape [..., in]: [..., out]. Leading dimensions are
    /// flattened into one matrix product ([`affine`]).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut out = x.dims().to_vec();
        out.pop();
        out.push(self.weight.dim(0)?);
        self.forward_as(x, out)
    }

    /// [`Linear::forward`] with the result read as `shape` (as many elements as [..., out]),
    /// without a reshape node in the graph (whose backward would copy the gradient).
    pub fn forward_as(&self, x: &Tensor, shape: impl Into<Shape>) -> Result<Tensor> {
        let in_dim = self.weight.dim(1)?;
        let x2 = x.reshape((x.elem_count() / in_dim.max(1), in_dim))?;
        affine_as(&x2, &self.weight, &self.bias, shape.into())
    }

    /// `relu(x W^T + b)` of `x` [..., in]: [..., out], as one fused operation ([`affine_relu`]):
    /// no separate ReLU node, whose forward and backward would each walk the whole result (and
    /// from 64k elements hand it to candle's own thread pool).
    pub fn forward_relu(&self, x: &Tensor) -> Result<Tensor> {
        let in_dim = self.weight.dim(1)?;
        let mut out = x.dims().to_vec();
        out.pop();
        out.push(self.weight.dim(0)?);
        let x2 = x.reshape((x.elem_count() / in_dim.max(1), in_dim))?;
        x2.contiguous()?.apply_op3(
            &self.weight.contiguous()?,
            &self.bias.contiguous()?,
            Affine {
                shape: out.into(),
                relu: true,
            },
        )
    }
}

/// `x W^T + b` for `x` [rows, in], `weight` [out, in], `bias` \[out\], as one graph node
/// (the custom op `Affine`) with a hand-written backward pass. In candle's own operations the
/// product, the bias broadcast and their gradients are five nodes, each allocating a result and
/// a zeroed gradient, and its matmul splits these small products over threads at a cost larger
/// than the product ([`crate::nn::matmul`]).
pub fn affine(x: &Tensor, weight: &Tensor, bias: &Tensor) -> Result<Tensor> {
    let shape = Shape::from((x.dim(0)?, weight.dim(0)?));
    affine_as(x, weight, bias, shape)
}

/// [`affine`] with the [rows, out] result read as `shape` (the same number of elements).
pub fn affine_as(x: &Tensor, weight: &Tensor, bias: &Tensor, shape: Shape) -> Result<Tensor> {
    x.contiguous()?.apply_op3(
        &weight.contiguous()?,
        &bias.contiguous()?,
        Affine { shape, relu: false },
    )
}

/// `relu(x W^T + b)` for `x` [rows, in] as one graph node (the fused [`affine`] with the ReLU
/// applied in place; its backward masks the gradient where the result is 0).
pub fn affine_relu(x: &Tensor, weight: &Tensor, bias: &Tensor) -> Result<Tensor> {
    let shape = Shape::from((x.dim(0)?, weight.dim(0)?));
    x.contiguous()?.apply_op3(
        &weight.contiguous()?,
        &bias.contiguous()?,
        Affine { shape, relu: true },
    )
}

/// [`affine`] in candle's own operations: the reference the fused operation is tested against.
pub fn affine_unfused(x: &Tensor, weight: &Tensor, bias: &Tensor) -> Result<Tensor> {
    x.matmul(&weight.t()?)?.broadcast_add(bias)
}

/// Below this many rows the fused linear layer multiplies by dot products
/// ([`matmul_few_rows`]; gemm's kernels block 16 rows at a time).
const FEW_ROWS: usize = 16;

/// The fused `x W^T + b` (with `relu`, `relu(x W^T + b)`): inputs x [R, I], W [O, I], b
/// \[O\]; output [R, O] read as `shape`. Backward: `dx = dy W`, `dW = dy^T x`, `db = sum_rows
/// dy` (each only for an input that needs it), with `dy` zeroed where a ReLU output is 0.
struct Affine {
    shape: Shape,
    relu: bool,
}

impl Affine {
    fn dims(x: &Layout, w: &Layout) -> Result<(usize, usize, usize)> {
        let (rows, input) = x.shape().dims2()?;
        let (out, w_in) = w.shape().dims2()?;
        if w_in != input {
            candle_core::bail!("affine: input [{rows}, {input}] for weight [{out}, {w_in}]");
        }
        Ok((rows, input, out))
    }
}

impl CustomOp3 for Affine {
    fn name(&self) -> &'static str {
        "tip-affine"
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
        let (rows, input, out) = Self::dims(l1, l2)?;
        let (x, w, b) = (cpu_slice(s1, l1)?, cpu_slice(s2, l2)?, cpu_slice(s3, l3)?);
        if b.len() != out || self.shape.elem_count() != rows * out {
            candle_core::bail!(
                "affine: bias of {} for {out} outputs, result {:?} for [{rows}, {out}]",
                b.len(),
                self.shape
            );
        }
        let mut y = Vec::with_capacity(rows * out);
        affine_into(&mut y, x, (rows, input), (w, b, None), self.relu)?;
        Ok((CpuStorage::F32(y), self.shape.clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        b: &Tensor,
        res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (rows, input) = x.dims2()?;
        let out = w.dim(0)?;
        let masked;
        let grad = if self.relu {
            masked = with_host(grad, |g| {
                with_host(res, |y| {
                    let m: Vec<f32> = g
                        .iter()
                        .zip(y)
                        .map(|(&g, &y)| if y > 0.0 { g } else { 0.0 })
                        .collect();
                    Tensor::from_vec(m, grad.shape(), grad.device())
                })
            })?;
            &masked
        } else {
            grad
        };
        with_host(grad, |g| {
            let gx = if x.track_op() {
                let mut gx = vec![0f32; rows * input];
                with_host(w, |w| {
                    matmul(
                        &mut gx,
                        Mat::new(g, rows, out),
                        Mat::new(w, out, input),
                        false,
                    )
                })?;
                Some(Tensor::from_vec(gx, (rows, input), x.device())?)
            } else {
                None
            };
            let gw = if w.track_op() {
                let mut gw = vec![0f32; out * input];
                with_host(x, |x| {
                    matmul(
                        &mut gw,
                        Mat::new(g, rows, out).t(),
                        Mat::new(x, rows, input),
                        false,
                    )
                })?;
                Some(Tensor::from_vec(gw, (out, input), w.device())?)
            } else {
                None
            };
            let gb = if b.track_op() {
                let mut gb = vec![0f32; out];
                for row in g.chunks_exact(out) {
                    for (s, v) in gb.iter_mut().zip(row) {
                        *s += v;
                    }
                }
                Some(Tensor::from_vec(gb, out, b.device())?)
            } else {
                None
            };
            Ok((gx, gw, gb))
        })
    }
}

/// `y = x W^T + b` (with `relu`, `relu(x W^T + b)`) for `x` [rows, input], `w` [out, input] and
/// `b` \[out\] into `y` (cleared first): the one body of the fused layer's forward pass, for
/// candle's graph (`Affine`) and for inference on host buffers ([`HostLinear`]). Fewer than
/// [`FEW_ROWS`] rows multiply by dot products (through `packed`, the same weight laid out for
/// [`matmul_few_rows_packed`], when given: the same bits, faster), more through `gemm`.
fn affine_into(
    y: &mut Vec<f32>,
    x: &[f32],
    (rows, input): (usize, usize),
    (w, b, packed): (&[f32], &[f32], Option<&PackedWeight>),
    relu: bool,
) -> Result<()> {
    let out = b.len();
    y.clear();
    for _ in 0..rows {
        y.extend_from_slice(b);
    }
    if rows < FEW_ROWS {
        match packed {
            Some(p) => matmul_few_rows_packed(y, x, rows, p)?,
            None => matmul_few_rows(y, x, rows, w, out, input)?,
        }
    } else {
        matmul(
            y,
            Mat::new(x, rows, input),
            Mat::new(w, out, input).t(),
            true,
        )?;
    }
    if relu {
        y.iter_mut().for_each(|v| *v = v.max(0.0));
    }
    Ok(())
}

/// A [`Linear`] layer's weights copied to the host once, for inference without a graph: the
/// same arithmetic as the fused layer ([`affine_into`]), bit for bit.
#[derive(Debug, Clone)]
pub struct HostLinear {
    weight: Vec<f32>,
    bias: Vec<f32>,
    packed: PackedWeight,
}

impl HostLinear {
    /// The weights of `layer`.
    pub fn of(layer: &Linear) -> Result<Self> {
        let (out, input) = layer.weight.dims2()?;
        let weight = host_vec(&layer.weight)?;
        Ok(Self {
            packed: PackedWeight::new(&weight, out, input)?,
            weight,
            bias: host_vec(&layer.bias)?,
        })
    }

    /// Outputs of the layer.
    pub fn outputs(&self) -> usize {
        self.bias.len()
    }

    /// `y = x W^T + b` (with `relu`, `relu(x W^T + b)`) for the rows of `x` [rows, in], into
    /// `y` [rows, out]. Errors when `x` is not whole rows.
    pub fn forward_into(&self, x: &[f32], relu: bool, y: &mut Vec<f32>) -> Result<()> {
        let input = self.packed.inputs();
        if input == 0 || !x.len().is_multiple_of(input) {
            candle_core::bail!("linear: {} inputs for rows of {input}", x.len());
        }
        let rows = x.len() / input;
        let parts = (
            self.weight.as_slice(),
            self.bias.as_slice(),
            Some(&self.packed),
        );
        affine_into(y, x, (rows, input), parts, relu)
    }

    /// [`HostLinear::forward_into`] into a new buffer.
    pub fn forward(&self, x: &[f32], relu: bool) -> Result<Vec<f32>> {
        let mut y = Vec::with_capacity(x.len() / self.packed.inputs().max(1) * self.outputs());
        self.forward_into(x, relu, &mut y)?;
        Ok(y)
    }
}

/// Inverted dropout with probability `p` (PyTorch's `nn.Dropout`): at training time each
/// element is zeroed with probability p and the rest scaled by 1 / (1 - p); at evaluation time
/// it is the identity. The mask is drawn from `rng` (one `u < p` test per element, row-major).
pub fn dropout(x: &Tensor, p: f32, rng: Option<&mut ChaCha8Rng>) -> Result<Tensor> {
    match dropout_mask(x.elem_count(), p, rng) {
        Some(mask) => x.mul(&Tensor::from_vec(mask, x.shape(), x.device())?),
        None => Ok(x.clone()),
    }
}

/// The multipliers of [`dropout`] for `n` elements (0 or 1 / (1 - p)), or `None` when
/// dropout is off (no generator, or p = 0).
pub fn dropout_mask(n: usize, p: f32, rng: Option<&mut ChaCha8Rng>) -> Option<Vec<f32>> {
    let rng = rng?;
    if p <= 0.0 {
        return None;
    }
    let keep = 1.0 / (1.0 - p);
    Some(
        (0..n)
            .map(|_| if rng.random::<f32>() < p { 0.0 } else { keep })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::test_support::{assert_all_close, host, random_var};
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
    fn fused_affine_matches_candle_values_and_gradients() {
        use candle_core::Var;
        let dev = Device::Cpu;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut var = |dims: &[usize]| random_var(&mut rng, dims, 1.0);
        let (w, b) = (var(&[9, 5]), var(&[9]));
        // 7 rows for 9 outputs multiply transposed (fewer than 16 rows); 20 rows do not.
        for x in [var(&[7, 5]), var(&[20, 5])] {
            let rows = x.dim(0).unwrap();
            // A loss that weighs every output differently, so every gradient element differs.
            let weights = Tensor::arange(0f32, (rows * 9) as f32, &dev)
                .unwrap()
                .reshape((rows, 9))
                .unwrap();
            let run = |f: fn(&Tensor, &Tensor, &Tensor) -> Result<Tensor>| {
                let y = f(x.as_tensor(), w.as_tensor(), b.as_tensor()).unwrap();
                let grads = (&y * &weights)
                    .unwrap()
                    .sum_all()
                    .unwrap()
                    .backward()
                    .unwrap();
                let g = |v: &Var| host(grads.get(v.as_tensor()).unwrap());
                [host(&y), g(&x), g(&w), g(&b)]
            };
            let close = |fused: [Vec<f32>; 4], plain: [Vec<f32>; 4]| {
                assert_all_close(&fused, &plain, 1e-4);
            };
            close(run(affine), run(affine_unfused));
            // The fused ReLU against candle's affine then relu: some outputs are cut.
            fn relu_unfused(x: &Tensor, w: &Tensor, b: &Tensor) -> Result<Tensor> {
                affine_unfused(x, w, b)?.relu()
            }
            let fused = run(affine_relu);
            assert!(fused[0].iter().filter(|&&v| v == 0.0).count() > rows);
            close(fused, run(relu_unfused));
        }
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
