//! MIA's Parquet tables: the columns of each, written through
//! `mapit-table` so pandas and MIA's code read them unchanged, and read
//! back leniently.
//!
//! The columns are the Graph API's fields flattened with dots, as pandas'
//! `json_normalize` names them (`computed_geometry.long`); MIA's FPV stage
//! appends the four `.long`/`.lat` columns split from the coordinates.
//! `image_points.parquet` has one row per image of the place's coverage
//! tiles; the three `image_metadata*` tables share one schema, one row per
//! image entity, with `make`/`model` normalised the way MIA's filters
//! compare them.
//!
//! Column order follows `json_normalize` where it matters to a reader at
//! all (it does not to pandas); missing values are nulls (pandas NaN/None).
//! The pandas index column `__index_level_0__` that MIA's files carry is not
//! written: readers ignore it, except that [`parse_metadata`] takes the ids
//! from it when a writer made `id` the index.
//!
//! Readers must expect drift: where values are missing, pandas turns an
//! integer column into doubles, so a column may be int64 in one file and
//! double in the next.

use std::collections::HashMap;

use mapit_mapillary::filters::normalize_make_model;
use mapit_mapillary::graph::ImageEntity;
use mapit_mapillary::mvt::ImagePoint;
use mapit_table::{Column, Table, TableError};

/// Column names shared by the writers and readers below.
pub mod col {
    /// Image id (utf8).
    pub const ID: &str = "id";
    /// The pandas index column, where a writer made `id` the index.
    pub const PANDAS_INDEX: &str = "__index_level_0__";
    /// Original upload height, px (int64).
    pub const HEIGHT: &str = "height";
    /// Original upload width, px (int64).
    pub const WIDTH: &str = "width";
    /// `perspective`, `fisheye`, `spherical`, `equirectangular` (utf8).
    pub const CAMERA_TYPE: &str = "camera_type";
    /// Capture time, ms since the epoch (int64).
    pub const CAPTURED_AT: &str = "captured_at";
    /// SfM heading, degrees clockwise from north (double).
    pub const COMPUTED_COMPASS_ANGLE: &str = "computed_compass_angle";
    /// Camera make, normalised (utf8).
    pub const MAKE: &str = "make";
    /// Camera model, normalised (utf8).
    pub const MODEL: &str = "model";
    /// Mapillary's quality score in [0, 1] (double).
    pub const QUALITY_SCORE: &str = "quality_score";
    /// The uploader's user name (utf8).
    pub const CREATOR_USERNAME: &str = "creator.username";
}

/// `image_points.parquet`: one row per unique image of the tiles.
pub fn image_points(points: &[ImagePoint]) -> Result<Table, TableError> {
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
            col::CAPTURED_AT,
            points.iter().map(|p| p.captured_at).collect(),
        ),
        Column::float64(
            "compass_angle",
            points.iter().map(|p| p.compass_angle).collect(),
        ),
        Column::utf8(col::ID, s(&|p| Some(p.id.clone()))),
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
pub fn image_metadata(entities: &[ImageEntity], normalise: bool) -> Result<Table, TableError> {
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
        utf8(col::ID, &|x| Some(x.id.clone())),
        Column::int64(
            col::HEIGHT,
            e.iter().map(|x| x.height.map(i64::from)).collect(),
        ),
        Column::int64(
            col::WIDTH,
            e.iter().map(|x| x.width.map(i64::from)).collect(),
        ),
        list("camera_parameters", &|x| x.camera_parameters.clone()),
        utf8(col::CAMERA_TYPE, &|x| x.camera_type.clone()),
        Column::int64(col::CAPTURED_AT, e.iter().map(|x| x.captured_at).collect()),
        f64c("compass_angle", &|x| x.compass_angle),
        f64c("altitude", &|x| x.altitude),
        f64c(col::COMPUTED_COMPASS_ANGLE, &|x| x.computed_compass_angle),
        f64c("computed_altitude", &|x| x.computed_altitude),
        list("computed_rotation", &|x| x.computed_rotation.clone()),
        utf8("thumb_2048_url", &|x| x.thumb_2048_url.clone()),
        utf8("thumb_original_url", &|x| x.thumb_original_url.clone()),
        utf8("sequence", &|x| x.sequence.clone()),
        utf8(col::MAKE, &|x| norm(&x.make)),
        utf8(col::MODEL, &|x| norm(&x.model)),
        Column::bool("is_pano", e.iter().map(|x| x.is_pano).collect()),
        f64c(col::QUALITY_SCORE, &|x| x.quality_score),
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
        utf8(col::CREATOR_USERNAME, &|x| {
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

/// What the metadata table adds about an image.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metadata {
    /// Camera make (normalised by the engine).
    pub make: Option<String>,
    /// Camera model.
    pub model: Option<String>,
    /// `perspective`, `fisheye`, `spherical`, `equirectangular`.
    pub camera_type: Option<String>,
    /// Capture time, ms since the epoch.
    pub captured_at: Option<i64>,
    /// SfM heading, degrees clockwise from north.
    pub computed_compass_angle: Option<f64>,
    /// Mapillary's quality score in [0, 1].
    pub quality_score: Option<f64>,
    /// Uploader's user name.
    pub creator: Option<String>,
    /// Original upload width and height, pixels.
    pub original_size: Option<(i64, i64)>,
}

/// The metadata rows of `image_metadata_filtered_processed.parquet`, by
/// image id (the `id` column, or pandas' index column where `id` became
/// the index).
pub fn parse_metadata(bytes: &[u8]) -> Result<HashMap<String, Metadata>, TableError> {
    let t = Table::from_parquet_columns(
        bytes,
        &[
            col::ID,
            col::PANDAS_INDEX,
            col::MAKE,
            col::MODEL,
            col::CAMERA_TYPE,
            col::CREATOR_USERNAME,
            col::WIDTH,
            col::HEIGHT,
            col::CAPTURED_AT,
            col::COMPUTED_COMPASS_ANGLE,
            col::QUALITY_SCORE,
        ],
    )?;
    let ids = t
        .utf8(col::ID)
        .or_else(|_| t.utf8(col::PANDAS_INDEX))
        .map(<[Option<String>]>::to_vec)
        .or_else(|_| {
            t.int64(col::ID)
                .map(|v| v.iter().map(|x| x.map(|x| x.to_string())).collect())
        })?;
    let s = |name: &str| t.utf8(name).ok();
    // Integer columns turn into doubles where NaNs appear (module docs).
    let int = |name: &str, row: usize| -> Option<i64> {
        if let Ok(v) = t.int64(name) {
            return v[row];
        }
        t.float64(name)
            .ok()
            .and_then(|v| v[row])
            .filter(|x| x.is_finite())
            .map(|x| x as i64)
    };
    let float = |name: &str, row: usize| -> Option<f64> {
        if let Ok(v) = t.float64(name) {
            return v[row].filter(|x| x.is_finite());
        }
        t.int64(name).ok().and_then(|v| v[row]).map(|x| x as f64)
    };
    let (make, model, ctype, creator) = (
        s(col::MAKE),
        s(col::MODEL),
        s(col::CAMERA_TYPE),
        s(col::CREATOR_USERNAME),
    );
    let get = |c: Option<&[Option<String>]>, row: usize| c.and_then(|c| c[row].clone());
    let mut out = HashMap::with_capacity(ids.len());
    for (row, id) in ids.into_iter().enumerate() {
        let Some(id) = id else { continue };
        let size = match (int(col::WIDTH, row), int(col::HEIGHT, row)) {
            (Some(w), Some(h)) => Some((w, h)),
            _ => None,
        };
        out.insert(
            id,
            Metadata {
                make: get(make, row),
                model: get(model, row),
                camera_type: get(ctype, row),
                captured_at: int(col::CAPTURED_AT, row),
                computed_compass_angle: float(col::COMPUTED_COMPASS_ANGLE, row),
                quality_score: float(col::QUALITY_SCORE, row),
                creator: get(creator, row),
                original_size: size,
            },
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_rows_by_id_with_drifting_types() {
        let t = Table::new(vec![
            Column::utf8("id", vec![Some("1".into()), Some("2".into()), None]),
            Column::utf8("make", vec![Some("<Apple>".into()), None, Some("x".into())]),
            Column::utf8("model", vec![Some("iPhone 12".into()), None, None]),
            Column::float64("captured_at", vec![Some(1.6e12), Some(f64::NAN), None]),
            Column::int64("computed_compass_angle", vec![Some(90), None, None]),
            Column::int64("width", vec![Some(4032), Some(1), None]),
            Column::int64("height", vec![Some(3024), None, None]),
        ])
        .unwrap();
        let m = parse_metadata(&t.to_parquet()).unwrap();
        assert_eq!(m.len(), 2);
        let a = &m["1"];
        assert_eq!(a.make.as_deref(), Some("<Apple>"));
        assert_eq!(a.captured_at, Some(1_600_000_000_000));
        assert_eq!(a.computed_compass_angle, Some(90.0));
        assert_eq!(a.original_size, Some((4032, 3024)));
        assert_eq!(m["2"], Metadata::default());
        assert!(parse_metadata(b"not parquet").is_err());
    }

    #[test]
    fn what_the_writer_names_the_reader_finds() {
        let e: ImageEntity = serde_json::from_value(serde_json::json!({
            "id": "42", "width": 4032, "height": 3024, "camera_type": "perspective",
            "captured_at": 1625000000000i64, "computed_compass_angle": 90.5,
            "make": "Apple", "model": "iPhone 12", "quality_score": 0.8,
            "creator": {"id": "7", "username": "someone"}
        }))
        .unwrap();
        let t = image_metadata(&[e], true).unwrap();
        let m = &parse_metadata(&t.to_parquet()).unwrap()["42"];
        assert_eq!(m.make.as_deref(), Some("apple"));
        assert_eq!(m.model.as_deref(), Some("iphone12"));
        assert_eq!(m.camera_type.as_deref(), Some("perspective"));
        assert_eq!(m.captured_at, Some(1_625_000_000_000));
        assert_eq!(m.computed_compass_angle, Some(90.5));
        assert_eq!(m.quality_score, Some(0.8));
        assert_eq!(m.creator.as_deref(), Some("someone"));
        assert_eq!(m.original_size, Some((4032, 3024)));
    }
}
