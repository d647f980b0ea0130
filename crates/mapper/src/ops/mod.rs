//! Numerical kernels shared by the model parts.
//!
//! Each kernel states the PyTorch operator whose arithmetic it reproduces;
//! the model modules ([`crate::vit`], [`crate::projection`],
//! [`crate::decoder`]) only wire them together.

pub mod activation;
pub mod conv;
pub mod matmul;
pub mod norm;
pub mod par;
pub mod resize;
pub mod simd;
