//! The map's data: one script per place that pushes its points onto
//! `window.mapitPoints`.
//!
//! Scripts rather than JSON because `fetch` does not work from `file://`
//! and the Content-Security-Policy forbids inline data scripts; one file a
//! place so a page can load the places it wants. Positions are integers in
//! 1e-5 degree steps (about a metre), the first absolute and the others as
//! differences from the previous one: images along a sequence are a few
//! metres apart, so most numbers have one or two digits.
//!
//! A city of 200,000 images would make a 6 MB script: a place of more than
//! [`TILE_POINTS`] points carries an overview of them in its script and
//! the rest in tiles of compact areas, each under
//! [`MAX_POINTS_FILE_BYTES`], which the map loads as it zooms in
//! (`window.mapitTiles`).

use serde::Serialize;

/// One point on the map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPoint {
    /// The sample page's file stem ([`crate::escape::slug`] of the id).
    pub id_slug: String,
    /// Index into the split names given to [`points_js`].
    pub split: usize,
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
}

#[derive(Serialize)]
struct PlaceData<'a> {
    place: &'a str,
    slug: &'a str,
    splits: &'a [String],
    ids: Vec<&'a str>,
    s: Vec<usize>,
    c: Vec<i64>,
    /// Points of the place, tiles included.
    total: usize,
    /// Where the tiles are, from the map page.
    #[serde(skip_serializing_if = "Option::is_none")]
    dir: Option<&'a str>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    tiles: Vec<TileRef>,
}

/// A tile as the place's script lists it: its number, its bounding box
/// (`[west, south, east, north]` in [`STEPS_PER_DEGREE`] steps) and its
/// count of points, so the map loads only the tiles it shows.
#[derive(Serialize)]
struct TileRef {
    n: usize,
    b: [i64; 4],
    count: usize,
}

#[derive(Serialize)]
struct TileData<'a> {
    slug: &'a str,
    n: usize,
    ids: Vec<&'a str>,
    s: Vec<usize>,
    c: Vec<i64>,
}

/// Quantisation of positions: 1e-5 degrees.
pub const STEPS_PER_DEGREE: f64 = 1e5;

/// Most points in one points file. A point takes about 27 bytes with
/// Mapillary's 16-digit ids, so a file stays well under
/// [`MAX_POINTS_FILE_BYTES`] even with ids of 30 characters.
pub const TILE_POINTS: usize = 20_000;

/// The size every points file stays under (a 200,000-image city makes
/// about ten such tiles instead of one 6 MB script).
pub const MAX_POINTS_FILE_BYTES: usize = 1_000_000;

/// Points a tiled place's own script carries: every k-th, for the map
/// zoomed out to the place or further.
pub const OVERVIEW_POINTS: usize = 4_000;

/// Quantised `(lon, lat)` of a point.
fn steps(p: &MapPoint) -> (i64, i64) {
    (
        (p.lon * STEPS_PER_DEGREE).round() as i64,
        (p.lat * STEPS_PER_DEGREE).round() as i64,
    )
}

/// Ids, splits and delta-coded positions of `points`, in order.
fn encode<'a>(points: &[&'a MapPoint]) -> (Vec<&'a str>, Vec<usize>, Vec<i64>) {
    let (mut ids, mut s, mut c) = (
        Vec::with_capacity(points.len()),
        Vec::with_capacity(points.len()),
        Vec::with_capacity(points.len() * 2),
    );
    let (mut plon, mut plat) = (0i64, 0i64);
    for p in points {
        let (lon, lat) = steps(p);
        ids.push(p.id_slug.as_str());
        s.push(p.split);
        c.push(lon - plon);
        c.push(lat - plat);
        (plon, plat) = (lon, lat);
    }
    (ids, s, c)
}

/// Every string is written by serde_json, so no id or name can end the
/// string literal it sits in.
fn push_script(array: &str, value: &impl Serialize) -> String {
    let json = serde_json::to_string(value).unwrap_or_else(|_| "null".into());
    format!("(window.{array} = window.{array} || []).push({json});\n")
}

/// The script for one place, with all its points. Points with non-finite
/// coordinates are left out.
pub fn points_js(place: &str, place_slug: &str, splits: &[String], points: &[MapPoint]) -> String {
    place_points(place, place_slug, splits, points, "").script
}

/// A place's points: its script, which the map page loads, and the tiles
/// that script names, which the map loads as it zooms in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlacePoints {
    /// The place's script: every point, or for a place of more than
    /// [`TILE_POINTS`] an overview of [`OVERVIEW_POINTS`] and the list of
    /// tiles.
    pub script: String,
    /// Tile `n`'s script at `n`: the other points, by area, at most
    /// [`TILE_POINTS`] each.
    pub tiles: Vec<String>,
}

/// The points files of a place. `tiles_url` is where the tiles are from
/// the map page, ending in `/`. Points with non-finite coordinates are
/// left out.
pub fn place_points(
    place: &str,
    place_slug: &str,
    splits: &[String],
    points: &[MapPoint],
    tiles_url: &str,
) -> PlacePoints {
    let ok: Vec<&MapPoint> = points
        .iter()
        .filter(|p| p.lat.is_finite() && p.lon.is_finite())
        .collect();
    let total = ok.len();
    let (overview, rest): (Vec<&MapPoint>, Vec<(usize, &MapPoint)>) = if total <= TILE_POINTS {
        (ok, Vec::new())
    } else {
        let every = total.div_ceil(OVERVIEW_POINTS);
        let mut overview = Vec::with_capacity(OVERVIEW_POINTS);
        let mut rest = Vec::with_capacity(total);
        for (i, p) in ok.into_iter().enumerate() {
            if i % every == 0 {
                overview.push(p);
            } else {
                rest.push((i, p));
            }
        }
        (overview, rest)
    };
    let mut groups = Vec::new();
    split_by_area(rest, &mut groups);
    let mut refs = Vec::with_capacity(groups.len());
    let mut tiles = Vec::with_capacity(groups.len());
    for (n, mut group) in groups.into_iter().enumerate() {
        // Back in the given (capture) order, where neighbours are a few
        // metres apart and the deltas short.
        group.sort_by_key(|(i, _)| *i);
        let pts: Vec<&MapPoint> = group.iter().map(|(_, p)| *p).collect();
        let mut b = [i64::MAX, i64::MAX, i64::MIN, i64::MIN];
        for p in &pts {
            let (lon, lat) = steps(p);
            b = [b[0].min(lon), b[1].min(lat), b[2].max(lon), b[3].max(lat)];
        }
        refs.push(TileRef {
            n,
            b,
            count: pts.len(),
        });
        let (ids, s, c) = encode(&pts);
        tiles.push(push_script(
            "mapitTiles",
            &TileData {
                slug: place_slug,
                n,
                ids,
                s,
                c,
            },
        ));
    }
    let (ids, s, c) = encode(&overview);
    let script = push_script(
        "mapitPoints",
        &PlaceData {
            place,
            slug: place_slug,
            splits,
            ids,
            s,
            c,
            total,
            dir: (!refs.is_empty()).then_some(tiles_url),
            tiles: refs,
        },
    );
    PlacePoints { script, tiles }
}

/// Splits `points` (with their order of capture) into groups of at most
/// [`TILE_POINTS`], halving the longer side of the bounding box at the
/// median each time, so a tile covers a compact area and the map loads
/// only what it shows.
fn split_by_area<'a>(
    mut points: Vec<(usize, &'a MapPoint)>,
    out: &mut Vec<Vec<(usize, &'a MapPoint)>>,
) {
    if points.is_empty() {
        return;
    }
    if points.len() <= TILE_POINTS {
        out.push(points);
        return;
    }
    let (mut w, mut s, mut e, mut n) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (_, p) in &points {
        (w, s, e, n) = (w.min(p.lon), s.min(p.lat), e.max(p.lon), n.max(p.lat));
    }
    // A degree of longitude is cos(latitude) of one of latitude.
    let k = ((s + n) / 2.0).to_radians().cos().abs();
    if (e - w) * k >= n - s {
        points.sort_by(|a, b| a.1.lon.total_cmp(&b.1.lon).then(a.0.cmp(&b.0)));
    } else {
        points.sort_by(|a, b| a.1.lat.total_cmp(&b.1.lat).then(a.0.cmp(&b.0)));
    }
    let upper = points.split_off(points.len() / 2);
    split_by_area(points, out);
    split_by_area(upper, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(js: &str) -> serde_json::Value {
        let start = js.find(".push(").unwrap() + 6;
        let end = js.rfind(");").unwrap();
        serde_json::from_str(&js[start..end]).unwrap()
    }

    #[test]
    fn delta_coded_positions_decode_to_the_inputs() {
        let splits = vec!["train".to_string(), "val".to_string()];
        let pts = vec![
            MapPoint {
                id_slug: "1".into(),
                split: 0,
                lat: 60.17012,
                lon: 24.94018,
            },
            MapPoint {
                id_slug: "2".into(),
                split: 1,
                lat: 60.17015,
                lon: 24.94011,
            },
            MapPoint {
                id_slug: "x".into(),
                split: 1,
                lat: f64::NAN,
                lon: 0.0,
            },
            MapPoint {
                id_slug: "3".into(),
                split: 0,
                lat: -33.5,
                lon: -70.25,
            },
        ];
        let v = decode(&points_js("Hel\"</script>", "hel", &splits, &pts));
        assert_eq!(v["place"], "Hel\"</script>");
        assert_eq!(v["ids"], serde_json::json!(["1", "2", "3"]));
        assert_eq!(v["s"], serde_json::json!([0, 1, 0]));
        let c: Vec<i64> = v["c"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_i64().unwrap())
            .collect();
        let (mut lon, mut lat) = (0i64, 0i64);
        let mut got = Vec::new();
        for pair in c.chunks(2) {
            lon += pair[0];
            lat += pair[1];
            got.push((lat as f64 / 1e5, lon as f64 / 1e5));
        }
        let want = [(60.17012, 24.94018), (60.17015, 24.94011), (-33.5, -70.25)];
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g.0 - w.0).abs() < 1e-9 && (g.1 - w.1).abs() < 1e-9,
                "{g:?} {w:?}"
            );
        }
        assert_eq!(c[2], -7, "the second point is stored as a difference");
    }

    #[test]
    fn a_million_points_stay_compact() {
        // A sequence walk: 4 m steps, ids of 16 digits as Mapillary's.
        let pts: Vec<MapPoint> = (0..1_000_000u64)
            .map(|i| MapPoint {
                id_slug: format!("{}", 1_000_000_000_000_000 + i * 7919),
                split: (i % 3) as usize,
                lat: 60.1 + (i % 1000) as f64 * 3.6e-5,
                lon: 24.9 + (i / 1000) as f64 * 7.2e-5,
            })
            .collect();
        let splits = vec!["train".into(), "val".into(), "test".into()];
        let js = points_js("big", "big", &splits, &pts);
        // 16-digit id in quotes and a comma (19), split and comma (2),
        // two short deltas (~6): well under 32 bytes a point.
        assert!(js.len() < 32_000_000, "{} bytes", js.len());
        eprintln!("map points of a million images: {} bytes", js.len());
    }

    /// The points of a script or a tile, decoded as the map script does.
    fn points_of(v: &serde_json::Value) -> Vec<(String, i64, i64)> {
        let ids = v["ids"].as_array().unwrap();
        let c = v["c"].as_array().unwrap();
        let (mut lon, mut lat) = (0, 0);
        ids.iter()
            .enumerate()
            .map(|(i, id)| {
                lon += c[2 * i].as_i64().unwrap();
                lat += c[2 * i + 1].as_i64().unwrap();
                (id.as_str().unwrap().to_string(), lon, lat)
            })
            .collect()
    }

    #[test]
    fn a_city_of_200k_images_is_tiled_into_small_files() {
        // Twenty sequences criss-crossing a 10 km square, 10,000 images
        // each, ids of 16 digits.
        let pts: Vec<MapPoint> = (0..200_000u64)
            .map(|i| {
                let (seq, k) = (i / 10_000, (i % 10_000) as f64);
                let (lat, lon) = if seq % 2 == 0 {
                    (60.1 + seq as f64 * 0.004, 24.8 + k * 1.8e-5)
                } else {
                    (60.1 + k * 1.1e-5, 24.8 + seq as f64 * 0.009)
                };
                MapPoint {
                    id_slug: format!("{}", 1_000_000_000_000_000 + i * 7919),
                    split: (i % 3) as usize,
                    lat,
                    lon,
                }
            })
            .collect();
        let splits = vec!["train".into(), "val".into(), "test".into()];
        let files = place_points("big", "big", &splits, &pts, "data/points-big/");
        let index = decode(&files.script);
        assert_eq!(index["total"], 200_000);
        assert_eq!(index["dir"], "data/points-big/");
        assert_eq!(index["ids"].as_array().unwrap().len(), OVERVIEW_POINTS);
        assert!(files.script.len() < 150_000, "{} bytes", files.script.len());
        let refs = index["tiles"].as_array().unwrap();
        assert_eq!(refs.len(), files.tiles.len());
        assert!(files.tiles.len() >= 10);
        let mut seen = std::collections::HashSet::new();
        for (id, _, _) in points_of(&index) {
            assert!(seen.insert(id));
        }
        for (n, (tile, r)) in files.tiles.iter().zip(refs).enumerate() {
            assert!(
                tile.len() < MAX_POINTS_FILE_BYTES,
                "tile {n}: {} bytes",
                tile.len()
            );
            let start = tile.find(".push(").unwrap() + 6;
            let v: serde_json::Value =
                serde_json::from_str(&tile[start..tile.rfind(");").unwrap()]).unwrap();
            assert_eq!(
                (v["n"].as_u64(), r["n"].as_u64()),
                (Some(n as u64), Some(n as u64))
            );
            let got = points_of(&v);
            assert!(got.len() <= TILE_POINTS && got.len() as u64 == r["count"].as_u64().unwrap());
            let b: Vec<i64> = r["b"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_i64().unwrap())
                .collect();
            for (id, lon, lat) in got {
                assert!(b[0] <= lon && lon <= b[2] && b[1] <= lat && lat <= b[3]);
                assert!(seen.insert(id), "a point in two files");
            }
        }
        assert_eq!(seen.len(), 200_000, "every point once");
        eprintln!(
            "map points of a city of 200,000 images: a script of {} bytes and {} tiles of at most {} bytes",
            files.script.len(),
            files.tiles.len(),
            files.tiles.iter().map(String::len).max().unwrap_or(0)
        );
        // A small place keeps everything in its script, as before.
        let small = place_points("s", "s", &splits, &pts[..100], "data/points-s/");
        assert!(small.tiles.is_empty());
        let v = decode(&small.script);
        assert!(v.get("tiles").is_none() && v.get("dir").is_none());
        assert_eq!(v["ids"].as_array().unwrap().len(), 100);
    }
}
