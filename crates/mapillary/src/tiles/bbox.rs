//! Longitude/latitude boxes in degrees: checked on construction, parsed
//! from MIA's `custom_bbox` strings, or built around a point.

use super::error::TileError;

/// A longitude/latitude box in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bbox {
    /// Western edge (longitude).
    pub west: f64,
    /// Southern edge (latitude).
    pub south: f64,
    /// Eastern edge (longitude); below `west` for a box across the antimeridian.
    pub east: f64,
    /// Northern edge (latitude).
    pub north: f64,
}

impl Bbox {
    /// A box from its edges; rejects non-finite values and `south > north`.
    pub fn new(west: f64, south: f64, east: f64, north: f64) -> Result<Self, TileError> {
        let b = Bbox {
            west,
            south,
            east,
            north,
        };
        if ![west, south, east, north].iter().all(|v| v.is_finite()) || south > north {
            return Err(TileError::InvalidBbox(format!(
                "west={west}, south={south}, east={east}, north={north}"
            )));
        }
        Ok(b)
    }

    /// The box reaching `half_m` metres north, south, east and west of a
    /// point (1° of latitude taken as 111.32 km; longitude scaled by the
    /// point's latitude, kept finite near the poles). Enough for search
    /// boxes and MIA's `custom_size` squares, not for geodesy.
    pub fn around(lat: f64, lon: f64, half_m: f64) -> Result<Self, TileError> {
        let dlat = half_m / 111_320.0;
        let dlon = half_m / (111_320.0 * lat.to_radians().cos().max(0.01));
        Bbox::new(lon - dlon, lat - dlat, lon + dlon, lat + dlat)
    }

    /// Parses MIA's `custom_bbox` string `"W,S,E,N"` (spaces allowed).
    pub fn parse(s: &str) -> Result<Self, TileError> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let bad = || TileError::InvalidBbox(format!("{s:?} (expected \"W,S,E,N\")"));
        if parts.len() != 4 {
            return Err(bad());
        }
        let mut v = [0.0; 4];
        for (slot, p) in v.iter_mut().zip(&parts) {
            *slot = p.parse().map_err(|_| bad())?;
        }
        Bbox::new(v[0], v[1], v[2], v[3])
    }

    /// Whether `(lon, lat)` lies inside or on the box (no antimeridian wrap).
    pub fn contains(&self, lon: f64, lat: f64) -> bool {
        lon >= self.west && lon <= self.east && lat >= self.south && lat <= self.north
    }
}
