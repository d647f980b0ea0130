//! OpenStreetMap readers for mapit.
//!
//! This crate turns OSM data bytes into one in-memory model, [`OsmData`], and
//! assembles multipolygon relations into rings for the BEV renderer. It does
//! no I/O (readers take `&[u8]`) and builds for `wasm32-unknown-unknown`.
//!
//! # How the pieces meet
//!
//! - **Readers** decode one format each: [`read_osm_xml`] (OSM API 0.6 `/map`
//!   answers and Overpass XML), [`read_overpass_json`] (Overpass `out body` /
//!   `out geom` and OSM API `map.json`) and [`read_pbf`] (OSM PBF extracts).
//!   [`detect_format`] sniffs the format and [`read_any`] dispatches. The
//!   `*_with` variants take [`ReadOptions`].
//! - All readers feed the same assembly step, so they agree on policy:
//!   duplicate ids keep the last element, ways referencing absent nodes are
//!   skipped and counted in [`LoadStats`], Overpass `out geom` geometry
//!   without node ids gets synthetic ids ([`is_synthetic_node_id`]).
//! - **The model**: [`OsmData`] holds [`Node`]s, [`Way`]s (with node ids *and*
//!   resolved [`LatLon`] coordinates), [`Relation`]s (with [`Member`]s), the
//!   declared [`Bounds`] and the [`LoadStats`]; lookups by id are O(1).
//!   Every element carries [`Tags`].
//! - **Multipolygons**: [`assemble_multipolygon`] takes a [`Relation`] and the
//!   [`OsmData`] it came with and glues its `outer`/`inner` member ways into
//!   [`Ring`]s of a [`Multipolygon`], counting members that are missing.
//! - **Errors**: every failure is an [`OsmError`] naming the element and/or
//!   byte offset; an Overpass runtime-error remark is
//!   [`OsmError::OverpassRemark`]. Bad input never panics.
//!
//! ```
//! let xml = br#"<osm version="0.6">
//!   <node id="1" lat="52.5" lon="13.4"/>
//!   <node id="2" lat="52.6" lon="13.4"/>
//!   <way id="10"><nd ref="1"/><nd ref="2"/><tag k="highway" v="footway"/></way>
//! </osm>"#;
//! let data = mapit_osm::read_any(xml).unwrap();
//! let way = data.way(10).unwrap();
//! assert_eq!(way.tags.get("highway"), Some("footway"));
//! assert_eq!(way.coords[1], mapit_osm::LatLon::new(52.6, 13.4));
//! ```

#![warn(missing_docs)]

mod builder;
pub mod error;
mod json;
pub mod model;
pub mod multipolygon;
pub mod nominatim;
pub mod overpass;
mod pbf;
pub mod tags;
mod xml;

pub use error::{Format, Location, OsmError, Result};
pub use json::{read_overpass_json, read_overpass_json_with};
pub use model::{
    is_synthetic_node_id, same_vertex, Bounds, LatLon, LoadStats, Member, MemberType, Node,
    OsmData, ReadOptions, Relation, Way, SYNTHETIC_NODE_ID_BASE,
};
pub use multipolygon::{assemble_multipolygon, glue_ways, Multipolygon, Ring};
pub use pbf::{read_pbf, read_pbf_with};
pub use tags::Tags;
pub use xml::{read_osm_xml, read_osm_xml_with};

/// Guesses the format from the first bytes: after an optional UTF-8 BOM and
/// whitespace, `<` means XML and `{` means JSON; otherwise PBF if the bytes
/// start with a plausible 4-byte big-endian BlobHeader length followed by
/// the header's `type` field set to `"OSMHeader"`.
pub fn detect_format(bytes: &[u8]) -> Option<Format> {
    if pbf::looks_like_pbf(bytes) {
        return Some(Format::Pbf);
    }
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    match text.iter().find(|b| !b.is_ascii_whitespace()) {
        Some(b'<') => Some(Format::OsmXml),
        Some(b'{') => Some(Format::OverpassJson),
        _ => None,
    }
}

/// Reads any supported format with default [`ReadOptions`].
pub fn read_any(bytes: &[u8]) -> Result<OsmData> {
    read_any_with(bytes, &ReadOptions::default())
}

/// Reads any supported format, chosen by [`detect_format`].
pub fn read_any_with(bytes: &[u8], options: &ReadOptions) -> Result<OsmData> {
    match detect_format(bytes) {
        Some(Format::OsmXml) => read_osm_xml_with(bytes, options),
        Some(Format::OverpassJson) => read_overpass_json_with(bytes, options),
        Some(Format::Pbf) => read_pbf_with(bytes, options),
        None => Err(OsmError::UnknownFormat(error::preview(bytes))),
    }
}
