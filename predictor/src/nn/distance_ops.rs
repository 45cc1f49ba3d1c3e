//! Fused distance reductions with hand-written gradients: each turns a whole [N, K, T, 2]
//! sample tensor into one [N, K] result in a single graph node, where the same expression in
//! elementary tensor operations (subtract, square, sum, add epsilon, square root, reduce) would
//! add six nodes of the sample tensor's size, each costing a zero-filled gradient buffer and an
//! addition in candle's backward pass. That made up most of a training step.
//!
//! Every norm is `sqrt(dx^2 + dy^2 + EPS_M2)` ([`EPS_M2`], so that its gradient is finite at
//! zero distance), accumulated in f64 (as the planner computes its utilities) and returned as
//! f32. Inputs are read as
//! contiguous row-major buffers of the stated sizes, whatever their tensor shapes; gradients
//! come back in the inputs' shapes.
//!
//! - [`reduced_distance`]: `mean_t` or `min_t ||a[n,k,t] - b[n,r,t]||`, or the whole
//!   trajectory's norm `sqrt(sum_t ||a[n,k,t] - b[n,r,t]||^2)`, with `r = 0` (one reference
//!   per n, e.g. the truth or the plan) or `r = k` (one per sample).
//! - [`path_length`]: `sum_t ||a[n,k,t] - a[n,k,t-1]||` with `a[n,k,-1] = start[n]`.
//! - [`joint_min_distance`]: `min_t ||a[n,k,t,0] + gap[n] - a[n,k,t,1]||` for joint samples of
//!   two agents (ego, object) stored together.
//!
//! The minimum picks the first step with the smallest squared distance (as the planner's
//! `closest_approach` does) and sends its gradient to that step alone.

use std::sync::Mutex;

use candle_core::{CpuStorage, CustomOp2, Layout, Result, Shape, Tensor};

use crate::nn::host::{cpu_slice, with_host};

/// Added inside every square root of a norm, m^2.
pub const EPS_M2: f64 = 1e-12;

/// How [`reduced_distance`] reduces over the steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reduce {
    /// The mean over steps of the distances (average displacement).
    Mean,
    /// The minimum over steps (closest approach).
    Min,
    /// The Euclidean norm of the whole trajectory's difference, `sqrt(sum_t (dx_t^2 + dy_t^2)
    /// + EPS_M2)` (one epsilon for the whole sum): the paper's `||x^(k) - S||_2`.
    Trajectory,
}

/// `(dx, dy, sqrt(dx^2 + dy^2 + eps))` of two points given as slices of length 2, in f64.
fn diff(a: &[f32], b: &[f32]) -> (f64, f64, f64) {
    let dx = f64::from(a[0]) - f64::from(b[0]);
    let dy = f64::from(a[1]) - f64::from(b[1]);
    (dx, dy, (dx * dx + dy * dy + EPS_M2).sqrt())
}

/// Index of the first step with the smallest squared distance, and that squared distance.
fn argmin_sq(steps: usize, mut d2: impl FnMut(usize) -> f64) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for t in 0..steps {
        let v = d2(t);
        if v < best.1 {
            best = (t, v);
        }
    }
    best
}

fn check_len(what: &str, found: usize, expected: usize) -> Result<()> {
    if found != expected {
        candle_core::bail!("{what}: {found} elements, expected {expected}");
    }
    Ok(())
}

struct Distance {
    n: usize,
    k: usize,
    t: usize,
    refs: usize,
    reduce: Reduce,
    trace: Mutex<Option<DistanceTrace>>,
}

/// What the forward pass keeps for the backward pass: `1 / d` of every point (mean), the
/// closest step and its `1 / d` per sample (min), or `1 / D` of each sample's norm
/// (trajectory).
enum DistanceTrace {
    Mean(Vec<f32>),
    Min(Vec<(usize, f32)>),
    Trajectory(Vec<f32>),
}

impl Distance {
    /// The T points of sample (n, k) and of its reference, as flat [T, 2] slices.
    fn rows<'a>(&self, a: &'a [f32], b: &'a [f32], s: usize) -> (&'a [f32], &'a [f32]) {
        let r = if self.refs == 1 { s / self.k } else { s };
        let span = self.t * 2;
        (&a[s * span..(s + 1) * span], &b[r * span..(r + 1) * span])
    }

    fn forward(&self, a: &[f32], b: &[f32]) -> Result<(Vec<f32>, DistanceTrace)> {
        check_len("distance samples", a.len(), self.n * self.k * self.t * 2)?;
        check_len(
            "distance references",
            b.len(),
            self.n * self.refs * self.t * 2,
        )?;
        let samples = self.n * self.k;
        let mut out = Vec::with_capacity(samples);
        let trace = match self.reduce {
            Reduce::Mean => {
                let mut inv = Vec::with_capacity(samples * self.t);
                for s in 0..samples {
                    let (pa, pb) = self.rows(a, b, s);
                    let mut sum = 0.0;
                    for (p, q) in pa.chunks_exact(2).zip(pb.chunks_exact(2)) {
                        let d = diff(p, q).2;
                        inv.push((1.0 / d) as f32);
                        sum += d;
                    }
                    out.push((sum / self.t as f64) as f32);
                }
                DistanceTrace::Mean(inv)
            }
            Reduce::Min => {
                let mut closest = Vec::with_capacity(samples);
                for s in 0..samples {
                    let (pa, pb) = self.rows(a, b, s);
                    let (ti, d2) = argmin_sq(self.t, |ti| {
                        let (dx, dy, _) = diff(&pa[2 * ti..2 * ti + 2], &pb[2 * ti..2 * ti + 2]);
                        dx * dx + dy * dy
                    });
                    let d = (d2 + EPS_M2).sqrt();
                    closest.push((ti, (1.0 / d) as f32));
                    out.push(d as f32);
                }
                DistanceTrace::Min(closest)
            }
            Reduce::Trajectory => {
                let mut inv = Vec::with_capacity(samples);
                for s in 0..samples {
                    let (pa, pb) = self.rows(a, b, s);
                    let sum: f64 = pa
                        .chunks_exact(2)
                        .zip(pb.chunks_exact(2))
                        .map(|(p, q)| {
                            let (dx, dy, _) = diff(p, q);
                            dx * dx + dy * dy
                        })
                        .sum();
                    let d = (sum + EPS_M2).sqrt();
                    inv.push((1.0 / d) as f32);
                    out.push(d as f32);
                }
                DistanceTrace::Trajectory(inv)
            }
        };
        Ok((out, trace))
    }

    /// Gradients of the samples and (when `with_b`) of the references from the output
    /// gradient `g` [N, K].
    fn backward(
        &self,
        a: &[f32],
        b: &[f32],
        g: &[f32],
        trace: &DistanceTrace,
        with_b: bool,
    ) -> (Vec<f32>, Option<Vec<f32>>) {
        let mut ga = vec![0f32; a.len()];
        let mut gb = with_b.then(|| vec![0f32; b.len()]);
        let span = self.t * 2;
        for (s, &gs) in g.iter().enumerate() {
            let (pa, pb) = self.rows(a, b, s);
            let r = if self.refs == 1 { s / self.k } else { s };
            let out_a = &mut ga[s * span..(s + 1) * span];
            // ux = w (a - b) per point: the gradient of ||a - b|| scaled by w = g / d.
            match trace {
                DistanceTrace::Mean(inv) => {
                    let scale = gs / self.t as f32;
                    let inv = &inv[s * self.t..(s + 1) * self.t];
                    for (((o, p), q), w) in out_a
                        .chunks_exact_mut(2)
                        .zip(pa.chunks_exact(2))
                        .zip(pb.chunks_exact(2))
                        .zip(inv)
                    {
                        let w = scale * w;
                        o[0] = w * (p[0] - q[0]);
                        o[1] = w * (p[1] - q[1]);
                    }
                }
                DistanceTrace::Min(closest) => {
                    let (ti, inv) = closest[s];
                    let w = gs * inv;
                    let i = 2 * ti;
                    out_a[i] = w * (pa[i] - pb[i]);
                    out_a[i + 1] = w * (pa[i + 1] - pb[i + 1]);
                }
                // d sqrt(sum_t |a_t - b_t|^2) / d a_t = (a_t - b_t) / D.
                DistanceTrace::Trajectory(inv) => {
                    let w = gs * inv[s];
                    for ((o, p), q) in out_a
                        .chunks_exact_mut(2)
                        .zip(pa.chunks_exact(2))
                        .zip(pb.chunks_exact(2))
                    {
                        o[0] = w * (p[0] - q[0]);
                        o[1] = w * (p[1] - q[1]);
                    }
                }
            }
            if let Some(gb) = gb.as_mut() {
                let out_b = &mut gb[r * span..(r + 1) * span];
                for (o, v) in out_b.iter_mut().zip(out_a.iter()) {
                    *o -= v;
                }
            }
        }
        (ga, gb)
    }
}

impl CustomOp2 for Distance {
    fn name(&self) -> &'static str {
        "tip-reduced-distance"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (out, trace) = self.forward(cpu_slice(s1, l1)?, cpu_slice(s2, l2)?)?;
        if let Ok(mut slot) = self.trace.lock() {
            *slot = Some(trace);
        }
        Ok((CpuStorage::F32(out), Shape::from((self.n, self.k))))
    }

    fn bwd(
        &self,
        a: &Tensor,
        b: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let with_b = b.track_op();
        let (ga, gb) = with_host(a, |a| {
            with_host(b, |b| {
                with_host(grad, |g| {
                    let slot = self.trace.lock().map_err(|_| {
                        candle_core::Error::Msg("distance trace lock poisoned".into())
                    })?;
                    match slot.as_ref() {
                        Some(trace) => Ok(self.backward(a, b, g, trace, with_b)),
                        None => Ok(self.backward(a, b, g, &self.forward(a, b)?.1, with_b)),
                    }
                })
            })
        })?;
        let gb = match gb {
            Some(gb) => Some(Tensor::from_vec(gb, b.shape(), b.device())?),
            None => None,
        };
        Ok((Some(Tensor::from_vec(ga, a.shape(), a.device())?), gb))
    }
}

/// `reduce_t ||a[n,k,t] - b[n,r,t]||` -> [N, K], m. `a` holds N K T points (any shape, read
/// row-major as [N, K, T, 2]); `b` holds N T points (one reference per n, broadcast over k) or
/// N K T points (one per sample). `dims` = [N, K, T].
pub fn reduced_distance(
    a: &Tensor,
    b: &Tensor,
    dims: [usize; 3],
    reduce: Reduce,
) -> Result<Tensor> {
    let [n, k, t] = dims;
    if t == 0 {
        candle_core::bail!("distance over zero steps");
    }
    let refs = match b.elem_count() {
        c if c == n * t * 2 => 1,
        c if c == n * k * t * 2 => k,
        c => candle_core::bail!("distance references: {c} elements for N {n}, K {k}, T {t}"),
    };
    a.contiguous()?.apply_op2(
        &b.contiguous()?,
        Distance {
            n,
            k,
            t,
            refs,
            reduce,
            trace: Mutex::new(None),
        },
    )
}

struct PathLength {
    n: usize,
    k: usize,
    t: usize,
}

impl PathLength {
    /// Index of point t of sample (n, k), and of the point before it (`None`: the start).
    fn at(&self, ni: usize, ki: usize, ti: usize) -> (usize, Option<usize>) {
        let i = ((ni * self.k + ki) * self.t + ti) * 2;
        (i, ti.checked_sub(1).map(|_| i - 2))
    }

    fn step(
        &self,
        a: &[f32],
        start: &[f32],
        ni: usize,
        ki: usize,
        ti: usize,
    ) -> (usize, Option<usize>, (f64, f64, f64)) {
        let (i, prev) = self.at(ni, ki, ti);
        let p = match prev {
            Some(j) => &a[j..j + 2],
            None => &start[ni * 2..ni * 2 + 2],
        };
        (i, prev, diff(&a[i..i + 2], p))
    }
}

impl CustomOp2 for PathLength {
    fn name(&self) -> &'static str {
        "tip-path-length"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (a, start) = (cpu_slice(s1, l1)?, cpu_slice(s2, l2)?);
        check_len("path samples", a.len(), self.n * self.k * self.t * 2)?;
        check_len("path starts", start.len(), self.n * 2)?;
        let mut out = Vec::with_capacity(self.n * self.k);
        for ni in 0..self.n {
            for ki in 0..self.k {
                let total: f64 = (0..self.t)
                    .map(|ti| self.step(a, start, ni, ki, ti).2.2)
                    .sum();
                out.push(total as f32);
            }
        }
        Ok((CpuStorage::F32(out), Shape::from((self.n, self.k))))
    }

    fn bwd(
        &self,
        a: &Tensor,
        start: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let (ga, gs) = with_host(a, |a| {
            with_host(start, |start| {
                with_host(grad, |g| {
                    let mut ga = vec![0f64; a.len()];
                    let mut gs = vec![0f64; start.len()];
                    for ni in 0..self.n {
                        for ki in 0..self.k {
                            let gk = f64::from(g[ni * self.k + ki]);
                            for ti in 0..self.t {
                                let (i, prev, (dx, dy, d)) = self.step(a, start, ni, ki, ti);
                                let (ux, uy) = (gk * dx / d, gk * dy / d);
                                ga[i] += ux;
                                ga[i + 1] += uy;
                                let target = match prev {
                                    Some(j) => &mut ga[j..j + 2],
                                    None => &mut gs[ni * 2..ni * 2 + 2],
                                };
                                target[0] -= ux;
                                target[1] -= uy;
                            }
                        }
                    }
                    let to32 = |v: Vec<f64>| v.into_iter().map(|x| x as f32).collect::<Vec<_>>();
                    Ok((to32(ga), to32(gs)))
                })
            })
        })?;
        Ok((
            Some(Tensor::from_vec(ga, a.shape(), a.device())?),
            Some(Tensor::from_vec(gs, start.shape(), start.device())?),
        ))
    }
}

/// `sum_t ||a[n,k,t] - a[n,k,t-1]||` with `a[n,k,-1] = start[n]` -> [N, K], m: the distance
/// travelled by each sample. `a` holds N K T points, `start` N points; `dims` = [N, K, T].
pub fn path_length(a: &Tensor, start: &Tensor, dims: [usize; 3]) -> Result<Tensor> {
    let [n, k, t] = dims;
    a.contiguous()?
        .apply_op2(&start.contiguous()?, PathLength { n, k, t })
}

struct JointMin {
    n: usize,
    k: usize,
    t: usize,
}

impl JointMin {
    /// Indices of the ego's and the object's point t in sample (n, k), and their difference.
    fn pair(
        &self,
        a: &[f32],
        gap: &[f32],
        ni: usize,
        ki: usize,
        ti: usize,
    ) -> (usize, usize, (f64, f64, f64)) {
        let e = (((ni * self.k + ki) * self.t + ti) * 2) * 2;
        let o = e + 2;
        let g = &gap[ni * 2..ni * 2 + 2];
        let ego = [a[e] + g[0], a[e + 1] + g[1]];
        (e, o, diff(&ego, &a[o..o + 2]))
    }

    fn closest(&self, a: &[f32], gap: &[f32], ni: usize, ki: usize) -> (usize, f64) {
        argmin_sq(self.t, |ti| {
            let (_, _, (dx, dy, _)) = self.pair(a, gap, ni, ki, ti);
            dx * dx + dy * dy
        })
    }
}

impl CustomOp2 for JointMin {
    fn name(&self) -> &'static str {
        "tip-joint-min-distance"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (a, gap) = (cpu_slice(s1, l1)?, cpu_slice(s2, l2)?);
        check_len("joint samples", a.len(), self.n * self.k * self.t * 4)?;
        check_len("joint gaps", gap.len(), self.n * 2)?;
        let mut out = Vec::with_capacity(self.n * self.k);
        for ni in 0..self.n {
            for ki in 0..self.k {
                let (_, d2) = self.closest(a, gap, ni, ki);
                out.push((d2 + EPS_M2).sqrt() as f32);
            }
        }
        Ok((CpuStorage::F32(out), Shape::from((self.n, self.k))))
    }

    fn bwd(
        &self,
        a: &Tensor,
        gap: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let (ga, ggap) = with_host(a, |a| {
            with_host(gap, |gap| {
                with_host(grad, |g| {
                    let mut ga = vec![0f32; a.len()];
                    let mut ggap = vec![0f64; gap.len()];
                    for ni in 0..self.n {
                        for ki in 0..self.k {
                            let gk = f64::from(g[ni * self.k + ki]);
                            let (ti, _) = self.closest(a, gap, ni, ki);
                            let (e, o, (dx, dy, d)) = self.pair(a, gap, ni, ki, ti);
                            let (ux, uy) = (gk * dx / d, gk * dy / d);
                            ga[e] += ux as f32;
                            ga[e + 1] += uy as f32;
                            ga[o] -= ux as f32;
                            ga[o + 1] -= uy as f32;
                            ggap[ni * 2] += ux;
                            ggap[ni * 2 + 1] += uy;
                        }
                    }
                    Ok((ga, ggap.into_iter().map(|v| v as f32).collect::<Vec<_>>()))
                })
            })
        })?;
        Ok((
            Some(Tensor::from_vec(ga, a.shape(), a.device())?),
            Some(Tensor::from_vec(ggap, gap.shape(), gap.device())?),
        ))
    }
}

/// `min_t ||a[n,k,t,0] + gap[n] - a[n,k,t,1]||` -> [N, K], m: the closest approach of the two
/// agents of joint samples, `a` holding N K T pairs of points (agent 0 then agent 1, read
/// row-major as [N, K, T, 2, 2]) and `gap` N points added to agent 0 (its offset from agent 1's
/// frame; zeros when both are in one frame). `dims` = [N, K, T].
pub fn joint_min_distance(a: &Tensor, gap: &Tensor, dims: [usize; 3]) -> Result<Tensor> {
    let [n, k, t] = dims;
    if t == 0 {
        candle_core::bail!("distance over zero steps");
    }
    a.contiguous()?
        .apply_op2(&gap.contiguous()?, JointMin { n, k, t })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::test_support::{host, random_var};
    use candle_core::{D, Device, Var};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The same norm in elementary tensor operations (candle's autograd as the reference).
    fn norm(d: &Tensor) -> Tensor {
        (d.sqr().unwrap().sum(D::Minus1).unwrap() + EPS_M2)
            .unwrap()
            .sqrt()
            .unwrap()
    }

    /// Fused and composed values and gradients agree (within f32 rounding: 1e-5 relative or
    /// absolute, the fused ops accumulating in f64).
    fn assert_same(fused: &Tensor, composed: &Tensor, vars: &[&Var]) {
        let close = |a: &[f32], b: &[f32]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| (x - y).abs() <= 1e-5 * y.abs().max(1.0))
        };
        assert!(close(&host(fused), &host(composed)), "values");
        // A weighted sum, so that every output has its own gradient.
        let w = Tensor::from_vec(
            (0..fused.elem_count())
                .map(|i| 0.5 + i as f32 * 0.1)
                .collect(),
            fused.shape(),
            &Device::Cpu,
        )
        .unwrap();
        let gf = (fused * &w).unwrap().sum_all().unwrap().backward().unwrap();
        let gc = (composed * &w)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        for v in vars {
            let (a, b) = (gf.get(v).unwrap(), gc.get(v).unwrap());
            assert_eq!(a.dims(), v.dims());
            assert!(close(&host(a), &host(b)), "gradients");
        }
    }

    #[test]
    fn reduced_distances_match_composed_tensor_ops() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (n, k, t) = (3, 4, 5);
        let a = random_var(&mut rng, &[n, k, t, 2], 3.0);
        for refs in [1, k] {
            let b = random_var(&mut rng, &[n, refs, t, 2], 3.0);
            let d = norm(&a.broadcast_sub(&b).unwrap());
            let mean = reduced_distance(&a, &b, [n, k, t], Reduce::Mean).unwrap();
            assert_same(&mean, &d.mean(D::Minus1).unwrap(), &[&a, &b]);
            let min = reduced_distance(&a, &b, [n, k, t], Reduce::Min).unwrap();
            assert_same(&min, &d.min(D::Minus1).unwrap(), &[&a, &b]);
            // The whole trajectory's norm: sqrt of the sum over steps of squared distances.
            let squared = a.broadcast_sub(&b).unwrap().sqr().unwrap();
            let composed = (squared.sum(D::Minus1).unwrap().sum(D::Minus1).unwrap() + EPS_M2)
                .unwrap()
                .sqrt()
                .unwrap();
            let whole = reduced_distance(&a, &b, [n, k, t], Reduce::Trajectory).unwrap();
            assert_same(&whole, &composed, &[&a, &b]);
        }
        let b = random_var(&mut rng, &[n, 2, t, 2], 3.0);
        assert!(reduced_distance(&a, &b, [n, k, t], Reduce::Mean).is_err());
    }

    #[test]
    fn path_length_matches_composed_tensor_ops() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (n, k, t) = (2, 3, 6);
        let a = random_var(&mut rng, &[n, k, t, 2], 3.0);
        let start = random_var(&mut rng, &[n, 2], 3.0);
        let s = start
            .reshape((n, 1, 1, 2))
            .unwrap()
            .broadcast_as((n, k, 1, 2))
            .unwrap();
        let prev = Tensor::cat(&[&s, &a.narrow(2, 0, t - 1).unwrap()], 2).unwrap();
        let composed = norm(&(a.as_tensor() - prev).unwrap())
            .sum(D::Minus1)
            .unwrap();
        assert_same(
            &path_length(&a, &start, [n, k, t]).unwrap(),
            &composed,
            &[&a, &start],
        );
    }

    #[test]
    fn joint_min_distance_matches_composed_tensor_ops() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (n, k, t) = (2, 3, 7);
        let a = random_var(&mut rng, &[n, k, t, 2, 2], 3.0);
        let gap = random_var(&mut rng, &[n, 2], 3.0);
        let ego = a
            .narrow(3, 0, 1)
            .unwrap()
            .squeeze(3)
            .unwrap()
            .broadcast_add(&gap.reshape((n, 1, 1, 2)).unwrap())
            .unwrap();
        let object = a.narrow(3, 1, 1).unwrap().squeeze(3).unwrap();
        let composed = norm(&(ego - object).unwrap()).min(D::Minus1).unwrap();
        assert_same(
            &joint_min_distance(&a, &gap, [n, k, t]).unwrap(),
            &composed,
            &[&a, &gap],
        );
    }
}
