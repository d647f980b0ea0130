//! Mapbox Vector Tile v2 decoding, and the image points of Mapillary's
//! coverage tiles.
//!
//! [`decode_tile`] turns the raw bytes of one tile (not gzipped; an HTTP
//! client undoes `Content-Encoding`) into [`Layer`]s of [`Feature`]s, each
//! with its geometry in tile-local integer coordinates and its properties as
//! indices into the layer's key and [`PropValue`] tables. The wire format is
//! read with [`mapit_core::wire`].
//!
//! **Coordinates.** Tile-local `(px, py)` has its origin at the tile's
//! north-west corner, x east and **y down (south)**, in units of
//! `1/extent` of the tile (4096 for Mapillary). This is the convention MIA
//! uses (`mapbox_vector_tile.decode(..., y_coord_down=True)`, i.e. no flip)
//! and [`Layer::to_lonlat`] converts exactly as `vt2geojson` does:
//! `size = extent·2^z`, `lon = (px + extent·x)·360/size − 180`,
//! `lat = 360/π·atan(exp((180 − (py + extent·y)·360/size)·π/180)) − 90`.
//! Features in the tile buffer have coordinates just outside `0..extent`,
//! which is why one image can appear in two neighbouring tiles
//! ([`dedup_image_points`]).
//!
//! **Image points.** [`ImagePoints::from_layer`] reads the `image` layer of a
//! coverage tile into typed [`ImagePoint`]s (`id`, `captured_at`,
//! `compass_angle`, `is_pano`, `sequence_id`, `creator_id`,
//! `organization_id`, anything else in [`ImagePoint::extra`]); features
//! without a usable `id` are reported, not dropped silently.

use mapit_core::wire::{self, Message, WireError};

use crate::tiles::Tile;

/// The MVT layer holding one point per image (zoom 14 only).
pub const IMAGE_LAYER: &str = "image";
/// The MVT layer holding one line per sequence (zooms 6–14).
pub const SEQUENCE_LAYER: &str = "sequence";

/// A tile that cannot be decoded; each variant says where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MvtError {
    /// The protobuf structure is broken.
    #[error("malformed {what}: {source}")]
    Wire {
        /// Which message (e.g. `layer "image" feature 12`).
        what: String,
        /// The wire-level problem.
        source: WireError,
    },
    /// The bytes are gzip-compressed.
    #[error("the tile is gzip-compressed; decompress it before decoding")]
    Gzip,
    /// The layer violates the MVT spec (missing name, bad version, bad index).
    #[error("layer {layer:?}: {message}")]
    Layer {
        /// Layer name (or `#index` when the name is missing).
        layer: String,
        /// What is wrong.
        message: String,
    },
    /// A feature's geometry commands are invalid.
    #[error("layer {layer:?} feature {feature}: {message}")]
    Geometry {
        /// Layer name.
        layer: String,
        /// Index of the feature in the layer.
        feature: usize,
        /// What is wrong.
        message: String,
    },
    /// An `image` feature lacks a property the image point needs, or has it
    /// with the wrong type.
    #[error("image feature {feature}: property {key:?} {message}")]
    ImageProperty {
        /// Index of the feature in the layer.
        feature: usize,
        /// Property name.
        key: &'static str,
        /// What is wrong (includes the value found).
        message: String,
    },
}

/// One property value (the `Value` message of the MVT spec).
#[derive(Debug, Clone, PartialEq)]
pub enum PropValue {
    /// `string_value`.
    String(String),
    /// `float_value`.
    Float(f32),
    /// `double_value`.
    Double(f64),
    /// `int_value` (`int64`, two's complement varint).
    Int(i64),
    /// `uint_value`.
    Uint(u64),
    /// `sint_value` (zigzag).
    Sint(i64),
    /// `bool_value`.
    Bool(bool),
}

impl PropValue {
    /// The value as a string, if it is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            PropValue::String(s) => Some(s),
            _ => None,
        }
    }

    /// The value as a signed integer, if it is an integer that fits.
    pub fn as_i64(&self) -> Option<i64> {
        match *self {
            PropValue::Int(v) | PropValue::Sint(v) => Some(v),
            PropValue::Uint(v) => i64::try_from(v).ok(),
            _ => None,
        }
    }

    /// The value as a float, if it is numeric.
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            PropValue::Float(v) => Some(f64::from(v)),
            PropValue::Double(v) => Some(v),
            PropValue::Int(v) | PropValue::Sint(v) => Some(v as f64),
            PropValue::Uint(v) => Some(v as f64),
            _ => None,
        }
    }

    /// The value as a boolean, if it is one.
    pub fn as_bool(&self) -> Option<bool> {
        match *self {
            PropValue::Bool(b) => Some(b),
            _ => None,
        }
    }
}

/// The `GeomType` of a feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeomType {
    /// 0, or any unknown value.
    Unknown,
    /// 1.
    Point,
    /// 2.
    LineString,
    /// 3.
    Polygon,
}

/// A feature's geometry in tile-local integer coordinates `[px, py]`.
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// One or more points (a `MoveTo` with count ≥ 1).
    Points(Vec<[i32; 2]>),
    /// One or more line strings.
    Lines(Vec<Vec<[i32; 2]>>),
    /// One or more polygons, each a list of closed rings (first point
    /// repeated at the end): the exterior (positive area by the MVT spec's
    /// surveyor's formula, y down) then its holes.
    Polygons(Vec<Vec<Vec<[i32; 2]>>>),
    /// A feature of unknown type: its geometry is not interpreted.
    Unknown,
}

impl Geometry {
    /// Every vertex, in order.
    pub fn vertices(&self) -> Box<dyn Iterator<Item = [i32; 2]> + '_> {
        match self {
            Geometry::Points(p) => Box::new(p.iter().copied()),
            Geometry::Lines(l) => Box::new(l.iter().flatten().copied()),
            Geometry::Polygons(p) => Box::new(p.iter().flatten().flatten().copied()),
            Geometry::Unknown => Box::new(std::iter::empty()),
        }
    }
}

/// One feature of a layer.
#[derive(Debug, Clone, PartialEq)]
pub struct Feature {
    /// The optional MVT feature id (not an image id: MIA discards it).
    pub id: Option<u64>,
    /// The declared geometry type.
    pub geom_type: GeomType,
    /// The decoded geometry.
    pub geometry: Geometry,
    /// `(key index, value index)` pairs into the layer's tables, checked.
    pub tags: Vec<(u32, u32)>,
}

/// One layer of a tile.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// Layer name (`image`, `sequence`, `overview`…).
    pub name: String,
    /// MVT version (1 or 2).
    pub version: u32,
    /// Units per tile side (default 4096).
    pub extent: u32,
    /// Property names, indexed by the first half of a tag pair.
    pub keys: Vec<String>,
    /// Property values, indexed by the second half of a tag pair.
    pub values: Vec<PropValue>,
    /// The features, in tile order.
    pub features: Vec<Feature>,
}

impl Layer {
    /// A feature's properties as `(name, value)` pairs, in tile order.
    pub fn properties<'a>(
        &'a self,
        feature: &'a Feature,
    ) -> impl Iterator<Item = (&'a str, &'a PropValue)> + 'a {
        // Decoded tags are checked against the tables; a hand-built feature
        // with a bad index simply has no such property.
        feature.tags.iter().filter_map(|&(k, v)| {
            Some((
                self.keys.get(k as usize)?.as_str(),
                self.values.get(v as usize)?,
            ))
        })
    }

    /// One property of a feature (the last one, should a key repeat).
    pub fn property<'a>(&'a self, feature: &'a Feature, key: &str) -> Option<&'a PropValue> {
        self.properties(feature)
            .filter(|(k, _)| *k == key)
            .map(|(_, v)| v)
            .last()
    }

    /// Converts tile-local coordinates of this layer in `tile` to
    /// `[lon, lat]` degrees, exactly as `vt2geojson` does (y down, no flip).
    pub fn to_lonlat(&self, tile: Tile, p: [i32; 2]) -> [f64; 2] {
        tile_to_lonlat(tile, self.extent, p)
    }
}

/// `vt2geojson`'s projection of tile-local `p` (y down) in `tile` with the
/// given `extent` to `[lon, lat]` degrees.
pub fn tile_to_lonlat(tile: Tile, extent: u32, p: [i32; 2]) -> [f64; 2] {
    let extent = i64::from(extent);
    let size = (extent << tile.z) as f64;
    let x0 = extent * i64::from(tile.x);
    let y0 = extent * i64::from(tile.y);
    let pi = std::f64::consts::PI;
    let y2 = 180.0 - ((i64::from(p[1]) + y0) as f64) * 360.0 / size;
    let lon = ((i64::from(p[0]) + x0) as f64) * 360.0 / size - 180.0;
    let lat = 360.0 / pi * (y2 * pi / 180.0).exp().atan() - 90.0;
    [lon, lat]
}

/// A decoded tile.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VectorTile {
    /// Layers in file order.
    pub layers: Vec<Layer>,
}

impl VectorTile {
    /// The first layer called `name`.
    pub fn layer(&self, name: &str) -> Option<&Layer> {
        self.layers.iter().find(|l| l.name == name)
    }
}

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

const MOVE_TO: u64 = 1;
const LINE_TO: u64 = 2;
const CLOSE_PATH: u64 = 7;

/// Walks the command stream into runs: each run is one `MoveTo` point
/// followed by its `LineTo` points, with a flag for a trailing `ClosePath`.
fn decode_geometry(kind: GeomType, cmds: &[u64]) -> Result<Geometry, String> {
    if kind == GeomType::Unknown {
        return Ok(Geometry::Unknown);
    }
    let mut cursor = [0i64; 2];
    let mut i = 0;
    let mut points: Vec<[i32; 2]> = Vec::new();
    let mut runs: Vec<(Vec<[i32; 2]>, bool)> = Vec::new();
    let param = |i: &mut usize, cursor: &mut [i64; 2]| -> Result<[i32; 2], String> {
        let (Some(&dx), Some(&dy)) = (cmds.get(*i), cmds.get(*i + 1)) else {
            return Err(format!("command parameters truncated at integer {i}"));
        };
        *i += 2;
        for (c, d) in cursor.iter_mut().zip([dx, dy]) {
            // ParameterIntegers are zigzag-encoded 32-bit values.
            *c += wire::zigzag(d & 0xffff_ffff);
        }
        let x = i32::try_from(cursor[0]).map_err(|_| "coordinate overflows i32".to_string())?;
        let y = i32::try_from(cursor[1]).map_err(|_| "coordinate overflows i32".to_string())?;
        Ok([x, y])
    };
    while i < cmds.len() {
        let c = cmds[i];
        let (id, count) = (c & 7, c >> 3);
        i += 1;
        match (id, kind) {
            (MOVE_TO, GeomType::Point) => {
                if count == 0 {
                    return Err("MoveTo with count 0".into());
                }
                for _ in 0..count {
                    points.push(param(&mut i, &mut cursor)?);
                }
            }
            (MOVE_TO, _) => {
                if count != 1 {
                    return Err(format!("MoveTo with count {count} in a line or polygon"));
                }
                let p = param(&mut i, &mut cursor)?;
                runs.push((vec![p], false));
            }
            (LINE_TO, GeomType::LineString | GeomType::Polygon) => {
                let Some((run, _)) = runs.last_mut().filter(|(_, c)| !*c) else {
                    return Err("LineTo without a preceding MoveTo".into());
                };
                if count == 0 {
                    return Err("LineTo with count 0".into());
                }
                for _ in 0..count {
                    run.push(param(&mut i, &mut cursor)?);
                }
            }
            (CLOSE_PATH, GeomType::Polygon) => {
                let Some((run, closed)) = runs.last_mut().filter(|(_, c)| !*c) else {
                    return Err("ClosePath without an open ring".into());
                };
                if count != 1 {
                    return Err(format!("ClosePath with count {count}"));
                }
                let first = run[0];
                run.push(first);
                *closed = true;
            }
            _ => {
                return Err(format!(
                    "command {id} (count {count}) is not valid in a {kind:?} geometry"
                ))
            }
        }
    }
    match kind {
        GeomType::Point => {
            if points.is_empty() {
                return Err("point feature without points".into());
            }
            Ok(Geometry::Points(points))
        }
        GeomType::LineString => {
            if runs.is_empty() {
                return Err("line feature without lines".into());
            }
            if let Some((r, _)) = runs.iter().find(|(r, _)| r.len() < 2) {
                return Err(format!("line with {} vertex", r.len()));
            }
            Ok(Geometry::Lines(runs.into_iter().map(|(r, _)| r).collect()))
        }
        GeomType::Polygon => {
            let mut polys: Vec<Vec<Vec<[i32; 2]>>> = Vec::new();
            for (ring, closed) in runs {
                if !closed {
                    return Err("polygon ring without ClosePath".into());
                }
                let area = ring_area(&ring);
                if area > 0.0 || polys.is_empty() {
                    polys.push(vec![ring]);
                } else if let Some(p) = polys.last_mut() {
                    p.push(ring);
                }
            }
            if polys.is_empty() {
                return Err("polygon feature without rings".into());
            }
            Ok(Geometry::Polygons(polys))
        }
        GeomType::Unknown => Ok(Geometry::Unknown),
    }
}

/// Twice the signed area by the MVT spec's surveyor's formula (positive for
/// an exterior ring, which is clockwise on screen with y down).
fn ring_area(ring: &[[i32; 2]]) -> f64 {
    ring.windows(2)
        .map(|w| f64::from(w[0][0]) * f64::from(w[1][1]) - f64::from(w[1][0]) * f64::from(w[0][1]))
        .sum()
}

/// One image from the `image` layer of a coverage tile.
#[derive(Debug, Clone, PartialEq)]
pub struct ImagePoint {
    /// Image id, as the string the Graph API uses (tiles store it as an int;
    /// MIA casts it with `str`).
    pub id: String,
    /// Longitude (original GPS, quantised to the tile grid).
    pub lon: f64,
    /// Latitude.
    pub lat: f64,
    /// Capture time, ms since the Unix epoch.
    pub captured_at: Option<i64>,
    /// Original compass angle, degrees clockwise from north.
    pub compass_angle: Option<f64>,
    /// Whether the image is a panorama.
    pub is_pano: Option<bool>,
    /// The sequence the image belongs to.
    pub sequence_id: Option<String>,
    /// The uploader's id, where the tile carries one.
    pub creator_id: Option<String>,
    /// The organisation, where the tile carries one (MIA drops this column).
    pub organization_id: Option<String>,
    /// Every other property, in tile order.
    pub extra: Vec<(String, PropValue)>,
}

fn id_string(v: &PropValue) -> Option<String> {
    match v {
        PropValue::Int(i) | PropValue::Sint(i) if *i >= 0 => Some(i.to_string()),
        PropValue::Uint(u) => Some(u.to_string()),
        PropValue::String(s) if !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric()) => {
            Some(s.clone())
        }
        _ => None,
    }
}

impl ImagePoint {
    /// Reads feature `index` of an `image` layer of `tile`. A point feature
    /// with several points (not seen in Mapillary tiles) uses its first.
    pub fn from_feature(layer: &Layer, tile: Tile, index: usize) -> Result<Self, MvtError> {
        let bad = |key: &'static str, message: String| MvtError::ImageProperty {
            feature: index,
            key,
            message,
        };
        let Some(f) = layer.features.get(index) else {
            return Err(bad("geometry", "no such feature".into()));
        };
        let p = match &f.geometry {
            Geometry::Points(p) if !p.is_empty() => p[0],
            other => return Err(bad("geometry", format!("is not a point: {other:?}"))),
        };
        let [lon, lat] = layer.to_lonlat(tile, p);
        let mut pt = ImagePoint {
            id: String::new(),
            lon,
            lat,
            captured_at: None,
            compass_angle: None,
            is_pano: None,
            sequence_id: None,
            creator_id: None,
            organization_id: None,
            extra: Vec::new(),
        };
        // The id first, so that an unusable id is what gets reported.
        let id = layer
            .property(f, "id")
            .ok_or_else(|| bad("id", "is missing".into()))?;
        pt.id = id_string(id)
            .ok_or_else(|| bad("id", format!("is not a non-negative integer id: {id:?}")))?;
        for (key, v) in layer.properties(f) {
            let typed = |k: &'static str, ok: bool| {
                if ok {
                    Ok(())
                } else {
                    Err(bad(k, format!("has an unexpected value {v:?}")))
                }
            };
            match key {
                "id" => {}
                "captured_at" => {
                    pt.captured_at = v.as_i64();
                    typed("captured_at", pt.captured_at.is_some())?;
                }
                "compass_angle" => {
                    pt.compass_angle = v.as_f64();
                    typed("compass_angle", pt.compass_angle.is_some())?;
                }
                "is_pano" => {
                    pt.is_pano = v.as_bool();
                    typed("is_pano", pt.is_pano.is_some())?;
                }
                "sequence_id" => {
                    pt.sequence_id = v.as_str().map(str::to_owned);
                    typed("sequence_id", pt.sequence_id.is_some())?;
                }
                "creator_id" => {
                    pt.creator_id = id_string(v);
                    typed("creator_id", pt.creator_id.is_some())?;
                }
                "organization_id" => {
                    pt.organization_id = id_string(v);
                    typed("organization_id", pt.organization_id.is_some())?;
                }
                other => pt.extra.push((other.to_owned(), v.clone())),
            }
        }
        Ok(pt)
    }
}

/// The image points of one `image` layer, and the features that could not
/// be read as one.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImagePoints {
    /// Readable image points, in tile order.
    pub points: Vec<ImagePoint>,
    /// One error per unreadable feature (each names the feature and key).
    pub rejected: Vec<MvtError>,
}

impl ImagePoints {
    /// Reads every feature of `layer` (the `image` layer of `tile`).
    pub fn from_layer(layer: &Layer, tile: Tile) -> Self {
        let mut out = ImagePoints::default();
        for i in 0..layer.features.len() {
            match ImagePoint::from_feature(layer, tile, i) {
                Ok(p) => out.points.push(p),
                Err(e) => out.rejected.push(e),
            }
        }
        out
    }

    /// Decodes `bytes` as the coverage tile `tile` and reads its `image`
    /// layer; a tile without that layer has no points.
    pub fn from_tile_bytes(bytes: &[u8], tile: Tile) -> Result<Self, MvtError> {
        let vt = decode_tile(bytes)?;
        Ok(vt
            .layer(IMAGE_LAYER)
            .map(|l| ImagePoints::from_layer(l, tile))
            .unwrap_or_default())
    }
}

/// Drops repeated image ids, keeping the first occurrence (MIA's
/// `drop_duplicates(subset="id")`: tile buffers put edge images in two tiles).
pub fn dedup_image_points(points: Vec<ImagePoint>) -> Vec<ImagePoint> {
    let mut seen = std::collections::HashSet::new();
    points
        .into_iter()
        .filter(|p| seen.insert(p.id.clone()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn lonlat_corners_are_tile_bounds() {
        let t = Tile::new(4555, 6176, 14).unwrap();
        let b = t.bounds();
        let nw = tile_to_lonlat(t, 4096, [0, 0]);
        let se = tile_to_lonlat(t, 4096, [4096, 4096]);
        assert!((nw[0] - b.west).abs() < 1e-12 && (nw[1] - b.north).abs() < 1e-12);
        assert!((se[0] - b.east).abs() < 1e-12 && (se[1] - b.south).abs() < 1e-12);
    }
}
