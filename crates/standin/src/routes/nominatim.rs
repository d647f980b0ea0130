//! Nominatim's search: the one place it knows, "Grand Junction", whose
//! box covers the recorded tiles and sequence, with its outline when asked.

use serde_json::json;

use crate::fixtures::Data;
use crate::http::{Request, Response};

/// `/nominatim/search?city=…` (or `q=…`).
pub(super) fn search(d: &Data, req: &Request) -> Response {
    if req.header("user-agent").is_none_or(|u| u.trim().is_empty()) {
        // Nominatim's usage policy requires an identifying User-Agent.
        return Response::text(403, "Access blocked: provide a valid User-Agent");
    }
    let name = req
        .param("city")
        .or(req.param("q"))
        .unwrap_or("")
        .to_lowercase();
    if !name.contains("grand junction") {
        return Response::json(200, "[]");
    }
    let [w, s, e, n] = d.place_bbox;
    let mut place = json!({
        "place_id": 307_483_052,
        "licence": "Data © OpenStreetMap contributors, ODbL 1.0. http://osm.org/copyright",
        "osm_type": "relation",
        "osm_id": 112_311,
        "lat": format!("{:.7}", (s + n) / 2.0),
        "lon": format!("{:.7}", (w + e) / 2.0),
        "class": "boundary",
        "type": "administrative",
        "display_name": "Grand Junction, Mesa County, Colorado, United States",
        "boundingbox": [format!("{s:.7}"), format!("{n:.7}"), format!("{w:.7}"), format!("{e:.7}")],
    });
    if req.param("polygon_geojson") == Some("1") {
        place["geojson"] = json!({
            "type": "Polygon",
            "coordinates": [[[w, s], [e, s], [e, n], [w, n], [w, s]]],
        });
    }
    Response::json(200, json!([place]).to_string())
}
