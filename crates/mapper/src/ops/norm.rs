//! LayerNorm (ViT) and InstanceNorm (decoder). Statistics are accumulated in
//! `f64` with two passes, so they are at least as accurate as PyTorch's.

use super::par;

/// `nn.LayerNorm` over the last dimension of a row-major `rows × d` matrix,
/// written to `out` (biased variance, affine).
pub fn layer_norm(x: &[f32], d: usize, gamma: &[f32], beta: &[f32], eps: f32, out: &mut [f32]) {
    debug_assert_eq!(x.len(), out.len());
    par::for_each_chunk(out, d * 64, |chunk, o| {
        let x = &x[chunk * d * 64..chunk * d * 64 + o.len()];
        super::simd::dispatch(
            #[inline(always)]
            || {
                for (xr, or) in x.chunks_exact(d).zip(o.chunks_exact_mut(d)) {
                    layer_norm_row(xr, gamma, beta, eps, or);
                }
            },
        );
    });
}

#[inline(always)]
fn layer_norm_row(xr: &[f32], gamma: &[f32], beta: &[f32], eps: f32, or: &mut [f32]) {
    let d = xr.len();
    let mean = lane_sum(xr, |v| v) / d as f64;
    let var = lane_sum(xr, |v| (v - mean) * (v - mean)) / d as f64;
    let inv = 1.0 / (var + f64::from(eps)).sqrt();
    for ((o, &xv), (&g, &b)) in or.iter_mut().zip(xr).zip(gamma.iter().zip(beta)) {
        *o = ((f64::from(xv) - mean) * inv) as f32 * g + b;
    }
}

/// `Σ f(x)` in `f64`, over eight independent lanes so that it vectorises.
#[inline(always)]
fn lane_sum(x: &[f32], f: impl Fn(f64) -> f64) -> f64 {
    const L: usize = 8;
    let mut lanes = [0.0f64; L];
    let mut chunks = x.chunks_exact(L);
    for c in &mut chunks {
        for j in 0..L {
            lanes[j] += f(f64::from(c[j]));
        }
    }
    let tail: f64 = chunks.remainder().iter().map(|&v| f(f64::from(v))).sum();
    lanes.iter().sum::<f64>() + tail
}

/// `nn.InstanceNorm2d` without affine parameters on a channels-last
/// `hw × c` map: each channel is normalised by its own spatial statistics.
pub fn instance_norm_hwc(x: &mut [f32], c: usize, eps: f32) {
    let hw = x.len() / c;
    let mut mean = vec![0.0f64; c];
    for px in x.chunks_exact(c) {
        for (m, &v) in mean.iter_mut().zip(px) {
            *m += f64::from(v);
        }
    }
    mean.iter_mut().for_each(|m| *m /= hw as f64);
    let mut var = vec![0.0f64; c];
    for px in x.chunks_exact(c) {
        for ((s, &v), &m) in var.iter_mut().zip(px).zip(&mean) {
            *s += (f64::from(v) - m).powi(2);
        }
    }
    let inv: Vec<f64> = var
        .iter()
        .map(|&s| 1.0 / (s / hw as f64 + f64::from(eps)).sqrt())
        .collect();
    for px in x.chunks_exact_mut(c) {
        for ((v, &m), &s) in px.iter_mut().zip(&mean).zip(&inv) {
            *v = ((f64::from(*v) - m) * s) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layer_norm_unit_rows() {
        let x = [1.0f32, 2.0, 3.0, 4.0, -1.0, -1.0, -1.0, -1.0];
        let mut o = [0.0f32; 8];
        layer_norm(&x, 4, &[1.0; 4], &[0.5; 4], 1e-6, &mut o);
        // Row 1: mean 2.5, var 1.25.
        let s = 1.0 / (1.25f64 + 1e-6).sqrt();
        assert!((f64::from(o[0]) - (-1.5 * s + 0.5)).abs() < 1e-6);
        assert!((o[4] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn instance_norm_per_channel() {
        // Two channels interleaved: [0, 10], [2, 10].
        let mut x = [0.0f32, 10.0, 2.0, 10.0];
        instance_norm_hwc(&mut x, 2, 1e-5);
        let s = 1.0 / (1.0f64 + 1e-5).sqrt();
        assert!((f64::from(x[0]) + s).abs() < 1e-6 && (f64::from(x[2]) - s).abs() < 1e-6);
        assert_eq!(x[1], 0.0);
    }
}
