//! A decoded tile: its layers, each with its key and value tables and its
//! features, and the conversion of tile-local coordinates to lon/lat
//! exactly as `vt2geojson` does it.

use crate::tiles::Tile;

use super::geometry::{GeomType, Geometry};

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

#[cfg(test)]
mod tests {
    use super::*;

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
