//! The BEV semantic-mask renderer: OSM in, MIA-compatible masks out.
//!
//! The pieces meet in this order:
//!
//! 1. A [`Style`] (TOML, see `styles/`) says which OSM tags become which
//!    class and how wide they are drawn.
//! 2. [`Scene::build`] applies it once to a city's [`mapit_osm::OsmData`]:
//!    every element becomes classed [`Shape`]s, stroke outlines included, in
//!    the scene pixels of one local metric frame.
//! 3. [`BevRenderer`] indexes the shapes on a grid; for each [`Pose`] it
//!    fills the nearby shapes into one anti-aliased tiny-skia mask per class
//!    under the pose's transform ([`camera::Placement`]), keeps every touched
//!    pixel, and applies the style's class subtractions, giving a
//!    [`BevMask`].
//! 4. [`visibility_mask`] ray-casts the building channel into the
//!    visibility ("flood") mask; [`preview`] draws a mask with its legend.
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use mapit_bev::{BevRenderer, Style};
//! let osm = br#"<osm version="0.6">
//!   <node id="1" lat="60.0" lon="24.999"/><node id="2" lat="60.0" lon="25.001"/>
//!   <way id="3"><nd ref="1"/><nd ref="2"/><tag k="highway" v="residential"/></way>
//! </osm>"#;
//! let data = mapit_osm::read_osm_xml(osm)?;
//! let renderer = BevRenderer::new(&data, Style::builtin("mapit")?, None)?;
//! let pose = mapit_core::Pose { id: "a".into(), lat: 60.0, lon: 25.0, heading: 90.0 };
//! let mask = renderer.render(&pose)?;
//! assert!(mask.get(50, 112, mapit_core::BevClass::Road)); // the road runs ahead
//! # Ok(()) }
//! ```
//!
//! Nothing here does I/O; the crate builds for `wasm32-unknown-unknown`.
#![warn(missing_docs)]

pub mod camera;
pub mod coverage;
pub mod geometry;
pub mod index;
pub mod preview;
pub mod render;
pub mod scene;
pub mod style;
pub mod tags;
pub mod visibility;

pub use mapit_core::{BevMask, Pose};
pub use render::{BevRenderer, CityError, Rasterizer, RenderError, Scratch};
pub use scene::{Scene, SceneStats, Shape};
pub use style::{DrivingSide, Options, Style, StyleError};
pub use visibility::visibility_mask;
