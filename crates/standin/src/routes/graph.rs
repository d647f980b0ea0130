//! The Graph API v4 as mapit asks it: an image entity (only the fields
//! asked for), an `/images` search over the documented parameters, a
//! sequence's image ids, and the recorded errors for a missing object, a
//! bad request and a search too costly for the server (an admission mode).

use mapit_core::time::days_from_civil;
use serde_json::{json, Value};

use crate::admission;
use crate::fixtures::Data;
use crate::http::{Request, Response};
use crate::service::Service;
use crate::state::State;

use super::auth::mapillary_auth;
use super::bbox::parse_bbox;

/// `/graph/{rest}`: `images`, `image_ids` or an object id.
pub(super) fn answer(state: &State, rest: &str, req: &Request) -> Response {
    if let Some(r) = mapillary_auth(state, req, Service::Graph) {
        return r;
    }
    let modes = state.modes.lock().expect("modes").admission;
    if rest == "images" {
        let too_big = modes.search_timeout_above.is_some_and(|limit| {
            req.param("bbox")
                .and_then(parse_bbox)
                .is_some_and(|b| admission::area(b) > limit)
        });
        if too_big {
            return admission::query_timeout();
        }
    }
    graph(&state.data, rest, req)
}

/// The Graph API's answer for an id it does not know (code 100).
fn graph_error_missing(id: &str) -> Response {
    let body = json!({"error": {
        "message": format!("Unsupported get request. Object with ID '{id}' does not exist, cannot be loaded due to missing permissions, or does not support this operation"),
        "type": "MLYApiException", "code": 100, "error_subcode": 33, "fbtrace_id": "standin"}});
    Response::json(400, body.to_string())
}

/// The answer to an admitted Graph request.
fn graph(d: &Data, rest: &str, req: &Request) -> Response {
    let fields = req.param("fields");
    match rest {
        "images" => {
            let bbox = req.param("bbox").and_then(parse_bbox);
            if req.param("bbox").is_some() && bbox.is_none() {
                return Response::json(400, json!({"error": {"message": "Invalid bbox", "type": "MLYApiException", "code": 100}}).to_string());
            }
            let limit: usize = req.param("limit").and_then(|l| l.parse().ok()).unwrap_or(2000).min(2000);
            // Documented search parameters: bbox, start/end_captured_at,
            // limit, organization_id, sequence_ids, fields.
            let seq = req.param("sequence_ids");
            let data: Vec<Value> = d
                .images
                .values()
                .filter(|v| {
                    let c = &v["geometry"]["coordinates"];
                    let (lon, lat) = (c[0].as_f64().unwrap_or(f64::NAN), c[1].as_f64().unwrap_or(f64::NAN));
                    bbox.is_none_or(|b| lon >= b[0] && lat >= b[1] && lon <= b[2] && lat <= b[3])
                        && seq.is_none_or(|s| s.split(',').any(|s| v["sequence"].as_str() == Some(s)))
                        && captured_between(v, req.param("start_captured_at"), req.param("end_captured_at"))
                })
                .take(limit)
                .map(|v| select_fields(v, fields))
                .collect();
            Response::json(200, json!({ "data": data }).to_string())
        }
        "image_ids" => match req.param("sequence_id") {
            Some(seq) => match d.sequences.get(seq) {
                Some(b) => Response::json(200, b.clone()),
                None => Response::json(200, r#"{"data":[]}"#),
            },
            None => Response::json(400, json!({"error": {"message": "sequence_id is required", "type": "MLYApiException", "code": 100}}).to_string()),
        },
        id => match d.images.get(id).or_else(|| d.others.get(id)) {
            Some(v) => Response::json(200, select_fields(v, fields).to_string()),
            None => graph_error_missing(id),
        },
    }
}

/// The entity with only `fields` (and the id, always), as the API answers.
fn select_fields(entity: &Value, fields: Option<&str>) -> Value {
    let Some(fields) = fields else {
        return json!({ "id": entity["id"] });
    };
    let mut out = serde_json::Map::new();
    for f in fields.split(',').map(str::trim).filter(|f| !f.is_empty()) {
        if let Some(v) = entity.get(f) {
            out.insert(f.to_string(), v.clone());
        }
    }
    out.insert("id".into(), entity["id"].clone());
    Value::Object(out)
}

/// `captured_at` (ms since the epoch) against ISO 8601 bounds; only the
/// date part of a bound is read (`2019-07-21` or `2019-07-21T…`).
fn captured_between(v: &Value, start: Option<&str>, end: Option<&str>) -> bool {
    let Some(ms) = v["captured_at"].as_i64() else {
        return start.is_none() && end.is_none();
    };
    let day = |s: &str| -> Option<i64> {
        let d = s.get(..10)?;
        let days = days_from_civil(
            d.get(..4)?.parse().ok()?,
            d.get(5..7)?.parse().ok()?,
            d.get(8..10)?.parse().ok()?,
        );
        Some(days * 86_400_000)
    };
    start.and_then(day).is_none_or(|s| ms >= s)
        && end.and_then(day).is_none_or(|e| ms < e + 86_400_000)
}
