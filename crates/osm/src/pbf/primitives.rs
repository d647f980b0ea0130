//! The `OSMData` blocks: groups of nodes, DenseNodes, ways and relations,
//! all delta-coded, decoded into the common model's builder.

use mapit_core::wire::{
    self as protobuf, for_each_varint, push_delta_sint64, push_varints, zigzag, Message, WireError,
};

use crate::builder::{Builder, RawRelation, RawWay};
use crate::error::Result;
use crate::model::{Member, MemberType, Node};

use super::block::Block;
use super::context::Ctx;

/// Buffers reused across elements to avoid per-element allocation.
#[derive(Default)]
pub(super) struct Scratch {
    ids: Vec<i64>,
    lats: Vec<i64>,
    lons: Vec<i64>,
    keys: Vec<u64>,
    vals: Vec<u64>,
    refs: Vec<i64>,
    roles: Vec<u64>,
    types: Vec<u64>,
}

impl Scratch {
    /// Empties every buffer (keeping its capacity): each element starts
    /// from nothing, whichever buffers it uses.
    fn clear(&mut self) {
        for v in [
            &mut self.ids,
            &mut self.lats,
            &mut self.lons,
            &mut self.refs,
        ] {
            v.clear();
        }
        for v in [
            &mut self.keys,
            &mut self.vals,
            &mut self.roles,
            &mut self.types,
        ] {
            v.clear();
        }
    }
}

/// An `OSMData` block: its string table and scaling, then every group's
/// elements into `b`.
pub(super) fn parse_primitive_block(
    data: &[u8],
    ctx: &Ctx,
    b: &mut Builder,
    s: &mut Scratch,
) -> Result<()> {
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
    s.clear();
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
    s.clear();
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
    s.clear();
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
    s.clear();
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
