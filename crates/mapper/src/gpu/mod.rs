//! The WebGPU backend: the whole Mapper forward pass as WGSL compute
//! kernels through the `wgpu` crate (re-exported as [`api`]), natively (Vulkan, Metal, DX12) and in
//! the browser (`wasm32-unknown-unknown` + WebGPU).
//!
//! # Pieces
//!
//! - [`GpuBackend`] uploads [`Weights`](crate::Weights) once and runs
//!   [`GpuBackend::forward`], returning the same
//!   [`Prediction`](crate::Prediction) as the CPU backend, intermediates
//!   included.
//! - [`request_device`] opens the default adapter with WebGPU's default
//!   limits; any `wgpu::Device` the caller already has works too.
//! - [`Kernels`] runs single operators on host data, for tests and
//!   debugging.
//!
//! Inside, `context` checks device limits and owns buffer creation and
//! readback; `pipelines` compiles the kernels in `kernels/`; `operand`
//! describes a product's operands and epilogue, `recorder` records each
//! operator into a command encoder and `conv` holds a convolution's
//! device weights; `upload` puts the weights on the device by walking
//! the [`ModelSpec`](crate::ModelSpec), `forward` and `decode` record a
//! pass, and `model` is the [`GpuBackend`] around them.
//!
//! # Design
//!
//! Activations are f32; weight matrices are f32, or f16 where the device
//! has `shader-f16` and [`WeightPrecision`] allows it (by default only where
//! that is exact), widened on load so products accumulate in f32.
//! Everything is sized for WebGPU's default limits (256
//! invocations and 16 KiB of workgroup memory per workgroup, 128 MiB per
//! storage binding): matrix products use 64×64 tiles staged through 8 KiB of
//! workgroup memory; attention is computed in chunks of query rows so the
//! score matrix (81 MB for ViT-B at 512²) never needs one large binding;
//! convolutions read their input through an implicit im2col instead of
//! materialising it. Results agree with the CPU backend to ~1e-5 on logits
//! (see `tests/gpu.rs`).
//!
//! All entry points are `async`. Nothing blocks on wasm: readback waits on
//! `map_async` through a future; on native the device is polled to
//! completion, so `pollster::block_on` (or any executor) drives it.
//!
//! ```no_run
//! # async fn run(weights: &mapit_mapper::Weights, input: &mapit_mapper::Preprocessed)
//! # -> Result<(), mapit_mapper::wgpu::GpuError> {
//! use mapit_mapper::wgpu::GpuBackend;
//! let model = GpuBackend::from_default_adapter(weights).await?;
//! let prediction = model.predict(input).await?;
//! let road = &prediction.probabilities.data()[..100 * 100];
//! # Ok(()) }
//! ```

mod context;
mod conv;
mod decode;
mod error;
mod forward;
mod model;
mod operand;
mod pipelines;
mod recorder;
mod single;
mod upload;

pub use context::{request_device, GpuOptions, WeightPrecision};
pub use error::GpuError;
pub use model::GpuBackend;
pub use single::Kernels;
pub use upload::WeightStorage;

/// The wgpu version this backend is built against, for creating devices.
pub use ::wgpu as api;
