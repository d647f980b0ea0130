//! Who may ask Mapillary: the token checks of the coverage tiles (header,
//! query or either, [`TileAuth`]) and of the Graph API (the header only),
//! answered with the recorded invalid-token error when they fail.

use crate::http::{Request, Response};
use crate::modes::TileAuth;
use crate::service::Service;
use crate::state::State;

fn valid_token(t: &str) -> bool {
    // A well-formed token the server has revoked, for clients' error
    // paths: anything with "revoked" in it.
    t.starts_with("MLY") && t.len() > 10 && !t.contains("revoked")
}

/// `None` when the request may go on, else the refusal.
pub(super) fn mapillary_auth(state: &State, req: &Request, service: Service) -> Option<Response> {
    let header = req
        .header("authorization")
        .and_then(|h| h.strip_prefix("OAuth "));
    let query = req.param("access_token");
    let ok = match service {
        Service::Tiles => {
            let mode = state.modes.lock().expect("modes").tile_auth;
            let by_header = header.is_some_and(valid_token);
            let by_query = query.is_some_and(valid_token);
            match mode {
                TileAuth::Either => by_header || by_query,
                TileAuth::HeaderOnly => by_header,
                TileAuth::QueryOnly => by_query,
            }
        }
        _ => {
            if query.is_some() {
                // The Graph API takes the header; mapit never puts the token
                // in a Graph URL, where it would end up in logs.
                return Some(Response::text(
                    400,
                    "stand-in: access_token in a Graph API URL is refused, use the Authorization header",
                ));
            }
            header.is_some_and(valid_token)
        }
    };
    (!ok).then(|| Response::json(401, state.data.bad_token_body.clone()))
}
