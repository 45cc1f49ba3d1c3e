//! A PointNet encoder of polylines (Qi et al. 2017) as one fused operation: two per-point
//! layers with ReLU, then the max over each polyline's points ([`super::segment`]).
//!
//! ```text
//! h1 = relu(x W1^T + b1)   [N, P]      h2 = relu(h1 W2^T + b2)   [N, H]
//! out[slot] = max over the slot's points of h2                  [slots, H]
//! ```
//!
//! Why fused: the per-point activations are the largest tensors of the vector backbone (about
//! 16,000 points of a shard of 16 maps, times 96 columns), and in candle's graph every tensor
//! costs a zero-filled gradient and an addition in the backward pass, handed from 64k elements
//! to candle's own thread pool; measured, that pool's barrier took over a third of a training
//! step on two shared cores. Here the activations stay inside the operation (kept for the
//! backward pass), and only the pooled [slots, H] result enters the graph. The max sends each
//! column's gradient to its first arg-max point alone, and none where the maximum is 0 (a ReLU
//! that is off).

use std::sync::{Arc, Mutex};

use candle_core::{CpuStorage, CustomOp2, Layout, Result, Shape, Tensor};
use candle_nn::VarBuilder;

use crate::nn::host::{cpu_slice, host_vec, vectorized, with_host};
use crate::nn::layers::{Linear, affine_unfused};
use crate::nn::matmul::{Mat, matmul};
use crate::nn::segment::{Segments, segment_max_unfused};

/// Two per-point layers (`point1`, `point2`, each `weight`/`bias`) and the max per polyline.
#[derive(Debug, Clone)]
pub struct PointNet {
    point1: Linear,
    point2: Linear,
}

impl PointNet {
    /// An encoder of points of `features` columns through `hidden` to `out` columns.
    pub fn new(features: usize, hidden: usize, out: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            point1: Linear::new(features, hidden, vb.pp("point1"))?,
            point2: Linear::new(hidden, out, vb.pp("point2"))?,
        })
    }

    /// One row per slot [slots, out] from the packed points [N, features] of `segments`, as
    /// one fused operation (the weights packed into its second input on every call).
    pub fn forward(&self, points: &Tensor, segments: &Arc<Segments>) -> Result<Tensor> {
        points
            .contiguous()?
            .apply_op2(&self.packed()?, self.op(segments)?)
    }

    /// The weights packed as the fused operation takes them: `[W1; b1; W2; b2]` flattened.
    fn packed(&self) -> Result<Tensor> {
        let (p1, p2) = (&self.point1, &self.point2);
        Tensor::cat(
            &[
                &p1.weight().flatten_all()?,
                p1.bias(),
                &p2.weight().flatten_all()?,
                p2.bias(),
            ],
            0,
        )
    }

    /// The fused operation over `segments`.
    fn op(&self, segments: &Arc<Segments>) -> Result<PointOp> {
        Ok(PointOp {
            features: self.point1.weight().dim(1)?,
            hidden: self.point1.weight().dim(0)?,
            out: self.point2.weight().dim(0)?,
            segments: Arc::clone(segments),
            trace: Mutex::new(None),
        })
    }

    /// [`PointNet::forward`] in candle's operations (and [`segment_max_unfused`]): the
    /// reference the fused operation is tested against.
    pub fn forward_unfused(&self, points: &Tensor, segments: &Segments) -> Result<Tensor> {
        let (p1, p2) = (&self.point1, &self.point2);
        let h1 = affine_unfused(points, p1.weight(), p1.bias())?.relu()?;
        let h2 = affine_unfused(&h1, p2.weight(), p2.bias())?.relu()?;
        segment_max_unfused(&h2, segments)
    }
}

/// A [`PointNet`]'s weights copied to the host once, for inference without a graph: the fused
/// operation's own forward pass, bit for bit.
#[derive(Debug, Clone)]
pub struct HostPointNet {
    net: PointNet,
    packed: Vec<f32>,
}

impl HostPointNet {
    /// The weights of `net`.
    pub fn of(net: &PointNet) -> Result<Self> {
        Ok(Self {
            net: net.clone(),
            packed: host_vec(&net.packed()?)?,
        })
    }

    /// One row per slot [slots, out] from the packed points `x` [N, features] of `segments`.
    pub fn forward(&self, x: &[f32], segments: &Arc<Segments>) -> Result<Vec<f32>> {
        let op = self.net.op(segments)?;
        let trace = op.run(x, &op.unpack(&self.packed)?)?;
        Ok(op.pooled(&trace))
    }
}

/// No arg-max row: the slot has no points.
const NONE: u32 = u32::MAX;

/// The forward pass's activations and the arg-max row of every (slot, column) ([`NONE`] for
/// an empty slot).
struct Trace {
    h1: Vec<f32>,
    h2: Vec<f32>,
    argmax: Vec<u32>,
}

struct PointOp {
    features: usize,
    hidden: usize,
    out: usize,
    segments: Arc<Segments>,
    trace: Mutex<Option<Trace>>,
}

/// `v = max(v, 0)` in place, run by [`vectorized`].
struct Relu<'a>(&'a mut [f32]);

impl pulp::WithSimd for Relu<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        for v in self.0.iter_mut() {
            *v = if *v > 0.0 { *v } else { 0.0 };
        }
    }
}

/// The first arg-max row of every (slot, column) of `h2` [N, h], run by [`vectorized`].
struct ArgMax<'a> {
    h2: &'a [f32],
    h: usize,
    groups: &'a [(usize, usize, usize)],
    argmax: &'a mut [u32],
}

impl pulp::WithSimd for ArgMax<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            h2,
            h,
            groups,
            argmax,
        } = self;
        let mut best = vec![0f32; h];
        for &(slot, start, end) in groups {
            let arg = &mut argmax[slot * h..(slot + 1) * h];
            best.copy_from_slice(&h2[start * h..(start + 1) * h]);
            arg.fill(start as u32);
            for r in start + 1..end {
                // Branch-free, so that the columns vectorise: the first row of the maximum.
                let row = r as u32;
                for ((b, a), &v) in best.iter_mut().zip(arg.iter_mut()).zip(&h2[r * h..][..h]) {
                    let better = v > *b;
                    *b = if better { v } else { *b };
                    *a = if better { row } else { *a };
                }
            }
        }
    }
}

/// The four blocks of the packed weights.
struct Weights<'a> {
    w1: &'a [f32],
    b1: &'a [f32],
    w2: &'a [f32],
    b2: &'a [f32],
}

impl PointOp {
    fn unpack<'a>(&self, packed: &'a [f32]) -> Result<Weights<'a>> {
        let (f, p, h) = (self.features, self.hidden, self.out);
        if packed.len() != p * f + p + h * p + h {
            candle_core::bail!(
                "pointnet: {} packed weights for {f} -> {p} -> {h}",
                packed.len()
            );
        }
        let (w1, rest) = packed.split_at(p * f);
        let (b1, rest) = rest.split_at(p);
        let (w2, b2) = rest.split_at(h * p);
        Ok(Weights { w1, b1, w2, b2 })
    }

    fn run(&self, x: &[f32], w: &Weights) -> Result<Trace> {
        let (f, p, h) = (self.features, self.hidden, self.out);
        let n = self.segments.rows();
        if x.len() != n * f {
            candle_core::bail!("pointnet: {} inputs for {n} points of {f}", x.len());
        }
        let layer = |input: &[f32], rows, cols, weight, bias: &[f32]| -> Result<Vec<f32>> {
            let mut y = Vec::with_capacity(rows * bias.len());
            for _ in 0..rows {
                y.extend_from_slice(bias);
            }
            matmul(
                &mut y,
                Mat::new(input, rows, cols),
                Mat::new(weight, bias.len(), cols).t(),
                true,
            )?;
            vectorized(Relu(&mut y));
            Ok(y)
        };
        let h1 = layer(x, n, f, w.w1, w.b1)?;
        let h2 = layer(&h1, n, p, w.w2, w.b2)?;
        if u32::try_from(n).is_err() {
            candle_core::bail!("pointnet: {n} points do not fit u32 indices");
        }
        let mut argmax = vec![NONE; self.segments.slots() * h];
        vectorized(ArgMax {
            h2: &h2,
            h,
            groups: self.segments.groups(),
            argmax: &mut argmax,
        });
        Ok(Trace { h1, h2, argmax })
    }

    /// The pooled rows [slots, out] of a forward pass: each column's maximum, 0 for an empty
    /// slot.
    fn pooled(&self, trace: &Trace) -> Vec<f32> {
        let h = self.out;
        trace
            .argmax
            .iter()
            .enumerate()
            .map(|(i, &r)| {
                if r == NONE {
                    0.0
                } else {
                    trace.h2[r as usize * h + i % h]
                }
            })
            .collect()
    }

    /// Gradients of the packed weights and (with `with_x`) of the points.
    fn backward(
        &self,
        x: &[f32],
        w: &Weights,
        trace: &Trace,
        g: &[f32],
        with_x: bool,
    ) -> Result<(Vec<f32>, Option<Vec<f32>>)> {
        let (f, p, h) = (self.features, self.hidden, self.out);
        let n = self.segments.rows();
        let mut dh2 = vec![0f32; n * h];
        for (i, &arg) in trace.argmax.iter().enumerate() {
            if arg != NONE {
                let at = arg as usize * h + i % h;
                if trace.h2[at] > 0.0 {
                    dh2[at] += g[i];
                }
            }
        }
        let (mut dw1, mut db1) = (vec![0f32; p * f], vec![0f32; p]);
        let (mut dw2, mut db2) = (vec![0f32; h * p], vec![0f32; h]);
        let mut dh1 = vec![0f32; n * p];
        if n > 0 {
            matmul(
                &mut dw2,
                Mat::new(&dh2, n, h).t(),
                Mat::new(&trace.h1, n, p),
                false,
            )?;
            matmul(&mut dh1, Mat::new(&dh2, n, h), Mat::new(w.w2, h, p), false)?;
        }
        for row in dh2.chunks_exact(h) {
            db2.iter_mut().zip(row).for_each(|(s, v)| *s += v);
        }
        for (d, &a) in dh1.iter_mut().zip(&trace.h1) {
            if a <= 0.0 {
                *d = 0.0;
            }
        }
        for row in dh1.chunks_exact(p) {
            db1.iter_mut().zip(row).for_each(|(s, v)| *s += v);
        }
        let mut dx = None;
        if n > 0 {
            matmul(&mut dw1, Mat::new(&dh1, n, p).t(), Mat::new(x, n, f), false)?;
            if with_x {
                let mut gx = vec![0f32; n * f];
                matmul(&mut gx, Mat::new(&dh1, n, p), Mat::new(w.w1, p, f), false)?;
                dx = Some(gx);
            }
        } else if with_x {
            dx = Some(Vec::new());
        }
        let mut packed = dw1;
        packed.extend(db1);
        packed.extend(dw2);
        packed.extend(db2);
        Ok((packed, dx))
    }
}

impl CustomOp2 for PointOp {
    fn name(&self) -> &'static str {
        "tip-pointnet"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let w = self.unpack(cpu_slice(s2, l2)?)?;
        let trace = self.run(cpu_slice(s1, l1)?, &w)?;
        let h = self.out;
        let out = self.pooled(&trace);
        if let Ok(mut slot) = self.trace.lock() {
            *slot = Some(trace);
        }
        Ok((
            CpuStorage::F32(out),
            Shape::from((self.segments.slots(), h)),
        ))
    }

    fn bwd(
        &self,
        x: &Tensor,
        packed: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let with_x = x.track_op();
        let (gw, gx) = with_host(x, |xs| {
            with_host(packed, |p| {
                let w = self.unpack(p)?;
                with_host(grad, |g| {
                    let slot = self.trace.lock().map_err(|_| {
                        candle_core::Error::Msg("pointnet trace lock poisoned".into())
                    })?;
                    match slot.as_ref() {
                        Some(trace) => self.backward(xs, &w, trace, g, with_x),
                        None => self.backward(xs, &w, &self.run(xs, &w)?, g, with_x),
                    }
                })
            })
        })?;
        Ok((
            gx.map(|gx| Tensor::from_vec(gx, x.shape(), x.device()))
                .transpose()?,
            Some(Tensor::from_vec(gw, packed.shape(), packed.device())?),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::test_support::{assert_all_close, host, random_var};
    use candle_core::{DType, Device, Var};
    use candle_nn::VarMap;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn fused_pointnet_matches_candle_values_and_gradients() {
        let dev = Device::Cpu;
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
        let net = PointNet::new(5, 6, 4, vb).unwrap();
        let mut s = Segments::new(7);
        for (slot, len) in [(2, 4), (0, 1), (6, 9), (3, 5)] {
            s.push(slot, len).unwrap();
        }
        let segments = Arc::new(s);
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let x = random_var(&mut rng, &[segments.rows(), 5], 2.0);
        let weights = Tensor::arange(0f32, 28.0, &dev)
            .unwrap()
            .reshape((7, 4))
            .unwrap()
            .sin()
            .unwrap();
        let mut vars: Vec<(String, Var)> = vm.data().lock().unwrap().clone().into_iter().collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let run = |fused: bool| {
            let y = if fused {
                net.forward(x.as_tensor(), &segments).unwrap()
            } else {
                net.forward_unfused(x.as_tensor(), &segments).unwrap()
            };
            let g = (&y * &weights)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            let mut out = vec![host(&y), host(g.get(x.as_tensor()).unwrap())];
            out.extend(
                vars.iter()
                    .map(|(_, v)| host(g.get(v.as_tensor()).unwrap())),
            );
            out
        };
        let (fused, plain) = (run(true), run(false));
        assert_eq!(fused.len(), 6);
        // Some pooled maxima are off (0) and some on: both paths are exercised.
        assert!(fused[0].contains(&0.0) && fused[0].iter().any(|&v| v > 0.0));
        assert_all_close(&fused, &plain, 1e-5);
    }
}
