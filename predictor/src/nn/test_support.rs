//! What the custom ops' tests share: seeded random variables, tensors read back to the host, and
//! the comparison of a fused op with its stock-candle reference.

use candle_core::{Device, Tensor, Var};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A CPU variable of shape `dims`, each value drawn uniformly from (-spread, spread) by `rng`.
pub fn random_var(rng: &mut ChaCha8Rng, dims: &[usize], spread: f32) -> Var {
    let n = dims.iter().product();
    let v: Vec<f32> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
    Var::from_tensor(&Tensor::from_vec(v, dims, &Device::Cpu).unwrap()).unwrap()
}

/// A tensor's values, flattened, on the host.
pub fn host(t: &Tensor) -> Vec<f32> {
    t.flatten_all().unwrap().to_vec1::<f32>().unwrap()
}

/// Asserts that every output of the fused op (values, then gradients, in any fixed order)
/// equals the reference's to `tolerance` (absolute).
pub fn assert_all_close(fused: &[Vec<f32>], plain: &[Vec<f32>], tolerance: f32) {
    assert_eq!(fused.len(), plain.len());
    for (fused, plain) in fused.iter().zip(plain) {
        assert_eq!(fused.len(), plain.len());
        for (p, q) in fused.iter().zip(plain) {
            assert!((p - q).abs() < tolerance, "{p} vs {q}");
        }
    }
}
