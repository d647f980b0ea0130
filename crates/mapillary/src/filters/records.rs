//! How this crate's record types expose MIA's columns: the Graph API's
//! [`ImageEntity`] with every column of MIA's metadata table, a tile's
//! [`ImagePoint`] with the few a vector tile carries (the rest read as
//! missing).

use std::borrow::Cow;

use super::columns::{normalize_make_model, Cell, Column, Columns};
use crate::graph::ImageEntity;
use crate::mvt::ImagePoint;

fn opt_num<'a>(v: Option<f64>) -> Cell<'a> {
    v.map_or(Cell::Missing, Cell::Num)
}
fn opt_str(v: Option<&str>) -> Cell<'_> {
    v.map_or(Cell::Missing, |s| Cell::Str(Cow::Borrowed(s)))
}

impl Columns for ImageEntity {
    fn column(&self, column: Column) -> Cell<'_> {
        use Column::*;
        let geo = |g: &Option<crate::graph::GeoPoint>, part: usize| {
            opt_num(
                g.as_ref()
                    .and_then(|g| g.lon_lat())
                    .map(|(lon, lat)| if part == 0 { lon } else { lat }),
            )
        };
        match column {
            Id => Cell::Str(Cow::Borrowed(&self.id)),
            Height => opt_num(self.height.map(f64::from)),
            Width => opt_num(self.width.map(f64::from)),
            CameraParameters => self
                .camera_parameters
                .as_deref()
                .map_or(Cell::Missing, |v| Cell::List(Cow::Borrowed(v))),
            CameraType => opt_str(self.camera_type.as_deref()),
            CapturedAt => opt_num(self.captured_at.map(|v| v as f64)),
            CompassAngle => opt_num(self.compass_angle),
            Altitude => opt_num(self.altitude),
            ComputedCompassAngle => opt_num(self.computed_compass_angle),
            ComputedAltitude => opt_num(self.computed_altitude),
            ComputedRotation => self
                .computed_rotation
                .as_deref()
                .map_or(Cell::Missing, |v| Cell::List(Cow::Borrowed(v))),
            Thumb256Url => opt_str(self.thumb_256_url.as_deref()),
            Thumb1024Url => opt_str(self.thumb_1024_url.as_deref()),
            Thumb2048Url => opt_str(self.thumb_2048_url.as_deref()),
            ThumbOriginalUrl => opt_str(self.thumb_original_url.as_deref()),
            Sequence => opt_str(self.sequence.as_deref()),
            Make => self.make.as_deref().map_or(Cell::Missing, |s| {
                Cell::Str(Cow::Owned(normalize_make_model(s)))
            }),
            Model => self.model.as_deref().map_or(Cell::Missing, |s| {
                Cell::Str(Cow::Owned(normalize_make_model(s)))
            }),
            IsPano => self.is_pano.map_or(Cell::Missing, Cell::Bool),
            QualityScore => opt_num(self.quality_score),
            ExifOrientation => opt_num(self.exif_orientation.map(|v| v as f64)),
            AtomicScale => opt_num(self.atomic_scale),
            MergeCc => opt_num(self.merge_cc),
            GeometryCoordinates => self
                .geometry
                .as_ref()
                .map_or(Cell::Missing, |g| Cell::List(Cow::Borrowed(&g.coordinates))),
            GeometryLong => geo(&self.geometry, 0),
            GeometryLat => geo(&self.geometry, 1),
            ComputedGeometryCoordinates => self
                .computed_geometry
                .as_ref()
                .map_or(Cell::Missing, |g| Cell::List(Cow::Borrowed(&g.coordinates))),
            ComputedGeometryLong => geo(&self.computed_geometry, 0),
            ComputedGeometryLat => geo(&self.computed_geometry, 1),
            SfmClusterId => opt_str(self.sfm_cluster.as_ref().map(|c| c.id.as_str())),
            SfmClusterUrl => opt_str(self.sfm_cluster.as_ref().and_then(|c| c.url.as_deref())),
            CreatorId => opt_str(self.creator.as_ref().map(|c| c.id.as_str())),
            CreatorUsername => opt_str(self.creator.as_ref().and_then(|c| c.username.as_deref())),
            MeshId => opt_str(self.mesh.as_ref().map(|m| m.id.as_str())),
            SequenceId | OrganizationId => Cell::Missing,
        }
    }
}

impl Columns for ImagePoint {
    fn column(&self, column: Column) -> Cell<'_> {
        use Column::*;
        match column {
            Id => Cell::Str(Cow::Borrowed(&self.id)),
            CapturedAt => opt_num(self.captured_at.map(|v| v as f64)),
            CompassAngle => opt_num(self.compass_angle),
            IsPano => self.is_pano.map_or(Cell::Missing, Cell::Bool),
            SequenceId => opt_str(self.sequence_id.as_deref()),
            OrganizationId => opt_str(self.organization_id.as_deref()),
            CreatorId => opt_str(self.creator_id.as_deref()),
            GeometryCoordinates => Cell::List(Cow::Owned(vec![self.lon, self.lat])),
            GeometryLong => Cell::Num(self.lon),
            GeometryLat => Cell::Num(self.lat),
            _ => Cell::Missing,
        }
    }
}
