//! Slippy-map (Web Mercator XYZ) tile math, as `mercantile` 1.2.1 computes it.
//!
//! MIA finds a place's images by fetching every z14 coverage tile that the
//! place's bounding box touches ([`tiles_in_bbox`], bit-for-bit the tile set
//! of `mercantile.tiles(w, s, e, n, zooms=14)`, including its antimeridian
//! split, its clamping to ±85.051129° and its `1e-11` corner nudges). For a
//! city outline it is better to fetch only the tiles that the outline itself
//! touches ([`tiles_in_polygons`]) and to clip the
//! points to it ([`Polygon::contains`], shapely's strict `contains_xy`).
//!
//! Coordinates are `[lon, lat]` degrees (GeoJSON order). Polygon edges are
//! straight lines in lon/lat, as GeoJSON and shapely treat them; polygons are
//! not wrapped across the antimeridian.
//!
//! One module per job, each using only those listed after it: `cover`
//! (the tiles a box or an outline touches), `polygon` (outlines, from
//! GeoJSON, and the strict point test), `tile` (one tile: mercantile's
//! projection, bounds and MIA's key), `bbox` (lon/lat boxes), `error`
//! ([`TileError`]) and `limits` (the zooms and counts accepted).

mod bbox;
mod cover;
mod error;
mod limits;
mod polygon;
mod tile;

pub use bbox::Bbox;
pub use cover::{tiles_in_bbox, tiles_in_polygons};
pub use error::TileError;
pub use limits::{COVERAGE_ZOOM, MAX_TILES, MAX_ZOOM};
pub use polygon::Polygon;
pub use tile::Tile;
