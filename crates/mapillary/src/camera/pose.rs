//! A shot's pose in the city frame, as MIA builds it from the SfM fields
//! of its entity (`computed_geometry`, `computed_altitude`,
//! `computed_rotation`); missing or malformed fields are named.

use crate::graph::ImageEntity;
use crate::projection::Projection;

use super::error::CameraError;
use super::rotation::{rodrigues, roll_pitch_yaw, Mat3};

/// `e`'s `field` is missing or malformed.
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
