//! Reading pose lists, and making pose lists for benchmarks and demos.

use anyhow::{Context, Result};
use mapit_core::Pose;
use mapit_osm::OsmData;

/// A pose list entry that could not be used, with its position in the file.
#[derive(Debug)]
pub struct BadEntry {
    /// Index in the JSON array.
    pub index: usize,
    /// The id, if the entry had one.
    pub id: Option<String>,
    /// What is wrong.
    pub reason: String,
}

/// Parses a JSON array of `{"id", "lat", "lon", "heading"}` objects. A bad
/// entry does not spoil the others: it is returned separately.
pub fn parse(text: &str, source: &str) -> Result<(Vec<Pose>, Vec<BadEntry>)> {
    let values: Vec<serde_json::Value> = serde_json::from_str(text)
        .with_context(|| format!("{source}: expected a JSON array of poses"))?;
    let mut poses = Vec::with_capacity(values.len());
    let mut bad = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (index, v) in values.into_iter().enumerate() {
        let id = v.get("id").map(|id| match id {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        });
        // Mapillary ids are often written as JSON numbers.
        let mut v = v;
        if let (Some(obj), Some(id)) = (v.as_object_mut(), id.clone()) {
            obj.insert("id".into(), serde_json::Value::String(id));
        }
        match serde_json::from_value::<Pose>(v) {
            Ok(p) => match p.validate() {
                Ok(()) if !seen.insert(p.id.clone()) => bad.push(BadEntry {
                    index,
                    id,
                    reason: "duplicate id".into(),
                }),
                Ok(()) => poses.push(p),
                Err(reason) => bad.push(BadEntry { index, id, reason }),
            },
            Err(e) => bad.push(BadEntry {
                index,
                id,
                reason: e.to_string(),
            }),
        }
    }
    Ok((poses, bad))
}

/// `n` poses on road segments of `data`, heading along the road, spread
/// evenly over the ways that carry a `highway` tag for motor traffic.
/// Deterministic for given data.
pub fn on_roads(data: &OsmData, n: usize) -> Vec<Pose> {
    const ROADS: [&str; 9] = [
        "primary",
        "secondary",
        "tertiary",
        "residential",
        "unclassified",
        "living_street",
        "service",
        "trunk",
        "pedestrian",
    ];
    let segments: Vec<(mapit_osm::LatLon, mapit_osm::LatLon)> = data
        .ways
        .iter()
        .filter(|w| w.tags.get("highway").is_some_and(|h| ROADS.contains(&h)))
        .flat_map(|w| w.coords.windows(2).map(|s| (s[0], s[1])))
        .filter(|(a, b)| a != b)
        .collect();
    if segments.is_empty() {
        return Vec::new();
    }
    (0..n)
        .map(|i| {
            // Golden-ratio stepping spreads picks over the list without
            // clustering; the position along the segment varies too.
            let k = ((i as f64 * 0.618_033_988_75).fract() * segments.len() as f64) as usize;
            let (a, b) = segments[k.min(segments.len() - 1)];
            let t = (i as f64 * 0.381_966).fract();
            let lat = a.lat + t * (b.lat - a.lat);
            let lon = a.lon + t * (b.lon - a.lon);
            let de = (b.lon - a.lon) * a.lat.to_radians().cos();
            let dn = b.lat - a.lat;
            let heading = de.atan2(dn).to_degrees().rem_euclid(360.0);
            Pose {
                id: format!("pose{i:05}"),
                lat,
                lon,
                heading,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_entries_are_reported_and_the_rest_kept() {
        let text = r#"[
            {"id": "a", "lat": 60.1, "lon": 24.9, "heading": 0},
            {"id": 123, "lat": 60.1, "lon": 24.9, "heading": 10},
            {"id": "b", "lat": 60.1},
            {"id": "../x", "lat": 60.1, "lon": 24.9, "heading": 0},
            {"id": "a", "lat": 60.2, "lon": 24.9, "heading": 0}
        ]"#;
        let (ok, bad) = parse(text, "poses.json").unwrap();
        assert_eq!(
            ok.iter().map(|p| p.id.as_str()).collect::<Vec<_>>(),
            ["a", "123"]
        );
        assert_eq!(bad.iter().map(|b| b.index).collect::<Vec<_>>(), [2, 3, 4]);
        assert!(bad[0].reason.contains("lon"), "{}", bad[0].reason);
        assert!(parse("{}", "p.json")
            .unwrap_err()
            .to_string()
            .contains("p.json"));
    }
}
