//! The stand-in's own control API (`/_control/…`): queue faults, set the
//! modes, read the counts, reset — how a run in another process
//! (`mapit fixtures serve`) is driven.

use std::collections::HashMap;

use serde_json::{json, Value};

use crate::fault::Fault;
use crate::http::{Request, Response};
use crate::modes::{HfMode, TileAuth};
use crate::service::Service;
use crate::state::State;

/// `/_control/{what}`.
pub(super) fn answer(state: &State, what: &str, req: &Request) -> Response {
    if matches!(what, "fault" | "reset" | "mode") && req.method != "POST" {
        return Response::text(405, "use POST");
    }
    match what {
        "fault" => {
            let service = req.param("service").and_then(Service::parse);
            let fault = req.param("kind").and_then(Fault::parse);
            let times: usize = req.param("times").and_then(|t| t.parse().ok()).unwrap_or(1);
            match (service, fault) {
                (Some(s), Some(f)) => {
                    state.inject(s, f, times);
                    Response::text(200, "ok")
                }
                _ => Response::text(400, "need service=nominatim|tiles|graph|cdn|overpass|weights and kind=429|500|504|truncate|slow:<ms>|query-timeout|remark-timeout|remark-oom"),
            }
        }
        "counts" => per_service(&state.counts.lock().expect("counts")),
        "bytes" => per_service(&state.bytes.lock().expect("bytes")),
        "mode" => {
            let mut modes = state.modes.lock().expect("modes");
            if let Some(t) = req.param("tile_auth") {
                match TileAuth::parse(t) {
                    Some(t) => modes.tile_auth = t,
                    None => return Response::text(400, "tile_auth=either|header|query"),
                }
            }
            if let Some(r) = req.param("ranges") {
                match r {
                    "on" => modes.ranges = true,
                    "off" => modes.ranges = false,
                    _ => return Response::text(400, "ranges=on|off"),
                }
            }
            if let Some(h) = req.param("hf") {
                match HfMode::parse(h) {
                    Some(h) => modes.hf = h,
                    None => return Response::text(400, "hf=direct|redirect|strict"),
                }
            }
            for (k, v) in &req.query {
                if let Err(e) = modes.admission.set(k, v) {
                    return Response::text(400, &e);
                }
            }
            Response::text(200, "ok")
        }
        "overpass" => {
            let (max_in_flight, refused) = state.admission.overpass_counts();
            Response::json(
                200,
                json!({"max_in_flight": max_in_flight, "refused_for_slots": refused}).to_string(),
            )
        }
        "reset" => {
            state.admission.reset();
            state.faults.lock().expect("faults").clear();
            state.counts.lock().expect("counts").clear();
            state.bytes.lock().expect("bytes").clear();
            Response::text(200, "ok")
        }
        _ => Response::text(404, "unknown control"),
    }
}

/// A per-service tally as a JSON object keyed by the lower-case service
/// name (`{"graph": 3}`).
fn per_service<T: Copy + Into<Value>>(tally: &HashMap<Service, T>) -> Response {
    let m: serde_json::Map<String, Value> = tally
        .iter()
        .map(|(k, v)| (format!("{k:?}").to_lowercase(), (*v).into()))
        .collect();
    Response::json(200, Value::Object(m).to_string())
}
