//! The static dataset site: everything `mapit site` writes, rendered from
//! data by pure functions, and the policy of writing it.
//!
//! The site is plain files (HTML, CSS, two scripts, JPEG/PNG/SVG pictures)
//! with no server-side code, so it can be hosted anywhere, GitHub Pages, a
//! bucket or `file://`. Keeping the rendering free of I/O lets the tests
//! check pages, charts and page sizes for a million-image dataset without
//! writing a million files. What a run writes, keeps and removes (the
//! ownership marker, freshness, incremental rewrites, the sweep of stale
//! files) is [`publish`]'s, over a file system the caller gives; finding
//! the dataset's files, parallelism and the real, atomic writes are the
//! CLI's (`crates/cli/src/site_cmd.rs`).
//!
//! What goes where:
//!
//! - [`dataset`]: a [`dataset::Sample`] as the pages show it, from the
//!   types `mapit-dataset` reads MIA's files into;
//! - [`publish`]: a run into an output directory, place by place: which
//!   directory is the site's, which places are unchanged since the last
//!   run, which pictures to remake, which pages to rewrite, what to sweep;
//!   [`publish::PlacePlan`], a place's files, and [`publish::SitePages`],
//!   the site-wide ones;
//! - [`images`]: thumbnails (JPEG decode, area-average downscale with
//!   [`mapit_photo::resample`], JPEG encode) and mask pictures in the one
//!   palette ([`mapit_core::BevClass::color`]), as RGBA or palette PNGs;
//! - [`pages`]: the four kinds of HTML page (overview, map, galleries, one
//!   per sample), each a body inside the shared [`layout`] (head with the
//!   Content-Security-Policy of [`config`], navigation, footer with the
//!   attribution); [`charts`] draws the overview's [`summary`];
//! - [`urls`]: where every page and picture lives, and the links between
//!   them (all relative); [`splits`]: the splits' order and colours;
//! - [`svg`]: bar charts and the position plot, as SVG text;
//! - [`mapdata`]: the per-place point files the map script reads, tiled
//!   for a big place;
//! - [`assets`]: the stylesheet, the map script and the vendored MapLibre
//!   GL JS, embedded so the binary alone can build a site;
//! - [`paginate`], [`escape`]: the arithmetic and the escaping everything
//!   above relies on.
//!
//! Dependencies run one way, top to bottom: `publish`; `pages`; `charts`;
//! `layout`; `summary`, `urls`, `assets`; `config`, `splits`; `dataset`,
//! `escape`, `paginate`, `svg`, `mapdata`, `images`; `error`. No module uses
//! one above it.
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
//!                                     (linking the dataset: thumb.jpg, mask.png, vis.png)
//! data/points-<place>.js, data/plot-<place>.svg
//! data/points-<place>/<n>.js          a big place's point tiles
//! assets/site.css, assets/map.js, assets/vendor/maplibre-gl/…
//! app/…                               the browser app, where `mapit site --app` copies it in
//! _headers                            with the app: its COOP/COEP for `/app/*` (Netlify, Cloudflare Pages)
//! .mapit-site, .mapit-site-state.json the ownership marker, what the last run made
//! ```
#![warn(missing_docs)]

pub mod assets;
pub mod charts;
pub mod config;
pub mod dataset;
mod error;
pub mod escape;
pub mod images;
pub mod layout;
pub mod mapdata;
pub mod pages;
pub mod paginate;
pub mod publish;
pub mod splits;
pub mod summary;
pub mod svg;
pub mod urls;

pub use config::{SiteConfig, TileSource};
pub use error::SiteError;
