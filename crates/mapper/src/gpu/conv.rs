//! A decoder convolution on the device: its weights repacked as the B
//! operand of the implicit-im2col product, `(cout, k·k·cin)` in (ky, kx, c)
//! order to match the channels-last loader of `kernels/gemm_load_conv.wgsl`.

use super::context::{Gpu, Matrix};
use super::error::GpuError;
use crate::decoder::ConvSpec;
use crate::ops::conv::Kernel;

type Buffer = ::wgpu::Buffer;

/// A convolution's weights and geometry on the device (recorded by
/// [`Recorder::conv`](super::recorder::Recorder::conv)).
#[derive(Debug)]
pub(crate) struct GpuConv {
    weight: Matrix,
    pub(crate) bias: Option<Buffer>,
    pub(crate) cout: usize,
    pub(crate) kernel: Kernel,
}

impl GpuConv {
    /// Repacks and uploads (BatchNorm is already folded into `spec`); the
    /// weights are kept as a weight matrix.
    pub(crate) fn upload(gpu: &Gpu, spec: &ConvSpec, what: &str) -> Result<Self, GpuError> {
        let (cout, cin, k) = (spec.cout, spec.cin, spec.k);
        if spec.weight.len() != cout * cin * k * k {
            return Err(GpuError::Shape(format!(
                "{what}: {} weights for ({cout}, {cin}, {k}, {k})",
                spec.weight.len()
            )));
        }
        let packed = crate::ops::conv::taps_by_channel(&spec.weight, cout, cin, k);
        let bias = match &spec.bias {
            Some(b) if b.len() == cout => Some(gpu.upload(what, b)?),
            Some(b) => {
                return Err(GpuError::Shape(format!(
                    "{what}: {} biases for {cout} channels",
                    b.len()
                )))
            }
            None => None,
        };
        Ok(Self {
            weight: gpu.upload_matrix(what, &packed)?,
            bias,
            cout,
            kernel: spec.kernel(),
        })
    }

    /// The packed weights.
    pub(crate) fn weight(&self) -> &Matrix {
        &self.weight
    }

    /// Output size for an `h × w` input.
    pub(crate) fn out_size(&self, h: usize, w: usize) -> Result<(usize, usize), GpuError> {
        self.kernel.out_size(h, w).ok_or_else(|| {
            GpuError::Shape(format!(
                "{h}×{w} map is smaller than the {k}×{k} kernel",
                k = self.kernel.k
            ))
        })
    }
}
