//! Why a camera cannot be built or used, naming the image and the field.

use mapit_photo::PhotoError;

use crate::projection::OutOfBounds;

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
