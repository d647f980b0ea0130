//! OSM XML reader (OSM API 0.6 `/map` answers and Overpass XML).
//!
//! A streaming pass over quick-xml events, without a DOM: a city-sized file
//! is read in one go with allocation only for tag strings and id vectors.
//! It understands `<bounds>`, `<node>`, `<way>` (`<nd ref>` and Overpass
//! `out geom` `<nd ref lat lon>`), `<relation>` (including `<member>` with
//! nested `<nd lat lon>` geometry), skips `<note>`, `<meta>` and unknown
//! elements, and turns an Overpass runtime-error `<remark>` into
//! [`OsmError::OverpassRemark`].

use std::borrow::Cow;

use quick_xml::escape::resolve_predefined_entity;
use quick_xml::events::attributes::{Attribute, Attributes};
use quick_xml::events::{BytesStart, Event};
use quick_xml::{Reader, XmlVersion};

use crate::builder::{Builder, RawRelation, RawWay};
use crate::error::{Format, Location, OsmError, Result};
use crate::model::{Bounds, LatLon, Member, MemberType, Node, OsmData, ReadOptions};
use crate::tags::Tags;

const FMT: Format = Format::OsmXml;

/// Reads OSM XML with default [`ReadOptions`].
pub fn read_osm_xml(bytes: &[u8]) -> Result<OsmData> {
    read_osm_xml_with(bytes, &ReadOptions::default())
}

/// Reads OSM XML.
pub fn read_osm_xml_with(bytes: &[u8], options: &ReadOptions) -> Result<OsmData> {
    let mut p = XmlParser::new();
    let mut reader = Reader::from_reader(bytes);
    loop {
        let start = reader.buffer_position();
        let event = reader.read_event().map_err(|e| OsmError::Syntax {
            format: FMT,
            offset: reader.error_position(),
            message: xml_message(&e),
        })?;
        match event {
            Event::Start(e) => p.open(&e, start)?,
            Event::Empty(e) => {
                p.open(&e, start)?;
                p.close(start)?;
            }
            Event::End(_) => p.close(start)?,
            Event::Text(t) => {
                if let Some(text) = p.remark.as_mut() {
                    text.push_str(&t.xml10_content());
                } else if p.stack.is_empty() && !t.xml10_content().trim().is_empty() {
                    return Err(syntax(start, "text outside the root element"));
                }
            }
            Event::CData(t) => {
                if let Some(text) = p.remark.as_mut() {
                    text.push_str(&t.xml10_content());
                }
            }
            Event::GeneralRef(r) => {
                if let Some(text) = p.remark.as_mut() {
                    let ch = r
                        .resolve_char_ref()
                        .map_err(|e| syntax(start, e.to_string()))?;
                    match ch {
                        Some(c) => text.push(c),
                        None => {
                            let name = r.xml10_content();
                            match resolve_predefined_entity(&name) {
                                Some(s) => text.push_str(s),
                                None => {
                                    return Err(syntax(start, format!("unknown entity &{name};")))
                                }
                            }
                        }
                    }
                }
            }
            Event::Eof => {
                let end = reader.buffer_position();
                return p.finish(end, options);
            }
            Event::Decl(_) | Event::PI(_) | Event::Comment(_) | Event::DocType(_) => {}
        }
    }
}

/// quick-xml's message without its own "syntax error: " prefix.
fn xml_message(e: &quick_xml::Error) -> String {
    let m = e.to_string();
    m.strip_prefix("syntax error: ")
        .map(str::to_owned)
        .unwrap_or(m)
}

fn syntax(offset: u64, message: impl Into<String>) -> OsmError {
    OsmError::Syntax {
        format: FMT,
        offset,
        message: message.into(),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Elem {
    Osm,
    Node,
    Way,
    Relation,
    Member,
    Remark,
    Other,
}

impl Elem {
    fn name(self) -> &'static str {
        match self {
            Elem::Osm => "<osm>",
            Elem::Node => "<node>",
            Elem::Way => "<way>",
            Elem::Relation => "<relation>",
            Elem::Member => "<member>",
            Elem::Remark => "<remark>",
            Elem::Other => "element",
        }
    }
}

struct XmlParser {
    builder: Builder,
    stack: Vec<Elem>,
    root_done: bool,
    node: Option<Node>,
    way: Option<RawWay>,
    relation: Option<RawRelation>,
    /// Offset of the current top-level element, for errors.
    element_offset: u64,
    remark: Option<String>,
}

/// The attributes of `e`, without quick-xml's duplicate-name check (a
/// repeated attribute simply overrides; this saves a scan per attribute).
fn attrs<'b>(e: &'b BytesStart<'_>) -> Attributes<'b> {
    let mut a = e.attributes();
    a.with_checks(false);
    a
}

/// Parses an integer attribute value without allocating.
fn parse_i64(v: &str) -> Option<i64> {
    v.trim().parse().ok()
}

fn parse_f64(v: &str) -> Option<f64> {
    let x: f64 = v.trim().parse().ok()?;
    x.is_finite().then_some(x)
}

impl XmlParser {
    fn new() -> Self {
        XmlParser {
            builder: Builder::new(),
            stack: Vec::with_capacity(8),
            root_done: false,
            node: None,
            way: None,
            relation: None,
            element_offset: 0,
            remark: None,
        }
    }

    /// The element whose content is being read, for error locations.
    fn current(&self) -> Option<(MemberType, i64)> {
        if let Some(n) = &self.node {
            Some((MemberType::Node, n.id))
        } else if let Some(w) = &self.way {
            Some((MemberType::Way, w.id))
        } else {
            self.relation.as_ref().map(|r| (MemberType::Relation, r.id))
        }
    }

    fn invalid(
        &self,
        element: Option<(MemberType, i64)>,
        offset: u64,
        msg: impl Into<String>,
    ) -> OsmError {
        OsmError::invalid(
            FMT,
            Location {
                element,
                offset: Some(offset),
            },
            msg,
        )
    }

    fn attr_err(&self, offset: u64, e: impl std::fmt::Display) -> OsmError {
        match self.current() {
            Some(el) => self.invalid(Some(el), offset, format!("bad attribute: {e}")),
            None => syntax(offset, format!("bad attribute: {e}")),
        }
    }

    fn open(&mut self, e: &BytesStart<'_>, offset: u64) -> Result<()> {
        let parent = self.stack.last().copied();
        let name = e.name();
        let name = name.as_ref();
        let elem = match parent {
            None => {
                if self.root_done {
                    return Err(syntax(offset, "a second root element after </osm>"));
                }
                if name != "osm" {
                    return Err(syntax(
                        offset,
                        format!("the root element is <{}>, expected <osm>", name),
                    ));
                }
                Elem::Osm
            }
            Some(Elem::Osm) => {
                self.element_offset = offset;
                match name {
                    "node" => {
                        self.node = Some(self.read_node(e, offset)?);
                        Elem::Node
                    }
                    "way" => {
                        let id = self.read_id(e, MemberType::Way, offset)?;
                        self.way = Some(RawWay {
                            id,
                            ..Default::default()
                        });
                        Elem::Way
                    }
                    "relation" => {
                        let id = self.read_id(e, MemberType::Relation, offset)?;
                        self.relation = Some(RawRelation {
                            id,
                            ..Default::default()
                        });
                        Elem::Relation
                    }
                    "bounds" => {
                        self.builder.bounds = Some(self.read_bounds(e, offset)?);
                        Elem::Other
                    }
                    "remark" => {
                        self.remark = Some(String::new());
                        Elem::Remark
                    }
                    "note" | "meta" => Elem::Other,
                    _ => {
                        self.builder.stats.skipped_elements += 1;
                        Elem::Other
                    }
                }
            }
            Some(Elem::Node) | Some(Elem::Way) | Some(Elem::Relation) if name == "tag" => {
                self.read_tag(e, offset)?;
                Elem::Other
            }
            Some(Elem::Way) if name == "nd" => {
                self.read_way_nd(e, offset)?;
                Elem::Other
            }
            Some(Elem::Relation) if name == "member" => {
                self.read_member(e, offset)?;
                Elem::Member
            }
            Some(Elem::Member) if name == "nd" => {
                let p = self.read_point(e, offset)?;
                if let Some(rel) = self.relation.as_mut() {
                    if let Some(last) = rel.members.len().checked_sub(1) {
                        match rel.member_geom.last_mut() {
                            Some((i, g)) if *i == last => g.push(p),
                            _ => rel.member_geom.push((last, vec![p])),
                        }
                    }
                }
                Elem::Other
            }
            Some(_) => Elem::Other,
        };
        self.stack.push(elem);
        Ok(())
    }

    fn close(&mut self, offset: u64) -> Result<()> {
        let Some(elem) = self.stack.pop() else {
            return Err(syntax(offset, "closing tag without an open element"));
        };
        match elem {
            Elem::Osm => self.root_done = true,
            Elem::Node => {
                if let Some(n) = self.node.take() {
                    self.builder.add_node(n);
                }
            }
            Elem::Way => {
                if let Some(w) = self.way.take() {
                    self.builder.add_way(w);
                }
            }
            Elem::Relation => {
                if let Some(r) = self.relation.take() {
                    self.builder.add_relation(r);
                }
            }
            Elem::Remark => {
                let text = self.remark.take().unwrap_or_default();
                let text = text.trim().to_owned();
                if text.to_ascii_lowercase().contains("runtime error") {
                    return Err(OsmError::OverpassRemark(text));
                }
                self.builder.stats.remarks.push(text);
            }
            Elem::Member | Elem::Other => {}
        }
        Ok(())
    }

    fn finish(self, end: u64, options: &ReadOptions) -> Result<OsmData> {
        if let Some(open) = self.stack.last() {
            let message = match self.current() {
                Some((k, id)) => {
                    format!("inside {k} {id} (started at byte {})", self.element_offset)
                }
                None => format!("inside {} (not closed)", open.name()),
            };
            return Err(OsmError::Truncated {
                format: FMT,
                offset: end,
                message,
            });
        }
        if !self.root_done {
            return Err(OsmError::Truncated {
                format: FMT,
                offset: end,
                message: "no <osm> root element".to_owned(),
            });
        }
        Ok(self.builder.finish(options))
    }

    fn read_id(&self, e: &BytesStart<'_>, kind: MemberType, offset: u64) -> Result<i64> {
        for a in attrs(e) {
            let a = a.map_err(|err| syntax(offset, format!("bad attribute in <{kind}>: {err}")))?;
            if a.key.as_ref() == "id" {
                return parse_i64(&a.value).ok_or_else(|| {
                    self.invalid(None, offset, format!("{kind} has a bad id {:?}", &*a.value))
                });
            }
        }
        Err(self.invalid(None, offset, format!("{kind} without an id")))
    }

    fn read_node(&self, e: &BytesStart<'_>, offset: u64) -> Result<Node> {
        let (mut id, mut lat, mut lon) = (None, None, None);
        let mut bad = None;
        for a in attrs(e) {
            let a = a.map_err(|err| syntax(offset, format!("bad attribute in <node>: {err}")))?;
            match a.key.as_ref() {
                "id" => match parse_i64(&a.value) {
                    Some(v) => id = Some(v),
                    None => {
                        return Err(self.invalid(
                            None,
                            offset,
                            format!("node has a bad id {:?}", &*a.value),
                        ))
                    }
                },
                "lat" => {
                    lat = parse_f64(&a.value);
                    if lat.is_none() {
                        bad = Some(format!("bad lat {:?}", &*a.value));
                    }
                }
                "lon" => {
                    lon = parse_f64(&a.value);
                    if lon.is_none() {
                        bad = Some(format!("bad lon {:?}", &*a.value));
                    }
                }
                _ => {}
            }
        }
        let Some(id) = id else {
            return Err(self.invalid(None, offset, "node without an id"));
        };
        let el = Some((MemberType::Node, id));
        if let Some(msg) = bad {
            return Err(self.invalid(el, offset, msg));
        }
        let (Some(lat), Some(lon)) = (lat, lon) else {
            return Err(self.invalid(el, offset, "node without lat/lon"));
        };
        let pos = LatLon::new(lat, lon);
        if !pos.is_valid() {
            return Err(self.invalid(
                el,
                offset,
                format!("coordinates out of range: {lat}, {lon}"),
            ));
        }
        Ok(Node {
            id,
            pos,
            tags: Tags::new(),
        })
    }

    fn read_tag(&mut self, e: &BytesStart<'_>, offset: u64) -> Result<()> {
        let (mut k, mut v) = (None, None);
        for a in attrs(e) {
            let a = a.map_err(|err| self.attr_err(offset, err))?;
            match a.key.as_ref() {
                "k" => k = Some(self.text_value(&a, offset)?),
                "v" => v = Some(self.text_value(&a, offset)?),
                _ => {}
            }
        }
        let (Some(k), Some(v)) = (k, v) else {
            return Err(self.invalid(self.current(), offset, "<tag> without k or v"));
        };
        let tags = if let Some(n) = self.node.as_mut() {
            &mut n.tags
        } else if let Some(w) = self.way.as_mut() {
            &mut w.tags
        } else if let Some(r) = self.relation.as_mut() {
            &mut r.tags
        } else {
            return Ok(());
        };
        tags.set(&k, &v);
        Ok(())
    }

    /// An attribute value with entities and character references resolved.
    fn text_value<'v>(&self, a: &Attribute<'v>, offset: u64) -> Result<Cow<'v, str>> {
        a.normalized_value(XmlVersion::Implicit1_0).map_err(|err| {
            self.invalid(
                self.current(),
                offset,
                format!("bad attribute value: {err}"),
            )
        })
    }

    /// `lat`/`lon` of an `<nd>`; `None` if it has neither.
    fn read_point(&self, e: &BytesStart<'_>, offset: u64) -> Result<Option<LatLon>> {
        let (mut lat, mut lon) = (None, None);
        for a in attrs(e) {
            let a = a.map_err(|err| self.attr_err(offset, err))?;
            match a.key.as_ref() {
                "lat" => lat = Some(parse_f64(&a.value)),
                "lon" => lon = Some(parse_f64(&a.value)),
                _ => {}
            }
        }
        match (lat, lon) {
            (None, None) => Ok(None),
            (Some(Some(lat)), Some(Some(lon))) if LatLon::new(lat, lon).is_valid() => {
                Ok(Some(LatLon::new(lat, lon)))
            }
            _ => Err(self.invalid(self.current(), offset, "<nd> with bad lat/lon")),
        }
    }

    fn read_way_nd(&mut self, e: &BytesStart<'_>, offset: u64) -> Result<()> {
        let mut r = None;
        for a in attrs(e) {
            let a = a.map_err(|err| self.attr_err(offset, err))?;
            if a.key.as_ref() == "ref" {
                r = parse_i64(&a.value);
                if r.is_none() {
                    return Err(self.invalid(
                        self.current(),
                        offset,
                        format!("bad <nd> ref {:?}", &*a.value),
                    ));
                }
            }
        }
        let p = self.read_point(e, offset)?;
        let Some(r) = r else {
            return Err(self.invalid(self.current(), offset, "<nd> without ref"));
        };
        if let Some(w) = self.way.as_mut() {
            if let Some(p) = p {
                // Inline geometry: keep `geom` parallel to `refs`.
                w.geom.resize(w.refs.len(), None);
                w.geom.push(Some(p));
            }
            w.refs.push(r);
        }
        Ok(())
    }

    fn read_member(&mut self, e: &BytesStart<'_>, offset: u64) -> Result<()> {
        let (mut kind, mut r, mut role) = (None, None, String::new());
        for a in attrs(e) {
            let a = a.map_err(|err| self.attr_err(offset, err))?;
            match a.key.as_ref() {
                "type" => {
                    kind = MemberType::parse(&a.value);
                    if kind.is_none() {
                        return Err(self.invalid(
                            self.current(),
                            offset,
                            format!("member of unknown type {:?}", &*a.value),
                        ));
                    }
                }
                "ref" => {
                    r = parse_i64(&a.value);
                    if r.is_none() {
                        return Err(self.invalid(
                            self.current(),
                            offset,
                            format!("bad member ref {:?}", &*a.value),
                        ));
                    }
                }
                "role" => role = self.text_value(&a, offset)?.into_owned(),
                _ => {}
            }
        }
        let (Some(kind), Some(ref_id)) = (kind, r) else {
            return Err(self.invalid(self.current(), offset, "<member> without type or ref"));
        };
        if let Some(rel) = self.relation.as_mut() {
            rel.members.push(Member { kind, ref_id, role });
        }
        Ok(())
    }

    fn read_bounds(&self, e: &BytesStart<'_>, offset: u64) -> Result<Bounds> {
        let mut v = [None; 4];
        for a in attrs(e) {
            let a = a.map_err(|err| syntax(offset, format!("bad attribute in <bounds>: {err}")))?;
            let slot = match a.key.as_ref() {
                "minlat" => 0,
                "minlon" => 1,
                "maxlat" => 2,
                "maxlon" => 3,
                _ => continue,
            };
            v[slot] = parse_f64(&a.value);
        }
        match v {
            [Some(a), Some(b), Some(c), Some(d)] => Ok(Bounds {
                min: LatLon::new(a, b),
                max: LatLon::new(c, d),
            }),
            _ => Err(self.invalid(
                None,
                offset,
                "<bounds> needs numeric minlat, minlon, maxlat, maxlon",
            )),
        }
    }
}
