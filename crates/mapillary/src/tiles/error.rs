//! A bad tile request: a position, zoom, tile, box or outline that cannot
//! be used, or an area too large, each naming the offending value.

use super::limits::MAX_ZOOM;

/// A bad tile request; each variant names the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TileError {
    /// A longitude or latitude is NaN/infinite, or the latitude is a pole.
    #[error("invalid position lon={lon}, lat={lat}: coordinates must be finite and |lat| < 90")]
    InvalidPosition {
        /// The longitude given.
        lon: f64,
        /// The latitude given.
        lat: f64,
    },
    /// The zoom is above [`MAX_ZOOM`].
    #[error("zoom {0} is above the maximum {MAX_ZOOM}")]
    InvalidZoom(u8),
    /// Tile numbers outside `0..2^z`.
    #[error("tile {z}/{x}/{y} does not exist (x and y must be below 2^{z})")]
    InvalidTile {
        /// Zoom.
        z: u8,
        /// Column.
        x: u32,
        /// Row.
        y: u32,
    },
    /// A bounding box with a NaN, a south above its north, or a bad string.
    #[error("invalid bounding box {0}")]
    InvalidBbox(String),
    /// A polygon ring with fewer than three distinct vertices or a bad vertex.
    #[error("polygon {polygon} ring {ring}: {message}")]
    InvalidPolygon {
        /// Index of the polygon in the input.
        polygon: usize,
        /// Index of the ring (0 = exterior).
        ring: usize,
        /// What is wrong.
        message: String,
    },
    /// GeoJSON that is not a Polygon, MultiPolygon, Feature or FeatureCollection of them.
    #[error("unsupported GeoJSON: {0}")]
    Geojson(String),
    /// The area covers more than [`MAX_TILES`](super::MAX_TILES) tiles.
    #[error("{count} tiles exceed the limit of {limit}")]
    TooManyTiles {
        /// How many tiles the area covers.
        count: u64,
        /// [`MAX_TILES`](super::MAX_TILES).
        limit: usize,
    },
}
