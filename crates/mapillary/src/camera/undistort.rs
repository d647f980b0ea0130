//! MIA's image path (`process_shot`): the undistortion map of a
//! perspective or fisheye camera (OpenSfM's `ComputeCameraMapping`), the
//! remap and the area downscale to at most `max_size`, and the COLMAP
//! `PINHOLE` camera of the result.

use serde::{Deserialize, Serialize};

use mapit_photo::resample::{remap_bilinear, resize_area, SampleMap};
use mapit_photo::Rgb8Image;

use super::error::CameraError;
use super::model::CameraModel;

/// MIA's `scale_camera` size: `factor = max_size / max(w, h)`; at `factor ≥ 1`
/// the size is unchanged, else each side is `round(side·factor)` with
/// Python's round-half-to-even (2048×1365 → 512×341).
pub fn scaled_size(w: u32, h: u32, max_size: u32) -> (u32, u32) {
    let factor = f64::from(max_size) / f64::from(w.max(h));
    if factor >= 1.0 {
        return (w, h);
    }
    let r = |v: u32| (f64::from(v) * factor).round_ties_even() as u32;
    (r(w), r(h))
}

/// A COLMAP `PINHOLE` camera as MIA writes it into `dump.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PinholeCamera {
    /// `<image_id>_undistorted` (set by the caller; empty here).
    pub id: String,
    /// Always `"PINHOLE"`.
    pub model: String,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `[fx, fy, cx, cy]`, px, origin at the top-left corner of the top-left
    /// pixel (COLMAP; consumers subtract 0.5 for pixel centres).
    pub params: [f64; 4],
}

impl PinholeCamera {
    /// OpenSfM's `get_K_in_pixel_coordinates(w, h)` of an undistorted camera
    /// with normalised `focal`: `fx = fy = focal·max(w, h)`, `cx = w/2`, `cy = h/2`.
    pub fn new(focal: f64, width: u32, height: u32) -> Self {
        let f = focal * f64::from(width.max(height));
        PinholeCamera {
            id: String::new(),
            model: "PINHOLE".into(),
            width,
            height,
            params: [f, f, f64::from(width) / 2.0, f64::from(height) / 2.0],
        }
    }
}

/// OpenSfM's `ComputeCameraMapping` from the distorted `model` to the
/// undistorted perspective camera with the same focal, both `w`×`h`: for
/// every pixel index `(u, v)`, `n = ((u − w/2)/N, (v − h/2)/N)` with
/// `N = max(w, h)` (no +0.5, unlike
/// [`normalized_from_pixel`](super::normalized_from_pixel): MIA's half-pixel
/// quirk is kept), `b = normalize(n/f, 1)`, and the source is
/// `N·model.project(b) + (w/2, h/2)`. Fisheye images become the rectilinear
/// view with the same focal.
pub fn undistortion_map(model: &CameraModel, w: u32, h: u32) -> Result<SampleMap, CameraError> {
    let focal = model
        .focal()
        .ok_or(CameraError::NotUndistortable(model.name()))?;
    let n = f64::from(w.max(h));
    let (hw, hh) = (f64::from(w) / 2.0, f64::from(h) / 2.0);
    let len = w as usize * h as usize;
    let (mut map_x, mut map_y) = (Vec::with_capacity(len), Vec::with_capacity(len));
    for v in 0..h {
        for u in 0..w {
            let nx = (f64::from(u) - hw) / n;
            let ny = (f64::from(v) - hh) / n;
            let b = [nx / focal, ny / focal, 1.0];
            let l = (b[0] * b[0] + b[1] * b[1] + 1.0).sqrt();
            let s = model
                .project([b[0] / l, b[1] / l, b[2] / l])
                .unwrap_or([f64::NAN, f64::NAN]);
            map_x.push((n * s[0] + hw) as f32);
            map_y.push((n * s[1] + hh) as f32);
        }
    }
    Ok(SampleMap {
        width: w,
        height: h,
        map_x,
        map_y,
    })
}

/// MIA's image path for one perspective/fisheye shot: undistort the
/// thumbnail at its own size (its real size, not the metadata's), then, if
/// its longer side exceeds `max_size`, area-downscale it to [`scaled_size`].
/// Returns the image and its `PINHOLE` intrinsics (the id left empty).
pub fn undistort_and_scale(
    image: &Rgb8Image,
    model: &CameraModel,
    max_size: u32,
) -> Result<(Rgb8Image, PinholeCamera), CameraError> {
    image.check()?;
    let map = undistortion_map(model, image.width, image.height)?;
    let undistorted = remap_bilinear(image, &map)?;
    let (w, h) = scaled_size(image.width, image.height, max_size);
    let out = if (w, h) == (image.width, image.height) {
        undistorted
    } else {
        resize_area(&undistorted, w, h)?
    };
    let focal = model
        .focal()
        .ok_or(CameraError::NotUndistortable(model.name()))?;
    Ok((out, PinholeCamera::new(focal, w, h)))
}
