//! Pixel resampling as OpenCV does it, bit for bit: the bilinear `remap`
//! and the `INTER_AREA` downscale.
//!
//! The data engine undistorts and shrinks every thumbnail with these (the
//! geometry of the undistortion, which pixel samples where, is
//! `mapit-mapillary`'s), and a dataset only matches MIA's if the pixels do.
//! Nothing here knows about cameras.

use crate::error::PhotoError;
use crate::rgb8::Rgb8Image;

/// Where every destination pixel samples the source: `map_x`/`map_y` are
/// row-major `width·height` source coordinates (pixel-index convention, as
/// `cv2.remap` reads them), stored as `f32` like MIA's maps.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleMap {
    /// Width, px (the destination's).
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Source x per destination pixel.
    pub map_x: Vec<f32>,
    /// Source y per destination pixel.
    pub map_y: Vec<f32>,
}

/// `cv2.remap(src, map_x, map_y, INTER_LINEAR)` with the default constant
/// black border, reproducing the 8-bit fixed-point arithmetic of OpenCV up to
/// 4.10 (what MIA ran in 2024; OpenCV 4.11+ interpolates in `f32` without the
/// 1/32 px grid, which moves some pixels by ±1): coordinates rounded
/// (half to even) to 1/32 px, bilinear weights `32·(32−fx)(32−fy)…` summing
/// to 2¹⁵, result `(Σ w·p + 2¹⁴) >> 15`; neighbours outside the source count
/// as black, and a sample with all four outside is black. NaN maps sample black.
pub fn remap_bilinear(src: &Rgb8Image, map: &SampleMap) -> Result<Rgb8Image, PhotoError> {
    src.check()?;
    let n = map.width as usize * map.height as usize;
    if map.map_x.len() != n || map.map_y.len() != n {
        return Err(PhotoError::Map {
            width: map.width,
            height: map.height,
            len_x: map.map_x.len(),
            len_y: map.map_y.len(),
        });
    }
    let (sw, sh) = (src.width as i64, src.height as i64);
    let mut out = vec![0u8; map.width as usize * map.height as usize * 3];
    let px = |x: i64, y: i64, c: usize| -> i32 {
        if x < 0 || y < 0 || x >= sw || y >= sh {
            0
        } else {
            i32::from(src.data[((y * sw + x) * 3) as usize + c])
        }
    };
    for (i, (mx, my)) in map.map_x.iter().zip(&map.map_y).enumerate() {
        if !mx.is_finite() || !my.is_finite() {
            continue;
        }
        // saturate_cast<int>(float·32): round half to even.
        let x = (mx * 32.0)
            .round_ties_even()
            .clamp(i32::MIN as f32, i32::MAX as f32) as i64;
        let y = (my * 32.0)
            .round_ties_even()
            .clamp(i32::MIN as f32, i32::MAX as f32) as i64;
        let (ix, iy) = (x >> 5, y >> 5);
        let (fx, fy) = ((x & 31) as i32, (y & 31) as i32);
        if ix >= sw || ix + 1 < 0 || iy >= sh || iy + 1 < 0 {
            continue;
        }
        let w = [
            32 * (32 - fx) * (32 - fy),
            32 * fx * (32 - fy),
            32 * (32 - fx) * fy,
            32 * fx * fy,
        ];
        for c in 0..3 {
            let t = px(ix, iy, c) * w[0]
                + px(ix + 1, iy, c) * w[1]
                + px(ix, iy + 1, c) * w[2]
                + px(ix + 1, iy + 1, c) * w[3];
            out[i * 3 + c] = ((t + (1 << 14)) >> 15).clamp(0, 255) as u8;
        }
    }
    Ok(Rgb8Image {
        width: map.width,
        height: map.height,
        data: out,
    })
}

/// One contribution of a source row/column to a destination one
/// (OpenCV's `DecimateAlpha`).
struct Alpha {
    di: usize,
    si: usize,
    alpha: f32,
}

/// OpenCV's `computeResizeAreaTab`.
fn area_tab(ssize: usize, dsize: usize, scale: f64) -> Vec<Alpha> {
    let mut tab = Vec::new();
    for dx in 0..dsize {
        let fsx1 = dx as f64 * scale;
        let fsx2 = fsx1 + scale;
        let cell = scale.min(ssize as f64 - fsx1);
        let mut sx1 = fsx1.ceil() as i64;
        let mut sx2 = fsx2.floor() as i64;
        sx2 = sx2.min(ssize as i64 - 1);
        sx1 = sx1.min(sx2);
        if sx1 as f64 - fsx1 > 1e-3 {
            tab.push(Alpha {
                di: dx,
                si: (sx1 - 1) as usize,
                alpha: ((sx1 as f64 - fsx1) / cell) as f32,
            });
        }
        for sx in sx1..sx2 {
            tab.push(Alpha {
                di: dx,
                si: sx as usize,
                alpha: (1.0 / cell) as f32,
            });
        }
        if fsx2 - sx2 as f64 > 1e-3 {
            tab.push(Alpha {
                di: dx,
                si: sx2 as usize,
                alpha: ((fsx2 - sx2 as f64).min(1.0).min(cell) / cell) as f32,
            });
        }
    }
    tab
}

/// `cv2.resize(src, (w, h), interpolation=INTER_AREA)` for downscaling,
/// reproducing OpenCV's two paths: integer factors average each block
/// (`round_half_even(sum · (1/area as f32))`), other factors accumulate
/// fractional coverage in `f32` as `resizeArea_` does. A factor of exactly 2
/// in both directions takes OpenCV's `INTER_LINEAR`, the same 2×2 mean but
/// rounded half up.
/// Upscaling is not used by MIA and returns a copy when the size is unchanged.
pub fn resize_area(src: &Rgb8Image, w: u32, h: u32) -> Result<Rgb8Image, PhotoError> {
    src.check()?;
    if (w, h) == (src.width, src.height) || w == 0 || h == 0 || src.width == 0 || src.height == 0 {
        return Ok(src.clone());
    }
    let (sw, sh) = (src.width as usize, src.height as usize);
    let (dw, dh) = (w as usize, h as usize);
    let scale_x = sw as f64 / dw as f64;
    let scale_y = sh as f64 / dh as f64;
    let (isx, isy) = (scale_x.round() as usize, scale_y.round() as usize);
    let fast =
        (scale_x - isx as f64).abs() < f64::EPSILON && (scale_y - isy as f64).abs() < f64::EPSILON;
    let mut out = vec![0u8; dw * dh * 3];
    if fast && (isx, isy) == (2, 2) {
        halve(&src.data, sw, dw, &mut out);
    } else if fast {
        integer_factor(&src.data, sw, (dw, dh), (isx, isy), &mut out);
    } else {
        let xtab = area_tab(sw, dw, scale_x);
        let ytab = area_tab(sh, dh, scale_y);
        let width = dw * 3;
        let mut buf = vec![0f32; width];
        let mut sum = vec![0f32; width];
        let mut prev_dy = ytab.first().map_or(0, |a| a.di);
        let flush = |out: &mut [u8], dy: usize, sum: &[f32]| {
            for (o, s) in out[dy * width..(dy + 1) * width].iter_mut().zip(sum) {
                *o = s.round_ties_even().clamp(0.0, 255.0) as u8;
            }
        };
        for ya in &ytab {
            let row = &src.data[ya.si * sw * 3..(ya.si + 1) * sw * 3];
            buf.iter_mut().for_each(|b| *b = 0.0);
            for xa in &xtab {
                let (d, s) = (xa.di * 3, xa.si * 3);
                for c in 0..3 {
                    buf[d + c] += f32::from(row[s + c]) * xa.alpha;
                }
            }
            if ya.di != prev_dy {
                flush(&mut out, prev_dy, &sum);
                for (s, b) in sum.iter_mut().zip(&buf) {
                    *s = ya.alpha * b;
                }
                prev_dy = ya.di;
            } else {
                for (s, b) in sum.iter_mut().zip(&buf) {
                    *s += ya.alpha * b;
                }
            }
        }
        flush(&mut out, prev_dy, &sum);
    }
    Ok(Rgb8Image {
        width: w,
        height: h,
        data: out,
    })
}

/// An exact integer shrink by `isx × isy`: each pixel the mean of its
/// block, rounded half to even as OpenCV's area path does, except the
/// 2 × 2 mean, where OpenCV switches to its bit-exact INTER_LINEAR, which
/// rounds half up.
fn integer_factor(
    src: &[u8],
    sw: usize,
    (dw, dh): (usize, usize),
    (isx, isy): (usize, usize),
    out: &mut [u8],
) {
    let area = isx * isy;
    let inv = 1.0f32 / area as f32;
    for dy in 0..dh {
        for dx in 0..dw {
            for c in 0..3 {
                let mut sum = 0u32;
                for y in dy * isy..(dy + 1) * isy {
                    let row = &src[y * sw * 3..];
                    for x in dx * isx..(dx + 1) * isx {
                        sum += u32::from(row[x * 3 + c]);
                    }
                }
                out[(dy * dw + dx) * 3 + c] = if area == 4 && isx == 2 {
                    ((sum + 2) >> 2) as u8
                } else {
                    (sum as f32 * inv).round_ties_even().clamp(0.0, 255.0) as u8
                };
            }
        }
    }
}

/// [`integer_factor`] for 2 × 2, a row pair at a time: the same result in
/// a fraction of the time. MIA's 512 px photos halve to the dataset site's
/// gallery thumbnails, which a million pairs notice.
fn halve(src: &[u8], sw: usize, dw: usize, out: &mut [u8]) {
    let stride = sw * 3;
    // The two rows are summed first, over whole rows (which vectorises),
    // then neighbouring pixels of the sums: twice as fast as summing each
    // 2 × 2 block of bytes in one go.
    let mut rows = vec![0u16; 2 * dw * 3];
    for (y, o) in out.chunks_exact_mut(dw * 3).enumerate() {
        let a = &src[2 * y * stride..][..rows.len()];
        let b = &src[(2 * y + 1) * stride..][..rows.len()];
        for ((r, &p), &q) in rows.iter_mut().zip(a).zip(b) {
            *r = u16::from(p) + u16::from(q);
        }
        for (o, pair) in o.chunks_exact_mut(3).zip(rows.chunks_exact(6)) {
            for c in 0..3 {
                o[c] = ((pair[c] + pair[c + 3] + 2) >> 2) as u8;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halving_row_pairs_equals_the_block_mean() {
        let (sw, sh) = (64, 48);
        let mut x: u32 = 7;
        let data: Vec<u8> = (0..sw * sh * 3)
            .map(|_| {
                x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (x >> 24) as u8
            })
            .collect();
        let (dw, dh) = (sw / 2, sh / 2);
        let (mut fast, mut reference) = (vec![0u8; dw * dh * 3], vec![0u8; dw * dh * 3]);
        halve(&data, sw, dw, &mut fast);
        integer_factor(&data, sw, (dw, dh), (2, 2), &mut reference);
        assert_eq!(fast, reference);
    }
}
