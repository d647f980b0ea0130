//! OpenSfM cameras as Mapillary describes them, poses, and MIA's
//! undistortion of a thumbnail into a ≤ 512 px pinhole image.
//!
//! - [`CameraModel`]: `camera_type` + `camera_parameters` (`[focal, k1, k2]`,
//!   focal normalised by the image's larger side) → perspective, fisheye or
//!   spherical, with [`CameraModel::project`] (camera frame → normalised
//!   image coordinates) and [`CameraModel::bearing`] (the inverse).
//! - Rotations: [`rodrigues`] of an angle-axis vector; Mapillary's
//!   `computed_rotation` is **world→camera** (OpenCV camera axes: x right,
//!   y down, z forward; world East-North-Up), so `R_c2w = rodrigues(−r)` and a
//!   camera centre is `−Rᵀt` ([`camera_centre`]). [`roll_pitch_yaw`] is
//!   MIA's decomposition (yaw = compass heading, positive pitch = looking down).
//! - [`undistort_and_scale`]: the whole of MIA's `process_shot` image path —
//!   [`undistortion_map`] (`ComputeCameraMapping`), then mapit-photo's
//!   [`remap_bilinear`] (OpenCV `remap`, `INTER_LINEAR`, black border, in
//!   OpenCV's fixed-point arithmetic) and [`resize_area`] (OpenCV `resize`,
//!   `INTER_AREA`) to
//!   [`scaled_size`] — returning the image and the [`PinholeCamera`] written
//!   to `dump.json`.

use serde::{Deserialize, Serialize};

use mapit_photo::resample::{remap_bilinear, resize_area, SampleMap};
use mapit_photo::{PhotoError, Rgb8Image};

use crate::graph::ImageEntity;
use crate::projection::{OutOfBounds, Projection};

/// A camera that cannot be built or used; each variant names the cause.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// `camera_type` is not one OpenSfM knows.
    #[error("image {id}: unsupported camera_type {camera_type:?}")]
    UnsupportedType {
        /// Image id (empty when not known).
        id: String,
        /// The value given.
        camera_type: String,
    },
    /// A required field is missing or malformed.
    #[error("image {id}: field {field} {message}")]
    Field {
        /// Image id (empty when not known).
        id: String,
        /// Field name.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The operation needs a perspective or fisheye camera.
    #[error("undistortion of a {0} camera is not supported (MIA's panorama path is dead code)")]
    NotUndistortable(&'static str),
    /// An image or sampling map that does not hold what its size says.
    #[error(transparent)]
    Image(#[from] PhotoError),
    /// The position is outside the city's projection.
    #[error(transparent)]
    OutOfBounds(#[from] OutOfBounds),
}

/// An OpenSfM camera model as Mapillary's metadata gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraModel {
    /// `PerspectiveProjection → Disto24 → UniformScale`.
    Perspective {
        /// Focal length / max(width, height).
        focal: f64,
        /// r² radial coefficient.
        k1: f64,
        /// r⁴ radial coefficient.
        k2: f64,
    },
    /// `FisheyeProjection` (equidistant, θ) `→ Disto24 → UniformScale`.
    Fisheye {
        /// Focal length / max(width, height).
        focal: f64,
        /// θ² radial coefficient.
        k1: f64,
        /// θ⁴ radial coefficient.
        k2: f64,
    },
    /// Equirectangular (`spherical` or `equirectangular`).
    Spherical,
}

fn disto24(p: [f64; 2], k1: f64, k2: f64) -> [f64; 2] {
    let r2 = p[0] * p[0] + p[1] * p[1];
    let d = 1.0 + k1 * r2 + k2 * r2 * r2;
    [p[0] * d, p[1] * d]
}

/// Inverts `r_d = r·(1 + k1 r² + k2 r⁴)` for `r` by Newton's method.
fn undistort_radius(rd: f64, k1: f64, k2: f64) -> Option<f64> {
    let mut r = rd;
    for _ in 0..20 {
        let r2 = r * r;
        let f = r * (1.0 + k1 * r2 + k2 * r2 * r2) - rd;
        let df = 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2;
        if df.abs() < 1e-12 {
            return None;
        }
        let step = f / df;
        r -= step;
        if step.abs() < 1e-12 {
            break;
        }
    }
    r.is_finite().then_some(r)
}

impl CameraModel {
    /// The model for Mapillary's `camera_type` and `camera_parameters`,
    /// unpacked positionally as `[focal, k1, k2]` (spherical needs none).
    /// `id` only labels errors.
    pub fn from_mapillary(
        id: &str,
        camera_type: &str,
        params: &[f64],
    ) -> Result<Self, CameraError> {
        let field = |message: String| CameraError::Field {
            id: id.to_owned(),
            field: "camera_parameters",
            message,
        };
        let three = || -> Result<(f64, f64, f64), CameraError> {
            match params {
                [f, k1, k2] if params.iter().all(|v| v.is_finite()) => {
                    if *f <= 0.0 {
                        return Err(field(format!("has focal {f} (must be > 0)")));
                    }
                    Ok((*f, *k1, *k2))
                }
                _ => Err(field(format!(
                    "must be 3 finite numbers [focal, k1, k2], got {params:?}"
                ))),
            }
        };
        match camera_type {
            "perspective" => {
                let (focal, k1, k2) = three()?;
                Ok(CameraModel::Perspective { focal, k1, k2 })
            }
            "fisheye" => {
                let (focal, k1, k2) = three()?;
                Ok(CameraModel::Fisheye { focal, k1, k2 })
            }
            "spherical" | "equirectangular" => Ok(CameraModel::Spherical),
            other => Err(CameraError::UnsupportedType {
                id: id.to_owned(),
                camera_type: other.to_owned(),
            }),
        }
    }

    /// The model of an image entity.
    pub fn from_entity(e: &ImageEntity) -> Result<Self, CameraError> {
        let t = e.camera_type.as_deref().ok_or_else(|| CameraError::Field {
            id: e.id.clone(),
            field: "camera_type",
            message: "is missing".into(),
        })?;
        CameraModel::from_mapillary(&e.id, t, e.camera_parameters.as_deref().unwrap_or(&[]))
    }

    /// The model's name as Mapillary spells it.
    pub fn name(&self) -> &'static str {
        match self {
            CameraModel::Perspective { .. } => "perspective",
            CameraModel::Fisheye { .. } => "fisheye",
            CameraModel::Spherical => "spherical",
        }
    }

    /// The normalised focal (`None` for spherical).
    pub fn focal(&self) -> Option<f64> {
        match *self {
            CameraModel::Perspective { focal, .. } | CameraModel::Fisheye { focal, .. } => {
                Some(focal)
            }
            CameraModel::Spherical => None,
        }
    }

    /// Projects a point in the camera frame to normalised image coordinates
    /// (OpenSfM's `Project`). `None` for a perspective point not in front of
    /// the camera, or any non-finite result.
    pub fn project(&self, x: [f64; 3]) -> Option<[f64; 2]> {
        let n = match *self {
            CameraModel::Perspective { focal, k1, k2 } => {
                if x[2] <= 0.0 {
                    return None;
                }
                let p = disto24([x[0] / x[2], x[1] / x[2]], k1, k2);
                [focal * p[0], focal * p[1]]
            }
            CameraModel::Fisheye { focal, k1, k2 } => {
                let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
                let p = if r < 1e-8 {
                    [x[0] / x[2], x[1] / x[2]]
                } else {
                    let theta = r.atan2(x[2]);
                    [theta / r * x[0], theta / r * x[1]]
                };
                let p = disto24(p, k1, k2);
                [focal * p[0], focal * p[1]]
            }
            CameraModel::Spherical => {
                let lon = x[0].atan2(x[2]);
                let lat = (-x[1]).atan2((x[0] * x[0] + x[2] * x[2]).sqrt());
                let tau = 2.0 * std::f64::consts::PI;
                [lon / tau, -lat / tau]
            }
        };
        (n[0].is_finite() && n[1].is_finite()).then_some(n)
    }

    /// The unit bearing of normalised image coordinates (the inverse of
    /// [`CameraModel::project`]; the radial distortion is inverted by
    /// Newton's method). `None` where the distortion cannot be inverted.
    pub fn bearing(&self, n: [f64; 2]) -> Option<[f64; 3]> {
        let normalize = |v: [f64; 3]| {
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / l, v[1] / l, v[2] / l]
        };
        match *self {
            CameraModel::Perspective { focal, k1, k2 } => {
                let d = [n[0] / focal, n[1] / focal];
                let rd = (d[0] * d[0] + d[1] * d[1]).sqrt();
                let s = if rd == 0.0 {
                    1.0
                } else {
                    undistort_radius(rd, k1, k2)? / rd
                };
                Some(normalize([d[0] * s, d[1] * s, 1.0]))
            }
            CameraModel::Fisheye { focal, k1, k2 } => {
                let d = [n[0] / focal, n[1] / focal];
                let rd = (d[0] * d[0] + d[1] * d[1]).sqrt();
                if rd == 0.0 {
                    return Some([0.0, 0.0, 1.0]);
                }
                let theta = undistort_radius(rd, k1, k2)?;
                let (s, c) = theta.sin_cos();
                Some([s * d[0] / rd, s * d[1] / rd, c])
            }
            CameraModel::Spherical => {
                let tau = 2.0 * std::f64::consts::PI;
                let lon = n[0] * tau;
                let lat = -n[1] * tau;
                Some([lat.cos() * lon.sin(), -lat.sin(), lat.cos() * lon.cos()])
            }
        }
    }
}

/// OpenSfM's normalised image coordinates of pixel `(u, v)` in a `w`×`h`
/// image: `((u + 0.5 − w/2)/max, (v + 0.5 − h/2)/max)` (`features.normalized_image_coordinates`).
pub fn normalized_from_pixel(u: f64, v: f64, w: u32, h: u32) -> [f64; 2] {
    let s = f64::from(w.max(h));
    [
        (u + 0.5 - f64::from(w) / 2.0) / s,
        (v + 0.5 - f64::from(h) / 2.0) / s,
    ]
}

/// A 3×3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// `exp([r]×)`: the rotation of angle `|r|` about `r/|r|` (identity for 0).
pub fn rodrigues(r: [f64; 3]) -> Mat3 {
    let theta = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    if theta == 0.0 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let k = [r[0] / theta, r[1] / theta, r[2] / theta];
    let (s, c) = theta.sin_cos();
    let v = 1.0 - c;
    [
        [
            c + k[0] * k[0] * v,
            k[0] * k[1] * v - k[2] * s,
            k[0] * k[2] * v + k[1] * s,
        ],
        [
            k[1] * k[0] * v + k[2] * s,
            c + k[1] * k[1] * v,
            k[1] * k[2] * v - k[0] * s,
        ],
        [
            k[2] * k[0] * v - k[1] * s,
            k[2] * k[1] * v + k[0] * s,
            c + k[2] * k[2] * v,
        ],
    ]
}

/// Transpose.
pub fn transpose(m: &Mat3) -> Mat3 {
    let mut t = [[0.0; 3]; 3];
    for (i, row) in m.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            t[j][i] = *v;
        }
    }
    t
}

fn matmul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

/// The camera centre `−Rᵀt` of a world→camera pose (angle-axis `rotation`,
/// `translation`), as in OpenSfM reconstructions.
pub fn camera_centre(rotation: [f64; 3], translation: [f64; 3]) -> [f64; 3] {
    let r = rodrigues(rotation);
    let mut c = [0.0; 3];
    for (j, cj) in c.iter_mut().enumerate() {
        *cj = -(0..3).map(|i| r[i][j] * translation[i]).sum::<f64>();
    }
    c
}

/// `(roll, pitch, yaw)` in degrees of a camera→world (ENU) rotation, MIA's
/// `decompose_rotmat`: `M = Rx(−90°)·R_c2wᵀ = Ry(roll)·Rx(pitch)·Rz(yaw)`
/// (scipy `as_euler("YXZ")`). Yaw is the compass heading (east = +90°),
/// positive pitch looks down, roll and yaw in [−180, 180], pitch in [−90, 90].
/// At gimbal lock (pitch ±90°) yaw is set to 0, as scipy does.
pub fn roll_pitch_yaw(r_c2w: &Mat3) -> [f64; 3] {
    let cv2xyz: Mat3 = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]];
    let m = matmul(&cv2xyz, &transpose(r_c2w));
    let sp = (-m[1][2]).clamp(-1.0, 1.0);
    let pitch = sp.asin();
    let (roll, yaw) = if (1.0 - sp.abs()) > 1e-12 {
        (m[0][2].atan2(m[2][2]), m[1][0].atan2(m[1][1]))
    } else {
        // cos(pitch) = 0: only roll ∓ yaw is defined; take yaw = 0.
        ((-m[2][0]).atan2(m[0][0]), 0.0)
    };
    [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()]
}

fn field_error(e: &ImageEntity, field: &'static str, message: &str) -> CameraError {
    CameraError::Field {
        id: e.id.clone(),
        field,
        message: message.to_owned(),
    }
}

/// `computed_rotation` (angle-axis, world→camera) when it is 3 finite
/// numbers; the error names the field.
pub(crate) fn sfm_rotation(e: &ImageEntity) -> Result<[f64; 3], CameraError> {
    match e.computed_rotation.as_deref() {
        Some([a, b, c]) if [a, b, c].iter().all(|v| v.is_finite()) => Ok([*a, *b, *c]),
        Some(_) => Err(field_error(
            e,
            "computed_rotation",
            "must be 3 finite numbers",
        )),
        None => Err(field_error(e, "computed_rotation", "is missing")),
    }
}

/// `(lon, lat)` of `computed_geometry`, the SfM position.
pub(crate) fn sfm_lon_lat(e: &ImageEntity) -> Result<(f64, f64), CameraError> {
    e.computed_geometry
        .as_ref()
        .and_then(|g| g.lon_lat())
        .ok_or_else(|| field_error(e, "computed_geometry", "is missing"))
}

/// A shot's pose in the city frame, as MIA builds it.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Camera→world rotation (`rodrigues(−computed_rotation)`).
    pub r_c2w: Mat3,
    /// Camera centre in the city's topocentric frame (`t_c2w` in `dump.json`).
    pub t_c2w: [f64; 3],
    /// `(roll, pitch, yaw)` degrees.
    pub roll_pitch_yaw: [f64; 3],
}

impl Pose {
    /// The pose of an image: position from `computed_geometry` and
    /// `computed_altitude` projected in `projection`, rotation from
    /// `computed_rotation` (errors name the missing field).
    pub fn from_entity(e: &ImageEntity, projection: &Projection) -> Result<Self, CameraError> {
        let r = sfm_rotation(e)?;
        let (lon, lat) = sfm_lon_lat(e)?;
        let alt = e
            .computed_altitude
            .filter(|a| a.is_finite())
            .ok_or_else(|| field_error(e, "computed_altitude", "is missing"))?;
        let t_c2w = projection.project(lat, lon, alt)?;
        let r_c2w = rodrigues([-r[0], -r[1], -r[2]]);
        Ok(Pose {
            roll_pitch_yaw: roll_pitch_yaw(&r_c2w),
            r_c2w,
            t_c2w,
        })
    }
}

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
/// `N = max(w, h)` (no +0.5, unlike [`normalized_from_pixel`]: MIA's half-pixel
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

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn pose_vectors() {
        // MIA's own result: R_c2w of computed_rotation [1.240568, −1.231937, 1.200077].
        let r = rodrigues([-1.240568, 1.231937, -1.200077]);
        let want = [
            [-0.0014409110, -0.0349136712, 0.9993892932],
            [-0.9999609273, -0.0086660625, -0.0017444842],
            [0.0087216764, -0.9993527580, -0.0348998200],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    close(r[i][j], want[i][j], 1e-9),
                    "{i}{j}: {} vs {}",
                    r[i][j],
                    want[i][j]
                );
            }
        }
        let rpy = roll_pitch_yaw(&r);
        for (g, w) in rpy.iter().zip([0.50003, 2.00002, 90.10001]) {
            assert!(close(*g, w, 1e-5), "{rpy:?}");
        }
        let rpy = roll_pitch_yaw(&rodrigues([-1.5, -0.1, 0.2]));
        for (g, w) in rpy
            .iter()
            .zip([-3.3060156919, -4.0509463891, -10.9341653605])
        {
            assert!(close(*g, w, 1e-9), "{rpy:?}");
        }
    }

    #[test]
    fn rpy_conventions() {
        // A level camera looking north: x east, y down, z north (columns of R_c2w).
        let north: Mat3 = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]];
        let rpy = roll_pitch_yaw(&north);
        assert!(rpy.iter().all(|v| v.abs() < 1e-12), "{rpy:?}");
        // Looking east: x south, y down, z east.
        let east: Mat3 = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]];
        assert!(close(roll_pitch_yaw(&east)[2], 90.0, 1e-12));
        // Looking straight down (gimbal lock): pitch +90.
        let down: Mat3 = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        let rpy = roll_pitch_yaw(&down);
        assert!(close(rpy[1], 90.0, 1e-9) && rpy[2] == 0.0, "{rpy:?}");
    }

    #[test]
    fn intrinsics_and_sizes() {
        // MIA's own result: focal 0.7708, 2048×1536 → 512×384, [394.6496, 394.6496, 256, 192].
        assert_eq!(scaled_size(2048, 1536, 512), (512, 384));
        assert_eq!(scaled_size(2048, 1152, 512), (512, 288));
        assert_eq!(scaled_size(2048, 1365, 512), (512, 341));
        assert_eq!(scaled_size(400, 300, 512), (400, 300));
        // Python round: 340.5 → 340, 341.5 → 342 (factor 0.25 on 1362 and 1366).
        assert_eq!(scaled_size(2048, 1362, 512), (512, 340));
        assert_eq!(scaled_size(2048, 1366, 512), (512, 342));
        assert_eq!(scaled_size(2048, 1365, 512).1, 341);
        let k = PinholeCamera::new(0.7708, 512, 384);
        assert!(close(k.params[0], 394.6496, 1e-9) && k.params[0] == k.params[1]);
        assert_eq!((k.params[2], k.params[3]), (256.0, 192.0));
        assert_eq!(k.model, "PINHOLE");
    }

    #[test]
    fn undistortion_map_vectors() {
        // MIA's own result (numpy port of ComputeCameraMapping).
        let m = CameraModel::Perspective {
            focal: 0.7708,
            k1: -0.0357,
            k2: 0.0051,
        };
        let map = undistortion_map(&m, 2048, 1536).unwrap();
        let at = |u: usize, v: usize| {
            (
                map.map_x[v * 2048 + u] as f64,
                map.map_y[v * 2048 + u] as f64,
            )
        };
        for ((u, v), (x, y)) in [
            ((0, 0), (21.777559796, 16.333169847)),
            ((1024, 768), (1024.0, 768.0)),
            ((2047, 1535), (2025.286352808, 1518.720070971)),
            ((100, 700), (110.803673343, 700.795075527)),
        ] {
            let (gx, gy) = at(u, v);
            assert!(
                close(gx, x, 2e-4) && close(gy, y, 2e-4),
                "({u},{v}): {gx},{gy}"
            );
        }
        let f = CameraModel::Fisheye {
            focal: 0.55,
            k1: 0.03,
            k2: -0.01,
        };
        let map = undistortion_map(&f, 2048, 1536).unwrap();
        let at = |u: usize, v: usize| {
            (
                map.map_x[v * 2048 + u] as f64,
                map.map_y[v * 2048 + u] as f64,
            )
        };
        for ((u, v), (x, y)) in [
            ((0, 0), (246.248044308, 184.686033231)),
            ((2047, 1535), (1801.335011306, 1350.811293912)),
            ((100, 700), (241.502197210, 710.413581613)),
        ] {
            let (gx, gy) = at(u, v);
            assert!(
                close(gx, x, 2e-4) && close(gy, y, 2e-4),
                "({u},{v}): {gx},{gy}"
            );
        }
        assert!(undistortion_map(&CameraModel::Spherical, 8, 4).is_err());
    }

    #[test]
    fn project_bearing_round_trip() {
        for m in [
            CameraModel::Perspective {
                focal: 0.85,
                k1: -0.03,
                k2: 0.005,
            },
            CameraModel::Fisheye {
                focal: 0.55,
                k1: 0.03,
                k2: -0.01,
            },
            CameraModel::Spherical,
        ] {
            for x in [[0.1, -0.2, 1.0], [0.0, 0.0, 1.0], [-0.3, 0.25, 0.9]] {
                let n = m.project(x).unwrap();
                let b = m.bearing(n).unwrap();
                let l = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                for k in 0..3 {
                    assert!(close(b[k], x[k] / l, 1e-9), "{m:?} {x:?} → {b:?}");
                }
            }
        }
        let p = CameraModel::Perspective {
            focal: 1.0,
            k1: 0.0,
            k2: 0.0,
        };
        assert_eq!(p.project([0.0, 0.0, -1.0]), None);
        assert_eq!(normalized_from_pixel(0.0, 0.0, 4, 2), [-0.375, -0.125]);
    }

    #[test]
    fn model_parsing_errors() {
        assert!(matches!(
            CameraModel::from_mapillary("7", "perspective", &[0.8, 0.0]),
            Err(CameraError::Field {
                field: "camera_parameters",
                ..
            })
        ));
        assert!(CameraModel::from_mapillary("7", "perspective", &[0.0, 0.0, 0.0]).is_err());
        assert!(CameraModel::from_mapillary("7", "perspective", &[f64::NAN, 0.0, 0.0]).is_err());
        let e = CameraModel::from_mapillary("7", "brown", &[]).unwrap_err();
        assert!(
            e.to_string().contains("image 7") && e.to_string().contains("brown"),
            "{e}"
        );
        assert_eq!(
            CameraModel::from_mapillary("7", "equirectangular", &[]),
            Ok(CameraModel::Spherical)
        );
    }
}
