//! Nominatim, OpenStreetMap's geocoder: the answer of `/search` as places.
//!
//! The data engine (a city name → the place's box or outline) and the
//! browser app (a search box → where to fly) read the same answers, so they
//! share this parser. Nominatim writes coordinates as JSON strings
//! (`"lat": "39.06"`) in `format=json`/`jsonv2`, and as numbers in some
//! proxies' copies; both are accepted.

use serde_json::Value;

/// Why a Nominatim answer could not be read.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum NominatimError {
    /// Not JSON at all (an HTML error page, a truncated body).
    #[error("Nominatim's answer is not JSON: {0}")]
    NotJson(String),
    /// JSON, but not the list of places `/search` returns.
    #[error("Nominatim's answer is not a list of places")]
    NotAList,
}

/// One place of a `/search` answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Place {
    /// `display_name` (empty when absent).
    pub name: String,
    /// Latitude of the place's centre, degrees.
    pub lat: f64,
    /// Longitude of the place's centre, degrees.
    pub lon: f64,
    /// `boundingbox` as Nominatim orders it: south, north, west, east.
    pub bbox: Option<[f64; 4]>,
    /// The place's whole JSON object (ids, `geojson` outline, …) for callers
    /// that keep more than the above.
    pub raw: Value,
}

impl Place {
    /// The bounding box as (west, south, east, north), when there is one.
    pub fn wsen(&self) -> Option<[f64; 4]> {
        self.bbox.map(|[s, n, w, e]| [w, s, e, n])
    }
}

/// Parses the answer of `/search?format=json` (or `jsonv2`). Entries without
/// a readable position are left out; a `boundingbox` that is not four
/// numbers reads as none.
pub fn parse_places(body: &[u8]) -> Result<Vec<Place>, NominatimError> {
    let v: Value =
        serde_json::from_slice(body).map_err(|e| NominatimError::NotJson(e.to_string()))?;
    let arr = v.as_array().ok_or(NominatimError::NotAList)?;
    Ok(arr
        .iter()
        .filter_map(|p| {
            let bbox = p
                .get("boundingbox")
                .and_then(Value::as_array)
                .and_then(|b| {
                    let v: Vec<f64> = b.iter().map(number).collect::<Option<_>>()?;
                    <[f64; 4]>::try_from(v).ok()
                });
            Some(Place {
                name: p
                    .get("display_name")
                    .and_then(Value::as_str)
                    .unwrap_or("")
                    .to_string(),
                lat: p.get("lat").and_then(number)?,
                lon: p.get("lon").and_then(number)?,
                bbox,
                raw: p.clone(),
            })
        })
        .collect())
}

fn number(x: &Value) -> Option<f64> {
    let v = x
        .as_str()
        .and_then(|s| s.trim().parse::<f64>().ok())
        .or_else(|| x.as_f64())?;
    v.is_finite().then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn places_parse_with_string_or_number_coordinates() {
        let body = br#"[{"display_name":"Grand Junction, Colorado","lat":"39.06","lon":"-108.55",
            "boundingbox":["39.0","39.1","-108.6","-108.5"], "osm_id": 112},
            {"display_name":"x","lat":1.5,"lon":2.5,"boundingbox":[1,2,3]},
            {"display_name":"no position"}]"#;
        let p = parse_places(body).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].name, "Grand Junction, Colorado");
        assert_eq!(p[0].bbox, Some([39.0, 39.1, -108.6, -108.5]));
        assert_eq!(p[0].wsen(), Some([-108.6, 39.0, -108.5, 39.1]));
        assert_eq!(p[0].raw["osm_id"], 112);
        assert_eq!((p[1].lat, p[1].lon, p[1].bbox), (1.5, 2.5, None));
    }

    #[test]
    fn what_is_not_a_list_of_places_is_an_error() {
        assert!(parse_places(b"[]").unwrap().is_empty());
        assert!(matches!(
            parse_places(b"<html>"),
            Err(NominatimError::NotJson(_))
        ));
        assert_eq!(
            parse_places(b"{\"error\": 1}"),
            Err(NominatimError::NotAList)
        );
    }
}
