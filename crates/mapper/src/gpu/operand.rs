//! How a matrix product's operands and epilogue are described: strided
//! views of buffers, the three ways the A operand is read, and the steps
//! applied to each product value before it is stored (the `flags` of
//! `kernels/gemm.wgsl`). Offsets and strides are in elements.

use super::context::Matrix;
use crate::ops::conv::Kernel;

type Buffer = ::wgpu::Buffer;

// Bits of `flags`, as `kernels/gemm.wgsl` tests them.
const BIAS: u32 = 1;
const GELU: u32 = 2;
const RELU: u32 = 4;
const RESIDUAL_GAMMA: u32 = 8;
const ADD_AUX: u32 = 16;
const RELU_AFTER: u32 = 32;

/// A strided view of a matrix in a buffer: element (i, j) of batch z is at
/// `off + z·batch + i·si + j·sj`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View<'a> {
    pub(crate) buf: &'a Buffer,
    pub(crate) off: usize,
    pub(crate) si: usize,
    pub(crate) sj: usize,
    pub(crate) batch: usize,
    /// The buffer holds f16 values (only weight matrices, only as B).
    pub(crate) half: bool,
}

impl<'a> View<'a> {
    /// A row-major matrix with `ld` values per row.
    pub(crate) fn rows(buf: &'a Buffer, ld: usize) -> Self {
        Self {
            buf,
            off: 0,
            si: ld,
            sj: 1,
            batch: 0,
            half: false,
        }
    }

    /// An f32 `(out, in)` matrix (PyTorch's weight layout) read as the K×N
    /// operand `Wᵀ`.
    pub(crate) fn weight(buf: &'a Buffer, inputs: usize) -> Self {
        Self {
            buf,
            off: 0,
            si: 1,
            sj: inputs,
            batch: 0,
            half: false,
        }
    }

    /// [`Self::weight`] for a weight matrix in whichever precision it was
    /// kept.
    pub(crate) fn matrix(m: &'a Matrix, inputs: usize) -> Self {
        Self {
            half: m.half,
            ..Self::weight(&m.buf, inputs)
        }
    }

    /// The same view starting `off` elements later.
    pub(crate) fn at(self, off: usize) -> Self {
        Self {
            off: self.off + off,
            ..self
        }
    }

    /// The same view with batch stride `batch`.
    pub(crate) fn batched(self, batch: usize) -> Self {
        Self { batch, ..self }
    }
}

/// How the product's A operand is read.
#[derive(Debug, Clone, Copy)]
pub(crate) enum ALoad<'a> {
    /// A strided matrix.
    Matrix(View<'a>),
    /// Implicit im2col of a channels-last `h × w` map, `out_w` output
    /// pixels a row.
    Conv {
        buf: &'a Buffer,
        kernel: Kernel,
        h: usize,
        w: usize,
        out_w: usize,
    },
    /// Patchify of a planar 3-channel image.
    Patch {
        buf: &'a Buffer,
        h: usize,
        w: usize,
        patch: usize,
        out_w: usize,
    },
}

/// What happens to each product value before it is stored, in this order:
/// `alpha·acc`, `+ bias[n]`, GELU, ReLU, `C + gamma[n]·v`, `+ aux[m, n]`,
/// ReLU.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Epilogue<'a> {
    pub(crate) alpha: f32,
    pub(crate) bias: Option<&'a Buffer>,
    gelu: bool,
    relu: bool,
    pub(crate) residual_gamma: Option<&'a Buffer>,
    pub(crate) aux: Option<View<'a>>,
    relu_after: bool,
}

impl<'a> Epilogue<'a> {
    /// Store the product as is.
    pub(crate) fn plain() -> Self {
        Self {
            alpha: 1.0,
            bias: None,
            gelu: false,
            relu: false,
            residual_gamma: None,
            aux: None,
            relu_after: false,
        }
    }

    /// Scale the product.
    pub(crate) fn alpha(self, alpha: f32) -> Self {
        Self { alpha, ..self }
    }

    /// Add a per-column bias.
    pub(crate) fn bias(self, bias: Option<&'a Buffer>) -> Self {
        Self { bias, ..self }
    }

    /// Apply exact GELU.
    pub(crate) fn gelu(self) -> Self {
        Self { gelu: true, ..self }
    }

    /// Apply ReLU (before any residual).
    pub(crate) fn relu(self) -> Self {
        Self { relu: true, ..self }
    }

    /// `C += gamma ⊙ v`: a LayerScale residual update of C in place.
    pub(crate) fn residual(self, gamma: &'a Buffer) -> Self {
        Self {
            residual_gamma: Some(gamma),
            ..self
        }
    }

    /// Add another matrix (same shape as C, row-major with its own stride).
    pub(crate) fn add(self, aux: View<'a>) -> Self {
        Self {
            aux: Some(aux),
            ..self
        }
    }

    /// ReLU after the additions.
    pub(crate) fn relu_after(self) -> Self {
        Self {
            relu_after: true,
            ..self
        }
    }

    /// The kernel's `flags` word for these steps.
    pub(crate) fn flags(&self) -> u32 {
        let mut f = 0;
        if self.bias.is_some() {
            f |= BIAS;
        }
        if self.gelu {
            f |= GELU;
        }
        if self.relu {
            f |= RELU;
        }
        if self.residual_gamma.is_some() {
            f |= RESIDUAL_GAMMA;
        }
        if self.aux.is_some() {
            f |= ADD_AUX;
        }
        if self.relu_after {
            f |= RELU_AFTER;
        }
        f
    }
}
