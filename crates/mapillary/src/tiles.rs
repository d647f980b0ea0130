//! Slippy-map (Web Mercator XYZ) tile math, as `mercantile` 1.2.1 computes it.
//!
//! MIA finds a place's images by fetching every z14 coverage tile that the
//! place's bounding box touches ([`tiles_in_bbox`], bit-for-bit the tile set
//! of `mercantile.tiles(w, s, e, n, zooms=14)`, including its antimeridian
//! split, its clamping to ±85.051129° and its `1e-11` corner nudges). For a
//! city outline it is better to fetch only the tiles that the outline itself
//! touches ([`tiles_in_polygons`]) and to clip the
//! points to it ([`Polygon::contains`], shapely's strict `contains_xy`).
//!
//! Coordinates are `[lon, lat]` degrees (GeoJSON order). Polygon edges are
//! straight lines in lon/lat, as GeoJSON and shapely treat them; polygons are
//! not wrapped across the antimeridian.

use std::fmt;

use serde_json::Value as Json;

/// The zoom of Mapillary's `image` layer in the coverage tiles.
pub const COVERAGE_ZOOM: u8 = 14;

/// The largest zoom accepted (tile numbers must fit in `u32`).
pub const MAX_ZOOM: u8 = 28;

/// The most tiles one call returns; a larger area is an error, not an
/// out-of-memory.
pub const MAX_TILES: usize = 1 << 20;

/// mercantile's `EPSILON`, added before flooring a tile coordinate.
const EPSILON: f64 = 1e-14;
/// mercantile's `LL_EPSILON`, the nudge of the lower-right corner inwards.
const LL_EPSILON: f64 = 1e-11;
/// mercantile clamps latitudes to this (the Web Mercator limit, rounded).
const MAX_LAT: f64 = 85.051129;

/// A bad tile request; each variant names the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TileError {
    /// A longitude or latitude is NaN/infinite, or the latitude is a pole.
    #[error("invalid position lon={lon}, lat={lat}: coordinates must be finite and |lat| < 90")]
    InvalidPosition {
        /// The longitude given.
        lon: f64,
        /// The latitude given.
        lat: f64,
    },
    /// The zoom is above [`MAX_ZOOM`].
    #[error("zoom {0} is above the maximum {MAX_ZOOM}")]
    InvalidZoom(u8),
    /// Tile numbers outside `0..2^z`.
    #[error("tile {z}/{x}/{y} does not exist (x and y must be below 2^{z})")]
    InvalidTile {
        /// Zoom.
        z: u8,
        /// Column.
        x: u32,
        /// Row.
        y: u32,
    },
    /// A bounding box with a NaN, a south above its north, or a bad string.
    #[error("invalid bounding box {0}")]
    InvalidBbox(String),
    /// A polygon ring with fewer than three distinct vertices or a bad vertex.
    #[error("polygon {polygon} ring {ring}: {message}")]
    InvalidPolygon {
        /// Index of the polygon in the input.
        polygon: usize,
        /// Index of the ring (0 = exterior).
        ring: usize,
        /// What is wrong.
        message: String,
    },
    /// GeoJSON that is not a Polygon, MultiPolygon, Feature or FeatureCollection of them.
    #[error("unsupported GeoJSON: {0}")]
    Geojson(String),
    /// The area covers more than [`MAX_TILES`] tiles.
    #[error("{count} tiles exceed the limit of {limit}")]
    TooManyTiles {
        /// How many tiles the area covers.
        count: u64,
        /// [`MAX_TILES`].
        limit: usize,
    },
}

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

fn unit_to_tile(u: f64, z2: f64) -> u32 {
    if u <= 0.0 {
        0
    } else if u >= 1.0 {
        (z2 - 1.0) as u32
    } else {
        ((u + EPSILON) * z2).floor() as u32
    }
}

fn check_zoom(z: u8) -> Result<f64, TileError> {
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

/// The tiles at zoom `z` that a box touches, x-major, exactly as
/// `mercantile.tiles(west, south, east, north, zooms=z)` yields them.
///
/// A box with `west > east` is split at the antimeridian into
/// `(-180, s, e, n)` then `(w, s, 180, n)`, like mercantile (so a tile can
/// appear twice only if mercantile would repeat it too).
pub fn tiles_in_bbox(bbox: &Bbox, z: u8) -> Result<Vec<Tile>, TileError> {
    let Bbox {
        west,
        south,
        east,
        north,
    } = *bbox;
    Bbox::new(west, south, east, north)?;
    check_zoom(z)?;
    let parts = if west > east {
        vec![(-180.0, south, east, north), (west, south, 180.0, north)]
    } else {
        vec![(west, south, east, north)]
    };
    let mut out = Vec::new();
    for (w, s, e, n) in parts {
        let (x0, x1, y0, y1) = tile_range(w, s, e, n, z)?;
        let count = u64::from(x1 + 1 - x0) * u64::from(y1 + 1 - y0);
        if count + out.len() as u64 > MAX_TILES as u64 {
            return Err(TileError::TooManyTiles {
                count: count + out.len() as u64,
                limit: MAX_TILES,
            });
        }
        for x in x0..=x1 {
            for y in y0..=y1 {
                out.push(Tile { x, y, z });
            }
        }
    }
    Ok(out)
}

/// mercantile's corner tiles of one (non-wrapping) box, clamped:
/// `(x_min, x_max, y_min, y_max)`, all inclusive.
fn tile_range(w: f64, s: f64, e: f64, n: f64, z: u8) -> Result<(u32, u32, u32, u32), TileError> {
    let w = w.max(-180.0);
    let s = s.max(-MAX_LAT);
    let e = e.min(180.0);
    let n = n.min(MAX_LAT);
    let ul = Tile::containing(w, n, z)?;
    let lr = Tile::containing(e - LL_EPSILON, s + LL_EPSILON, z)?;
    // A box narrower than the epsilons can give lr < ul; mercantile then
    // yields nothing, and so does an empty range here.
    if lr.x < ul.x || lr.y < ul.y {
        return Ok((1, 0, 1, 0));
    }
    Ok((ul.x, lr.x, ul.y, lr.y))
}

/// A polygon in `[lon, lat]` degrees: ring 0 is the exterior, the others are
/// holes. Rings may or may not repeat their first vertex at the end.
///
/// The geometric predicates are the `geo` crate's (robust orientation tests,
/// DE-9IM semantics as shapely's); the rings are kept as given for
/// validation and for the tile scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    rings: Vec<Vec<[f64; 2]>>,
    shape: geo::Polygon<f64>,
}

impl Polygon {
    /// A polygon from its rings.
    pub fn new(rings: Vec<Vec<[f64; 2]>>) -> Self {
        let ring = |r: &Vec<[f64; 2]>| {
            geo::LineString::from(r.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>())
        };
        let exterior = rings
            .first()
            .map(ring)
            .unwrap_or_else(|| geo::LineString(Vec::new()));
        let holes = rings.iter().skip(1).map(ring).collect();
        Polygon {
            shape: geo::Polygon::new(exterior, holes),
            rings,
        }
    }

    /// Exterior ring first, then holes, as given.
    pub fn rings(&self) -> &[Vec<[f64; 2]>] {
        &self.rings
    }

    /// The polygons of a GeoJSON `Polygon` or `MultiPolygon` geometry, or of
    /// a `Feature`/`FeatureCollection` holding them (the shape Nominatim
    /// returns and MIA stores in `boundary_info.json`).
    pub fn from_geojson(v: &Json) -> Result<Vec<Polygon>, TileError> {
        let kind = v.get("type").and_then(Json::as_str).unwrap_or("");
        let coords = || {
            v.get("coordinates")
                .ok_or_else(|| TileError::Geojson(format!("{kind} without coordinates")))
        };
        match kind {
            "Polygon" => Ok(vec![polygon_from_json(coords()?)?]),
            "MultiPolygon" => coords()?
                .as_array()
                .ok_or_else(|| TileError::Geojson("MultiPolygon coordinates not an array".into()))?
                .iter()
                .map(polygon_from_json)
                .collect(),
            "Feature" => Polygon::from_geojson(
                v.get("geometry")
                    .ok_or_else(|| TileError::Geojson("Feature without geometry".into()))?,
            ),
            "FeatureCollection" => {
                let mut out = Vec::new();
                let features = v.get("features").and_then(Json::as_array).ok_or_else(|| {
                    TileError::Geojson("FeatureCollection without features".into())
                })?;
                for f in features {
                    out.extend(Polygon::from_geojson(f)?);
                }
                Ok(out)
            }
            other => Err(TileError::Geojson(format!(
                "type {other:?} (expected Polygon, MultiPolygon, Feature or FeatureCollection)"
            ))),
        }
    }

    /// The bounding box of the exterior ring.
    pub fn bbox(&self) -> Option<Bbox> {
        use geo::BoundingRect;
        let r = self.shape.exterior().bounding_rect()?;
        Some(Bbox {
            west: r.min().x,
            south: r.min().y,
            east: r.max().x,
            north: r.max().y,
        })
    }

    /// Whether `(lon, lat)` lies strictly inside the polygon: inside the
    /// exterior, outside every hole, and on no edge (shapely's `contains_xy`,
    /// which MIA's `in_shape_filter` uses).
    pub fn contains(&self, lon: f64, lat: f64) -> bool {
        use geo::Contains;
        self.shape.contains(&geo::Point::new(lon, lat))
    }

    fn validate(&self, index: usize) -> Result<(), TileError> {
        if self.rings.is_empty() {
            return Err(TileError::InvalidPolygon {
                polygon: index,
                ring: 0,
                message: "no rings".into(),
            });
        }
        for (r, ring) in self.rings.iter().enumerate() {
            let bad = |message: String| TileError::InvalidPolygon {
                polygon: index,
                ring: r,
                message,
            };
            if let Some(p) = ring
                .iter()
                .find(|p| !p[0].is_finite() || !p[1].is_finite() || p[1].abs() >= 90.0)
            {
                return Err(bad(format!("vertex {p:?} is not a valid [lon, lat]")));
            }
            let mut distinct: Vec<[f64; 2]> = ring.clone();
            distinct.dedup();
            if distinct.len() > 1 && distinct.first() == distinct.last() {
                distinct.pop();
            }
            if distinct.len() < 3 {
                return Err(bad(format!(
                    "{} distinct vertices (at least 3 needed)",
                    distinct.len()
                )));
            }
        }
        Ok(())
    }
}

fn polygon_from_json(v: &Json) -> Result<Polygon, TileError> {
    let bad = |m: &str| TileError::Geojson(format!("Polygon coordinates: {m}"));
    let rings = v.as_array().ok_or_else(|| bad("not an array of rings"))?;
    let mut out = Vec::with_capacity(rings.len());
    for ring in rings {
        let pts = ring
            .as_array()
            .ok_or_else(|| bad("a ring is not an array"))?;
        let mut r = Vec::with_capacity(pts.len());
        for p in pts {
            let lon = p.get(0).and_then(Json::as_f64);
            let lat = p.get(1).and_then(Json::as_f64);
            match (lon, lat) {
                (Some(lon), Some(lat)) => r.push([lon, lat]),
                _ => return Err(bad("a position is not [lon, lat]")),
            }
        }
        out.push(r);
    }
    Ok(Polygon::new(out))
}

/// The closed edges of a ring (the closing edge is added when missing).
fn edges(ring: &[[f64; 2]]) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
    let n = ring.len();
    (0..n).filter_map(move |i| {
        let a = ring[i];
        let b = ring[(i + 1) % n];
        (a != b).then_some((a, b))
    })
}

/// Whether segment `a→b` meets the closed box.
fn segment_meets_box(a: [f64; 2], b: [f64; 2], r: &Bbox) -> bool {
    use geo::Intersects;
    let rect = geo::Rect::new((r.west, r.south), (r.east, r.north));
    geo::Line::new((a[0], a[1]), (b[0], b[1])).intersects(&rect)
}

/// The tiles at zoom `z` whose closed bounds intersect any of `polygons`
/// (interior or boundary), sorted x-major without duplicates.
///
/// Candidates are the [`tiles_in_bbox`] tiles of each polygon's exterior
/// bbox; a candidate is kept when a polygon edge meets it or, failing that,
/// when its centre lies inside the polygon (then the whole tile does, since
/// no edge crosses it). Tiles that merely touch the outline along an edge or
/// a corner are included: they can hold no point strictly inside it, but the
/// superset is safe and matches shapely's `box.intersects(polygon)`.
///
/// This fixes two MIA weaknesses: a MultiPolygon used only its first
/// polygon's bbox, and tiles wholly outside the shape were fetched.
pub fn tiles_in_polygons(polygons: &[Polygon], z: u8) -> Result<Vec<Tile>, TileError> {
    check_zoom(z)?;
    let mut out: Vec<Tile> = Vec::new();
    for (index, poly) in polygons.iter().enumerate() {
        poly.validate(index)?;
        let Some(bb) = poly.bbox() else { continue };
        let (x0, x1, y0, y1) = tile_range(bb.west, bb.south, bb.east, bb.north, z)?;
        if x1 < x0 || y1 < y0 {
            continue;
        }
        let (nx, ny) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
        let count = nx as u64 * ny as u64;
        if count > MAX_TILES as u64 {
            return Err(TileError::TooManyTiles {
                count,
                limit: MAX_TILES,
            });
        }
        let mut hit = vec![false; nx * ny];
        let bounds = |x: u32, y: u32| Tile { x, y, z }.bounds();
        // 1. Tiles met by an edge.
        for ring in &poly.rings {
            for (a, b) in edges(ring) {
                let lo = Tile::containing(a[0].min(b[0]), a[1].max(b[1]), z)?;
                let hi = Tile::containing(a[0].max(b[0]), a[1].min(b[1]), z)?;
                // One tile of slack: a vertex on a tile edge belongs to both.
                let ex0 = lo.x.saturating_sub(1).max(x0);
                let ex1 = (hi.x + 1).min(x1);
                let ey0 = lo.y.saturating_sub(1).max(y0);
                let ey1 = (hi.y + 1).min(y1);
                for x in ex0..=ex1 {
                    for y in ey0..=ey1 {
                        let i = (x - x0) as usize * ny + (y - y0) as usize;
                        if !hit[i] && segment_meets_box(a, b, &bounds(x, y)) {
                            hit[i] = true;
                        }
                    }
                }
            }
        }
        // 2. Untouched tiles are wholly in or out: test their centres, one
        //    scanline per tile row.
        let mut crossings = Vec::new();
        for y in y0..=y1 {
            let row = bounds(x0, y);
            let lat = 0.5 * (row.south + row.north);
            crossings.clear();
            for ring in &poly.rings {
                for (a, b) in edges(ring) {
                    if (a[1] > lat) != (b[1] > lat) {
                        crossings.push(a[0] + (lat - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
                    }
                }
            }
            crossings.sort_by(f64::total_cmp);
            for x in x0..=x1 {
                let i = (x - x0) as usize * ny + (y - y0) as usize;
                if hit[i] {
                    continue;
                }
                let tb = bounds(x, y);
                let lon = 0.5 * (tb.west + tb.east);
                let left = crossings.partition_point(|&c| c < lon);
                hit[i] = left % 2 == 1;
            }
        }
        for x in x0..=x1 {
            for y in y0..=y1 {
                if hit[(x - x0) as usize * ny + (y - y0) as usize] {
                    out.push(Tile { x, y, z });
                }
            }
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frick_park_vector() {
        // MIA's own result: Frick Park custom_bbox → (4555, 6176), (4555, 6177).
        let b = Bbox::parse("-79.9102,40.4277,-79.9011,40.4343").unwrap();
        let t = tiles_in_bbox(&b, COVERAGE_ZOOM).unwrap();
        assert_eq!(
            t,
            vec![
                Tile {
                    x: 4555,
                    y: 6176,
                    z: 14
                },
                Tile {
                    x: 4555,
                    y: 6177,
                    z: 14
                }
            ]
        );
        assert_eq!(t[0].key(), "z_14_x4555_y6176");
        assert_eq!(t[1].key(), "z_14_x4555_y6177");
        assert_eq!(Tile::from_key("z_14_x4555_y6177"), Some(t[1]));
        assert_eq!(Tile::from_key("z_14_x4555"), None);
        assert_eq!(t[0].to_string(), "14/4555/6176");
    }

    #[test]
    fn ely_vector() {
        // MIA's own result: Ely → 190 tiles, x 2953..=2971 × y 6248..=6257, x-major.
        let b = Bbox::parse("-115.1024,39.0709,-114.7045,39.2321").unwrap();
        let t = tiles_in_bbox(&b, 14).unwrap();
        assert_eq!(t.len(), 190);
        assert_eq!(
            t.first(),
            Some(&Tile {
                x: 2953,
                y: 6248,
                z: 14
            })
        );
        assert_eq!(
            t[1],
            Tile {
                x: 2953,
                y: 6249,
                z: 14
            }
        );
        assert_eq!(
            t.last(),
            Some(&Tile {
                x: 2971,
                y: 6257,
                z: 14
            })
        );
    }

    #[test]
    fn mercantile_edge_cases() {
        // Values from mercantile 1.2.1 (pip, run independently):
        // tiles(170, -10, -170, 10, 3): antimeridian split, west part first.
        let b = Bbox::new(170.0, -10.0, -170.0, 10.0).unwrap();
        let got: Vec<(u32, u32)> = tiles_in_bbox(&b, 3)
            .unwrap()
            .iter()
            .map(|t| (t.x, t.y))
            .collect();
        assert_eq!(got, vec![(0, 3), (0, 4), (7, 3), (7, 4)]);
        // tiles(-180, -90, 180, 90, 1): clamped to the Mercator square.
        let b = Bbox::new(-180.0, -90.0, 180.0, 90.0).unwrap();
        assert_eq!(tiles_in_bbox(&b, 1).unwrap().len(), 4);
        // A box whose east edge is exactly a tile edge does not take the
        // next column: tiles(-90, 0, 0, 45, 2) → x 1 only.
        let b = Bbox::new(-90.0, 0.0, 0.0, 45.0).unwrap();
        let got: Vec<(u32, u32)> = tiles_in_bbox(&b, 2)
            .unwrap()
            .iter()
            .map(|t| (t.x, t.y))
            .collect();
        assert_eq!(got, vec![(1, 1)]);
        // tile(-180, 0, 2) = (0, 2); tile(180, 0, 2) = (3, 2); tile(200, 0, 2) = (3, 2).
        assert_eq!(
            Tile::containing(-180.0, 0.0, 2).unwrap(),
            Tile { x: 0, y: 2, z: 2 }
        );
        assert_eq!(
            Tile::containing(180.0, 0.0, 2).unwrap(),
            Tile { x: 3, y: 2, z: 2 }
        );
        assert_eq!(
            Tile::containing(200.0, 0.0, 2).unwrap(),
            Tile { x: 3, y: 2, z: 2 }
        );
        // tile(-79.90502, 40.43001, 14) = (4555, 6177): 23 m south of the
        // 6176/6177 edge (MIA's sample data files it under y6176, which
        // only a tile buffer explains).
        assert_eq!(
            Tile::containing(-79.90502, 40.43001, 14).unwrap(),
            Tile {
                x: 4555,
                y: 6177,
                z: 14
            }
        );
    }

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

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            Tile::containing(f64::NAN, 0.0, 14),
            Err(TileError::InvalidPosition { .. })
        ));
        assert!(Tile::containing(0.0, 90.0, 14).is_err());
        assert_eq!(Tile::new(0, 0, 29), Err(TileError::InvalidZoom(29)));
        assert_eq!(
            Tile::new(16384, 0, 14),
            Err(TileError::InvalidTile {
                z: 14,
                x: 16384,
                y: 0
            })
        );
        assert!(Bbox::parse("1,2,3").is_err());
        assert!(Bbox::parse("1,x,3,4").is_err());
        assert!(Bbox::new(0.0, 2.0, 1.0, 1.0).is_err());
        let world = Bbox::new(-180.0, -85.0, 180.0, 85.0).unwrap();
        assert!(matches!(
            tiles_in_bbox(&world, 14),
            Err(TileError::TooManyTiles { .. })
        ));
        let degenerate = Polygon::new(vec![vec![[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]]]);
        assert!(matches!(
            tiles_in_polygons(&[degenerate], 14),
            Err(TileError::InvalidPolygon {
                polygon: 0,
                ring: 0,
                ..
            })
        ));
    }

    #[test]
    fn contains_is_strict() {
        let sq = Polygon::new(vec![
            vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0], [0.0, 0.0]],
            vec![[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]],
        ]);
        assert!(sq.contains(3.0, 3.0));
        assert!(!sq.contains(1.5, 1.5), "inside the hole");
        assert!(!sq.contains(4.0, 2.0), "on the boundary");
        assert!(!sq.contains(1.0, 1.5), "on the hole's boundary");
        assert!(!sq.contains(5.0, 2.0));
    }
}
