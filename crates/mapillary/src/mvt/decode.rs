//! The MVT v2 wire schema, decoded by hand on top of
//! [`mapit_core::wire`]: the tile's layers, each layer's tables and
//! features, every index checked against its table.

use mapit_core::wire::{self, Message, WireError};

use super::error::MvtError;
use super::geometry::{decode_geometry, GeomType};
use super::layer::{Feature, Layer, PropValue, VectorTile};

/// Decodes one MVT tile (raw protobuf bytes).
pub fn decode_tile(bytes: &[u8]) -> Result<VectorTile, MvtError> {
    if bytes.starts_with(&[0x1f, 0x8b]) {
        return Err(MvtError::Gzip);
    }
    let wire_err = |what: String| move |source: WireError| MvtError::Wire { what, source };
    let mut tile = VectorTile::default();
    let mut m = Message::new(bytes);
    while let Some((field, value)) = m.next_field().map_err(wire_err("Tile".into()))? {
        if field == 3 {
            let index = tile.layers.len();
            let buf = wire::bytes(value).map_err(wire_err(format!("layer #{index}")))?;
            tile.layers.push(decode_layer(buf, index)?);
        }
    }
    Ok(tile)
}

fn decode_layer(buf: &[u8], index: usize) -> Result<Layer, MvtError> {
    let mut name = None;
    let mut version = 1u32;
    let mut extent = 4096u32;
    let mut keys = Vec::new();
    let mut values = Vec::new();
    let mut raw_features = Vec::new();
    let label = |name: &Option<String>| match name {
        Some(n) => format!("layer {n:?}"),
        None => format!("layer #{index}"),
    };
    let mut m = Message::new(buf);
    loop {
        let next = m.next_field().map_err(|source| MvtError::Wire {
            what: label(&name),
            source,
        })?;
        let Some((field, value)) = next else { break };
        let r: Result<(), WireError> = (|| {
            match field {
                1 => name = Some(wire::string(value)?.to_owned()),
                2 => raw_features.push(wire::bytes(value)?),
                3 => keys.push(wire::string(value)?.to_owned()),
                4 => values.push(decode_value(wire::bytes(value)?)?),
                5 => extent = u32::try_from(wire::varint(value)?).unwrap_or(0),
                15 => version = u32::try_from(wire::varint(value)?).unwrap_or(0),
                _ => {}
            }
            Ok(())
        })();
        r.map_err(|source| MvtError::Wire {
            what: label(&name),
            source,
        })?;
    }
    let Some(name) = name else {
        return Err(MvtError::Layer {
            layer: format!("#{index}"),
            message: "no name".into(),
        });
    };
    let layer_err = |message: String| MvtError::Layer {
        layer: name.clone(),
        message,
    };
    if !(1..=2).contains(&version) {
        return Err(layer_err(format!("unsupported version {version}")));
    }
    if extent == 0 {
        return Err(layer_err("extent 0".into()));
    }
    let mut features = Vec::with_capacity(raw_features.len());
    for (i, buf) in raw_features.into_iter().enumerate() {
        features.push(decode_feature(buf, &name, i, keys.len(), values.len())?);
    }
    Ok(Layer {
        name,
        version,
        extent,
        keys,
        values,
        features,
    })
}

fn decode_value(buf: &[u8]) -> Result<PropValue, WireError> {
    let mut m = Message::new(buf);
    let mut out = None;
    while let Some((field, v)) = m.next_field()? {
        out = Some(match field {
            1 => PropValue::String(wire::string(v)?.to_owned()),
            2 => PropValue::Float(wire::float(v)?),
            3 => PropValue::Double(wire::double(v)?),
            4 => PropValue::Int(wire::varint(v)? as i64),
            5 => PropValue::Uint(wire::varint(v)?),
            6 => PropValue::Sint(wire::zigzag(wire::varint(v)?)),
            7 => PropValue::Bool(wire::varint(v)? != 0),
            _ => continue,
        });
    }
    out.ok_or(WireError {
        offset: 0,
        message: "Value message with no value",
    })
}

fn decode_feature(
    buf: &[u8],
    layer: &str,
    index: usize,
    nkeys: usize,
    nvalues: usize,
) -> Result<Feature, MvtError> {
    let what = || format!("layer {layer:?} feature {index}");
    let mut id = None;
    let mut tags_raw = Vec::new();
    let mut geom_type = GeomType::Unknown;
    let mut commands = Vec::new();
    let mut m = Message::new(buf);
    loop {
        let next = m.next_field().map_err(|source| MvtError::Wire {
            what: what(),
            source,
        })?;
        let Some((field, value)) = next else { break };
        let r: Result<(), WireError> = match field {
            1 => wire::varint(value).map(|v| id = Some(v)),
            2 => wire::push_varints(value, &mut tags_raw),
            3 => wire::varint(value).map(|v| {
                geom_type = match v {
                    1 => GeomType::Point,
                    2 => GeomType::LineString,
                    3 => GeomType::Polygon,
                    _ => GeomType::Unknown,
                }
            }),
            4 => wire::push_varints(value, &mut commands),
            _ => Ok(()),
        };
        r.map_err(|source| MvtError::Wire {
            what: what(),
            source,
        })?;
    }
    let geom_err = |message: String| MvtError::Geometry {
        layer: layer.to_owned(),
        feature: index,
        message,
    };
    if tags_raw.len() % 2 != 0 {
        return Err(geom_err(format!("odd number of tags ({})", tags_raw.len())));
    }
    let mut tags = Vec::with_capacity(tags_raw.len() / 2);
    for pair in tags_raw.chunks_exact(2) {
        let (k, v) = (pair[0], pair[1]);
        if k >= nkeys as u64 || v >= nvalues as u64 {
            return Err(geom_err(format!(
                "tag ({k}, {v}) out of range ({nkeys} keys, {nvalues} values)"
            )));
        }
        tags.push((k as u32, v as u32));
    }
    let geometry = decode_geometry(geom_type, &commands).map_err(geom_err)?;
    Ok(Feature {
        id,
        geom_type,
        geometry,
        tags,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mvt::geometry::Geometry;

    /// A tiny protobuf writer for hand-made test tiles.
    fn key(field: u32, wt: u8, out: &mut Vec<u8>) {
        varint(u64::from(field) << 3 | u64::from(wt), out);
    }
    fn varint(mut v: u64, out: &mut Vec<u8>) {
        while v >= 0x80 {
            out.push((v as u8) | 0x80);
            v >>= 7;
        }
        out.push(v as u8);
    }
    fn bytes_field(field: u32, b: &[u8], out: &mut Vec<u8>) {
        key(field, 2, out);
        varint(b.len() as u64, out);
        out.extend_from_slice(b);
    }
    fn packed(field: u32, vals: &[u64], out: &mut Vec<u8>) {
        let mut b = Vec::new();
        for &v in vals {
            varint(v, &mut b);
        }
        bytes_field(field, &b, out);
    }

    #[test]
    fn uint_sint_float_values_and_errors() {
        // A layer with a uint, a sint and a float value (types the Python
        // encoder never writes), one point feature.
        let mut layer = Vec::new();
        key(15, 0, &mut layer);
        varint(2, &mut layer);
        bytes_field(1, b"t", &mut layer);
        let mut feat = Vec::new();
        packed(2, &[0, 0, 1, 1, 2, 2], &mut feat);
        key(3, 0, &mut feat);
        varint(1, &mut feat);
        packed(4, &[9, 50, 34], &mut feat); // MoveTo(1) (25, 17)
        bytes_field(2, &feat, &mut layer);
        for k in [&b"u"[..], b"s", b"f"] {
            bytes_field(3, k, &mut layer);
        }
        let mut v = Vec::new();
        key(5, 0, &mut v);
        varint(u64::MAX, &mut v);
        bytes_field(4, &v, &mut layer);
        let mut v = Vec::new();
        key(6, 0, &mut v);
        varint(3, &mut v); // zigzag 3 = -2
        bytes_field(4, &v, &mut layer);
        let mut v = Vec::new();
        key(2, 5, &mut v);
        v.extend_from_slice(&0.5f32.to_le_bytes());
        bytes_field(4, &v, &mut layer);
        let mut tile = Vec::new();
        bytes_field(3, &layer, &mut tile);
        let t = decode_tile(&tile).unwrap();
        let l = t.layer("t").unwrap();
        assert_eq!(l.extent, 4096, "default extent");
        let props: Vec<_> = l.properties(&l.features[0]).collect();
        assert_eq!(
            props,
            vec![
                ("u", &PropValue::Uint(u64::MAX)),
                ("s", &PropValue::Sint(-2)),
                ("f", &PropValue::Float(0.5))
            ]
        );
        assert_eq!(l.features[0].geometry, Geometry::Points(vec![[25, 17]]));

        // Out-of-range tag index.
        let mut bad_layer = layer.clone();
        let mut feat = Vec::new();
        packed(2, &[7, 0], &mut feat);
        bytes_field(2, &feat, &mut bad_layer);
        let mut tile = Vec::new();
        bytes_field(3, &bad_layer, &mut tile);
        let e = decode_tile(&tile).unwrap_err();
        assert!(e.to_string().contains("feature 1"), "{e}");

        // Truncated geometry parameters.
        let mut bad_layer = layer.clone();
        let mut feat = Vec::new();
        key(3, 0, &mut feat);
        varint(2, &mut feat);
        packed(4, &[9, 2], &mut feat);
        bytes_field(2, &feat, &mut bad_layer);
        let mut tile = Vec::new();
        bytes_field(3, &bad_layer, &mut tile);
        assert!(matches!(
            decode_tile(&tile),
            Err(MvtError::Geometry { feature: 1, .. })
        ));

        // Gzip and garbage.
        assert_eq!(decode_tile(&[0x1f, 0x8b, 8, 0]), Err(MvtError::Gzip));
        assert!(decode_tile(&[0x1a, 0x05, 1]).is_err());
        // A layer without a name.
        let mut tile = Vec::new();
        bytes_field(3, &[0x28, 0x80, 0x20], &mut tile);
        assert!(matches!(decode_tile(&tile), Err(MvtError::Layer { .. })));
    }
}
