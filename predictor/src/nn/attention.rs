//! Multi-head scaled dot-product attention with a key mask (Vaswani et al. 2017), its core as
//! one fused operation with a hand-written gradient: the scores, the masked softmax and the
//! weighted values of every (example, head) in one node. In candle's operations that is two
//! batched products, a scale, a mask and a softmax, each node of the [B, heads, Nq, Nk] size,
//! and candle's batched product splits these tiny products over threads
//! ([`crate::nn::matmul`]).
//!
//! ```text
//! S = Q K^T / sqrt(d),  S[., j] = -inf for a masked key j,  P = softmax_j(S),  O = P V
//! ```
//!
//! The projections to Q, K and V and back are ordinary (fused) linear layers around it. A
//! masked query (a padding slot) is not computed and gets O = 0, as does a query whose keys are
//! all masked.

use std::sync::Arc;

use candle_core::{CpuStorage, CustomOp2, CustomOp3, D, Layout, Result, Shape, Tensor};

use crate::nn::host::{cpu_slice, host_vec, with_host};
use crate::nn::matmul::{Mat, matmul};

/// Which keys and queries of a batch are real: `keys` B Nk flags (row-major [B, Nk]),
/// `queries` B Nq flags.
#[derive(Debug, Clone)]
pub struct AttentionMask {
    /// Keys that may be attended to, [B, Nk] row-major.
    pub keys: Arc<Vec<bool>>,
    /// Queries that are computed (the others give 0), [B, Nq] row-major.
    pub queries: Arc<Vec<bool>>,
}

/// `softmax(Q K^T / sqrt(d)) V` per head over the valid keys, for the valid queries: `q`
/// [B, Nq, H] (the heads side by side, H = heads d), `kv` [B, Nk, 2H] (keys in the first H
/// columns, values in the last); result [B, Nq, H].
pub fn attention(q: &Tensor, kv: &Tensor, mask: &AttentionMask, heads: usize) -> Result<Tensor> {
    q.contiguous()?.apply_op2(
        &kv.contiguous()?,
        Attention {
            mask: mask.clone(),
            heads,
        },
    )
}

/// [`attention`] in candle's own operations (batched products, an additive mask of -1e9,
/// `candle_nn::ops::softmax`, the queries' mask as a product): the reference the fused
/// operation is tested against.
pub fn attention_unfused(
    q: &Tensor,
    kv: &Tensor,
    mask: &AttentionMask,
    heads: usize,
) -> Result<Tensor> {
    let (b, nq, h) = q.dims3()?;
    let nk = kv.dim(1)?;
    let d = h / heads;
    let split = |t: &Tensor, n: usize| -> Result<Tensor> {
        t.reshape((b, n, heads, d))?.transpose(1, 2)?.contiguous()
    };
    let (qh, kh, vh) = (
        split(q, nq)?,
        split(&kv.narrow(2, 0, h)?, nk)?,
        split(&kv.narrow(2, h, h)?, nk)?,
    );
    let bias: Vec<f32> = mask
        .keys
        .iter()
        .map(|&v| if v { 0.0 } else { -1e9 })
        .collect();
    let bias = Tensor::from_vec(bias, (b, 1, 1, nk), q.device())?;
    let s = (qh.matmul(&kh.t()?.contiguous()?)? / (d as f64).sqrt())?.broadcast_add(&bias)?;
    let p = candle_nn::ops::softmax(&s, D::Minus1)?;
    let on: Vec<f32> = mask
        .queries
        .iter()
        .map(|&v| f32::from(u8::from(v)))
        .collect();
    let on = Tensor::from_vec(on, (b, nq, 1), q.device())?;
    p.matmul(&vh)?
        .transpose(1, 2)?
        .contiguous()?
        .reshape((b, nq, h))?
        .broadcast_mul(&on)
}

struct Attention {
    mask: AttentionMask,
    heads: usize,
}

/// Sizes of one call: examples, queries, keys, heads, head width.
#[derive(Clone, Copy)]
struct Dims {
    b: usize,
    nq: usize,
    nk: usize,
    heads: usize,
    d: usize,
}

impl Dims {
    fn h(&self) -> usize {
        self.heads * self.d
    }
}

impl Attention {
    fn dims(&self, q: &Shape, kv: &Shape) -> Result<Dims> {
        let (b, nq, h) = q.dims3()?;
        let (kb, nk, h2) = kv.dims3()?;
        if kb != b
            || h2 != 2 * h
            || self.heads == 0
            || !h.is_multiple_of(self.heads)
            || self.mask.keys.len() != b * nk
            || self.mask.queries.len() != b * nq
        {
            candle_core::bail!(
                "attention: q {q:?}, kv {kv:?}, {} heads, {} key and {} query flags",
                self.heads,
                self.mask.keys.len(),
                self.mask.queries.len()
            );
        }
        Ok(Dims {
            b,
            nq,
            nk,
            heads: self.heads,
            d: h / self.heads,
        })
    }

    /// The probabilities P [Nq, Nk] of example `bi`, head `hi` (0 for masked keys), with the
    /// keys of that head transposed into `kt` [d, Nk] on the way.
    fn probabilities(
        &self,
        dims: Dims,
        q: &[f32],
        kv: &[f32],
        (bi, hi): (usize, usize),
        kt: &mut [f32],
        p: &mut [f32],
    ) {
        let Dims { nq, nk, d, .. } = dims;
        let h = dims.h();
        let valid = &self.mask.keys[bi * nk..(bi + 1) * nk];
        let scale = 1.0 / (d as f32).sqrt();
        for j in 0..nk {
            let row = &kv[(bi * nk + j) * 2 * h + hi * d..][..d];
            for c in 0..d {
                kt[c * nk + j] = row[c];
            }
        }
        for i in 0..nq {
            let qi = &q[(bi * nq + i) * h + hi * d..][..d];
            let s = &mut p[i * nk..(i + 1) * nk];
            s.fill(0.0);
            if !self.mask.queries[bi * nq + i] {
                continue;
            }
            for c in 0..d {
                let (w, col) = (qi[c] * scale, &kt[c * nk..(c + 1) * nk]);
                for (s, &k) in s.iter_mut().zip(col) {
                    *s += w * k;
                }
            }
            let max = s
                .iter()
                .zip(valid)
                .filter(|(_, v)| **v)
                .map(|(s, _)| *s)
                .fold(f32::NEG_INFINITY, f32::max);
            let mut sum = 0f32;
            for (s, &v) in s.iter_mut().zip(valid) {
                *s = if v { (*s - max).exp() } else { 0.0 };
                sum += *s;
            }
            if sum > 0.0 {
                let inv = 1.0 / sum;
                s.iter_mut().for_each(|s| *s *= inv);
            }
        }
    }
}

impl Attention {
    /// The attention of `q` [B, Nq, H] over `kv` [B, Nk, 2H]: [B, Nq, H].
    fn core_forward(&self, dims: Dims, q: &[f32], kv: &[f32]) -> Vec<f32> {
        let Dims { b, nq, nk, d, .. } = dims;
        let h = dims.h();
        let mut out = vec![0f32; b * nq * h];
        let (mut kt, mut p) = (vec![0f32; d * nk], vec![0f32; nq * nk]);
        for bi in 0..b {
            for hi in 0..dims.heads {
                self.probabilities(dims, q, kv, (bi, hi), &mut kt, &mut p);
                for i in 0..nq {
                    let o = &mut out[(bi * nq + i) * h + hi * d..][..d];
                    for (j, &pij) in p[i * nk..(i + 1) * nk].iter().enumerate() {
                        if pij != 0.0 {
                            let v = &kv[(bi * nk + j) * 2 * h + h + hi * d..][..d];
                            for (o, &v) in o.iter_mut().zip(v) {
                                *o += pij * v;
                            }
                        }
                    }
                }
            }
        }
        out
    }

    /// The gradients of `q` and `kv` from the output's gradient `g`.
    fn core_backward(
        &self,
        dims: Dims,
        qs: &[f32],
        kvs: &[f32],
        g: &[f32],
    ) -> (Vec<f32>, Vec<f32>) {
        let Dims { b, nq, nk, d, .. } = dims;
        let h = dims.h();
        let scale = 1.0 / (d as f32).sqrt();
        let mut gq = vec![0f32; qs.len()];
        let mut gkv = vec![0f32; kvs.len()];
        let (mut kt, mut p) = (vec![0f32; d * nk], vec![0f32; nq * nk]);
        let (mut vt, mut ds) = (vec![0f32; d * nk], vec![0f32; nk]);
        for bi in 0..b {
            for hi in 0..dims.heads {
                self.probabilities(dims, qs, kvs, (bi, hi), &mut kt, &mut p);
                for j in 0..nk {
                    let v = &kvs[(bi * nk + j) * 2 * h + h + hi * d..][..d];
                    for c in 0..d {
                        vt[c * nk + j] = v[c];
                    }
                }
                for i in 0..nq {
                    let go = &g[(bi * nq + i) * h + hi * d..][..d];
                    let pi = &p[i * nk..(i + 1) * nk];
                    // dP[i, j] = dO_i . V_j, as an axpy over the keys.
                    ds.fill(0.0);
                    for c in 0..d {
                        let (w, col) = (go[c], &vt[c * nk..(c + 1) * nk]);
                        for (s, &v) in ds.iter_mut().zip(col) {
                            *s += w * v;
                        }
                    }
                    // dS = P (dP - sum_j P dP), scaled for the scores' 1/sqrt(d).
                    let dot: f32 = ds.iter().zip(pi).map(|(a, b)| a * b).sum();
                    for (s, &pij) in ds.iter_mut().zip(pi) {
                        *s = pij * (*s - dot) * scale;
                    }
                    let qi = &qs[(bi * nq + i) * h + hi * d..][..d];
                    for j in 0..nk {
                        let (pij, dsij) = (pi[j], ds[j]);
                        if pij == 0.0 {
                            continue;
                        }
                        let base = (bi * nk + j) * 2 * h + hi * d;
                        // dV_j += P[i, j] dO_i; dK_j += dS[i, j] Q_i.
                        for (gv, &go) in gkv[base + h..base + h + d].iter_mut().zip(go) {
                            *gv += pij * go;
                        }
                        for (gk, &q) in gkv[base..base + d].iter_mut().zip(qi) {
                            *gk += dsij * q;
                        }
                        // dQ_i += dS[i, j] K_j.
                        let k = &kvs[base..base + d];
                        let gqi = &mut gq[(bi * nq + i) * h + hi * d..][..d];
                        for (gq, &k) in gqi.iter_mut().zip(k) {
                            *gq += dsij * k;
                        }
                    }
                }
            }
        }
        (gq, gkv)
    }
}

impl CustomOp2 for Attention {
    fn name(&self) -> &'static str {
        "tip-attention"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let dims = self.dims(l1.shape(), l2.shape())?;
        let out = self.core_forward(dims, cpu_slice(s1, l1)?, cpu_slice(s2, l2)?);
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        q: &Tensor,
        kv: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let dims = self.dims(q.shape(), kv.shape())?;
        let (gq, gkv) = with_host(q, |qs| {
            with_host(kv, |kvs| {
                with_host(grad, |g| Ok(self.core_backward(dims, qs, kvs, g)))
            })
        })?;
        Ok((
            Some(Tensor::from_vec(gq, q.shape(), q.device())?),
            Some(Tensor::from_vec(gkv, kv.shape(), kv.device())?),
        ))
    }
}

/// [`attention`] of `q` over the keys and values projected from `tokens` [B, Nk, H] by the
/// layer `weight` [2H, H] and `bias` \[2H\], as one fused operation: the [B, Nk, 2H] keys and
/// values, the largest tensor of an attention layer, never enter the graph (in it, every
/// tensor costs a zero-filled gradient and an addition, handed from 64k elements to candle's
/// own thread pool).
pub fn projected_attention(
    q: &Tensor,
    tokens: &Tensor,
    (weight, bias): (&Tensor, &Tensor),
    mask: &AttentionMask,
    heads: usize,
) -> Result<Tensor> {
    q.contiguous()?.apply_op3(
        &tokens.contiguous()?,
        &pack_kv(weight, bias)?,
        Projected(Attention {
            mask: mask.clone(),
            heads,
        }),
    )
}

/// The key/value layer packed as [`projected_attention`]'s third input: `[W; b]` flattened.
fn pack_kv(weight: &Tensor, bias: &Tensor) -> Result<Tensor> {
    Tensor::cat(&[&weight.flatten_all()?, bias], 0)
}

/// A key/value projection's weights packed on the host once, for [`HostKv::attend`]:
/// inference without a graph, the fused operation's own forward pass, bit for bit.
#[derive(Debug, Clone)]
pub struct HostKv {
    packed: Vec<f32>,
}

impl HostKv {
    /// The key/value layer `weight` [2H, H] and `bias` \[2H\].
    pub fn of(weight: &Tensor, bias: &Tensor) -> Result<Self> {
        Ok(Self {
            packed: host_vec(&pack_kv(weight, bias)?)?,
        })
    }

    /// [`projected_attention`] of `q` [B, Nq, H] over the keys and values projected from
    /// `tokens` [B, Nk, H], with `mask`'s B Nk key and B Nq query flags; result [B, Nq, H].
    pub fn attend(
        &self,
        q: &[f32],
        tokens: &[f32],
        (b, nq, nk, h): (usize, usize, usize, usize),
        mask: &AttentionMask,
        heads: usize,
    ) -> Result<Vec<f32>> {
        let op = Projected(Attention {
            mask: mask.clone(),
            heads,
        });
        if q.len() != b * nq * h || tokens.len() != b * nk * h {
            candle_core::bail!(
                "attention: {} query and {} token values for [{b}, {nq}, {h}] and [{b}, {nk}, {h}]",
                q.len(),
                tokens.len()
            );
        }
        let kv = op.project(tokens, &self.packed, h)?;
        let dims =
            op.0.dims(&Shape::from((b, nq, h)), &Shape::from((b, nk, 2 * h)))?;
        Ok(op.0.core_forward(dims, q, &kv))
    }
}

/// [`projected_attention`] in candle's operations ([`attention_unfused`] of the projection).
pub fn projected_attention_unfused(
    q: &Tensor,
    tokens: &Tensor,
    (weight, bias): (&Tensor, &Tensor),
    mask: &AttentionMask,
    heads: usize,
) -> Result<Tensor> {
    let kv = tokens.broadcast_matmul(&weight.t()?)?.broadcast_add(bias)?;
    attention_unfused(q, &kv, mask, heads)
}

struct Projected(Attention);

impl Projected {
    /// The keys and values [B Nk, 2H] of `tokens` [B Nk, H] under the packed `[W; b]`.
    fn project(&self, tokens: &[f32], packed: &[f32], h: usize) -> Result<Vec<f32>> {
        let rows = tokens.len() / h.max(1);
        if packed.len() != 2 * h * h + 2 * h || tokens.len() != rows * h {
            candle_core::bail!(
                "projected attention: {} weights and {} token values for width {h}",
                packed.len(),
                tokens.len()
            );
        }
        let (w, b) = packed.split_at(2 * h * h);
        let mut kv = Vec::with_capacity(rows * 2 * h);
        for _ in 0..rows {
            kv.extend_from_slice(b);
        }
        if rows > 0 {
            matmul(
                &mut kv,
                Mat::new(tokens, rows, h),
                Mat::new(w, 2 * h, h).t(),
                true,
            )?;
        }
        Ok(kv)
    }
}

impl CustomOp3 for Projected {
    fn name(&self) -> &'static str {
        "tip-projected-attention"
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
        let (b, nk, h) = l2.shape().dims3()?;
        let kv = self.project(cpu_slice(s2, l2)?, cpu_slice(s3, l3)?, h)?;
        let dims = self.0.dims(l1.shape(), &Shape::from((b, nk, 2 * h)))?;
        let out = self.0.core_forward(dims, cpu_slice(s1, l1)?, &kv);
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        q: &Tensor,
        tokens: &Tensor,
        packed: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (b, nk, h) = tokens.dims3()?;
        let dims = self.0.dims(q.shape(), &Shape::from((b, nk, 2 * h)))?;
        let rows = b * nk;
        let (gq, gt, gp) = with_host(q, |qs| {
            with_host(tokens, |ts| {
                with_host(packed, |ps| {
                    with_host(grad, |g| {
                        let kv = self.project(ts, ps, h)?;
                        let (gq, gkv) = self.0.core_backward(dims, qs, &kv, g);
                        let w = &ps[..2 * h * h];
                        let mut gt = vec![0f32; rows * h];
                        let mut gp = vec![0f32; ps.len()];
                        if rows > 0 {
                            matmul(
                                &mut gt,
                                Mat::new(&gkv, rows, 2 * h),
                                Mat::new(w, 2 * h, h),
                                false,
                            )?;
                            let (gw, gb) = gp.split_at_mut(2 * h * h);
                            matmul(
                                gw,
                                Mat::new(&gkv, rows, 2 * h).t(),
                                Mat::new(ts, rows, h),
                                false,
                            )?;
                            for row in gkv.chunks_exact(2 * h) {
                                gb.iter_mut().zip(row).for_each(|(s, v)| *s += v);
                            }
                        }
                        Ok((gq, gt, gp))
                    })
                })
            })
        })?;
        Ok((
            Some(Tensor::from_vec(gq, q.shape(), q.device())?),
            Some(Tensor::from_vec(gt, tokens.shape(), tokens.device())?),
            Some(Tensor::from_vec(gp, packed.shape(), packed.device())?),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::test_support::{assert_all_close, host, random_var};
    use candle_core::Device;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn one_query_two_keys_by_hand() {
        // One head of width 1: q = 1, keys 0 and ln 3 (scores 0 and ln 3), values 10 and 20:
        // P = (1/4, 3/4), O = 2.5 + 15 = 17.5. Masking the second key leaves O = 10.
        let dev = Device::Cpu;
        let q = Tensor::new(&[[[1f32]]], &dev).unwrap();
        let kv = Tensor::new(&[[[0f32, 10.0], [3f32.ln(), 20.0]]], &dev).unwrap();
        let mask = |keys: Vec<bool>, query: bool| AttentionMask {
            keys: Arc::new(keys),
            queries: Arc::new(vec![query]),
        };
        let o = attention(&q, &kv, &mask(vec![true, true], true), 1).unwrap();
        assert!((o.flatten_all().unwrap().to_vec1::<f32>().unwrap()[0] - 17.5).abs() < 1e-5);
        let o = attention(&q, &kv, &mask(vec![true, false], true), 1).unwrap();
        assert_eq!(o.flatten_all().unwrap().to_vec1::<f32>().unwrap(), [10.0]);
        // A masked query is a padding slot: 0.
        let o = attention(&q, &kv, &mask(vec![true, true], false), 1).unwrap();
        assert_eq!(o.flatten_all().unwrap().to_vec1::<f32>().unwrap(), [0.0]);
    }

    #[test]
    fn projected_attention_matches_candle_values_and_gradients() {
        let dev = Device::Cpu;
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let (b, nq, nk, heads, d) = (2, 3, 5, 2, 2);
        let h = heads * d;
        let mut var = |dims: &[usize]| random_var(&mut rng, dims, 1.0);
        let (q, tokens, w, bias) = (
            var(&[b, nq, h]),
            var(&[b, nk, h]),
            var(&[2 * h, h]),
            var(&[2 * h]),
        );
        let mask = AttentionMask {
            keys: Arc::new((0..b * nk).map(|i| i % 4 != 3).collect()),
            queries: Arc::new((0..b * nq).map(|i| i != 4).collect()),
        };
        let weights = Tensor::arange(0f32, (b * nq * h) as f32, &dev)
            .unwrap()
            .reshape((b, nq, h))
            .unwrap()
            .sin()
            .unwrap();
        let run = |fused: bool| {
            let args = (w.as_tensor(), bias.as_tensor());
            let o = if fused {
                projected_attention(q.as_tensor(), tokens.as_tensor(), args, &mask, heads)
            } else {
                projected_attention_unfused(q.as_tensor(), tokens.as_tensor(), args, &mask, heads)
            }
            .unwrap();
            let g = (&o * &weights)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            [&q, &tokens, &w, &bias]
                .into_iter()
                .map(|v| host(g.get(v.as_tensor()).unwrap()))
                .chain(std::iter::once(host(&o)))
                .collect::<Vec<_>>()
        };
        assert_all_close(&run(true), &run(false), 1e-5);
    }

    #[test]
    fn fused_attention_matches_candle_values_and_gradients() {
        let dev = Device::Cpu;
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let (b, nq, nk, heads, d) = (3, 4, 7, 2, 3);
        let h = heads * d;
        let mut var = |dims: &[usize]| random_var(&mut rng, dims, 1.5);
        let (q, kv) = (var(&[b, nq, h]), var(&[b, nk, 2 * h]));
        // Some keys masked in every example, never all; one query in four masked.
        let mask = AttentionMask {
            keys: Arc::new((0..b * nk).map(|i| i % 3 != 1).collect()),
            queries: Arc::new((0..b * nq).map(|i| i % 4 != 2).collect()),
        };
        let weights = Tensor::arange(0f32, (b * nq * h) as f32, &dev)
            .unwrap()
            .reshape((b, nq, h))
            .unwrap()
            .cos()
            .unwrap();
        let run = |fused: bool| {
            let o = if fused {
                attention(q.as_tensor(), kv.as_tensor(), &mask, heads).unwrap()
            } else {
                attention_unfused(q.as_tensor(), kv.as_tensor(), &mask, heads).unwrap()
            };
            let g = (&o * &weights)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            [
                host(&o),
                host(g.get(q.as_tensor()).unwrap()),
                host(g.get(kv.as_tensor()).unwrap()),
            ]
        };
        assert_all_close(&run(true), &run(false), 1e-5);
    }
}
