//! 2-D convolution on channels-last maps, as an implicit GEMM: row
//! `(oy, ox)` of the product's left operand is the receptive field of that
//! output pixel, gathered straight into the packed panels of the matrix
//! product ([`gemm_rows`]), so the im2col matrix (63 MB for the decoder's
//! first 7 × 7 convolution) is never written out.
//!
//! Channels-last keeps each receptive field a run of whole pixels and lets
//! the weights (`Cout × Cin × kh × kw` in PyTorch) be packed once at load
//! time in the matching `(ky, kx, c)` order. BatchNorm is folded in by the
//! caller.

use super::matmul::{gemm, gemm_rows, Bias, Epilogue, MatRef, PackedB, RowSource};

/// A convolution's geometry: `cin` input channels, a square `k × k`
/// kernel, `stride` and symmetric zero padding `pad`. Both backends read
/// their inputs by it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Kernel {
    pub(crate) cin: usize,
    pub(crate) k: usize,
    pub(crate) stride: usize,
    pub(crate) pad: usize,
}

impl Kernel {
    /// The output size on an `h × w` map; `None` where the padded map is
    /// smaller than the kernel or the stride is 0.
    pub(crate) fn out_size(&self, h: usize, w: usize) -> Option<(usize, usize)> {
        let Kernel { k, stride, pad, .. } = *self;
        let side = |n: usize| Some((n + 2 * pad).checked_sub(k)?.checked_div(stride)? + 1);
        Some((side(h)?, side(w)?))
    }

    /// Values per receptive field (`k·k·cin`): the product's inner size.
    pub(crate) fn taps(&self) -> usize {
        self.k * self.k * self.cin
    }

    /// A 1 × 1, stride-1, unpadded kernel: a plain product over pixels.
    pub(crate) fn is_pointwise(&self) -> bool {
        self.k == 1 && self.stride == 1 && self.pad == 0
    }
}

/// A convolution with square kernel, symmetric zero padding and a bias.
#[derive(Debug, Clone)]
pub struct Conv2d {
    kernel: Kernel,
    cout: usize,
    weight: PackedB,
    bias: Vec<f32>,
}

impl Conv2d {
    /// Builds from a PyTorch `(cout, cin, k, k)` weight; `bias` defaults to 0.
    pub fn new(
        weight: &[f32],
        cout: usize,
        cin: usize,
        k: usize,
        stride: usize,
        pad: usize,
        bias: Option<Vec<f32>>,
    ) -> Self {
        let kernel = Kernel {
            cin,
            k,
            stride,
            pad,
        };
        Self::with_kernel(weight, cout, kernel, bias)
    }

    /// [`Conv2d::new`] with the geometry as one value.
    pub(crate) fn with_kernel(
        weight: &[f32],
        cout: usize,
        kernel: Kernel,
        bias: Option<Vec<f32>>,
    ) -> Self {
        let Kernel { cin, k, .. } = kernel;
        assert_eq!(weight.len(), cout * kernel.taps(), "conv weight size");
        let packed = PackedB::from_nk(&taps_by_channel(weight, cout, cin, k), cout, kernel.taps());
        Self {
            kernel,
            cout,
            weight: packed,
            bias: bias.unwrap_or_else(|| vec![0.0; cout]),
        }
    }

    /// Output channels.
    pub fn cout(&self) -> usize {
        self.cout
    }

    /// Convolves an `h × w × cin` map; returns the output and its size.
    pub fn forward(&self, x: &[f32], h: usize, w: usize) -> (Vec<f32>, usize, usize) {
        let kernel = self.kernel;
        assert_eq!(x.len(), h * w * kernel.cin, "conv input size");
        let (oh, ow) = kernel
            .out_size(h, w)
            .expect("conv input smaller than the kernel");
        let mut out = vec![0.0f32; oh * ow * self.cout];
        if kernel.is_pointwise() {
            gemm(
                MatRef {
                    data: x,
                    m: h * w,
                    stride: kernel.cin,
                },
                &self.weight,
                Bias::Col(&self.bias),
                &mut out,
                self.cout,
            );
            return (out, oh, ow);
        }
        let fields = Fields {
            x,
            kernel,
            h,
            w,
            ow,
            rows: oh * ow,
        };
        debug_assert_eq!(self.weight.k(), kernel.taps());
        gemm_rows(
            fields,
            &self.weight,
            Bias::Col(&self.bias),
            Epilogue::None,
            &mut out,
            self.cout,
        );
        (out, oh, ow)
    }
}

/// A PyTorch `(cout, cin, k, k)` weight reordered to `(cout, k·k·cin)` with
/// columns in (ky, kx, c) order: the right operand of the implicit-im2col
/// product, as [`Fields`] gathers the input. Both backends pack it.
pub(crate) fn taps_by_channel(weight: &[f32], cout: usize, cin: usize, k: usize) -> Vec<f32> {
    let (taps, kk) = (k * k, k * k * cin);
    let mut rows = vec![0.0f32; cout * kk];
    for o in 0..cout {
        for c in 0..cin {
            for t in 0..taps {
                rows[o * kk + t * cin + c] = weight[(o * cin + c) * taps + t];
            }
        }
    }
    rows
}

/// The receptive fields of a convolution's output pixels, as the rows of
/// the product's left operand: row `oy·ow + ox`, column `(ky·k + kx)·cin
/// + c` is input pixel `(oy·stride + ky − pad, ox·stride + kx − pad)`,
/// channel `c`, or 0 in the padding.
#[derive(Clone, Copy)]
struct Fields<'a> {
    x: &'a [f32],
    kernel: Kernel,
    h: usize,
    w: usize,
    ow: usize,
    rows: usize,
}

impl RowSource for Fields<'_> {
    fn rows(&self) -> usize {
        self.rows
    }

    fn segment<'a>(&'a self, i: usize, k0: usize, tmp: &'a mut [f32]) -> &'a [f32] {
        let (oy, ox) = (i / self.ow, i % self.ow);
        let Kernel {
            cin,
            k,
            stride,
            pad,
        } = self.kernel;
        let end = k0 + tmp.len();
        let mut col = k0;
        while col < end {
            let (tap, c0) = (col / cin, col % cin);
            let run = (cin - c0).min(end - col);
            let (ky, kx) = (tap / k, tap % k);
            let iy = (oy * stride + ky).checked_sub(pad);
            let ix = (ox * stride + kx).checked_sub(pad);
            let dst = &mut tmp[col - k0..col - k0 + run];
            match (iy, ix) {
                (Some(iy), Some(ix)) if iy < self.h && ix < self.w => {
                    let at = (iy * self.w + ix) * cin + c0;
                    dst.copy_from_slice(&self.x[at..at + run]);
                }
                _ => dst.fill(0.0),
            }
            col += run;
        }
        tmp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strided_padded_conv_matches_direct_sum() {
        let (cin, cout, k, s, p, h, w) = (3, 2, 3, 2, 1, 5, 4);
        let wt: Vec<f32> = (0..cout * cin * k * k)
            .map(|i| (i % 5) as f32 - 2.0)
            .collect();
        let x: Vec<f32> = (0..h * w * cin).map(|i| (i % 7) as f32).collect();
        let conv = Conv2d::new(&wt, cout, cin, k, s, p, Some(vec![0.5, -1.0]));
        let (y, oh, ow) = conv.forward(&x, h, w);
        assert_eq!((oh, ow), (3, 2));
        for oy in 0..oh {
            for ox in 0..ow {
                for o in 0..cout {
                    let mut acc = if o == 0 { 0.5 } else { -1.0 };
                    for c in 0..cin {
                        for ky in 0..k {
                            for kx in 0..k {
                                let iy = (oy * s + ky) as isize - p as isize;
                                let ix = (ox * s + kx) as isize - p as isize;
                                if iy >= 0 && ix >= 0 && (iy as usize) < h && (ix as usize) < w {
                                    acc += wt[((o * cin + c) * k + ky) * k + kx]
                                        * x[(iy as usize * w + ix as usize) * cin + c];
                                }
                            }
                        }
                    }
                    assert_eq!(y[(oy * ow + ox) * cout + o], acc);
                }
            }
        }
    }
}
