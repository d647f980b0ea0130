//! City outlines: polygons with holes, read from the GeoJSON Nominatim
//! returns, with shapely's strict point-in-polygon test (MIA's
//! `in_shape_filter`).

use serde_json::Value as Json;

use super::bbox::Bbox;
use super::error::TileError;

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

    /// Checks that every ring has at least three distinct valid vertices;
    /// errors name polygon `index` of the input.
    pub(super) fn validate(&self, index: usize) -> Result<(), TileError> {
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

/// One GeoJSON Polygon's `coordinates`: rings of `[lon, lat]`.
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

#[cfg(test)]
mod tests {
    use super::*;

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
