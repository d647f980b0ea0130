//! Overpass as mapit asks it: `map?bbox=` and `interpreter` (the box read
//! from the query's first `(s,w,n,e)` filter), answered with the moved OSM
//! fixture in OSM XML; the status page; and the admission modes' refusals
//! that read the request (no User-Agent, a box too large for the server's
//! memory). Slots are held by the connection loop (`crate::server`).

use crate::admission;
use crate::fixtures::Data;
use crate::http::{Request, Response};
use crate::osm_xml;
use crate::state::State;

use super::bbox::parse_bbox;

/// `/overpass/{rest}`: `map`, `interpreter` or `status`.
pub(super) fn answer(state: &State, rest: &str, req: &Request) -> Response {
    if let Some(r) = admission::overpass_user_agent(req) {
        return r;
    }
    let modes = state.modes.lock().expect("modes").admission;
    if rest == "status" {
        return state.admission.overpass_status(&modes);
    }
    overpass(&state.data, rest, req, &modes)
}

/// A query's answer: the fixture's data in the box it asks for.
fn overpass(d: &Data, rest: &str, req: &Request, modes: &admission::AdmissionModes) -> Response {
    let bbox = match rest {
        "map" => req.param("bbox").and_then(parse_bbox),
        "interpreter" => {
            let body_q = crate::http::parse_query(&String::from_utf8_lossy(&req.body));
            let ql = req.param("data").map(str::to_string).or_else(|| {
                body_q
                    .iter()
                    .find(|(k, _)| k == "data")
                    .map(|(_, v)| v.clone())
            });
            ql.as_deref()
                .and_then(ql_bbox)
                .map(|[s, w, n, e]| [w, s, e, n])
        }
        _ => return Response::text(404, "unknown Overpass endpoint"),
    };
    match bbox {
        Some(b)
            if modes
                .overpass_max_area
                .is_some_and(|m| admission::area(b) > m) =>
        {
            admission::overpass_remark(admission::OOM_REMARK)
        }
        Some([w, s, e, n]) => {
            let xml = osm_xml::map_call(&d.osm, w, s, e, n);
            Response::new(200, "application/osm3s+xml", xml.into_bytes())
        }
        None => Response::text(
            400,
            "Error: need a bbox (map?bbox=w,s,e,n, or a (s,w,n,e) filter in the query)",
        ),
    }
}

/// The first `(s,w,n,e)` group of four numbers in an Overpass QL query.
fn ql_bbox(ql: &str) -> Option<[f64; 4]> {
    let mut rest = ql;
    while let Some(i) = rest.find('(') {
        let after = &rest[i + 1..];
        if let Some(j) = after.find(')') {
            let v: Option<Vec<f64>> = after[..j]
                .split(',')
                .map(|x| x.trim().parse().ok())
                .collect();
            if let Some(v) = v.filter(|v| v.len() == 4) {
                return Some([v[0], v[1], v[2], v[3]]);
            }
        }
        rest = after;
    }
    None
}
