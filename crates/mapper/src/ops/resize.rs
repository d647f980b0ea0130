//! Resampling rules of PyTorch's `F.interpolate`, reproduced in the same
//! single-precision arithmetic so sample positions agree bit for bit.

/// The taps of one output sample: first input index and normalised weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Taps {
    /// First input index.
    pub start: usize,
    /// Weights for `start..start + weights.len()`.
    pub weights: Vec<f32>,
}

/// Kernel of an antialiased resize.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Filter {
    /// Triangle (`mode="bilinear", antialias=True`).
    Triangle,
    /// Keys cubic with a = −0.5 (`mode="bicubic", antialias=True`).
    Cubic,
}

impl Filter {
    fn half_width(self) -> f32 {
        match self {
            Filter::Triangle => 1.0,
            Filter::Cubic => 2.0,
        }
    }

    fn eval(self, x: f32) -> f32 {
        let x = x.abs();
        match self {
            Filter::Triangle => {
                if x < 1.0 {
                    1.0 - x
                } else {
                    0.0
                }
            }
            Filter::Cubic => {
                const A: f32 = -0.5;
                if x < 1.0 {
                    ((A + 2.0) * x - (A + 3.0)) * x * x + 1.0
                } else if x < 2.0 {
                    ((A * x - 5.0 * A) * x + 8.0 * A) * x - 4.0 * A
                } else {
                    0.0
                }
            }
        }
    }
}

/// Taps of PyTorch's antialiased ("PIL-style") separable resize from
/// `input` to `output` samples: when shrinking, the kernel is stretched by
/// the scale so every input sample contributes; when enlarging it is the
/// plain kernel. Weights are normalised per output sample.
pub fn aa_taps(input: usize, output: usize, filter: Filter) -> Vec<Taps> {
    let scale = input as f32 / output as f32;
    let support = if scale >= 1.0 {
        filter.half_width() * scale
    } else {
        filter.half_width()
    };
    let invscale = if scale >= 1.0 { 1.0 / scale } else { 1.0 };
    (0..output)
        .map(|i| {
            let center = scale * (i as f32 + 0.5);
            // `as i64` truncates toward zero, like the C++ static_cast.
            let xmin = ((center - support + 0.5) as i64).max(0);
            let xmax = ((center + support + 0.5) as i64).min(input as i64);
            let mut weights: Vec<f32> = (0..(xmax - xmin).max(0))
                .map(|j| filter.eval(((j + xmin) as f32 - center + 0.5) * invscale))
                .collect();
            let total: f32 = weights.iter().sum();
            if total != 0.0 {
                weights.iter_mut().for_each(|w| *w /= total);
            }
            Taps {
                start: xmin as usize,
                weights,
            }
        })
        .collect()
}

/// Applies `taps` along one axis of a row-major `outer × len × inner` array.
pub fn apply_taps(x: &[f32], outer: usize, len: usize, inner: usize, taps: &[Taps]) -> Vec<f32> {
    let out_len = taps.len();
    let mut out = vec![0.0f32; outer * out_len * inner];
    // Each outer slice on its own (a channel of the positional embedding):
    // in parallel, in chunks of at least ~16K outputs.
    let per = (out_len * inner).max(1);
    let group = (1usize << 14).div_ceil(per);
    super::par::for_each_chunk(&mut out, group * per, |g, chunk| {
        for (oi, dst) in chunk.chunks_exact_mut(per).enumerate() {
            let o = g * group + oi;
            apply_taps_one(&x[o * len * inner..(o + 1) * len * inner], inner, taps, dst);
        }
    });
    out
}

/// [`apply_taps`] for one outer slice.
fn apply_taps_one(src: &[f32], inner: usize, taps: &[Taps], dst: &mut [f32]) {
    for (i, t) in taps.iter().enumerate() {
        for c in 0..inner {
            // Same accumulation order as PyTorch: first product, then adds.
            let mut acc = 0.0f32;
            for (j, &w) in t.weights.iter().enumerate() {
                let v = src[(t.start + j) * inner + c] * w;
                acc = if j == 0 { v } else { acc + v };
            }
            dst[i * inner + c] = acc;
        }
    }
}

/// Antialiased resize of a planar `channels × h × w` image to `oh × ow`,
/// width first then height (PyTorch's order).
pub fn resize_aa(
    x: &[f32],
    channels: usize,
    h: usize,
    w: usize,
    oh: usize,
    ow: usize,
    filter: Filter,
) -> Vec<f32> {
    let horizontal = if ow != w {
        apply_taps(x, channels * h, w, 1, &aa_taps(w, ow, filter))
    } else {
        x.to_vec()
    };
    if oh != h {
        apply_taps(&horizontal, channels, h, ow, &aa_taps(h, oh, filter))
    } else {
        horizontal
    }
}

/// Source index of PyTorch's legacy `mode="nearest"`:
/// `min(floor(dst · in/out), in − 1)` with a single-precision scale.
pub fn nearest_index(dst: usize, input: usize, output: usize) -> usize {
    if input == output {
        return dst;
    }
    let scale = input as f32 / output as f32;
    (((dst as f32) * scale).floor() as usize).min(input - 1)
}

/// One output sample of `mode="bilinear", align_corners=False`: the two
/// input indices and the weight of the second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linear {
    /// Lower input index.
    pub i0: usize,
    /// Upper input index (clamped at the edge).
    pub i1: usize,
    /// Weight of `i1`.
    pub lambda: f32,
}

/// Sample positions of a (non-antialiased) bilinear resize. `scale` is the
/// input/output ratio PyTorch uses: `1/scale_factor` when a scale factor is
/// given, `in/out` when a size is.
pub fn linear_indices(input: usize, output: usize, scale: f32) -> Vec<Linear> {
    (0..output)
        .map(|d| {
            let src = (scale * (d as f32 + 0.5) - 0.5).max(0.0);
            let i0 = (src as usize).min(input - 1);
            let lambda = (src - i0 as f32).clamp(0.0, 1.0);
            let i1 = if i0 < input - 1 { i0 + 1 } else { i0 };
            Linear { i0, i1, lambda }
        })
        .collect()
}

/// Bilinear resize (align_corners=False) of a channels-last `h × w × c` map
/// to `oh × ow`; `scales` are the (height, width) ratios of
/// [`linear_indices`].
pub fn resize_bilinear_hwc(
    x: &[f32],
    (h, w, c): (usize, usize, usize),
    (oh, ow): (usize, usize),
    (scale_h, scale_w): (f32, f32),
) -> Vec<f32> {
    let ys = linear_indices(h, oh, scale_h);
    let xs = linear_indices(w, ow, scale_w);
    let mut out = vec![0.0f32; oh * ow * c];
    for (oy, ly) in ys.iter().enumerate() {
        for (ox, lx) in xs.iter().enumerate() {
            let p = |y: usize, xx: usize| &x[(y * w + xx) * c..(y * w + xx + 1) * c];
            let (a, b, cc, d) = (
                p(ly.i0, lx.i0),
                p(ly.i0, lx.i1),
                p(ly.i1, lx.i0),
                p(ly.i1, lx.i1),
            );
            let o = &mut out[(oy * ow + ox) * c..(oy * ow + ox + 1) * c];
            let (wy0, wy1, wx0, wx1) = (1.0 - ly.lambda, ly.lambda, 1.0 - lx.lambda, lx.lambda);
            for k in 0..c {
                o[k] = wy0 * (wx0 * a[k] + wx1 * b[k]) + wy1 * (wx0 * cc[k] + wx1 * d[k]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rule() {
        // 512 → 504: scale 1.015873; dst 503 → floor(510.98) = 510.
        assert_eq!(nearest_index(503, 512, 504), 510);
        assert_eq!(nearest_index(0, 512, 504), 0);
        assert_eq!(nearest_index(7, 7, 7), 7);
    }

    #[test]
    fn aa_weights_sum_to_one_and_halve_exactly() {
        for t in aa_taps(37, 27, Filter::Cubic) {
            assert!((t.weights.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
        // Exact 2:1 triangle shrink averages pairs with weights 1/4, 1/2, 1/4
        // spread over a 4-tap window (support 2) → [1/8, 3/8, 3/8, 1/8].
        let t = &aa_taps(8, 4, Filter::Triangle)[1];
        assert_eq!(t.start, 1);
        assert_eq!(t.weights, vec![0.125, 0.375, 0.375, 0.125]);
    }

    #[test]
    fn bilinear_upsample_edges() {
        let l = linear_indices(2, 4, 0.5);
        assert_eq!(
            l[0],
            Linear {
                i0: 0,
                i1: 1,
                lambda: 0.0
            }
        );
        assert_eq!(
            l[1],
            Linear {
                i0: 0,
                i1: 1,
                lambda: 0.25
            }
        );
        assert_eq!(
            l[3],
            Linear {
                i0: 1,
                i1: 1,
                lambda: 0.25
            }
        );
    }
}
