//! The image bytes behind the Graph API's `thumb_*_url`s: each image id
//! gets one of the real Lund photos (a pairing for plumbing tests, not
//! real data), and a photo removed with `StandIn::remove_photo` is gone
//! for good.

use crate::http::Response;
use crate::state::State;

/// `/cdn/{id}.jpg`, `rest` being `{id}.jpg`.
pub(super) fn answer(state: &State, rest: &str) -> Response {
    let d = &state.data;
    let id = rest.trim_end_matches(".jpg");
    let gone = state.gone.lock().expect("gone").contains(id);
    match d.images.keys().position(|k| k == id).filter(|_| !gone) {
        Some(i) if !d.photos.is_empty() => match std::fs::read(&d.photos[i % d.photos.len()]) {
            Ok(body) => Response::new(200, "image/jpeg", body),
            Err(_) => Response::text(500, "photo unreadable"),
        },
        _ => Response::text(404, "Not Found"),
    }
}
