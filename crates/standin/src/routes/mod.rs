//! What each path answers, one module per service, from the fixtures
//! loaded once at start (`crate::fixtures`).
//!
//! [`handle`] sends a path to its service's module: `control` (the
//! stand-in's own `/_control/` API), `nominatim`, `tiles`, `graph`, `cdn`,
//! `overpass` and `weights` (Hugging Face's `resolve/` URLs and its CDN).
//! They share `auth` (the Mapillary token checks, [`crate::TileAuth`]) and `bbox`
//! (the `w,s,e,n` boxes of query strings), which use none of them.

mod auth;
mod bbox;
mod cdn;
mod control;
mod graph;
mod nominatim;
mod overpass;
mod tiles;
mod weights;

use crate::http::{Request, Response};
use crate::service::Service;
use crate::state::State;

/// Answers `req`; the service is `None` for control and unknown paths.
pub(crate) fn handle(state: &State, req: &Request) -> (Option<Service>, Response) {
    let path = req.path.as_str();
    if let Some(rest) = path.strip_prefix("/_control/") {
        return (None, control::answer(state, rest, req));
    }
    if path.starts_with("/nominatim/search") {
        return (
            Some(Service::Nominatim),
            nominatim::search(&state.data, req),
        );
    }
    if let Some(rest) = path.strip_prefix("/tiles/maps/vtp/mly1_public/2/") {
        return (Some(Service::Tiles), tiles::answer(state, rest, req));
    }
    if let Some(rest) = path.strip_prefix("/graph/") {
        return (Some(Service::Graph), graph::answer(state, rest, req));
    }
    if let Some(rest) = path.strip_prefix("/cdn/") {
        return (Some(Service::Cdn), cdn::answer(state, rest));
    }
    if let Some(rest) = path.strip_prefix("/overpass/") {
        return (Some(Service::Overpass), overpass::answer(state, rest, req));
    }
    if let Some(rest) = path.strip_prefix("/hf/") {
        return (Some(Service::Weights), weights::resolve(state, rest, req));
    }
    if let Some(rest) = path.strip_prefix(crate::hf::CDN_PREFIX) {
        return (Some(Service::Weights), weights::cdn(state, rest, req));
    }
    (None, Response::text(404, "stand-in: unknown path"))
}
