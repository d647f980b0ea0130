//! Inference of the Map It Anywhere "Mapper" model: one street-level photo
//! in, a 100×100 bird's-eye-view semantic map (0.5 m cells, 50 m ahead,
//! 25 m to each side) out.
//!
//! # Data flow
//!
//! 1. [`Weights`] loads a PyTorch Lightning checkpoint (a torch ZIP archive
//!    read by [`mapit_core::zip`] and [`pickle`]) or a [`safetensors`] file, and checks
//!    every tensor against the [`ModelSpec`] (each tensor's name, shape and
//!    [`Role`]) of the [`MapperConfig`] derived from the shapes
//!    (ViT-B/14, ViT-S/14, or a reduced test model), and a checkpoint's
//!    `hyper_parameters` against it and the preprocessing ([`hparams`]);
//!    tensors the architecture does not read are dropped. Given the file as
//!    [`SharedBytes`] (the CLI maps it), [`Weights::from_shared`] keeps the
//!    `f32` tensors where they lie in it instead of copying them.
//!    [`convert`] turns a checkpoint into safetensors; [`RangedCheckpoint`]
//!    reads one by byte ranges, fetching the state_dict and not the
//!    optimizer state.
//! 2. [`preprocess()`] takes a decoded RGB8 photo, its PINHOLE [`Camera`] and
//!    optional [`Gravity`] angles, and produces a [`Preprocessed`] image:
//!    gravity-aligned, resized to 512 on the long side, padded to a square.
//! 3. [`CpuBackend`] runs the network: DINOv2 ViT ([`vit`]), the polar and
//!    Cartesian projections ([`projection`]) and the BEV decoder
//!    ([`decoder`]), returning a [`Prediction`] with probabilities, logits,
//!    the frustum mask and all intermediates. Both backends take their
//!    tensors through [`Weights::fetch`], walking the same spec.
//!
//! ```no_run
//! use mapit_mapper::{preprocess, Camera, CpuBackend, Gravity, PreprocessOptions, Weights};
//! # fn run(bytes: &[u8], rgb: &[u8]) -> Result<(), Box<dyn std::error::Error>> {
//! let weights = Weights::from_bytes(bytes)?;
//! let model = CpuBackend::new(&weights);
//! let camera = Camera { width: 1024, height: 768, fx: 995.5, fy: 995.5, cx: 512.0, cy: 384.0 };
//! let input = preprocess(rgb, 1024, 768, &camera, Some(Gravity { roll: 1.5, pitch: -3.0 }), &PreprocessOptions::default())?;
//! let prediction = model.predict(&input)?;
//! let road = &prediction.probabilities.data()[..100 * 100];
//! # Ok(()) }
//! ```
//!
// The backend's page exists only with the feature, so only then is it a link.
#![cfg_attr(
    feature = "wgpu",
    doc = "With the `wgpu` feature, [`wgpu::GpuBackend`] runs the same network as"
)]
#![cfg_attr(
    not(feature = "wgpu"),
    doc = "With the `wgpu` feature, `wgpu::GpuBackend` runs the same network as"
)]
//! WGSL compute kernels (natively or on WebGPU in the browser).
//!
//! Image decoding is the caller's job; nothing here does I/O, so the crate
//! builds for `wasm32-unknown-unknown` (without the default `parallel`
//! feature, which runs matrix products on rayon).
#![warn(missing_docs)]

pub mod config;
pub mod cpu;
pub mod decoder;
pub mod dtype;
pub mod hparams;
mod input;
mod memo;
pub mod ops;
pub mod pickle;
pub mod preprocess;
pub mod projection;
pub mod ranged;
pub mod safetensors;
mod shared;
pub mod spec;
pub mod tensor;
pub mod vit;
pub mod weights;
#[cfg(feature = "wgpu")]
#[path = "gpu/mod.rs"]
pub mod wgpu;
pub use config::{BevConfig, DecoderConfig, MapperConfig, VitConfig};
pub use cpu::{CpuBackend, Prediction, Stage};
pub use hparams::{Disagreement, HyperParameterMismatch, HyperParameters};
pub use input::ForwardError;
pub use preprocess::{
    preprocess, Camera, Gravity, ModelCamera, PreprocessError, PreprocessOptions, Preprocessed,
    INPUT_SIZE,
};
pub use ranged::RangedCheckpoint;
pub use safetensors::StoreAs;
pub use shared::SharedBytes;
pub use spec::{ModelSpec, Role, TensorSpec, LEGACY_TENSORS};
pub use tensor::Tensor;
pub use weights::{convert, FetchError, Footprint, Mismatch, Misshapen, Weights, WeightsError};
