//! Points of each example turned by its own rotation and scaled, as one fused operation with a
//! hand-written gradient: how a model that works in a per-example frame (each object heading
//! +x, coordinates in units of some metres) gives its output back in the case frame, in m.
//! In candle's operations the per-example rotation is two slices, four broadcast products, an
//! addition, a subtraction and a concatenation of the output's size.
//!
//! ```text
//! out = scale (c x - s y, s x + c y)     for every point (x, y) of example b, (c, s) = rot[b]
//! ```

use std::sync::Arc;

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

use crate::nn::host::{cpu_slice, with_host};

/// `x` [B, ..., 2] with every point of example b rotated by `rotations[b]` = (cos, sin) and
/// multiplied by `scale`; same shape.
pub fn rotate_scale(x: &Tensor, rotations: &Arc<Vec<[f32; 2]>>, scale: f32) -> Result<Tensor> {
    x.contiguous()?.apply_op1(Rotate {
        rotations: Arc::clone(rotations),
        scale,
    })
}

/// [`rotate_scale`] on a host buffer (inference without a graph): the same arithmetic.
pub fn rotate_scale_host(
    x: &[f32],
    rotations: &Arc<Vec<[f32; 2]>>,
    scale: f32,
) -> Result<Vec<f32>> {
    Rotate {
        rotations: Arc::clone(rotations),
        scale,
    }
    .apply(x, false)
}

/// [`rotate_scale`] in candle's own operations: the reference the fused one is tested against.
pub fn rotate_scale_unfused(x: &Tensor, rotations: &[[f32; 2]], scale: f32) -> Result<Tensor> {
    let b = rotations.len();
    let flat = x.reshape((b, x.elem_count() / (2 * b.max(1)), 2))?;
    let (px, py) = (flat.narrow(2, 0, 1)?, flat.narrow(2, 1, 1)?);
    let col = |i: usize| -> Result<Tensor> {
        let v: Vec<f32> = rotations.iter().map(|r| r[i]).collect();
        Tensor::from_vec(v, (b, 1, 1), x.device())
    };
    let (c, s) = (col(0)?, col(1)?);
    let rx = (px.broadcast_mul(&c)? - py.broadcast_mul(&s)?)?;
    let ry = (px.broadcast_mul(&s)? + py.broadcast_mul(&c)?)?;
    (Tensor::cat(&[rx, ry], 2)? * f64::from(scale))?.reshape(x.shape())
}

struct Rotate {
    rotations: Arc<Vec<[f32; 2]>>,
    scale: f32,
}

impl Rotate {
    /// `x` rotated by each example's (cos, sin), or by its inverse with `inverse`, and scaled.
    fn apply(&self, x: &[f32], inverse: bool) -> Result<Vec<f32>> {
        let b = self.rotations.len();
        if b == 0 || !x.len().is_multiple_of(2 * b) {
            candle_core::bail!("rotate: {} elements for {b} examples of points", x.len());
        }
        let mut out = vec![0f32; x.len()];
        let per = x.len() / b;
        for ((block, o), r) in x
            .chunks_exact(per)
            .zip(out.chunks_exact_mut(per))
            .zip(self.rotations.iter())
        {
            let (c, s) = (r[0] * self.scale, r[1] * self.scale);
            let s = if inverse { -s } else { s };
            for (p, o) in block.chunks_exact(2).zip(o.chunks_exact_mut(2)) {
                o[0] = c * p[0] - s * p[1];
                o[1] = s * p[0] + c * p[1];
            }
        }
        Ok(out)
    }
}

impl CustomOp1 for Rotate {
    fn name(&self) -> &'static str {
        "tip-rotate"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let out = self.apply(cpu_slice(s, l)?, false)?;
        Ok((CpuStorage::F32(out), l.shape().clone()))
    }

    /// The gradient is the transposed map: the inverse rotation, with the same scale.
    fn bwd(&self, x: &Tensor, _res: &Tensor, grad: &Tensor) -> Result<Option<Tensor>> {
        let g = with_host(grad, |g| self.apply(g, true))?;
        Ok(Some(Tensor::from_vec(g, x.shape(), x.device())?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn a_quarter_turn_by_hand_and_against_candle() {
        let dev = Device::Cpu;
        // Example 0 turns a quarter left and doubles: (1, 0) -> (0, 2), (0, 1) -> (-2, 0);
        // example 1 does not turn: (3, 4) -> (6, 8), (-1, 2) -> (-2, 4).
        let rot = Arc::new(vec![[0f32, 1.0], [1.0, 0.0]]);
        let x = Var::new(
            &[[[1f32, 0.0], [0.0, 1.0]], [[3.0, 4.0], [-1.0, 2.0]]],
            &dev,
        )
        .unwrap();
        let y = rotate_scale(x.as_tensor(), &rot, 2.0).unwrap();
        assert_eq!(
            y.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            [0.0, 2.0, -2.0, 0.0, 6.0, 8.0, -2.0, 4.0]
        );
        let weights = Tensor::new(
            &[[[1f32, -2.0], [0.5, 3.0]], [[-1.0, 0.25], [2.0, 1.0]]],
            &dev,
        )
        .unwrap();
        let grad = |y: Tensor| {
            let g = (y * &weights)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            g.get(x.as_tensor())
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        };
        let plain = rotate_scale_unfused(x.as_tensor(), &rot, 2.0).unwrap();
        assert_eq!(
            plain.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            y.flatten_all().unwrap().to_vec1::<f32>().unwrap()
        );
        assert_eq!(grad(y), grad(plain));
    }
}
