//! Which tiles to fetch: those a box touches, bit for bit as mercantile
//! yields them, or those a city outline touches (edge tiles by segment
//! tests, inner ones by a scanline per tile row).

use super::bbox::Bbox;
use super::error::TileError;
use super::limits::MAX_TILES;
use super::polygon::Polygon;
use super::tile::{check_zoom, Tile};

/// mercantile's `LL_EPSILON`, the nudge of the lower-right corner inwards.
const LL_EPSILON: f64 = 1e-11;
/// mercantile clamps latitudes to this (the Web Mercator limit, rounded).
const MAX_LAT: f64 = 85.051129;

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
        for ring in poly.rings() {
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
            for ring in poly.rings() {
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
    use crate::tiles::limits::COVERAGE_ZOOM;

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
}
