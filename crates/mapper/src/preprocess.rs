//! From a decoded photo to the padded square image the network sees.
//!
//! This is MIA's evaluation pipeline: gravity alignment by a
//! homography, an antialiased resize to `target_size` on the long side, and
//! zero padding at the bottom/right to a square. The per-pixel `valid` mask
//! records which pixels came from the photo. Steps that happen inside the
//! network (nearest resize to a multiple of 14, normalisation) live in
//! [`crate::cpu`].

use crate::ops::resize::{nearest_index, resize_aa, Filter};
use crate::tensor::Tensor;

/// A PINHOLE camera in COLMAP convention: `(0, 0)` is the top-left corner of
/// the top-left pixel, so the centre of a W×H image is `(W/2, H/2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Focal length along x, in pixels.
    pub fx: f64,
    /// Focal length along y, in pixels.
    pub fy: f64,
    /// Principal point x (COLMAP convention).
    pub cx: f64,
    /// Principal point y (COLMAP convention).
    pub cy: f64,
}

/// A camera in the model's convention: pixel centres at integer
/// coordinates (COLMAP principal point − 0.5), as MIA stores it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelCamera {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Focal length along x.
    pub fx: f64,
    /// Focal length along y.
    pub fy: f64,
    /// Principal point x, pixel-centre convention.
    pub cx: f64,
    /// Principal point y, pixel-centre convention.
    pub cy: f64,
}

impl Camera {
    /// The same camera in the model's pixel-centre convention.
    pub fn to_model(&self) -> ModelCamera {
        ModelCamera {
            width: self.width,
            height: self.height,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx - 0.5,
            cy: self.cy - 0.5,
        }
    }
}

impl ModelCamera {
    /// MIA's `Camera.scale`: focal lengths scale, and the principal point
    /// scales about the pixel corner, `c' = (c + 0.5)·s − 0.5`.
    pub fn scaled(&self, sx: f64, sy: f64, width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
        }
    }
}

/// Gravity angles in degrees, as MIA's `roll_pitch_yaw` (roll about the
/// optical axis, then pitch about the camera x axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gravity {
    /// Roll in degrees.
    pub roll: f64,
    /// Pitch in degrees.
    pub pitch: f64,
}

/// The side of the square the network is trained and tested on (MIA's
/// `resize_image` and `max_image_size`): the photo's long side is resized
/// to it and the short side padded to it.
pub const INPUT_SIZE: usize = 512;

/// Options of [`preprocess`].
#[derive(Debug, Clone, PartialEq)]
pub struct PreprocessOptions {
    /// Long side after resizing, and the side of the padded square
    /// ([`INPUT_SIZE`]).
    pub target_size: usize,
    /// Pad to `target_size × target_size` (MIA's training distribution).
    pub pad_to_square: bool,
    /// Also undo pitch, not only roll (MIA: true).
    pub rectify_pitch: bool,
}

impl Default for PreprocessOptions {
    fn default() -> Self {
        Self {
            target_size: INPUT_SIZE,
            pad_to_square: true,
            rectify_pitch: true,
        }
    }
}

/// The network input.
#[derive(Debug, Clone)]
pub struct Preprocessed {
    /// RGB in [0, 1], planar `(3, H, W)`.
    pub image: Tensor,
    /// `H × W` row-major: whether a pixel came from the photo.
    pub valid: Vec<bool>,
    /// The camera of `image`, pixel-centre convention.
    pub camera: ModelCamera,
}

/// Why an image could not be preprocessed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PreprocessError {
    /// The byte count is not `width · height · 3`.
    #[error("RGB buffer has {got} bytes, expected {width}×{height}×3")]
    BufferSize {
        /// Bytes given.
        got: usize,
        /// Declared width.
        width: usize,
        /// Declared height.
        height: usize,
    },
    /// The camera's size differs from the image's.
    #[error("camera is {cam_w}×{cam_h} but the image is {width}×{height}")]
    CameraSize {
        /// Camera width.
        cam_w: usize,
        /// Camera height.
        cam_h: usize,
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
    },
    /// A dimension or focal length is zero, negative or not finite.
    #[error("degenerate image or camera: {0}")]
    Degenerate(&'static str),
}

/// `scipy Rotation.from_euler("ZX", (roll, pitch), degrees=True)`: an
/// intrinsic rotation, i.e. `Rz(roll) · Rx(pitch)`.
fn gravity_rotation(roll_deg: f64, pitch_deg: f64) -> [[f64; 3]; 3] {
    let (sr, cr) = roll_deg.to_radians().sin_cos();
    let (sp, cp) = pitch_deg.to_radians().sin_cos();
    let rz = [[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]];
    let rx = [[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]];
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| rz[i][k] * rx[k][j]).sum();
        }
    }
    r
}

/// Warps a planar image so that gravity points straight down: each output
/// pixel p samples the input at `K R K⁻¹ p` (bilinear, zeros outside).
/// Returns the warped image and the mask of samples inside the input.
pub fn rectify(
    image: &[f32],
    cam: &ModelCamera,
    gravity: Gravity,
    rectify_pitch: bool,
) -> (Vec<f32>, Vec<bool>) {
    let (w, h) = (cam.width, cam.height);
    let pitch = if rectify_pitch { gravity.pitch } else { 0.0 };
    let r = gravity_rotation(gravity.roll, pitch);
    let mut out = vec![0.0f32; 3 * w * h];
    let mut valid = vec![false; w * h];
    let plane = w * h;
    for y in 0..h {
        for x in 0..w {
            let ray = [
                (x as f64 - cam.cx) / cam.fx,
                (y as f64 - cam.cy) / cam.fy,
                1.0,
            ];
            let q: Vec<f64> = (0..3)
                .map(|i| r[i][0] * ray[0] + r[i][1] * ray[1] + r[i][2] * ray[2])
                .collect();
            let sx = q[0] / (q[2] + 1e-8) * cam.fx + cam.cx;
            let sy = q[1] / (q[2] + 1e-8) * cam.fy + cam.cy;
            valid[y * w + x] =
                (-0.5..=w as f64 - 0.5).contains(&sx) && (-0.5..=h as f64 - 0.5).contains(&sy);
            if !(sx.is_finite() && sy.is_finite()) {
                continue;
            }
            let (x0, y0) = (sx.floor(), sy.floor());
            let (ax, ay) = (sx - x0, sy - y0);
            let mut acc = [0.0f64; 3];
            for (dy, wy) in [(0.0, 1.0 - ay), (1.0, ay)] {
                for (dx, wx) in [(0.0, 1.0 - ax), (1.0, ax)] {
                    let (px, py) = (x0 + dx, y0 + dy);
                    if px >= 0.0 && py >= 0.0 && px < w as f64 && py < h as f64 {
                        let at = py as usize * w + px as usize;
                        for (c, a) in acc.iter_mut().enumerate() {
                            *a += wy * wx * f64::from(image[c * plane + at]);
                        }
                    }
                }
            }
            for (c, a) in acc.iter().enumerate() {
                out[c * plane + y * w + x] = *a as f32;
            }
        }
    }
    (out, valid)
}

/// Runs the preprocessing on an interleaved RGB8 image.
///
/// `gravity` is `None` when roll and pitch are unknown: the image is then
/// used as is.
pub fn preprocess(
    rgb: &[u8],
    width: usize,
    height: usize,
    camera: &Camera,
    gravity: Option<Gravity>,
    options: &PreprocessOptions,
) -> Result<Preprocessed, PreprocessError> {
    if width == 0 || height == 0 || options.target_size == 0 {
        return Err(PreprocessError::Degenerate("zero image or target size"));
    }
    if rgb.len() != width * height * 3 {
        return Err(PreprocessError::BufferSize {
            got: rgb.len(),
            width,
            height,
        });
    }
    if camera.width != width || camera.height != height {
        return Err(PreprocessError::CameraSize {
            cam_w: camera.width,
            cam_h: camera.height,
            width,
            height,
        });
    }
    let finite = [camera.fx, camera.fy, camera.cx, camera.cy]
        .iter()
        .all(|v| v.is_finite());
    if !finite || camera.fx <= 0.0 || camera.fy <= 0.0 {
        return Err(PreprocessError::Degenerate(
            "camera intrinsics must be finite with positive focal lengths",
        ));
    }
    let plane = width * height;
    let mut image = vec![0.0f32; 3 * plane];
    for (i, px) in rgb.chunks_exact(3).enumerate() {
        for c in 0..3 {
            image[c * plane + i] = f32::from(px[c]) / 255.0;
        }
    }
    let mut cam = camera.to_model();
    let (image, valid) = match gravity {
        Some(g) => rectify(&image, &cam, g, options.rectify_pitch),
        None => (image, vec![true; plane]),
    };

    // Long side to target_size; Python's round() (half to even) for sizes.
    let s = options.target_size as f64 / width.max(height) as f64;
    let nh = ((height as f64 * s).round_ties_even() as usize).max(1);
    let nw = ((width as f64 * s).round_ties_even() as usize).max(1);
    let (image, valid) = if (nh, nw) != (height, width) {
        let mut resized = resize_aa(&image, 3, height, width, nh, nw, Filter::Triangle);
        resized.iter_mut().for_each(|v| *v = v.clamp(0.0, 1.0));
        let mut v = vec![false; nh * nw];
        for y in 0..nh {
            let sy = nearest_index(y, height, nh);
            for x in 0..nw {
                v[y * nw + x] = valid[sy * width + nearest_index(x, width, nw)];
            }
        }
        (resized, v)
    } else {
        (image, valid)
    };
    cam = cam.scaled(s, s, nw, nh);

    let (ow, oh) = if options.pad_to_square {
        (options.target_size.max(nw), options.target_size.max(nh))
    } else {
        (nw, nh)
    };
    let mut padded = vec![0.0f32; 3 * ow * oh];
    let mut pvalid = vec![false; ow * oh];
    for c in 0..3 {
        for y in 0..nh {
            let src = &image[c * nh * nw + y * nw..c * nh * nw + (y + 1) * nw];
            padded[c * oh * ow + y * ow..c * oh * ow + y * ow + nw].copy_from_slice(src);
        }
    }
    for y in 0..nh {
        pvalid[y * ow..y * ow + nw].copy_from_slice(&valid[y * nw..(y + 1) * nw]);
    }
    cam.width = ow;
    cam.height = oh;
    Ok(Preprocessed {
        image: Tensor::new(vec![3, oh, ow], padded).expect("sized above"),
        valid: pvalid,
        camera: cam,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_rz_times_rx() {
        // Rz(90°)·Rx(90°) maps x→y, y→z, z→x.
        let r = gravity_rotation(90.0, 90.0);
        let want = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        for i in 0..3 {
            for j in 0..3 {
                assert!((r[i][j] - want[i][j]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn camera_scale_about_pixel_corner() {
        // f = 400 at 512 → 28.125 and c = 256 → 17.535 at 36/512.
        let c = ModelCamera {
            width: 512,
            height: 512,
            fx: 400.0,
            fy: 400.0,
            cx: 256.0,
            cy: 256.0,
        };
        let s = c.scaled(36.0 / 512.0, 36.0 / 512.0, 36, 36);
        assert!((s.fx - 28.125).abs() < 1e-12);
        assert!((s.cx - 17.535_156_25).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_input() {
        let cam = Camera {
            width: 4,
            height: 2,
            fx: 3.0,
            fy: 3.0,
            cx: 2.0,
            cy: 1.0,
        };
        let opts = PreprocessOptions::default();
        assert!(matches!(
            preprocess(&[0; 5], 4, 2, &cam, None, &opts),
            Err(PreprocessError::BufferSize { .. })
        ));
        assert!(matches!(
            preprocess(&[0; 24], 2, 4, &cam, None, &opts),
            Err(PreprocessError::CameraSize { .. })
        ));
        let bad = Camera { fx: 0.0, ..cam };
        assert!(matches!(
            preprocess(&[0; 24], 4, 2, &bad, None, &opts),
            Err(PreprocessError::Degenerate(_))
        ));
    }

    #[test]
    fn sizes_round_half_to_even_like_python() {
        // 144 · 150/192 = 112.5 → Python's round gives 112, not 113.
        let cam = Camera {
            width: 192,
            height: 144,
            fx: 150.0,
            fy: 150.0,
            cx: 96.0,
            cy: 72.0,
        };
        let opts = PreprocessOptions {
            target_size: 150,
            pad_to_square: false,
            ..Default::default()
        };
        let p = preprocess(&vec![128; 192 * 144 * 3], 192, 144, &cam, None, &opts).unwrap();
        assert_eq!(p.image.shape(), [3, 112, 150]);
        assert_eq!((p.camera.width, p.camera.height), (150, 112));
        // A constant image stays constant through the antialiased resize.
        assert!(p
            .image
            .data()
            .iter()
            .all(|&v| (v - 128.0 / 255.0).abs() < 1e-6));
    }

    #[test]
    fn identity_without_gravity_pads_top_left() {
        let cam = Camera {
            width: 4,
            height: 2,
            fx: 3.0,
            fy: 3.0,
            cx: 2.0,
            cy: 1.0,
        };
        let rgb: Vec<u8> = (0..24).map(|i| i as u8 * 10).collect();
        let opts = PreprocessOptions {
            target_size: 4,
            ..Default::default()
        };
        let p = preprocess(&rgb, 4, 2, &cam, None, &opts).unwrap();
        assert_eq!(p.image.shape(), [3, 4, 4]);
        assert_eq!(p.image.data()[1], 30.0 / 255.0);
        assert_eq!(p.image.data()[8], 0.0);
        assert_eq!(p.valid.iter().filter(|&&v| v).count(), 8);
        assert_eq!(p.camera.cx, 1.5);
    }
}
