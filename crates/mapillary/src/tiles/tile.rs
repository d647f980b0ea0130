//! One XYZ tile, as mercantile computes it: the tile containing a
//! position (Web Mercator, with mercantile's epsilon), a tile's bounds,
//! and MIA's key for it in `images_points_dump.json`.

use std::fmt;

use super::bbox::Bbox;
use super::error::TileError;
use super::limits::MAX_ZOOM;

/// mercantile's `EPSILON`, added before flooring a tile coordinate.
const EPSILON: f64 = 1e-14;

/// One XYZ tile: column `x` from the antimeridian eastwards, row `y` from the
/// north edge southwards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Tile {
    /// Column, `0..2^z`.
    pub x: u32,
    /// Row, `0..2^z`.
    pub y: u32,
    /// Zoom.
    pub z: u8,
}

impl fmt::Display for Tile {
    /// `z/x/y`, the order of tile URLs.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}/{}", self.z, self.x, self.y)
    }
}

/// Web Mercator x, y in `[0, 1]` (y grows southwards), as mercantile's `_xy`.
fn unit_xy(lon: f64, lat: f64) -> Result<(f64, f64), TileError> {
    if !lon.is_finite() || !lat.is_finite() || lat.abs() >= 90.0 {
        return Err(TileError::InvalidPosition { lon, lat });
    }
    let x = lon / 360.0 + 0.5;
    let s = lat.to_radians().sin();
    let y = 0.5 - 0.25 * ((1.0 + s) / (1.0 - s)).ln() / std::f64::consts::PI;
    Ok((x, y))
}

/// The tile number of a Web Mercator coordinate in `[0, 1]` at `z2`
/// tiles per side, clamped to the edge tiles.
fn unit_to_tile(u: f64, z2: f64) -> u32 {
    if u <= 0.0 {
        0
    } else if u >= 1.0 {
        (z2 - 1.0) as u32
    } else {
        ((u + EPSILON) * z2).floor() as u32
    }
}

/// `2^z` for a zoom that is accepted.
pub(super) fn check_zoom(z: u8) -> Result<f64, TileError> {
    if z > MAX_ZOOM {
        return Err(TileError::InvalidZoom(z));
    }
    Ok(f64::from(1u32 << z))
}

impl Tile {
    /// A tile from its numbers, checked against the zoom.
    pub fn new(x: u32, y: u32, z: u8) -> Result<Self, TileError> {
        check_zoom(z)?;
        let n = 1u64 << z;
        if u64::from(x) >= n || u64::from(y) >= n {
            return Err(TileError::InvalidTile { z, x, y });
        }
        Ok(Tile { x, y, z })
    }

    /// The tile containing `(lon, lat)` at zoom `z` (mercantile's `tile`):
    /// positions west of −180° or east of +180° land in the edge columns.
    pub fn containing(lon: f64, lat: f64, z: u8) -> Result<Self, TileError> {
        let z2 = check_zoom(z)?;
        let (x, y) = unit_xy(lon, lat)?;
        Ok(Tile {
            x: unit_to_tile(x, z2),
            y: unit_to_tile(y, z2),
            z,
        })
    }

    /// The tile's edges in degrees (mercantile's `bounds`).
    pub fn bounds(&self) -> Bbox {
        let z2 = f64::from(1u32 << self.z.min(MAX_ZOOM));
        let lon = |x: f64| x / z2 * 360.0 - 180.0;
        let lat = |y: f64| {
            (std::f64::consts::PI * (1.0 - 2.0 * y / z2))
                .sinh()
                .atan()
                .to_degrees()
        };
        let (x, y) = (f64::from(self.x), f64::from(self.y));
        Bbox {
            west: lon(x),
            south: lat(y + 1.0),
            east: lon(x + 1.0),
            north: lat(y),
        }
    }

    /// MIA's key in `images_points_dump.json`: `z_14_x4555_y6176`.
    pub fn key(&self) -> String {
        format!("z_{}_x{}_y{}", self.z, self.x, self.y)
    }

    /// Parses a key written by [`Tile::key`].
    pub fn from_key(key: &str) -> Option<Self> {
        let rest = key.strip_prefix("z_")?;
        let (z, rest) = rest.split_once("_x")?;
        let (x, y) = rest.split_once("_y")?;
        Tile::new(x.parse().ok()?, y.parse().ok()?, z.parse().ok()?).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_match_mercantile() {
        // mercantile.bounds(4555, 6176, 14)
        let b = Tile::new(4555, 6176, 14).unwrap().bounds();
        let want = [
            -79.91455078125,
            40.4302236345086,
            -79.892578125,
            40.4469470596005,
        ];
        for (g, w) in [b.west, b.south, b.east, b.north].iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{g} vs {w}");
        }
        // Every tile contains its own centre.
        let t = Tile::new(3251, 6257, 14).unwrap();
        let b = t.bounds();
        let c = Tile::containing(0.5 * (b.west + b.east), 0.5 * (b.south + b.north), 14).unwrap();
        assert_eq!(c, t);
    }
}
