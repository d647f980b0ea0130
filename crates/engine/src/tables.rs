//! The Parquet tables of MIA's layout, with MIA's flattened column names
//! (spec §1.10), written through `mapit-table` so pandas and MIA's code read
//! them unchanged.
//!
//! Column order follows `json_normalize` where it matters to a reader at
//! all (it does not to pandas); missing values are nulls (pandas NaN/None).
//! The pandas index column `__index_level_0__` that MIA's files carry is not
//! written: readers ignore it.

use mapit_mapillary::filters::normalize_make_model;
use mapit_mapillary::graph::ImageEntity;
use mapit_mapillary::mvt::ImagePoint;
use mapit_table::{Column, Table, TableError};

/// `image_points.parquet`: one row per unique image of the tiles.
pub(crate) fn image_points(points: &[ImagePoint]) -> Result<Table, TableError> {
    let s = |f: &dyn Fn(&ImagePoint) -> Option<String>| points.iter().map(f).collect::<Vec<_>>();
    let cols = vec![
        Column::list_f64(
            "geometry.coordinates",
            points
                .iter()
                .map(|p| Some(vec![Some(p.lon), Some(p.lat)]))
                .collect(),
        ),
        Column::int64(
            "captured_at",
            points.iter().map(|p| p.captured_at).collect(),
        ),
        Column::float64(
            "compass_angle",
            points.iter().map(|p| p.compass_angle).collect(),
        ),
        Column::utf8("id", s(&|p| Some(p.id.clone()))),
        Column::bool("is_pano", points.iter().map(|p| p.is_pano).collect()),
        Column::utf8("sequence_id", s(&|p| p.sequence_id.clone())),
        Column::utf8("creator_id", s(&|p| p.creator_id.clone())),
        Column::float64(
            "geometry.long",
            points.iter().map(|p| Some(p.lon)).collect(),
        ),
        Column::float64("geometry.lat", points.iter().map(|p| Some(p.lat)).collect()),
    ];
    Table::new(cols)
}

/// `image_metadata*.parquet`: one row per image entity, `make`/`model`
/// normalised when `normalise` (all files but MIA's chunk checkpoints).
pub(crate) fn image_metadata(
    entities: &[ImageEntity],
    normalise: bool,
) -> Result<Table, TableError> {
    let e = entities;
    let utf8 = |name: &str, f: &dyn Fn(&ImageEntity) -> Option<String>| {
        Column::utf8(name, e.iter().map(f).collect())
    };
    let f64c = |name: &str, f: &dyn Fn(&ImageEntity) -> Option<f64>| {
        Column::float64(name, e.iter().map(f).collect())
    };
    let list = |name: &str, f: &dyn Fn(&ImageEntity) -> Option<Vec<f64>>| {
        Column::list_f64(
            name,
            e.iter()
                .map(|x| f(x).map(|v| v.into_iter().map(Some).collect()))
                .collect(),
        )
    };
    let norm = |s: &Option<String>| {
        s.as_deref().map(|v| {
            if normalise {
                normalize_make_model(v)
            } else {
                v.to_owned()
            }
        })
    };
    let lonlat = |g: &Option<mapit_mapillary::graph::GeoPoint>, i: usize| {
        g.as_ref()
            .and_then(|g| g.lon_lat())
            .map(|(lon, lat)| if i == 0 { lon } else { lat })
    };
    let cols = vec![
        utf8("id", &|x| Some(x.id.clone())),
        Column::int64(
            "height",
            e.iter().map(|x| x.height.map(i64::from)).collect(),
        ),
        Column::int64("width", e.iter().map(|x| x.width.map(i64::from)).collect()),
        list("camera_parameters", &|x| x.camera_parameters.clone()),
        utf8("camera_type", &|x| x.camera_type.clone()),
        Column::int64("captured_at", e.iter().map(|x| x.captured_at).collect()),
        f64c("compass_angle", &|x| x.compass_angle),
        f64c("altitude", &|x| x.altitude),
        f64c("computed_compass_angle", &|x| x.computed_compass_angle),
        f64c("computed_altitude", &|x| x.computed_altitude),
        list("computed_rotation", &|x| x.computed_rotation.clone()),
        utf8("thumb_2048_url", &|x| x.thumb_2048_url.clone()),
        utf8("thumb_original_url", &|x| x.thumb_original_url.clone()),
        utf8("sequence", &|x| x.sequence.clone()),
        utf8("make", &|x| norm(&x.make)),
        utf8("model", &|x| norm(&x.model)),
        Column::bool("is_pano", e.iter().map(|x| x.is_pano).collect()),
        f64c("quality_score", &|x| x.quality_score),
        Column::int64(
            "exif_orientation",
            e.iter().map(|x| x.exif_orientation).collect(),
        ),
        list("geometry.coordinates", &|x| {
            x.geometry.as_ref().map(|g| g.coordinates.clone())
        }),
        list("computed_geometry.coordinates", &|x| {
            x.computed_geometry.as_ref().map(|g| g.coordinates.clone())
        }),
        utf8("sfm_cluster.id", &|x| {
            x.sfm_cluster.as_ref().map(|c| c.id.clone())
        }),
        utf8("sfm_cluster.url", &|x| {
            x.sfm_cluster.as_ref().and_then(|c| c.url.clone())
        }),
        utf8("creator.username", &|x| {
            x.creator.as_ref().and_then(|c| c.username.clone())
        }),
        utf8("creator.id", &|x| x.creator.as_ref().map(|c| c.id.clone())),
        f64c("geometry.long", &|x| lonlat(&x.geometry, 0)),
        f64c("geometry.lat", &|x| lonlat(&x.geometry, 1)),
        f64c("computed_geometry.long", &|x| {
            lonlat(&x.computed_geometry, 0)
        }),
        f64c("computed_geometry.lat", &|x| {
            lonlat(&x.computed_geometry, 1)
        }),
    ];
    Table::new(cols)
}
