//! Reading f32 tensor memory on the CPU, for the fused operations ([`crate::nn::distance_ops`],
//! [`crate::nn::lstm`]) that work on raw buffers instead of chains of small tensor operations,
//! and running their loops vectorised for the CPU at hand ([`vectorized`]).

use candle_core::{CpuStorage, Layout, Result, Storage, Tensor};

/// The contiguous f32 elements of `storage` under `layout`. Errors for another dtype or a
/// non-contiguous layout (callers make their inputs contiguous first).
pub fn cpu_slice<'a>(storage: &'a CpuStorage, layout: &Layout) -> Result<&'a [f32]> {
    let data = storage.as_slice::<f32>()?;
    match layout.contiguous_offsets() {
        Some((start, end)) => Ok(&data[start..end]),
        None => candle_core::bail!("fused op needs a contiguous input, got {layout:?}"),
    }
}

/// Runs `f` on the f32 elements of `t` in row-major order (copying only if `t` is not
/// contiguous). Errors for a tensor that is not on the CPU or not f32.
pub fn with_host<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> Result<R>) -> Result<R> {
    let t = t.contiguous()?;
    let (storage, layout) = t.storage_and_layout();
    match &*storage {
        Storage::Cpu(cpu) => f(cpu_slice(cpu, layout)?),
        _ => candle_core::bail!("fused op runs on the CPU only"),
    }
}

/// The f32 elements of `t` in row-major order, copied out.
pub fn host_vec(t: &Tensor) -> Result<Vec<f32>> {
    with_host(t, |v| Ok(v.to_vec()))
}

/// Runs `op` compiled for the widest instruction set the CPU has (AVX2 with FMA, or the
/// baseline), through `pulp`'s runtime dispatch (the crate `gemm` dispatches with): the loops
/// of `op.with_simd`, and the `#[inline(always)]` functions they call, vectorise 8 lanes wide
/// with fused multiply-adds instead of baseline x86-64's 4 lanes. `op` is a type whose
/// `with_simd` is `#[inline(always)]` (a closure would be compiled apart, for the baseline).
/// Results do not depend on the instruction set: the loops compute lane by lane in a fixed
/// order (the compiler never reorders float arithmetic), and `mul_add` is one exactly rounded
/// operation on every path.
pub fn vectorized<Op: pulp::WithSimd>(op: Op) -> Op::Output {
    pulp::Arch::new().dispatch(op)
}
