//! Mapbox Vector Tile v2 decoding, and the image points of Mapillary's
//! coverage tiles.
//!
//! [`decode_tile`] turns the raw bytes of one tile (not gzipped; an HTTP
//! client undoes `Content-Encoding`) into [`Layer`]s of [`Feature`]s, each
//! with its geometry in tile-local integer coordinates and its properties as
//! indices into the layer's key and [`PropValue`] tables. The wire format is
//! read with [`mapit_core::wire`].
//!
//! **Coordinates.** Tile-local `(px, py)` has its origin at the tile's
//! north-west corner, x east and **y down (south)**, in units of
//! `1/extent` of the tile (4096 for Mapillary). This is the convention MIA
//! uses (`mapbox_vector_tile.decode(..., y_coord_down=True)`, i.e. no flip)
//! and [`Layer::to_lonlat`] converts exactly as `vt2geojson` does:
//! `size = extent·2^z`, `lon = (px + extent·x)·360/size − 180`,
//! `lat = 360/π·atan(exp((180 − (py + extent·y)·360/size)·π/180)) − 90`.
//! Features in the tile buffer have coordinates just outside `0..extent`,
//! which is why one image can appear in two neighbouring tiles
//! ([`dedup_image_points`]).
//!
//! **Image points.** [`ImagePoints::from_layer`] reads the `image` layer of a
//! coverage tile into typed [`ImagePoint`]s (`id`, `captured_at`,
//! `compass_angle`, `is_pano`, `sequence_id`, `creator_id`,
//! `organization_id`, anything else in [`ImagePoint::extra`]); features
//! without a usable `id` are reported, not dropped silently.
//!
//! One module per job, each using only those listed after it:
//! `image_points` (Mapillary's `image` layer as typed points), `decode`
//! (the tile, layer, value and feature messages), `layer` (the decoded
//! tile and its property tables, `vt2geojson`'s projection), `geometry`
//! (geometry types and the command stream) and `error` ([`MvtError`]).

mod decode;
mod error;
mod geometry;
mod image_points;
mod layer;

pub use decode::decode_tile;
pub use error::MvtError;
pub use geometry::{GeomType, Geometry};
pub use image_points::{dedup_image_points, ImagePoint, ImagePoints, IMAGE_LAYER, SEQUENCE_LAYER};
pub use layer::{tile_to_lonlat, Feature, Layer, PropValue, VectorTile};
