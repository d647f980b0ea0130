//! Numerical kernels shared by the model parts.
//!
//! Each kernel states the PyTorch operator whose arithmetic it reproduces;
//! the model modules ([`crate::vit`], [`crate::projection`],
//! [`crate::decoder`]) only wire them together.

pub mod activation;
mod aligned;
pub(crate) mod attention;
mod column_softmax;
pub mod conv;
mod exp;
mod lanes;
pub mod matmul;
pub mod norm;
mod pack;
pub mod par;
pub mod resize;
pub mod simd;
mod tile;
