//! Overpass JSON reader (also OSM API 0.6 `map.json`, which has the same
//! element shape).
//!
//! Overpass answers are what a client fetches live, and `out geom` answers
//! often carry no node elements at all, only inline way and relation-member
//! geometry; this module maps both `out body` and `out geom` onto the common
//! model. A `"remark"` that reports a runtime error is an
//! [`OsmError::OverpassRemark`], never an empty map.

use std::borrow::Cow;

use serde::Deserialize;

use crate::builder::{Builder, RawRelation, RawWay};
use crate::error::{Format, Location, OsmError, Result};
use crate::model::{Bounds, LatLon, Member, MemberType, Node, OsmData, ReadOptions};
use crate::tags::Tags;

const FMT: Format = Format::OverpassJson;

#[derive(Deserialize)]
struct Doc<'a> {
    #[serde(borrow, default)]
    elements: Option<Vec<JElement<'a>>>,
    #[serde(default)]
    remark: Option<String>,
    #[serde(default)]
    bounds: Option<JBounds>,
}

#[derive(Deserialize)]
struct JBounds {
    minlat: f64,
    minlon: f64,
    maxlat: f64,
    maxlon: f64,
}

#[derive(Deserialize, Clone, Copy)]
struct JPoint {
    lat: f64,
    lon: f64,
}

#[derive(Deserialize)]
struct JElement<'a> {
    #[serde(rename = "type", borrow)]
    kind: Cow<'a, str>,
    #[serde(default)]
    id: Option<i64>,
    #[serde(default)]
    lat: Option<f64>,
    #[serde(default)]
    lon: Option<f64>,
    #[serde(default)]
    nodes: Option<Vec<i64>>,
    #[serde(default)]
    geometry: Option<Vec<Option<JPoint>>>,
    #[serde(default, borrow)]
    members: Option<Vec<JMember<'a>>>,
    #[serde(default)]
    tags: Option<Tags>,
}

#[derive(Deserialize)]
struct JMember<'a> {
    #[serde(rename = "type", borrow)]
    kind: Cow<'a, str>,
    #[serde(rename = "ref")]
    ref_id: i64,
    #[serde(default)]
    role: Option<String>,
    #[serde(default)]
    geometry: Option<Vec<Option<JPoint>>>,
}

/// Reads Overpass / OSM API JSON with default [`ReadOptions`].
pub fn read_overpass_json(bytes: &[u8]) -> Result<OsmData> {
    read_overpass_json_with(bytes, &ReadOptions::default())
}

/// Reads Overpass / OSM API JSON.
pub fn read_overpass_json_with(bytes: &[u8], options: &ReadOptions) -> Result<OsmData> {
    let body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let bom = (bytes.len() - body.len()) as u64;
    let doc: Doc<'_> = serde_json::from_slice(body).map_err(|e| json_error(body, bom, &e))?;

    if let Some(remark) = &doc.remark {
        if remark.to_ascii_lowercase().contains("runtime error") {
            return Err(OsmError::OverpassRemark(remark.trim().to_owned()));
        }
    }
    let Some(elements) = doc.elements else {
        return Err(OsmError::invalid(
            FMT,
            Location::at(0),
            "no \"elements\" array: not an Overpass/OSM JSON answer",
        ));
    };

    let mut b = Builder::new();
    if let Some(r) = doc.remark {
        b.stats.remarks.push(r.trim().to_owned());
    }
    if let Some(jb) = doc.bounds {
        let bounds = Bounds {
            min: LatLon::new(jb.minlat, jb.minlon),
            max: LatLon::new(jb.maxlat, jb.maxlon),
        };
        if !bounds.min.is_valid() || !bounds.max.is_valid() {
            return Err(OsmError::invalid(
                FMT,
                Location::default(),
                "bounds out of range",
            ));
        }
        b.bounds = Some(bounds);
    }
    b.reserve_nodes(elements.len());
    for (i, el) in elements.into_iter().enumerate() {
        add_element(&mut b, i, el)?;
    }
    Ok(b.finish(options))
}

fn geometry(
    points: Option<Vec<Option<JPoint>>>,
    kind: MemberType,
    id: i64,
) -> Result<Vec<Option<LatLon>>> {
    let points = points.unwrap_or_default();
    let mut out = Vec::with_capacity(points.len());
    for p in points {
        let p = p.map(|p| LatLon::new(p.lat, p.lon));
        if p.is_some_and(|p| !p.is_valid()) {
            return Err(invalid(kind, id, "geometry point out of range"));
        }
        out.push(p);
    }
    Ok(out)
}

fn invalid(kind: MemberType, id: i64, msg: impl Into<String>) -> OsmError {
    OsmError::invalid(FMT, Location::element(kind, id, None), msg)
}

fn add_element(b: &mut Builder, index: usize, el: JElement<'_>) -> Result<()> {
    let Some(kind) = MemberType::parse(&el.kind) else {
        // Overpass `area`, `count`, `timeline`, … elements.
        b.stats.skipped_elements += 1;
        return Ok(());
    };
    let Some(id) = el.id else {
        return Err(OsmError::invalid(
            FMT,
            Location::default(),
            format!("element #{index} ({kind}) has no id"),
        ));
    };
    let tags = el.tags.unwrap_or_default();
    match kind {
        MemberType::Node => {
            let (Some(lat), Some(lon)) = (el.lat, el.lon) else {
                return Err(invalid(kind, id, "node without lat/lon"));
            };
            let pos = LatLon::new(lat, lon);
            if !pos.is_valid() {
                return Err(invalid(
                    kind,
                    id,
                    format!("coordinates out of range: {lat}, {lon}"),
                ));
            }
            b.add_node(Node { id, pos, tags });
        }
        MemberType::Way => {
            let refs = el.nodes.unwrap_or_default();
            let geom = geometry(el.geometry, kind, id)?;
            if !refs.is_empty() && !geom.is_empty() && geom.len() != refs.len() {
                return Err(invalid(
                    kind,
                    id,
                    format!("{} node ids but {} geometry points", refs.len(), geom.len()),
                ));
            }
            b.add_way(RawWay {
                id,
                refs,
                geom,
                tags,
            });
        }
        MemberType::Relation => {
            let jm = el.members.unwrap_or_default();
            let mut members = Vec::with_capacity(jm.len());
            let mut member_geom = Vec::new();
            for m in jm {
                let Some(mkind) = MemberType::parse(&m.kind) else {
                    return Err(invalid(
                        kind,
                        id,
                        format!("member of unknown type {:?}", m.kind),
                    ));
                };
                if mkind == MemberType::Way && m.geometry.is_some() {
                    member_geom.push((members.len(), geometry(m.geometry, kind, id)?));
                }
                members.push(Member {
                    kind: mkind,
                    ref_id: m.ref_id,
                    role: m.role.unwrap_or_default(),
                });
            }
            b.add_relation(RawRelation {
                id,
                members,
                member_geom,
                tags,
            });
        }
    }
    Ok(())
}

/// Turns serde_json's line/column into a byte offset and picks the variant.
fn json_error(body: &[u8], base: u64, e: &serde_json::Error) -> OsmError {
    let offset = base + line_col_to_offset(body, e.line(), e.column()) as u64;
    let message = e.to_string();
    match e.classify() {
        serde_json::error::Category::Eof => OsmError::Truncated {
            format: FMT,
            offset,
            message,
        },
        serde_json::error::Category::Data => OsmError::invalid(FMT, Location::at(offset), message),
        _ => OsmError::Syntax {
            format: FMT,
            offset,
            message,
        },
    }
}

fn line_col_to_offset(body: &[u8], line: usize, column: usize) -> usize {
    let mut start = 0usize;
    if line > 1 {
        let mut seen = 1usize;
        for (i, &c) in body.iter().enumerate() {
            if c == b'\n' {
                seen += 1;
                if seen == line {
                    start = i + 1;
                    break;
                }
            }
        }
    }
    (start + column.saturating_sub(1)).min(body.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_from_line_col() {
        let s = b"ab\ncd\nef";
        assert_eq!(line_col_to_offset(s, 1, 1), 0);
        assert_eq!(line_col_to_offset(s, 2, 2), 4);
        assert_eq!(line_col_to_offset(s, 3, 1), 6);
        assert_eq!(line_col_to_offset(s, 9, 9), 8);
    }
}
