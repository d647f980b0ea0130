//! OSM PBF reader.
//!
//! City extracts ship as PBF: a sequence of length-prefixed blobs
//! (`BlobHeader` + `Blob`, raw or zlib), an `OSMHeader` block first, then
//! `OSMData` primitive blocks with a string table and groups of nodes,
//! DenseNodes, ways and relations, all delta-coded. This module decodes that
//! schema by hand on top of [`mapit_core::wire`], into the common model.

use crate::builder::{Builder, RawRelation, RawWay};
use crate::error::{Format, Location, OsmError, Result};
use crate::model::{Bounds, LatLon, Member, MemberType, Node, OsmData, ReadOptions};
use crate::tags::Tags;
use mapit_core::wire::{
    self as protobuf, for_each_varint, push_delta_sint64, push_varints, zigzag, Message, WireError,
};

const FMT: Format = Format::Pbf;
/// The PBF spec caps a BlobHeader at 64 KiB and a Blob at 32 MiB.
const MAX_HEADER: usize = 64 * 1024;
const MAX_BLOB: usize = 32 * 1024 * 1024;
/// Required features this reader implements.
const SUPPORTED_FEATURES: &[&str] = &["OsmSchema-V0.6", "DenseNodes"];

/// Reads OSM PBF with default [`ReadOptions`].
pub fn read_pbf(bytes: &[u8]) -> Result<OsmData> {
    read_pbf_with(bytes, &ReadOptions::default())
}

/// Reads OSM PBF.
pub fn read_pbf_with(bytes: &[u8], options: &ReadOptions) -> Result<OsmData> {
    let mut b = Builder::new();
    let mut scratch = Scratch::default();
    let mut inflated = Vec::new();
    let mut pos = 0usize;
    let mut blob_index = 0usize;
    let mut seen_header = false;
    while pos < bytes.len() {
        let blob_start = pos;
        let Some(len_bytes) = bytes.get(pos..pos + 4) else {
            return Err(truncated(pos, "in the 4-byte blob header length"));
        };
        let header_len =
            u32::from_be_bytes([len_bytes[0], len_bytes[1], len_bytes[2], len_bytes[3]]) as usize;
        pos += 4;
        if header_len == 0 || header_len > MAX_HEADER {
            return Err(OsmError::Syntax {
                format: FMT,
                offset: blob_start as u64,
                message: format!("blob header length {header_len} is not plausible (1..=65536)"),
            });
        }
        let Some(header) = bytes.get(pos..pos + header_len) else {
            return Err(truncated(
                pos,
                format!("in a {header_len}-byte blob header"),
            ));
        };
        let (kind, data_size) =
            parse_blob_header(header).map_err(|e| wire(pos, "BlobHeader", &e))?;
        pos += header_len;
        if data_size > MAX_BLOB {
            return Err(OsmError::Syntax {
                format: FMT,
                offset: blob_start as u64,
                message: format!("blob size {data_size} exceeds the 32 MiB limit"),
            });
        }
        let Some(blob) = bytes.get(pos..pos + data_size) else {
            return Err(truncated(pos, format!("in a {data_size}-byte {kind} blob")));
        };
        let ctx = Ctx {
            offset: pos as u64,
            index: blob_index,
        };
        pos += data_size;
        blob_index += 1;
        match kind {
            "OSMHeader" => {
                let data = decode_blob(blob, &ctx, &mut inflated)?;
                parse_header_block(data, &ctx, &mut b)?;
                seen_header = true;
            }
            "OSMData" => {
                if !seen_header {
                    return Err(ctx.invalid(None, "OSMData blob before the OSMHeader blob"));
                }
                let data = decode_blob(blob, &ctx, &mut inflated)?;
                parse_primitive_block(data, &ctx, &mut b, &mut scratch)?;
            }
            _ => b.stats.skipped_elements += 1,
        }
    }
    if !seen_header {
        return Err(truncated(pos, "no OSMHeader blob"));
    }
    Ok(b.finish(options))
}

fn truncated(offset: usize, message: impl Into<String>) -> OsmError {
    OsmError::Truncated {
        format: FMT,
        offset: offset as u64,
        message: message.into(),
    }
}

fn wire(base: usize, what: &str, e: &WireError) -> OsmError {
    OsmError::Syntax {
        format: FMT,
        offset: (base + e.offset) as u64,
        message: format!("in {what}: {}", e.message),
    }
}

/// Which blob is being decoded, for errors.
struct Ctx {
    /// File offset of the blob body.
    offset: u64,
    index: usize,
}

impl Ctx {
    fn invalid(&self, element: Option<(MemberType, i64)>, msg: impl std::fmt::Display) -> OsmError {
        OsmError::invalid(
            FMT,
            Location {
                element,
                offset: Some(self.offset),
            },
            format!("{msg} (blob #{})", self.index),
        )
    }

    /// A wire error inside decompressed block data (its offset is not a file
    /// offset, so it goes into the message).
    fn wire(&self, element: Option<(MemberType, i64)>, what: &str, e: &WireError) -> OsmError {
        self.invalid(
            element,
            format!(
                "malformed {what}: {} at offset {} of the message",
                e.message, e.offset
            ),
        )
    }
}

fn parse_blob_header(buf: &[u8]) -> protobuf::WireResult<(&str, usize)> {
    let mut m = Message::new(buf);
    let (mut kind, mut size) = (None, None);
    while let Some((field, v)) = m.next_field()? {
        match field {
            1 => {
                kind = Some(
                    std::str::from_utf8(protobuf::bytes(v)?).map_err(|_| WireError {
                        offset: 0,
                        message: "blob type is not UTF-8",
                    })?,
                )
            }
            3 => size = Some(protobuf::varint(v)?),
            _ => {}
        }
    }
    match (kind, size) {
        (Some(k), Some(s)) => Ok((k, usize::try_from(s).unwrap_or(usize::MAX))),
        _ => Err(WireError {
            offset: buf.len(),
            message: "BlobHeader lacks type or datasize",
        }),
    }
}

/// The decoded block bytes: `blob`'s raw data, or its zlib data inflated
/// into `buf` (reused across blobs to avoid fresh allocations).
fn decode_blob<'a>(blob: &'a [u8], ctx: &Ctx, buf: &'a mut Vec<u8>) -> Result<&'a [u8]> {
    let mut m = Message::new(blob);
    let (mut raw, mut raw_size, mut zlib, mut other) = (None, None, None, None);
    while let Some((field, v)) = m
        .next_field()
        .map_err(|e| wire(ctx.offset as usize, "Blob", &e))?
    {
        let as_bytes = |v| protobuf::bytes(v).map_err(|e| wire(ctx.offset as usize, "Blob", &e));
        match field {
            1 => raw = Some(as_bytes(v)?),
            2 => {
                raw_size =
                    Some(protobuf::varint(v).map_err(|e| wire(ctx.offset as usize, "Blob", &e))?)
            }
            3 => zlib = Some(as_bytes(v)?),
            4 => other = Some("lzma"),
            5 => other = Some("bzip2"),
            6 => other = Some("lz4"),
            7 => other = Some("zstd"),
            _ => {}
        }
    }
    if let Some(raw) = raw {
        return Ok(raw);
    }
    if let Some(z) = zlib {
        match raw_size {
            Some(size) => {
                let size = usize::try_from(size).unwrap_or(usize::MAX);
                if size > MAX_BLOB {
                    return Err(
                        ctx.invalid(None, format!("raw_size {size} exceeds the 32 MiB limit"))
                    );
                }
                buf.clear();
                buf.resize(size, 0);
                match miniz_oxide::inflate::decompress_slice_iter_to_slice(
                    buf,
                    std::iter::once(z),
                    true,
                    false,
                ) {
                    Ok(n) if n == size => {}
                    Ok(n) => {
                        return Err(ctx.invalid(
                            None,
                            format!("zlib data inflated to {n} bytes, raw_size says {size}"),
                        ))
                    }
                    Err(status) => {
                        return Err(ctx.invalid(None, format!("bad zlib data ({status:?})")));
                    }
                }
            }
            None => {
                *buf = miniz_oxide::inflate::decompress_to_vec_zlib_with_limit(z, MAX_BLOB)
                    .map_err(|e| ctx.invalid(None, format!("bad zlib data ({:?})", e.status)))?;
            }
        }
        return Ok(buf);
    }
    match other {
        Some(name) => Err(OsmError::Unsupported {
            format: FMT,
            offset: ctx.offset,
            message: format!("{name}-compressed blob (only raw and zlib are supported)"),
        }),
        None => Err(ctx.invalid(None, "blob without data")),
    }
}

fn parse_header_block(data: &[u8], ctx: &Ctx, b: &mut Builder) -> Result<()> {
    let mut m = Message::new(data);
    while let Some((field, v)) = m
        .next_field()
        .map_err(|e| ctx.wire(None, "HeaderBlock", &e))?
    {
        match field {
            1 => {
                let bbox = protobuf::bytes(v).map_err(|e| ctx.wire(None, "HeaderBlock", &e))?;
                let mut bm = Message::new(bbox);
                let mut v4 = [0i64; 4]; // left, right, top, bottom
                while let Some((f, v)) = bm
                    .next_field()
                    .map_err(|e| ctx.wire(None, "HeaderBBox", &e))?
                {
                    if (1..=4).contains(&f) {
                        let x =
                            protobuf::varint(v).map_err(|e| ctx.wire(None, "HeaderBBox", &e))?;
                        v4[f as usize - 1] = zigzag(x);
                    }
                }
                let deg = |n: i64| n as f64 / 1e9;
                let bounds = Bounds {
                    min: LatLon::new(deg(v4[3]), deg(v4[0])),
                    max: LatLon::new(deg(v4[2]), deg(v4[1])),
                };
                if !bounds.min.is_valid() || !bounds.max.is_valid() {
                    return Err(ctx.invalid(None, "header bbox out of range"));
                }
                b.bounds = Some(bounds);
            }
            4 => {
                let f = protobuf::bytes(v).map_err(|e| ctx.wire(None, "HeaderBlock", &e))?;
                let f = String::from_utf8_lossy(f);
                if !SUPPORTED_FEATURES.contains(&f.as_ref()) {
                    return Err(OsmError::Unsupported {
                        format: FMT,
                        offset: ctx.offset,
                        message: format!("required feature {f:?}"),
                    });
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Buffers reused across elements to avoid per-element allocation.
#[derive(Default)]
struct Scratch {
    ids: Vec<i64>,
    lats: Vec<i64>,
    lons: Vec<i64>,
    keys: Vec<u64>,
    vals: Vec<u64>,
    refs: Vec<i64>,
    roles: Vec<u64>,
    types: Vec<u64>,
}

/// Per-block decoding state: string table and coordinate scaling.
struct Block<'a> {
    strings: Vec<Option<&'a str>>,
    granularity: i64,
    lat_offset: i64,
    lon_offset: i64,
}

impl Block<'_> {
    fn string(&self, ctx: &Ctx, el: (MemberType, i64), idx: u64) -> Result<&str> {
        match usize::try_from(idx).ok().and_then(|i| self.strings.get(i)) {
            Some(Some(s)) => Ok(s),
            Some(None) => Err(ctx.invalid(Some(el), format!("string #{idx} is not UTF-8"))),
            None => Err(ctx.invalid(
                Some(el),
                format!(
                    "string index {idx} outside the table of {}",
                    self.strings.len()
                ),
            )),
        }
    }

    fn coord(&self, ctx: &Ctx, el: (MemberType, i64), lat: i64, lon: i64) -> Result<LatLon> {
        let scale = |off: i64, v: i64| {
            self.granularity
                .checked_mul(v)
                .and_then(|x| x.checked_add(off))
                .map(|n| n as f64 / 1e9)
        };
        match (scale(self.lat_offset, lat), scale(self.lon_offset, lon)) {
            (Some(a), Some(o)) if LatLon::new(a, o).is_valid() => Ok(LatLon::new(a, o)),
            _ => Err(ctx.invalid(Some(el), "coordinates out of range")),
        }
    }

    fn tags(&self, ctx: &Ctx, el: (MemberType, i64), keys: &[u64], vals: &[u64]) -> Result<Tags> {
        if keys.len() != vals.len() {
            return Err(ctx.invalid(
                Some(el),
                format!("{} tag keys but {} values", keys.len(), vals.len()),
            ));
        }
        self.tags_from_pairs(ctx, el, keys.iter().copied().zip(vals.iter().copied()))
    }

    /// Tags from string-table index pairs, allocated at their exact size.
    fn tags_from_pairs(
        &self,
        ctx: &Ctx,
        el: (MemberType, i64),
        pairs: impl Iterator<Item = (u64, u64)> + Clone,
    ) -> Result<Tags> {
        let mut n = 0;
        let mut bytes = 0;
        for (k, v) in pairs.clone() {
            n += 1;
            bytes += self.string(ctx, el, k)?.len() + self.string(ctx, el, v)?.len();
        }
        if n == 0 {
            return Ok(Tags::new());
        }
        let mut tags = Tags::with_capacity(n, bytes);
        for (k, v) in pairs {
            tags.set(self.string(ctx, el, k)?, self.string(ctx, el, v)?);
        }
        Ok(tags)
    }
}

fn parse_primitive_block(data: &[u8], ctx: &Ctx, b: &mut Builder, s: &mut Scratch) -> Result<()> {
    let mut m = Message::new(data);
    let mut block = Block {
        strings: Vec::new(),
        granularity: 100,
        lat_offset: 0,
        lon_offset: 0,
    };
    let mut groups = Vec::new();
    let err = |e: WireError| ctx.wire(None, "PrimitiveBlock", &e);
    while let Some((field, v)) = m.next_field().map_err(err)? {
        match field {
            1 => {
                let mut st = Message::new(protobuf::bytes(v).map_err(err)?);
                while let Some((f, v)) = st
                    .next_field()
                    .map_err(|e| ctx.wire(None, "StringTable", &e))?
                {
                    if f == 1 {
                        let raw =
                            protobuf::bytes(v).map_err(|e| ctx.wire(None, "StringTable", &e))?;
                        block.strings.push(std::str::from_utf8(raw).ok());
                    }
                }
            }
            2 => groups.push(protobuf::bytes(v).map_err(err)?),
            17 => block.granularity = protobuf::varint(v).map_err(err)? as i32 as i64,
            19 => block.lat_offset = protobuf::varint(v).map_err(err)? as i64,
            20 => block.lon_offset = protobuf::varint(v).map_err(err)? as i64,
            _ => {}
        }
    }
    if block.granularity <= 0 {
        return Err(ctx.invalid(
            None,
            format!("granularity {} is not positive", block.granularity),
        ));
    }
    for g in groups {
        let mut gm = Message::new(g);
        while let Some((field, v)) = gm
            .next_field()
            .map_err(|e| ctx.wire(None, "PrimitiveGroup", &e))?
        {
            let body = || protobuf::bytes(v).map_err(|e| ctx.wire(None, "PrimitiveGroup", &e));
            match field {
                1 => parse_node(body()?, &block, ctx, b, s)?,
                2 => parse_dense(body()?, &block, ctx, b, s)?,
                3 => parse_way(body()?, &block, ctx, b, s)?,
                4 => parse_relation(body()?, &block, ctx, b, s)?,
                _ => b.stats.skipped_elements += 1,
            }
        }
    }
    Ok(())
}

fn parse_node(
    buf: &[u8],
    block: &Block<'_>,
    ctx: &Ctx,
    b: &mut Builder,
    s: &mut Scratch,
) -> Result<()> {
    s.keys.clear();
    s.vals.clear();
    let (mut id, mut lat, mut lon) = (None, None, None);
    let mut m = Message::new(buf);
    let wire_err =
        |e: WireError, id: Option<i64>| ctx.wire(id.map(|i| (MemberType::Node, i)), "Node", &e);
    while let Some((field, v)) = m.next_field().map_err(|e| wire_err(e, id))? {
        let r = match field {
            1 => protobuf::varint(v).map(|x| id = Some(zigzag(x))),
            2 => push_varints(v, &mut s.keys),
            3 => push_varints(v, &mut s.vals),
            8 => protobuf::varint(v).map(|x| lat = Some(zigzag(x))),
            9 => protobuf::varint(v).map(|x| lon = Some(zigzag(x))),
            _ => Ok(()),
        };
        r.map_err(|e| wire_err(e, id))?;
    }
    let Some(id) = id else {
        return Err(ctx.invalid(None, "node without id"));
    };
    let el = (MemberType::Node, id);
    let (Some(lat), Some(lon)) = (lat, lon) else {
        return Err(ctx.invalid(Some(el), "node without lat/lon"));
    };
    let pos = block.coord(ctx, el, lat, lon)?;
    let tags = block.tags(ctx, el, &s.keys, &s.vals)?;
    b.add_node(Node { id, pos, tags });
    Ok(())
}

fn parse_dense(
    buf: &[u8],
    block: &Block<'_>,
    ctx: &Ctx,
    b: &mut Builder,
    s: &mut Scratch,
) -> Result<()> {
    s.ids.clear();
    s.lats.clear();
    s.lons.clear();
    s.keys.clear();
    let mut m = Message::new(buf);
    let err = |e: WireError| ctx.wire(None, "DenseNodes", &e);
    while let Some((field, v)) = m.next_field().map_err(err)? {
        match field {
            1 => push_delta_sint64(v, &mut s.ids).map_err(err)?,
            8 => push_delta_sint64(v, &mut s.lats).map_err(err)?,
            9 => push_delta_sint64(v, &mut s.lons).map_err(err)?,
            10 => push_varints(v, &mut s.keys).map_err(err)?,
            _ => {}
        }
    }
    if s.ids.len() != s.lats.len() || s.ids.len() != s.lons.len() {
        let first = s.ids.first().map(|&id| (MemberType::Node, id));
        return Err(ctx.invalid(
            first,
            format!(
                "DenseNodes has {} ids, {} lats, {} lons",
                s.ids.len(),
                s.lats.len(),
                s.lons.len()
            ),
        ));
    }
    b.reserve_nodes(s.ids.len());
    let kv = &s.keys[..];
    let mut kv_pos = 0usize;
    for i in 0..s.ids.len() {
        let id = s.ids[i];
        let el = (MemberType::Node, id);
        let pos = block.coord(ctx, el, s.lats[i], s.lons[i])?;
        // keys_vals: (key, value)* 0 per node; an empty list means no tags.
        let start = kv_pos;
        while kv_pos < kv.len() && kv[kv_pos] != 0 {
            if kv_pos + 1 >= kv.len() {
                return Err(ctx.invalid(Some(el), "keys_vals ends between a key and its value"));
            }
            kv_pos += 2;
        }
        let pairs = kv[start..kv_pos].chunks_exact(2).map(|p| (p[0], p[1]));
        kv_pos = (kv_pos + 1).min(kv.len()); // past the 0 delimiter
        let tags = block.tags_from_pairs(ctx, el, pairs)?;
        b.add_node(Node { id, pos, tags });
    }
    Ok(())
}

fn parse_way(
    buf: &[u8],
    block: &Block<'_>,
    ctx: &Ctx,
    b: &mut Builder,
    s: &mut Scratch,
) -> Result<()> {
    s.keys.clear();
    s.vals.clear();
    s.refs.clear();
    s.lats.clear();
    s.lons.clear();
    let mut id = None;
    let mut m = Message::new(buf);
    let wire_err =
        |e: WireError, id: Option<i64>| ctx.wire(id.map(|i| (MemberType::Way, i)), "Way", &e);
    while let Some((field, v)) = m.next_field().map_err(|e| wire_err(e, id))? {
        let r = match field {
            1 => protobuf::varint(v).map(|x| id = Some(x as i64)),
            2 => push_varints(v, &mut s.keys),
            3 => push_varints(v, &mut s.vals),
            8 => push_delta_sint64(v, &mut s.refs),
            9 => push_delta_sint64(v, &mut s.lats),
            10 => push_delta_sint64(v, &mut s.lons),
            _ => Ok(()),
        };
        r.map_err(|e| wire_err(e, id))?;
    }
    let Some(id) = id else {
        return Err(ctx.invalid(None, "way without id"));
    };
    let el = (MemberType::Way, id);
    let tags = block.tags(ctx, el, &s.keys, &s.vals)?;
    // LocationsOnWays: coordinates stored with the refs.
    let geom = if s.lats.is_empty() && s.lons.is_empty() {
        Vec::new()
    } else {
        if s.lats.len() != s.refs.len() || s.lons.len() != s.refs.len() {
            return Err(ctx.invalid(
                Some(el),
                format!(
                    "{} refs but {} lats and {} lons",
                    s.refs.len(),
                    s.lats.len(),
                    s.lons.len()
                ),
            ));
        }
        let mut g = Vec::with_capacity(s.refs.len());
        for (&lat, &lon) in s.lats.iter().zip(&s.lons) {
            g.push(Some(block.coord(ctx, el, lat, lon)?));
        }
        g
    };
    b.add_way(RawWay {
        id,
        refs: s.refs.clone(),
        geom,
        tags,
    });
    Ok(())
}

fn parse_relation(
    buf: &[u8],
    block: &Block<'_>,
    ctx: &Ctx,
    b: &mut Builder,
    s: &mut Scratch,
) -> Result<()> {
    s.keys.clear();
    s.vals.clear();
    s.roles.clear();
    s.refs.clear();
    s.types.clear();
    let mut id = None;
    let mut m = Message::new(buf);
    let wire_err = |e: WireError, id: Option<i64>| {
        ctx.wire(id.map(|i| (MemberType::Relation, i)), "Relation", &e)
    };
    while let Some((field, v)) = m.next_field().map_err(|e| wire_err(e, id))? {
        let r = match field {
            1 => protobuf::varint(v).map(|x| id = Some(x as i64)),
            2 => push_varints(v, &mut s.keys),
            3 => push_varints(v, &mut s.vals),
            8 => push_varints(v, &mut s.roles),
            9 => push_delta_sint64(v, &mut s.refs),
            10 => for_each_varint(v, |t| s.types.push(t)),
            _ => Ok(()),
        };
        r.map_err(|e| wire_err(e, id))?;
    }
    let Some(id) = id else {
        return Err(ctx.invalid(None, "relation without id"));
    };
    let el = (MemberType::Relation, id);
    let tags = block.tags(ctx, el, &s.keys, &s.vals)?;
    let n = s.refs.len();
    if s.roles.len() != n || s.types.len() != n {
        return Err(ctx.invalid(
            Some(el),
            format!(
                "{n} member ids but {} roles and {} types",
                s.roles.len(),
                s.types.len()
            ),
        ));
    }
    let mut members = Vec::with_capacity(n);
    for i in 0..n {
        let kind = match s.types[i] {
            0 => MemberType::Node,
            1 => MemberType::Way,
            2 => MemberType::Relation,
            t => return Err(ctx.invalid(Some(el), format!("member type {t} is not 0, 1 or 2"))),
        };
        // roles_sid is int32: negative values arrive sign-extended.
        let role = block.string(ctx, el, s.roles[i] as i32 as i64 as u64)?;
        members.push(Member {
            kind,
            ref_id: s.refs[i],
            role: role.to_owned(),
        });
    }
    b.add_relation(RawRelation {
        id,
        members,
        member_geom: Vec::new(),
        tags,
    });
    Ok(())
}

/// Whether `bytes` starts like an OSM PBF file: a plausible big-endian
/// BlobHeader length, then field 1 (`type`) = `"OSMHeader"`.
pub(crate) fn looks_like_pbf(bytes: &[u8]) -> bool {
    let Some(len) = bytes.get(..4) else {
        return false;
    };
    let len = u32::from_be_bytes([len[0], len[1], len[2], len[3]]) as usize;
    (1..=MAX_HEADER).contains(&len)
        && bytes.get(4..6) == Some(&[0x0a, 9][..])
        && bytes.get(6..15) == Some(&b"OSMHeader"[..])
}
