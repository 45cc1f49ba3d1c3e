//! The floor under the model: candle building blocks with hand-written gradients, and the
//! seeded randomness and optimizer that training draws on. Nothing here knows the TIP model,
//! its losses, examples or checkpoints; everything above is built from these pieces.
//!
//! Everything is f32 on the CPU. The fused operations read and write host buffers ([`host`])
//! and multiply on the calling thread ([`matmul`]), which keeps a training step at a few ms:
//! - [`layers`]: a fused linear layer (PyTorch's initialisation; with or without a ReLU) and
//!   seeded dropout;
//! - [`lstm`]: a single-layer LSTM over a whole sequence as one operation;
//! - [`pointnet`], [`segment`], [`norm`], [`attention`], [`frame`]: the vector backbone's
//!   pieces, one operation each: a PointNet polyline encoder (two point layers and the max over
//!   each polyline's packed points), the max alone, layer normalisation, masked multi-head
//!   attention, and the per-example rotation back to the case frame;
//! - [`distance_ops`]: the distance reductions of the losses and utilities as one operation
//!   each;
//! - [`adam`]: Adam with its state open for checkpoints;
//! - [`init`] and [`seed`]: seeded weight initialisation and one random stream per purpose.

pub mod adam;
pub mod attention;
pub mod distance_ops;
pub mod frame;
pub mod host;
pub mod init;
pub mod layers;
pub mod lstm;
pub mod matmul;
pub mod norm;
pub mod pointnet;
pub mod seed;
pub mod segment;
#[cfg(test)]
pub(crate) mod test_support;
