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
//! - [`dataset`]: a [`dataset::Sample`] as the pages show it, from the
//!   types `mapit-dataset` reads MIA's files into;
//! - [`images`]: thumbnails (JPEG decode, area-average downscale, JPEG
//!   encode) and mask pictures in the one palette ([`mapit_core::BevClass::color`]);
//! - [`pages`]: the four kinds of HTML page (overview, map, galleries, one
//!   per sample), each a body inside the shared [`layout`] (head with the
//!   Content-Security-Policy of [`config`], navigation, footer with the
//!   attribution); [`charts`] draws the overview's [`summary`];
//! - [`urls`]: where every page and picture lives, and the links between
//!   them (all relative); [`splits`]: the splits' order and colours;
//! - [`svg`]: bar charts and the position plot, as SVG text;
//! - [`mapdata`]: the per-place point files the map script reads;
//! - [`assets`]: the stylesheet, the map script and the vendored MapLibre
//!   GL JS, embedded so the binary alone can build a site;
//! - [`paginate`], [`escape`]: the arithmetic and the escaping everything
//!   above relies on.
//!
//! Dependencies run one way, top to bottom: `pages`; `charts`; `layout`;
//! `summary`, `urls`, `assets`; `config`, `splits`; `dataset`, `escape`,
//! `paginate`, `svg`. No module uses one above it.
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
//! app/…                               the browser app, where `mapit site --app` copies it in
//! ```
#![warn(missing_docs)]

pub mod assets;
pub mod charts;
pub mod config;
pub mod dataset;
pub mod escape;
pub mod images;
pub mod layout;
pub mod mapdata;
pub mod pages;
pub mod paginate;
pub mod splits;
pub mod summary;
pub mod svg;
pub mod urls;

pub use config::{SiteConfig, TileSource};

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
    /// A mask of the wrong size for its picture.
    #[error("mask: {0}")]
    Mask(String),
}
