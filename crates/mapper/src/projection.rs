//! From image features to a bird's-eye view (OrienterNet's projections).
//!
//! 1. **Polar**: for each image column, a distribution over image rows is
//!    formed for every depth from the scale classifier (`softmax` over the
//!    rows h, not over depth), and features are pooled with it, giving a
//!    depth × column map.
//! 2. **Cartesian**: each BEV cell at (x, z) reads the polar map at depth row
//!    z and column `u = fx·x/z + cx` (bilinear, zeros outside the image);
//!    cells whose u falls outside form the invalid part of the frustum.
//!
//! Sampling reproduces `grid_sample`'s normalise/unnormalise round trip in
//! `f32` so positions agree with the reference to the last bit.

use crate::config::BevConfig;
use crate::ops::activation::softmax_inplace;

/// A channels-last map.
#[derive(Debug, Clone)]
pub struct Map {
    /// Rows.
    pub h: usize,
    /// Columns.
    pub w: usize,
    /// Channels.
    pub c: usize,
    /// `h × w × c` values.
    pub data: Vec<f32>,
}

/// Depths of the polar rows, far to near: row r is `z_max − step·r`.
pub fn depths(bev: &BevConfig) -> Vec<f32> {
    let z = bev.num_depths();
    // arange(step, z_max + step, step) flipped: exact multiples of the step.
    (0..z).map(|r| bev.step() * (z - r) as f32).collect()
}

/// `grid_sample` bilinear weights at unnormalised position `(ix, iy)` of an
/// `h × w` map: four (row, col, weight) corners in PyTorch's summation order
/// (nw, ne, sw, se); out-of-range corners are `None` (zero padding).
fn corners(ix: f32, iy: f32, h: usize, w: usize) -> [Option<(usize, usize, f32)>; 4] {
    let (x0, y0) = (ix.floor(), iy.floor());
    let (fw, fe) = (ix - x0, 1.0 - (ix - x0));
    let (fn_, fs) = (iy - y0, 1.0 - (iy - y0));
    let at = |x: f32, y: f32, wt: f32| {
        (x >= 0.0 && y >= 0.0 && x < w as f32 && y < h as f32)
            .then_some((y as usize, x as usize, wt))
    };
    [
        at(x0, y0, fs * fe),
        at(x0 + 1.0, y0, fs * fw),
        at(x0, y0 + 1.0, fn_ * fe),
        at(x0 + 1.0, y0 + 1.0, fn_ * fw),
    ]
}

/// The scale-bin taps of every polar row (far to near) for the
/// feature-grid focal length `fy` and `bins` scale bins: up to two
/// (bin, weight) pairs, in `grid_sample`'s summation order; bins outside the
/// classifier's range are `None` (zero padding, not clamped).
///
/// Only the camera decides them, so backends share this host-side
/// computation and agree with the reference to the last bit.
pub fn depth_bin_taps(fy: f32, bins: usize, bev: &BevConfig) -> Vec<[Option<(usize, f32)>; 2]> {
    let (smin, smax) = bev.scale_range;
    // Continuous bin coordinate of each depth, via grid_sample's
    // align_corners=True round trip: y = 2·(log2(f/z) − min)/(max − min) − 1.
    depths(bev)
        .iter()
        .map(|&z| {
            let g = ((fy / z).log2() - smin) / (smax - smin) * 2.0 - 1.0;
            let iy = (g + 1.0) / 2.0 * (bins as f32 - 1.0);
            // The sampled map is one column wide, so the east corners (1 and
            // 3) always fall outside it.
            let [nw, _, sw, _] = corners(0.0, iy, bins, 1);
            [nw.map(|(b, _, wt)| (b, wt)), sw.map(|(b, _, wt)| (b, wt))]
        })
        .collect()
}

/// Polar projection. `features` is `h × w × L`, `scales` is `h × w × S`
/// (scale-classifier logits), `fy` the feature-grid focal length. Returns a
/// `Z × w × L` map (depth row, image column, channel).
pub fn polar(features: &Map, scales: &Map, fy: f32, bev: &BevConfig) -> Map {
    let (h, w, l, s) = (features.h, features.w, features.c, scales.c);
    let zs = depths(bev);
    let bins = depth_bin_taps(fy, s, bev);
    let nz = zs.len();
    // score[w][r][h], so the softmax over rows h is contiguous.
    let mut score = vec![0.0f32; w * nz * h];
    for y in 0..h {
        for x in 0..w {
            let logits = &scales.data[(y * w + x) * s..(y * w + x + 1) * s];
            for (r, cs) in bins.iter().enumerate() {
                let mut acc = 0.0f32;
                for (bin, wt) in cs.iter().flatten() {
                    acc += logits[*bin] * wt;
                }
                score[(x * nz + r) * h + y] = acc;
            }
        }
    }
    score.chunks_exact_mut(h).for_each(softmax_inplace);
    let mut out = vec![0.0f32; nz * w * l];
    let mut acc = vec![0.0f64; l];
    for x in 0..w {
        for r in 0..nz {
            acc.iter_mut().for_each(|a| *a = 0.0);
            let prob = &score[(x * nz + r) * h..(x * nz + r + 1) * h];
            for (y, &p) in prob.iter().enumerate() {
                let f = &features.data[(y * w + x) * l..(y * w + x + 1) * l];
                for (a, &v) in acc.iter_mut().zip(f) {
                    *a += f64::from(v) * f64::from(p);
                }
            }
            let dst = &mut out[(r * w + x) * l..(r * w + x + 1) * l];
            for (d, a) in dst.iter_mut().zip(&acc) {
                *d = *a as f32;
            }
        }
    }
    Map {
        h: nz,
        w,
        c: l,
        data: out,
    }
}

/// Cartesian projection of a `Z × W × L` polar map with the feature-grid
/// `fx`, `cx`. Returns the `Z × X × L` BEV (X = 2·x_max/step + 1 columns,
/// row 0 farthest) and its frustum mask.
pub fn cartesian(polar: &Map, fx: f32, cx: f32, bev: &BevConfig) -> (Map, Vec<bool>) {
    let (nz, wf, l) = (polar.h, polar.w, polar.c);
    let nx = bev.num_columns();
    let (taps, valid) = cartesian_taps(nz, wf, fx, cx, bev);
    let mut out = vec![0.0f32; nz * nx * l];
    for (cell, cs) in taps.iter().enumerate() {
        let dst = &mut out[cell * l..(cell + 1) * l];
        for (r, col, wt) in cs.iter().flatten() {
            let src = &polar.data[(r * wf + col) * l..(r * wf + col + 1) * l];
            for (d, &v) in dst.iter_mut().zip(src) {
                *d += v * wt;
            }
        }
    }
    (
        Map {
            h: nz,
            w: nx,
            c: l,
            data: out,
        },
        valid,
    )
}

/// The four bilinear corners one BEV cell reads, each (polar row, polar
/// column, weight), `None` where a corner falls outside the polar map.
pub type CellTaps = [Option<(usize, usize, f32)>; 4];

/// Bilinear corners each BEV cell (row-major `Z × X`) reads from an
/// `nz × wf` polar map, in `grid_sample`'s summation order, and the
/// frustum mask.
///
/// Only the camera decides them, so backends share this host-side
/// computation: the mask is then bit-identical everywhere.
pub fn cartesian_taps(
    nz: usize,
    wf: usize,
    fx: f32,
    cx: f32,
    bev: &BevConfig,
) -> (Vec<CellTaps>, Vec<bool>) {
    let step = bev.step();
    let nx = bev.num_columns();
    let mut taps = Vec::with_capacity(nz * nx);
    let mut valid = vec![false; nz * nx];
    let (wf32, nz32) = (wf as f32, nz as f32);
    for i in 0..nz {
        let z = bev.z_max - step * i as f32;
        // Polar row of depth z, flipped as in the reference (row 0 = far).
        let zi = (z - step) / step;
        let gy = -(((zi + 0.5) / nz32) * 2.0 - 1.0);
        let iy = gy * (nz32 / 2.0) + (nz32 - 1.0) / 2.0;
        for j in 0..nx {
            let x = -bev.x_max + step * j as f32;
            let u = fx * x / (z + 1e-8) + cx;
            let gx = (u + 0.5) / wf32 * 2.0 - 1.0;
            let ix = gx * (wf32 / 2.0) + (wf32 - 1.0) / 2.0;
            let cs = corners(ix, iy, nz, wf);
            let ones: f32 = cs.iter().flatten().map(|c| c.2).sum();
            valid[i * nx + j] = ones > 1.0 - 1e-4;
            taps.push(cs);
        }
    }
    (taps, valid)
}
