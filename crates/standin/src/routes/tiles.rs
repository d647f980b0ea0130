//! Mapillary's coverage tiles, from the recorded ones; a tile without a
//! recording is empty, as the real server's are where there is no imagery.

use crate::http::{Request, Response};
use crate::service::Service;
use crate::state::State;

use super::auth::mapillary_auth;

/// `/tiles/maps/vtp/mly1_public/2/{z}/{x}/{y}`, `rest` being `{z}/{x}/{y}`.
pub(super) fn answer(state: &State, rest: &str, req: &Request) -> Response {
    if let Some(r) = mapillary_auth(state, req, Service::Tiles) {
        return r;
    }
    let parts: Vec<u32> = rest.split('/').filter_map(|p| p.parse().ok()).collect();
    match parts.as_slice() {
        [z, x, y] => {
            let p = state
                .data
                .fixtures
                .join(format!("mapillary/tiles/mly1_public/2/{z}/{x}/{y}.mvt"));
            // Tiles without recorded data are empty, as on the real
            // server for places without imagery.
            let body = std::fs::read(p).unwrap_or_default();
            Response::new(200, "application/x-protobuf", body)
        }
        _ => Response::text(404, "no such tile"),
    }
}
