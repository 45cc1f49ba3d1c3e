//! A single-layer LSTM over a whole sequence as one fused operation: the input projection of
//! all steps is one matrix product, and nothing leaves the operation between steps.
//!
//! PyTorch's `nn.LSTM` equations and gate order (i, f, g, o), with its parameter names and
//! shapes (`weight_ih` [4H, I], `weight_hh` [4H, H], `bias_ih` and `bias_hh` \[4H\]) and its
//! initialisation (all uniform in ±1/sqrt(H)):
//!
//! ```text
//! [i; f; g; o] = W_ih x_t + b_ih + W_hh h_{t-1} + b_hh
//! i, f, o = sigmoid(.), g = tanh(.)
//! c_t = f * c_{t-1} + i * g,   h_t = o * tanh(c_t),   h_0 = c_0 = 0
//! ```

use std::sync::Mutex;

use candle_core::{CpuStorage, CustomOp2, Layout, Result, Shape, Tensor};
use candle_nn::VarBuilder;

use crate::nn::host::{cpu_slice, with_host};
use crate::nn::layers::{affine_unfused, pytorch_init};
use crate::nn::matmul::{Mat, matmul};

/// LSTM parameters for input size I and hidden size H.
#[derive(Debug, Clone)]
pub struct Lstm {
    weight_ih: Tensor,
    weight_hh: Tensor,
    bias_ih: Tensor,
    bias_hh: Tensor,
    hidden: usize,
}

impl Lstm {
    /// An LSTM from `input` features to `hidden` units with PyTorch's names and initialisation.
    pub fn new(input: usize, hidden: usize, vb: VarBuilder) -> Result<Self> {
        let init = pytorch_init(hidden);
        let weight_ih = vb.get_with_hints((4 * hidden, input), "weight_ih", init)?;
        let weight_hh = vb.get_with_hints((4 * hidden, hidden), "weight_hh", init)?;
        let bias_ih = vb.get_with_hints(4 * hidden, "bias_ih", init)?;
        let bias_hh = vb.get_with_hints(4 * hidden, "bias_hh", init)?;
        Ok(Self {
            weight_ih,
            weight_hh,
            bias_ih,
            bias_hh,
            hidden,
        })
    }

    /// The final hidden state h_T [N, H] of the sequences `x` [N, T, I] (T >= 1), as one
    /// fused operation ([`LstmSequence`]) with a hand-written backward pass through time. The
    /// weights are packed into its second input on every call, so that the packing follows
    /// the variables as training updates them.
    pub fn last_hidden(&self, x: &Tensor) -> Result<Tensor> {
        let input = self.weight_ih.dim(1)?;
        x.contiguous()?
            .apply_op2(&self.packed()?, LstmSequence::new(input, self.hidden))
    }

    /// The weights packed as [`LstmSequence`] takes them, [4H, I + H + 1].
    fn packed(&self) -> Result<Tensor> {
        let bias = (&self.bias_ih + &self.bias_hh)?.unsqueeze(1)?;
        Tensor::cat(&[&self.weight_ih, &self.weight_hh, &bias], 1)
    }

    /// [`Lstm::last_hidden`] in elementary tensor operations, one small graph per step: the
    /// reference the fused operation is tested against.
    pub fn last_hidden_unfused(&self, x: &Tensor) -> Result<Tensor> {
        let (n, steps, input) = x.dims3()?;
        let bias = (&self.bias_ih + &self.bias_hh)?;
        let xproj = affine_unfused(&x.reshape((n * steps, input))?, &self.weight_ih, &bias)?
            .reshape((n, steps, 4 * self.hidden))?;
        let w_hh_t = self.weight_hh.t()?;
        let hd = self.hidden;
        let mut state: Option<(Tensor, Tensor)> = None;
        for t in 0..xproj.dim(1)? {
            let mut gates = xproj.narrow(1, t, 1)?.squeeze(1)?;
            if let Some((h, _)) = &state {
                gates = (gates + h.matmul(&w_hh_t)?)?;
            }
            let s = candle_nn::ops::sigmoid(&gates)?;
            let i = s.narrow(1, 0, hd)?;
            let g = gates.narrow(1, 2 * hd, hd)?.tanh()?;
            let o = s.narrow(1, 3 * hd, hd)?;
            let c = match &state {
                Some((_, c)) => ((s.narrow(1, hd, hd)? * c)? + (i * g)?)?,
                None => (i * g)?,
            };
            let h = (o * c.tanh()?)?;
            state = Some((h, c));
        }
        match state {
            Some((h, _)) => Ok(h),
            None => candle_core::bail!("lstm over an empty sequence"),
        }
    }
}

/// An [`Lstm`]'s weights unpacked on the host once, for inference without a graph: the fused
/// operation's own forward pass ([`LstmSequence`]), bit for bit.
#[derive(Debug, Clone)]
pub struct HostLstm {
    input: usize,
    hidden: usize,
    w: Weights,
}

impl HostLstm {
    /// The weights of `lstm`.
    pub fn of(lstm: &Lstm) -> Result<Self> {
        let input = lstm.weight_ih.dim(1)?;
        let op = LstmSequence::new(input, lstm.hidden);
        let w = with_host(&lstm.packed()?, |p| op.unpack(p))?;
        Ok(Self {
            input,
            hidden: lstm.hidden,
            w,
        })
    }

    /// The final hidden states h_T [N, H] of the sequences `x` [N, T, I] (T >= 1).
    pub fn last_hidden(&self, x: &[f32], n: usize, steps: usize) -> Result<Vec<f32>> {
        let op = LstmSequence::new(self.input, self.hidden);
        Ok(op
            .run(x, &self.w, steps, n)?
            .last_hidden(self.hidden)
            .to_vec())
    }
}

/// `e^x` without libm, in a form the compiler vectorises (libm's `expf` is a call per element
/// and was the largest item of the recurrence): Cody and Waite's range reduction `x = n ln 2 +
/// r`, |r| <= ln 2 / 2, then the Taylor polynomial of degree 7 in r, whose remainder
/// `r^8 / 8!` is below 1e-8 relative; `2^n` is built in the exponent bits. Inputs are clamped
/// to [-87, 88], where `e^x` is a normal f32, which is all a sigmoid needs.
fn exp(x: f32) -> f32 {
    // ln 2 split into a part with 9 significant bits (n ln2_hi is exact for |n| < 2^15) and
    // the rest (Cephes' constants).
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // 1.5 * 2^23: adding and subtracting it rounds an f32 of magnitude < 2^22 to an integer.
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    let n = (x * std::f32::consts::LOG2_E + ROUND) - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // 2^n from the bits of n + 127 + ROUND, whose low mantissa bits hold the integer n + 127
    // (in 1..=254): integer operations only, which vectorise where a float-to-int cast does
    // not.
    let biased = (n + 127.0 + ROUND).to_bits().wrapping_sub(ROUND.to_bits());
    p * f32::from_bits(biased << 23)
}

/// `1 / (1 + e^-x)`.
fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// `tanh x = 1 - 2 / (e^{2x} + 1)`: one `exp`; absolute error below 2e-7, which is all the
/// recurrence needs (1 and -1 at the clamp).
fn tanh(x: f32) -> f32 {
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

/// What the forward pass keeps for the backward pass, all [T, N, ...] row-major.
struct Trace {
    steps: usize,
    n: usize,
    /// The inputs, time-major: [T, N, I].
    x: Vec<f32>,
    /// Activated gates i, f, g, o per step: [T, N, 4H].
    gates: Vec<f32>,
    /// Cell states c_t: [T, N, H].
    c: Vec<f32>,
    /// tanh(c_t): [T, N, H].
    tanh_c: Vec<f32>,
    /// Hidden states h_t: [T, N, H].
    h: Vec<f32>,
}

/// The LSTM's weights unpacked from the op's second input, [4H, I + H + 1] rows of
/// `[W_ih | W_hh | b_ih + b_hh]`.
#[derive(Debug, Clone)]
struct Weights {
    ih: Vec<f32>,
    hh: Vec<f32>,
    bias: Vec<f32>,
}

impl Trace {
    /// h_T [N, H], the last step's hidden states.
    fn last_hidden(&self, hidden: usize) -> &[f32] {
        &self.h[(self.steps - 1) * self.n * hidden..]
    }
}

/// `[a, t, b]` row-major -> `[t, a, b]`: swaps the two leading axes.
fn swap_leading(v: &[f32], a: usize, t: usize, b: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(v.len());
    for ti in 0..t {
        for ai in 0..a {
            let at = (ai * t + ti) * b;
            out.extend_from_slice(&v[at..at + b]);
        }
    }
    out
}

/// The whole LSTM over all steps as one graph node: inputs the sequences x [N, T, I] and the
/// packed weights [4H, I + H + 1] (`[W_ih | W_hh | b_ih + b_hh]`, so that one operation takes
/// them all), output h_T [N, H]. The input projection of all steps is one matrix product, the
/// recurrent products go straight into the trace's buffers ([`crate::nn::matmul`]), and the gates
/// are loops over contiguous blocks of H that the compiler vectorises; no [N, T, 4H] tensor
/// enters the graph. The forward pass keeps its activations for the backward pass
/// (recomputed if absent).
pub struct LstmSequence {
    input: usize,
    hidden: usize,
    trace: Mutex<Option<Trace>>,
}

impl LstmSequence {
    /// The operation for `input` features and `hidden` units.
    pub fn new(input: usize, hidden: usize) -> Self {
        Self {
            input,
            hidden,
            trace: Mutex::new(None),
        }
    }

    fn unpack(&self, packed: &[f32]) -> Result<Weights> {
        let (i, h) = (self.input, self.hidden);
        let width = i + h + 1;
        if packed.len() != 4 * h * width {
            candle_core::bail!(
                "lstm: {} packed weights for I {i}, H {h}, expected {}",
                packed.len(),
                4 * h * width
            );
        }
        let mut w = Weights {
            ih: Vec::with_capacity(4 * h * i),
            hh: Vec::with_capacity(4 * h * h),
            bias: Vec::with_capacity(4 * h),
        };
        for row in packed.chunks_exact(width) {
            w.ih.extend_from_slice(&row[..i]);
            w.hh.extend_from_slice(&row[i..i + h]);
            w.bias.push(row[i + h]);
        }
        Ok(w)
    }

    fn run(&self, x: &[f32], w: &Weights, steps: usize, n: usize) -> Result<Trace> {
        let (input, h) = (self.input, self.hidden);
        let h4 = 4 * h;
        if steps == 0 || x.len() != n * steps * input {
            candle_core::bail!(
                "lstm: {} inputs for N {n}, T {steps}, I {input} (T must be >= 1)",
                x.len()
            );
        }
        let x = swap_leading(x, n, steps, input);
        // Every step's input projection W_ih x_t + b in one product: [T N, 4H].
        let mut gates = Vec::with_capacity(steps * n * h4);
        for _ in 0..steps * n {
            gates.extend_from_slice(&w.bias);
        }
        matmul(
            &mut gates,
            Mat::new(&x, steps * n, input),
            Mat::new(&w.ih, h4, input).t(),
            true,
        )?;
        let w_t = Mat::new(&w.hh, h4, h).t();
        let mut trace = Trace {
            steps,
            n,
            x,
            gates,
            c: vec![0.0; steps * n * h],
            tanh_c: vec![0.0; steps * n * h],
            h: vec![0.0; steps * n * h],
        };
        let nh = n * h;
        for t in 0..steps {
            let (gs, hs) = (t * n * h4, t * nh);
            let gates = &mut trace.gates[gs..gs + n * h4];
            if t > 0 {
                matmul(gates, Mat::new(&trace.h[hs - nh..hs], n, h), w_t, true)?;
            }
            for row in 0..n {
                let g = &mut gates[row * h4..(row + 1) * h4];
                let (ifg, o) = g.split_at_mut(3 * h);
                let (i_f, gg) = ifg.split_at_mut(2 * h);
                i_f.iter_mut().for_each(|v| *v = sigmoid(*v));
                o.iter_mut().for_each(|v| *v = sigmoid(*v));
                gg.iter_mut().for_each(|v| *v = tanh(*v));
                let k = hs + row * h;
                let (i, f, gg, o) = (&g[..h], &g[h..2 * h], &g[2 * h..3 * h], &g[3 * h..]);
                // c_t = f c_{t-1} + i g (c_{t-1} = 0 at t = 0), then tanh c_t and h_t.
                let (before, now) = trace.c.split_at_mut(k);
                let c = &mut now[..h];
                match t {
                    0 => c
                        .iter_mut()
                        .zip(i)
                        .zip(gg)
                        .for_each(|((c, i), g)| *c = i * g),
                    _ => {
                        let prev = &before[k - nh..k - nh + h];
                        for ((((c, p), f), i), g) in c.iter_mut().zip(prev).zip(f).zip(i).zip(gg) {
                            *c = f * p + i * g;
                        }
                    }
                }
                let tanh_c = &mut trace.tanh_c[k..k + h];
                tanh_c
                    .iter_mut()
                    .zip(c.iter())
                    .for_each(|(tc, c)| *tc = tanh(*c));
                let hk = &mut trace.h[k..k + h];
                hk.iter_mut()
                    .zip(o)
                    .zip(tanh_c.iter())
                    .for_each(|((hv, o), tc)| *hv = o * tc);
            }
        }
        Ok(trace)
    }

    /// Backward pass through time from the gradient of h_T: the gradient of the inputs
    /// [N, T, I] (when `with_x`) and of the packed weights [4H, I + H + 1].
    fn backward(
        &self,
        trace: &Trace,
        w: &Weights,
        grad_h: &[f32],
        with_x: bool,
    ) -> Result<(Option<Vec<f32>>, Vec<f32>)> {
        let (steps, n, input, h) = (trace.steps, trace.n, self.input, self.hidden);
        let (h4, nh) = (4 * h, n * h);
        let mut dgates = vec![0f32; steps * n * h4];
        let mut dh = grad_h.to_vec();
        let mut dc = vec![0f32; nh];
        for t in (0..steps).rev() {
            let (gs, hs) = (t * n * h4, t * nh);
            let zeros = vec![0f32; h];
            for row in 0..n {
                let at = gs + row * h4;
                let g = &trace.gates[at..at + h4];
                let (d_if, d_go) = dgates[at..at + h4].split_at_mut(2 * h);
                let (di, df) = d_if.split_at_mut(h);
                let (dg, d_o) = d_go.split_at_mut(h);
                let k = row * h;
                let tanh_c = &trace.tanh_c[hs + k..hs + k + h];
                let c_prev = match t {
                    0 => &zeros[..],
                    _ => &trace.c[hs + k - nh..hs + k - nh + h],
                };
                let (dh, dc) = (&dh[k..k + h], &mut dc[k..k + h]);
                let (gi, gf, ggs, go) = (&g[..h], &g[h..2 * h], &g[2 * h..3 * h], &g[3 * h..h4]);
                let (di, df, dg, d_o) = (&mut di[..h], &mut df[..h], &mut dg[..h], &mut d_o[..h]);
                let c_prev = &c_prev[..h];
                for j in 0..h {
                    let (i, f, gg, o) = (gi[j], gf[j], ggs[j], go[j]);
                    let tc = tanh_c[j];
                    let dhk = dh[j];
                    let dct = dc[j] + dhk * o * (1.0 - tc * tc);
                    di[j] = dct * gg * i * (1.0 - i);
                    df[j] = dct * c_prev[j] * f * (1.0 - f);
                    dg[j] = dct * i * (1.0 - gg * gg);
                    d_o[j] = dhk * tc * o * (1.0 - o);
                    dc[j] = dct * f;
                }
            }
            if t > 0 {
                let dg = Mat::new(&dgates[gs..gs + n * h4], n, h4);
                matmul(&mut dh, dg, Mat::new(&w.hh, h4, h), false)?;
            }
        }
        let all = Mat::new(&dgates, steps * n, h4);
        // dW_ih = sum_t dgates_t^T x_t, dW_hh = sum_{t >= 1} dgates_t^T h_{t-1}, db = sum dgates.
        let mut grad_ih = vec![0f32; h4 * input];
        matmul(
            &mut grad_ih,
            all.t(),
            Mat::new(&trace.x, steps * n, input),
            false,
        )?;
        let mut grad_hh = vec![0f32; h4 * h];
        if steps > 1 {
            let rows = (steps - 1) * n;
            matmul(
                &mut grad_hh,
                Mat::new(&dgates[n * h4..], rows, h4).t(),
                Mat::new(&trace.h[..rows * h], rows, h),
                false,
            )?;
        }
        let mut grad_b = vec![0f32; h4];
        for row in dgates.chunks_exact(h4) {
            grad_b.iter_mut().zip(row).for_each(|(s, v)| *s += v);
        }
        let mut packed = Vec::with_capacity(h4 * (input + h + 1));
        for r in 0..h4 {
            packed.extend_from_slice(&grad_ih[r * input..(r + 1) * input]);
            packed.extend_from_slice(&grad_hh[r * h..(r + 1) * h]);
            packed.push(grad_b[r]);
        }
        let grad_x = if with_x {
            let mut gx = vec![0f32; steps * n * input];
            matmul(&mut gx, all, Mat::new(&w.ih, h4, input), false)?;
            Some(swap_leading(&gx, steps, n, input))
        } else {
            None
        };
        Ok((grad_x, packed))
    }
}

impl CustomOp2 for LstmSequence {
    fn name(&self) -> &'static str {
        "tip-lstm"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (n, steps, _) = l1.shape().dims3()?;
        let w = self.unpack(cpu_slice(s2, l2)?)?;
        let trace = self.run(cpu_slice(s1, l1)?, &w, steps, n)?;
        let h = self.hidden;
        let last = trace.last_hidden(h).to_vec();
        if let Ok(mut slot) = self.trace.lock() {
            *slot = Some(trace);
        }
        Ok((CpuStorage::F32(last), Shape::from((n, h))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        packed: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let (n, steps, _) = x.dims3()?;
        let with_x = x.track_op();
        let (gx, gw) = with_host(packed, |p| {
            let w = self.unpack(p)?;
            with_host(grad, |g| {
                let slot = self
                    .trace
                    .lock()
                    .map_err(|_| candle_core::Error::Msg("lstm trace lock poisoned".into()))?;
                match slot.as_ref() {
                    Some(trace) => self.backward(trace, &w, g, with_x),
                    None => {
                        let trace = with_host(x, |x| self.run(x, &w, steps, n))?;
                        self.backward(&trace, &w, g, with_x)
                    }
                }
            })
        })?;
        let gx = match gx {
            Some(gx) => Some(Tensor::from_vec(gx, x.shape(), x.device())?),
            None => None,
        };
        Ok((
            gx,
            Some(Tensor::from_vec(gw, packed.shape(), packed.device())?),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};
    use std::collections::HashMap;

    #[test]
    fn fast_exp_sigmoid_and_tanh_match_f64() {
        // Every 1/1000 over [-80, 80]: e^x within 3e-7 relative of f64's exp (a few f32 ulps;
        // the polynomial's own error is below 1e-8), sigmoid and tanh within 2e-7 absolute (near
        // tanh = -1, `e^{2x} + 1` rounds to 1 once e^{2x} is below half an f32 ulp, 6e-8).
        for i in -80_000..=80_000 {
            let x = i as f32 / 1000.0;
            let xd = f64::from(x);
            let e = xd.exp();
            assert!(((f64::from(exp(x)) - e) / e).abs() < 3e-7, "exp {x}");
            let s = 1.0 / (1.0 + (-xd).exp());
            assert!((f64::from(sigmoid(x)) - s).abs() < 2e-7, "sigmoid {x}");
            assert!((f64::from(tanh(x)) - xd.tanh()).abs() < 2e-7, "tanh {x}");
        }
        // Far outside the clamp: e^-87 = 1.6e-38, so sigmoid(-inf) comes out as that, not 0.
        assert!(sigmoid(-1e30) < 2e-38 && sigmoid(1e30) == 1.0);
        assert_eq!((tanh(-1e30), tanh(1e30)), (-1.0, 1.0));
    }

    #[test]
    fn one_unit_matches_a_hand_calculation() {
        // I = H = 1; every weight 0.5, every bias 0. Step 1, x = 1: every gate's pre-activation
        // is 0.5; i = f = o = sigmoid(0.5) = 0.6224593, g = tanh(0.5) = 0.4621172;
        // c1 = i g = 0.2876491, h1 = o tanh(c1) = 0.6224593 * 0.2799696 = 0.1742697.
        // Step 2, x = 0: pre = 0.5 h1 = 0.0871349; i = f = o = 0.5217699, g = 0.0869150;
        // c2 = f c1 + i g = 0.1500867 + 0.0453496 = 0.1954363, h2 = o tanh(c2) = 0.1006940.
        // (python3: s = lambda z: 1 / (1 + math.exp(-z)); the two steps with math.tanh.)
        let dev = Device::Cpu;
        let mut ts = HashMap::new();
        let fill = |r, c, v: f32| Tensor::full(v, (r, c), &dev).unwrap();
        ts.insert("weight_ih".to_string(), fill(4, 1, 0.5));
        ts.insert("weight_hh".to_string(), fill(4, 1, 0.5));
        ts.insert(
            "bias_ih".to_string(),
            Tensor::zeros(4, DType::F32, &dev).unwrap(),
        );
        ts.insert(
            "bias_hh".to_string(),
            Tensor::zeros(4, DType::F32, &dev).unwrap(),
        );
        let lstm = Lstm::new(1, 1, VarBuilder::from_tensors(ts, DType::F32, &dev)).unwrap();
        let x = Tensor::new(&[[[1f32], [0.0]]], &dev).unwrap();
        let h = lstm.last_hidden(&x).unwrap().to_vec2::<f32>().unwrap();
        assert!((h[0][0] - 0.100_694).abs() < 1e-6, "{}", h[0][0]);
        let h1 = lstm
            .last_hidden(&x.narrow(1, 0, 1).unwrap())
            .unwrap()
            .to_vec2::<f32>()
            .unwrap();
        assert!((h1[0][0] - 0.174_269_7).abs() < 1e-6, "{}", h1[0][0]);
    }

    #[test]
    fn fused_sequence_matches_the_unfused_graph() {
        use crate::nn::init::{SeededInit, sorted_vars};
        use crate::nn::seed::{Stream, rng};
        use candle_core::Var;
        use candle_nn::VarMap;
        use rand::{Rng, SeedableRng};

        let vm = VarMap::new();
        let lstm = Lstm::new(3, 5, SeededInit::var_builder(&vm, rng(9, Stream::Init))).unwrap();
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let xs: Vec<f32> = (0..4 * 6 * 3).map(|_| r.random_range(-2.0..2.0)).collect();
        let x = Var::from_tensor(&Tensor::from_vec(xs, (4, 6, 3), &Device::Cpu).unwrap()).unwrap();
        let host = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let close = |a: &[f32], b: &[f32]| {
            a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (p - q).abs() < 1e-5)
        };
        let fused = lstm.last_hidden(&x).unwrap();
        let plain = lstm.last_hidden_unfused(&x).unwrap();
        assert!(close(&host(&fused), &host(&plain)));
        // Gradients of a weighted sum of h_T with respect to the input and every weight.
        let w = Tensor::from_vec(
            (0..20).map(|i| 0.1 * i as f32 - 1.0).collect(),
            (4, 5),
            &Device::Cpu,
        )
        .unwrap();
        let gf = (fused * &w).unwrap().sum_all().unwrap().backward().unwrap();
        let gp = (plain * &w).unwrap().sum_all().unwrap().backward().unwrap();
        let mut vars: Vec<Var> = sorted_vars(&vm).unwrap().into_iter().map(|v| v.1).collect();
        vars.push(x);
        for v in &vars {
            let (a, b) = (gf.get(v).unwrap(), gp.get(v).unwrap());
            assert!(close(&host(a), &host(b)), "{:?}", v.dims());
        }
    }
}
