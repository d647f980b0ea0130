//! OpenSfM's camera models as Mapillary's metadata gives them
//! (`camera_type` and `[focal, k1, k2]`), with their projection to
//! normalised image coordinates and its inverse.

use crate::graph::ImageEntity;

use super::error::CameraError;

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

/// OpenSfM's `Disto24`: radial distortion by `k1 r² + k2 r⁴`.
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
