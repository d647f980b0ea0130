//! The image entity as the Graph API returns it: every documented field
//! typed, all but the id optional (the API omits what has no value and
//! what was not asked for), anything else kept verbatim.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value as Json};

/// A GeoJSON point `{"type":"Point","coordinates":[lon, lat]}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeoPoint {
    /// `[lon, lat]` (a third altitude value, if any, is kept).
    pub coordinates: Vec<f64>,
}

impl GeoPoint {
    /// `(lon, lat)`, if both are present and finite.
    pub fn lon_lat(&self) -> Option<(f64, f64)> {
        match self.coordinates.as_slice() {
            [lon, lat, ..] if lon.is_finite() && lat.is_finite() => Some((*lon, *lat)),
            _ => None,
        }
    }
}

/// An `{id, url}` link (`sfm_cluster`, `mesh`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Link {
    /// Id of the linked object.
    pub id: String,
    /// Its (signed, expiring) URL.
    #[serde(default)]
    pub url: Option<String>,
}

/// The uploader (`creator`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Creator {
    /// User id.
    pub id: String,
    /// User name.
    #[serde(default)]
    pub username: Option<String>,
}

/// An image entity. The Graph API omits fields without a value and returns
/// only the fields asked for, so everything but `id` is optional; fields not
/// listed here are kept in [`ImageEntity::extra`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageEntity {
    /// Image id (a string in Graph responses).
    pub id: String,
    /// Original upload height, px.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<u32>,
    /// Original upload width, px.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<u32>,
    /// `[focal, k1, k2]` for perspective/fisheye (focal normalised by the
    /// larger image side), empty for spherical.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_parameters: Option<Vec<f64>>,
    /// `perspective`, `fisheye`, `spherical` or `equirectangular`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_type: Option<String>,
    /// Capture time, ms since the epoch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub captured_at: Option<i64>,
    /// Original (EXIF) heading, degrees clockwise from north.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compass_angle: Option<f64>,
    /// Original (EXIF) GPS position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geometry: Option<GeoPoint>,
    /// Original (EXIF) altitude, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub altitude: Option<f64>,
    /// SfM heading, degrees clockwise from north.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computed_compass_angle: Option<f64>,
    /// SfM position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computed_geometry: Option<GeoPoint>,
    /// SfM altitude, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computed_altitude: Option<f64>,
    /// SfM world→camera rotation, angle-axis (3 values).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computed_rotation: Option<Vec<f64>>,
    /// Signed 256 px thumbnail URL (expires).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb_256_url: Option<String>,
    /// Signed 1024 px thumbnail URL (expires).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb_1024_url: Option<String>,
    /// Signed 2048 px thumbnail URL (expires): what MIA downloads.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb_2048_url: Option<String>,
    /// Signed original-size URL (expires).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb_original_url: Option<String>,
    /// Sequence id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sequence: Option<String>,
    /// SfM cluster (its id is `chunk_id` in `dump.json`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sfm_cluster: Option<Link>,
    /// Mesh link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<Link>,
    /// Uploader.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub creator: Option<Creator>,
    /// Camera make, as uploaded (see [`crate::filters::normalize_make_model`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub make: Option<String>,
    /// Camera model, as uploaded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Whether the image is a panorama.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is_pano: Option<bool>,
    /// Quality in `[0, 1]` (experimental).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quality_score: Option<f64>,
    /// EXIF orientation 1–8.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exif_orientation: Option<i64>,
    /// SfM scale around the image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atomic_scale: Option<f64>,
    /// Connected-component id (a JSON float in real recordings, so `f64`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merge_cc: Option<f64>,
    /// Any other field, verbatim.
    #[serde(flatten)]
    pub extra: Map<String, Json>,
}
