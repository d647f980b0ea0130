//! MIA's column names and the cells filters read from them: every filter
//! names its inputs by [`Column`] and reads them through [`Columns`], so one
//! pipeline judges Graph metadata and tile points alike.

use std::borrow::Cow;

/// A column of MIA's metadata table that filters can read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)] // each variant is the column of the same (flattened) name
pub enum Column {
    Id,
    Height,
    Width,
    CameraParameters,
    CameraType,
    CapturedAt,
    CompassAngle,
    Altitude,
    ComputedCompassAngle,
    ComputedAltitude,
    ComputedRotation,
    Thumb256Url,
    Thumb1024Url,
    Thumb2048Url,
    ThumbOriginalUrl,
    Sequence,
    Make,
    Model,
    IsPano,
    QualityScore,
    ExifOrientation,
    AtomicScale,
    MergeCc,
    GeometryCoordinates,
    GeometryLong,
    GeometryLat,
    ComputedGeometryCoordinates,
    ComputedGeometryLong,
    ComputedGeometryLat,
    SfmClusterId,
    SfmClusterUrl,
    CreatorId,
    CreatorUsername,
    MeshId,
    /// The tile property `sequence_id` (tile points only).
    SequenceId,
    /// The tile property `organization_id` (tile points only).
    OrganizationId,
}

impl Column {
    const ALL: [(Column, &'static str); 36] = {
        use Column::*;
        [
            (Id, "id"),
            (Height, "height"),
            (Width, "width"),
            (CameraParameters, "camera_parameters"),
            (CameraType, "camera_type"),
            (CapturedAt, "captured_at"),
            (CompassAngle, "compass_angle"),
            (Altitude, "altitude"),
            (ComputedCompassAngle, "computed_compass_angle"),
            (ComputedAltitude, "computed_altitude"),
            (ComputedRotation, "computed_rotation"),
            (Thumb256Url, "thumb_256_url"),
            (Thumb1024Url, "thumb_1024_url"),
            (Thumb2048Url, "thumb_2048_url"),
            (ThumbOriginalUrl, "thumb_original_url"),
            (Sequence, "sequence"),
            (Make, "make"),
            (Model, "model"),
            (IsPano, "is_pano"),
            (QualityScore, "quality_score"),
            (ExifOrientation, "exif_orientation"),
            (AtomicScale, "atomic_scale"),
            (MergeCc, "merge_cc"),
            (GeometryCoordinates, "geometry.coordinates"),
            (GeometryLong, "geometry.long"),
            (GeometryLat, "geometry.lat"),
            (ComputedGeometryCoordinates, "computed_geometry.coordinates"),
            (ComputedGeometryLong, "computed_geometry.long"),
            (ComputedGeometryLat, "computed_geometry.lat"),
            (SfmClusterId, "sfm_cluster.id"),
            (SfmClusterUrl, "sfm_cluster.url"),
            (CreatorId, "creator.id"),
            (CreatorUsername, "creator.username"),
            (MeshId, "mesh.id"),
            (SequenceId, "sequence_id"),
            (OrganizationId, "organization_id"),
        ]
    };

    /// The column called `name` (MIA's flattened name).
    pub fn from_name(name: &str) -> Option<Column> {
        Column::ALL
            .iter()
            .find(|(_, n)| *n == name)
            .map(|(c, _)| *c)
    }

    /// The column's name.
    pub fn name(self) -> &'static str {
        Column::ALL
            .iter()
            .find(|(c, _)| *c == self)
            .map(|(_, n)| *n)
            .unwrap_or("?")
    }
}

/// One cell of a record, as a filter sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell<'a> {
    /// Absent (pandas NaN/None).
    Missing,
    /// A number (integers too).
    Num(f64),
    /// A string.
    Str(Cow<'a, str>),
    /// A boolean.
    Bool(bool),
    /// A list of numbers (`camera_parameters`, coordinates…).
    List(Cow<'a, [f64]>),
}

impl Cell<'_> {
    /// Whether the cell is a list of exactly three finite numbers (a
    /// rotation, a camera's parameters).
    pub(crate) fn is_three_finite(&self) -> bool {
        matches!(self, Cell::List(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()))
    }

    /// The cell as a number (a boolean as 0/1); `None` when missing, NaN
    /// or not numeric.
    pub(crate) fn num(&self) -> Option<f64> {
        match *self {
            Cell::Num(v) if !v.is_nan() => Some(v),
            Cell::Bool(b) => Some(f64::from(u8::from(b))),
            _ => None,
        }
    }
}

/// A record that filters can read by MIA column name.
pub trait Columns {
    /// The cell of `column` ([`Cell::Missing`] when absent or unknown here).
    fn column(&self, column: Column) -> Cell<'_>;
}

/// MIA's `make`/`model` normalisation: lower-case, then remove every `' '`
/// and `'_'` (hyphens and dots stay): `"iPhone 12 Pro"` → `iphone12pro`.
pub fn normalize_make_model(s: &str) -> String {
    s.to_lowercase()
        .chars()
        .filter(|&c| c != ' ' && c != '_')
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalisation() {
        assert_eq!(normalize_make_model("iPhone 12 Pro"), "iphone12pro");
        assert_eq!(normalize_make_model("HDR-AS200V"), "hdr-as200v");
        assert_eq!(
            normalize_make_model("GoPro_Fusion FS1.04.01.80.00"),
            "goprofusionfs1.04.01.80.00"
        );
    }
}
