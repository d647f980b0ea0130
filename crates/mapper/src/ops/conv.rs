//! 2-D convolution on channels-last maps, as im2col + [`gemm`].
//!
//! Channels-last keeps each im2col row a run of whole pixels and lets the
//! weights (`Cout × Cin × kh × kw` in PyTorch) be packed once at load time in
//! the matching `(ky, kx, c)` order. BatchNorm is folded in by the caller.

use super::matmul::{gemm, Bias, MatRef, PackedB};

/// A convolution with square kernel, symmetric zero padding and a bias.
#[derive(Debug, Clone)]
pub struct Conv2d {
    cin: usize,
    cout: usize,
    k: usize,
    stride: usize,
    pad: usize,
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
        assert_eq!(weight.len(), cout * cin * k * k, "conv weight size");
        let kk = k * k * cin;
        let packed = PackedB::from_fn(kk, cout, |r, o| {
            let (tap, c) = (r / cin, r % cin);
            let (ky, kx) = (tap / k, tap % k);
            weight[((o * cin + c) * k + ky) * k + kx]
        });
        Self {
            cin,
            cout,
            k,
            stride,
            pad,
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
        let (k, s, p, cin) = (self.k, self.stride, self.pad, self.cin);
        assert_eq!(x.len(), h * w * cin, "conv input size");
        let oh = (h + 2 * p - k) / s + 1;
        let ow = (w + 2 * p - k) / s + 1;
        let mut out = vec![0.0f32; oh * ow * self.cout];
        let kk = k * k * cin;
        if k == 1 && s == 1 && p == 0 {
            gemm(
                MatRef {
                    data: x,
                    m: h * w,
                    stride: cin,
                },
                &self.weight,
                Bias::Col(&self.bias),
                &mut out,
                self.cout,
            );
            return (out, oh, ow);
        }
        let mut col = vec![0.0f32; oh * ow * kk];
        for oy in 0..oh {
            for ox in 0..ow {
                let row = &mut col[(oy * ow + ox) * kk..(oy * ow + ox + 1) * kk];
                for ky in 0..k {
                    let iy = (oy * s + ky) as isize - p as isize;
                    for kx in 0..k {
                        let ix = (ox * s + kx) as isize - p as isize;
                        let dst = &mut row[(ky * k + kx) * cin..(ky * k + kx + 1) * cin];
                        if iy >= 0 && ix >= 0 && (iy as usize) < h && (ix as usize) < w {
                            let at = (iy as usize * w + ix as usize) * cin;
                            dst.copy_from_slice(&x[at..at + cin]);
                        }
                    }
                }
            }
        }
        gemm(
            MatRef {
                data: &col,
                m: oh * ow,
                stride: kk,
            },
            &self.weight,
            Bias::Col(&self.bias),
            &mut out,
            self.cout,
        );
        (out, oh, ow)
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
