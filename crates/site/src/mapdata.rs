//! The map's data: one script per place that pushes its points onto
//! `window.mapitPoints`.
//!
//! Scripts rather than JSON because `fetch` does not work from `file://`
//! and the Content-Security-Policy forbids inline data scripts; one file a
//! place so a page can load the places it wants. Positions are integers in
//! 1e-5 degree steps (about a metre), the first absolute and the others as
//! differences from the previous one: images along a sequence are a few
//! metres apart, so most numbers have one or two digits.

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
}

/// Quantisation of positions: 1e-5 degrees.
pub const STEPS_PER_DEGREE: f64 = 1e5;

/// The script for one place. Points with non-finite coordinates are left
/// out. Every string is written by serde_json, so no id or name can end the
/// string literal it sits in.
pub fn points_js(place: &str, place_slug: &str, splits: &[String], points: &[MapPoint]) -> String {
    let mut d = PlaceData {
        place,
        slug: place_slug,
        splits,
        ids: Vec::with_capacity(points.len()),
        s: Vec::with_capacity(points.len()),
        c: Vec::with_capacity(points.len() * 2),
    };
    let (mut plon, mut plat) = (0i64, 0i64);
    for p in points
        .iter()
        .filter(|p| p.lat.is_finite() && p.lon.is_finite())
    {
        let (lon, lat) = (
            (p.lon * STEPS_PER_DEGREE).round() as i64,
            (p.lat * STEPS_PER_DEGREE).round() as i64,
        );
        d.ids.push(&p.id_slug);
        d.s.push(p.split);
        d.c.push(lon - plon);
        d.c.push(lat - plat);
        (plon, plat) = (lon, lat);
    }
    let json = serde_json::to_string(&d).unwrap_or_else(|_| "null".into());
    format!("(window.mapitPoints = window.mapitPoints || []).push({json});\n")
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
}
