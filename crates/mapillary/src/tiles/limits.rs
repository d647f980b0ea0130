//! The zooms and tile counts the tile math works with: Mapillary's
//! coverage zoom, and the bounds past which a request is an error rather
//! than an overflow or an out-of-memory.

/// The zoom of Mapillary's `image` layer in the coverage tiles.
pub const COVERAGE_ZOOM: u8 = 14;

/// The largest zoom accepted (tile numbers must fit in `u32`).
pub const MAX_ZOOM: u8 = 28;

/// The most tiles one call returns; a larger area is an error, not an
/// out-of-memory.
pub const MAX_TILES: usize = 1 << 20;
