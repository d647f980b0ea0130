//! The static dataset site: everything `mapit site` writes, rendered from
//! data by pure functions.
//!
//! The site is plain files (HTML, CSS, two scripts, JPEG/PNG/SVG pictures)
//! with no server-side code, so it can be hosted anywhere, GitHub Pages, a
//! bucket or `file://`. Keeping the rendering free of I/O lets the tests
//! check pages, charts and page sizes for a million-image dataset without
//! writing a million files, and leaves the file walking, parallelism and
//! atomic writes to the CLI (`crates/cli/src/site_cmd.rs`).
//!
//! What goes where:
//!
//! - [`dataset`]: MIA's dataset files (bytes of `dump.json`, the split file,
//!   the metadata Parquet, the `.npy` masks) into [`dataset::Sample`]s;
//! - [`images`]: thumbnails (JPEG decode, area-average downscale, JPEG
//!   encode) and mask pictures in the one palette ([`mapit_core::BevClass::color`]);
//! - [`pages`]: the HTML pages (overview, map, galleries, one per sample),
//!   their shared layout, footer and Content-Security-Policy;
//! - [`svg`]: bar charts and the position plot, as SVG text;
//! - [`mapdata`]: the per-place point files the map script reads;
//! - [`assets`]: the stylesheet, the map script and the vendored MapLibre
//!   GL JS, embedded so the binary alone can build a site;
//! - [`paginate`], [`escape`]: the arithmetic and the escaping everything
//!   above relies on.
//!
//! Output layout, relative to the site root (every name from the data
//! passes through [`escape::slug`]):
//!
//! ```text
//! index.html                          overview: tables and charts of `mapit stats`
//! map.html                            all images by split (MapLibre; SVG fallback)
//! gallery/<place>/<split>/<n>.html    [`paginate::DEFAULT_PER_PAGE`] pairs a page
//! samples/<place>/<id>.html           one pair: photo, masks, metadata, links
//! img/<place>/<id>.{thumb.jpg,photo.jpg,mask.png,preview.png,vis.png}
//! data/points-<place>.js, data/plot-<place>.svg
//! assets/site.css, assets/map.js, assets/vendor/maplibre-gl/…
//! ```
#![warn(missing_docs)]

pub mod assets;
pub mod dataset;
pub mod escape;
pub mod images;
pub mod mapdata;
pub mod pages;
pub mod paginate;
pub mod svg;

pub use pages::{SiteConfig, TileSource, APP_URL_TEMPLATE};

/// What can go wrong turning a dataset's bytes into a site. None of these
/// names a file: the caller knows which file it passed in and says so.
#[derive(Debug, thiserror::Error)]
pub enum SiteError {
    /// A JPEG that does not decode.
    #[error("JPEG does not decode: {0}")]
    JpegDecode(String),
    /// A picture whose size cannot be right (zero, or data of the wrong
    /// length).
    #[error("image of {width}×{height} pixels with {bytes} bytes of RGB data")]
    ImageSize {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// Bytes of pixel data.
        bytes: usize,
    },
    /// The JPEG encoder refused the picture.
    #[error("JPEG encoding failed: {0}")]
    JpegEncode(String),
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    PngEncode(String),
    /// A JSON file that does not parse, or does not have the expected shape.
    #[error("{what}: {message}")]
    Json {
        /// Which kind of file (`dump.json`, `split file`).
        what: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A `.npy` mask that does not decode or has the wrong dtype or shape.
    #[error("mask: {0}")]
    Mask(String),
    /// A Parquet file that does not read.
    #[error("metadata table: {0}")]
    Table(#[from] mapit_table::TableError),
}
