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
//!
//! One module per job, each using only those listed after it:
//! `undistort` (MIA's image path and the `PINHOLE` camera it writes),
//! `pose` (a shot's pose from its SfM fields), `model` (the camera models
//! and their projections), `rotation` (angle-axis, matrices and MIA's
//! roll/pitch/yaw) and `error` ([`CameraError`]).
//!
//! [`remap_bilinear`]: mapit_photo::resample::remap_bilinear
//! [`resize_area`]: mapit_photo::resample::resize_area

mod error;
mod model;
mod pose;
mod rotation;
mod undistort;

pub use error::CameraError;
pub use model::{normalized_from_pixel, CameraModel};
pub use pose::Pose;
pub(crate) use pose::{sfm_lon_lat, sfm_rotation};
pub use rotation::{camera_centre, rodrigues, roll_pitch_yaw, transpose, Mat3};
pub use undistort::{scaled_size, undistort_and_scale, undistortion_map, PinholeCamera};

#[cfg(test)]
mod tests;
