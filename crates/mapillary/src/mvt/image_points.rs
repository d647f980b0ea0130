//! The image points of Mapillary's coverage tiles: the `image` layer's
//! features read into typed [`ImagePoint`]s, features without a usable id
//! reported rather than dropped, and the duplicates of tile buffers
//! removed as MIA removes them.

use crate::tiles::Tile;

use super::decode::decode_tile;
use super::error::MvtError;
use super::geometry::Geometry;
use super::layer::{Layer, PropValue};

/// The MVT layer holding one point per image (zoom 14 only).
pub const IMAGE_LAYER: &str = "image";
/// The MVT layer holding one line per sequence (zooms 6–14).
pub const SEQUENCE_LAYER: &str = "sequence";

/// One image from the `image` layer of a coverage tile.
#[derive(Debug, Clone, PartialEq)]
pub struct ImagePoint {
    /// Image id, as the string the Graph API uses (tiles store it as an int;
    /// MIA casts it with `str`).
    pub id: String,
    /// Longitude (original GPS, quantised to the tile grid).
    pub lon: f64,
    /// Latitude.
    pub lat: f64,
    /// Capture time, ms since the Unix epoch.
    pub captured_at: Option<i64>,
    /// Original compass angle, degrees clockwise from north.
    pub compass_angle: Option<f64>,
    /// Whether the image is a panorama.
    pub is_pano: Option<bool>,
    /// The sequence the image belongs to.
    pub sequence_id: Option<String>,
    /// The uploader's id, where the tile carries one.
    pub creator_id: Option<String>,
    /// The organisation, where the tile carries one (MIA drops this column).
    pub organization_id: Option<String>,
    /// Every other property, in tile order.
    pub extra: Vec<(String, PropValue)>,
}

/// An id property as the Graph API writes ids: a non-negative integer
/// or an alphanumeric string.
fn id_string(v: &PropValue) -> Option<String> {
    match v {
        PropValue::Int(i) | PropValue::Sint(i) if *i >= 0 => Some(i.to_string()),
        PropValue::Uint(u) => Some(u.to_string()),
        PropValue::String(s) if !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric()) => {
            Some(s.clone())
        }
        _ => None,
    }
}

impl ImagePoint {
    /// Reads feature `index` of an `image` layer of `tile`. A point feature
    /// with several points (not seen in Mapillary tiles) uses its first.
    pub fn from_feature(layer: &Layer, tile: Tile, index: usize) -> Result<Self, MvtError> {
        let bad = |key: &'static str, message: String| MvtError::ImageProperty {
            feature: index,
            key,
            message,
        };
        let Some(f) = layer.features.get(index) else {
            return Err(bad("geometry", "no such feature".into()));
        };
        let p = match &f.geometry {
            Geometry::Points(p) if !p.is_empty() => p[0],
            other => return Err(bad("geometry", format!("is not a point: {other:?}"))),
        };
        let [lon, lat] = layer.to_lonlat(tile, p);
        let mut pt = ImagePoint {
            id: String::new(),
            lon,
            lat,
            captured_at: None,
            compass_angle: None,
            is_pano: None,
            sequence_id: None,
            creator_id: None,
            organization_id: None,
            extra: Vec::new(),
        };
        // The id first, so that an unusable id is what gets reported.
        let id = layer
            .property(f, "id")
            .ok_or_else(|| bad("id", "is missing".into()))?;
        pt.id = id_string(id)
            .ok_or_else(|| bad("id", format!("is not a non-negative integer id: {id:?}")))?;
        for (key, v) in layer.properties(f) {
            let typed = |k: &'static str, ok: bool| {
                if ok {
                    Ok(())
                } else {
                    Err(bad(k, format!("has an unexpected value {v:?}")))
                }
            };
            match key {
                "id" => {}
                "captured_at" => {
                    pt.captured_at = v.as_i64();
                    typed("captured_at", pt.captured_at.is_some())?;
                }
                "compass_angle" => {
                    pt.compass_angle = v.as_f64();
                    typed("compass_angle", pt.compass_angle.is_some())?;
                }
                "is_pano" => {
                    pt.is_pano = v.as_bool();
                    typed("is_pano", pt.is_pano.is_some())?;
                }
                "sequence_id" => {
                    pt.sequence_id = v.as_str().map(str::to_owned);
                    typed("sequence_id", pt.sequence_id.is_some())?;
                }
                "creator_id" => {
                    pt.creator_id = id_string(v);
                    typed("creator_id", pt.creator_id.is_some())?;
                }
                "organization_id" => {
                    pt.organization_id = id_string(v);
                    typed("organization_id", pt.organization_id.is_some())?;
                }
                other => pt.extra.push((other.to_owned(), v.clone())),
            }
        }
        Ok(pt)
    }
}

/// The image points of one `image` layer, and the features that could not
/// be read as one.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImagePoints {
    /// Readable image points, in tile order.
    pub points: Vec<ImagePoint>,
    /// One error per unreadable feature (each names the feature and key).
    pub rejected: Vec<MvtError>,
}

impl ImagePoints {
    /// Reads every feature of `layer` (the `image` layer of `tile`).
    pub fn from_layer(layer: &Layer, tile: Tile) -> Self {
        let mut out = ImagePoints::default();
        for i in 0..layer.features.len() {
            match ImagePoint::from_feature(layer, tile, i) {
                Ok(p) => out.points.push(p),
                Err(e) => out.rejected.push(e),
            }
        }
        out
    }

    /// Decodes `bytes` as the coverage tile `tile` and reads its `image`
    /// layer; a tile without that layer has no points.
    pub fn from_tile_bytes(bytes: &[u8], tile: Tile) -> Result<Self, MvtError> {
        let vt = decode_tile(bytes)?;
        Ok(vt
            .layer(IMAGE_LAYER)
            .map(|l| ImagePoints::from_layer(l, tile))
            .unwrap_or_default())
    }
}

/// Drops repeated image ids, keeping the first occurrence (MIA's
/// `drop_duplicates(subset="id")`: tile buffers put edge images in two tiles).
pub fn dedup_image_points(points: Vec<ImagePoint>) -> Vec<ImagePoint> {
    let mut seen = std::collections::HashSet::new();
    points
        .into_iter()
        .filter(|p| seen.insert(p.id.clone()))
        .collect()
}
