//! Max-pooling over groups of rows: PointNet's symmetric function (Qi et al. 2017) over the
//! points of each polyline, as one fused operation with a hand-written gradient.
//!
//! The points of every polyline of a batch are packed into one [N, C] matrix, only the valid
//! ones, each polyline's rows consecutive ([`Segments`]); the pooling gives one row per slot
//! (agent or map element of an example), 0 for a slot without points. The point layers before
//! it then cost nothing for padding (a batch of maps is about 85% filled, agents less), and the
//! pooling is one node instead of candle's padded max (index, reshape, max: three nodes of the
//! padded size, forward and backward).
//!
//! The maximum of a column takes the first row that reaches it and sends that column's
//! gradient to it alone.

use std::sync::Arc;

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

use crate::nn::host::{cpu_slice, with_host};

/// Groups of consecutive rows of a packed [N, C] matrix, each pooled into one of `slots` rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Segments {
    slots: usize,
    /// (slot, first row, end row) of every group, in row order.
    groups: Vec<(usize, usize, usize)>,
    rows: usize,
}

impl Segments {
    /// No groups yet over `slots` slots.
    pub fn new(slots: usize) -> Self {
        Self {
            slots,
            groups: Vec::new(),
            rows: 0,
        }
    }

    /// Appends a group of the next `len` rows, pooled into `slot`. Errors when the slot is out
    /// of range or already has a group, or `len` is 0.
    pub fn push(&mut self, slot: usize, len: usize) -> Result<()> {
        if slot >= self.slots || len == 0 || self.groups.iter().any(|g| g.0 == slot) {
            candle_core::bail!(
                "segments: a group of {len} rows for slot {slot} of {} (empty, out of range or taken)",
                self.slots
            );
        }
        self.groups.push((slot, self.rows, self.rows + len));
        self.rows += len;
        Ok(())
    }

    /// Rows N of the packed matrix.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Slots of the pooled result.
    pub fn slots(&self) -> usize {
        self.slots
    }

    /// Whether each slot has a group (rows), in slot order.
    pub fn occupied(&self) -> Vec<bool> {
        let mut occupied = vec![false; self.slots];
        for &(slot, _, _) in &self.groups {
            occupied[slot] = true;
        }
        occupied
    }

    /// The (slot, first row, end row) of every group, in row order.
    pub fn groups(&self) -> &[(usize, usize, usize)] {
        &self.groups
    }
}

/// `out[slot, c] = max over the group's rows r of points[r, c]` (0 for a slot without a group):
/// `points` [N, C] with N = `segments.rows()`, result [slots, C].
pub fn segment_max(points: &Tensor, segments: &Arc<Segments>) -> Result<Tensor> {
    points.contiguous()?.apply_op1(SegmentMax {
        segments: Arc::clone(segments),
    })
}

/// [`segment_max`] in candle's own operations (a narrow and a max per group, zero rows for
/// empty slots, one concatenation): the reference the fused operation is tested against.
pub fn segment_max_unfused(points: &Tensor, segments: &Segments) -> Result<Tensor> {
    let c = points.dim(1)?;
    let zero = Tensor::zeros((1, c), points.dtype(), points.device())?;
    let mut rows: Vec<Tensor> = vec![zero; segments.slots];
    for &(slot, start, end) in &segments.groups {
        rows[slot] = points.narrow(0, start, end - start)?.max_keepdim(0)?;
    }
    Tensor::cat(&rows, 0)
}

struct SegmentMax {
    segments: Arc<Segments>,
}

impl SegmentMax {
    /// The row index of the maximum of every (slot, column), `None` for an empty slot.
    fn argmax(&self, x: &[f32], c: usize) -> Vec<Option<usize>> {
        let mut arg = vec![None; self.segments.slots * c];
        for &(slot, start, end) in &self.segments.groups {
            let out = &mut arg[slot * c..(slot + 1) * c];
            let mut best: Vec<f32> = x[start * c..(start + 1) * c].to_vec();
            out.iter_mut().for_each(|a| *a = Some(start));
            for r in start + 1..end {
                let row = &x[r * c..(r + 1) * c];
                for ((b, a), &v) in best.iter_mut().zip(out.iter_mut()).zip(row) {
                    if v > *b {
                        *b = v;
                        *a = Some(r);
                    }
                }
            }
        }
        arg
    }

    fn columns(&self, l: &Layout) -> Result<usize> {
        let (n, c) = l.shape().dims2()?;
        if n != self.segments.rows {
            candle_core::bail!(
                "segment max: {n} rows for segments of {} rows",
                self.segments.rows
            );
        }
        Ok(c)
    }
}

impl CustomOp1 for SegmentMax {
    fn name(&self) -> &'static str {
        "tip-segment-max"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let c = self.columns(l)?;
        let x = cpu_slice(s, l)?;
        let mut out = vec![0f32; self.segments.slots * c];
        for &(slot, start, end) in &self.segments.groups {
            let o = &mut out[slot * c..(slot + 1) * c];
            o.copy_from_slice(&x[start * c..(start + 1) * c]);
            for r in start + 1..end {
                for (m, &v) in o.iter_mut().zip(&x[r * c..(r + 1) * c]) {
                    *m = m.max(v);
                }
            }
        }
        Ok((CpuStorage::F32(out), Shape::from((self.segments.slots, c))))
    }

    fn bwd(&self, x: &Tensor, _res: &Tensor, grad: &Tensor) -> Result<Option<Tensor>> {
        let (n, c) = x.dims2()?;
        let gx = with_host(x, |xs| {
            with_host(grad, |g| {
                let mut gx = vec![0f32; n * c];
                for (i, arg) in self.argmax(xs, c).into_iter().enumerate() {
                    if let Some(r) = arg {
                        gx[r * c + i % c] += g[i];
                    }
                }
                Ok(gx)
            })
        })?;
        Ok(Some(Tensor::from_vec(gx, (n, c), x.device())?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn pooling_by_hand_and_empty_slots_are_zero() {
        // Rows 0-1 pool into slot 2, row 2 into slot 0; slot 1 is empty.
        let mut s = Segments::new(3);
        s.push(2, 2).unwrap();
        s.push(0, 1).unwrap();
        assert!(s.push(0, 1).is_err(), "a slot takes one group");
        assert!(s.push(3, 1).is_err(), "out of range");
        assert_eq!(s.occupied(), [true, false, true]);
        let x = Tensor::new(&[[1f32, -2.0], [0.5, 3.0], [-4.0, -5.0]], &Device::Cpu).unwrap();
        let y = segment_max(&x, &Arc::new(s)).unwrap();
        assert_eq!(
            y.to_vec2::<f32>().unwrap(),
            [[-4.0, -5.0], [0.0, 0.0], [1.0, 3.0]]
        );
    }

    #[test]
    fn fused_segment_max_matches_candle_values_and_gradients() {
        let dev = Device::Cpu;
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut s = Segments::new(6);
        for (slot, len) in [(3, 5), (0, 1), (5, 7), (1, 3)] {
            s.push(slot, len).unwrap();
        }
        let c = 4;
        let v: Vec<f32> = (0..s.rows() * c)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let x = Var::from_tensor(&Tensor::from_vec(v, (s.rows(), c), &dev).unwrap()).unwrap();
        let weights = Tensor::arange(1f32, 25.0, &dev)
            .unwrap()
            .reshape((6, 4))
            .unwrap();
        let segments = Arc::new(s);
        let run = |fused: bool| {
            let y = if fused {
                segment_max(x.as_tensor(), &segments).unwrap()
            } else {
                segment_max_unfused(x.as_tensor(), &segments).unwrap()
            };
            let g = (&y * &weights)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            let host = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            (host(&y), host(g.get(x.as_tensor()).unwrap()))
        };
        let (fused, plain) = (run(true), run(false));
        assert_eq!(fused.0, plain.0);
        assert_eq!(fused.1, plain.1);
        // Every pooled column sends its weight to one row: the gradient sums to the weights of
        // the occupied slots (0, 1, 3 and 5: rows of 1..=4, 5..=8, 13..=16 and 21..=24).
        let total: f32 = fused.1.iter().sum();
        assert_eq!(total, 10.0 + 26.0 + 58.0 + 90.0);
    }
}
