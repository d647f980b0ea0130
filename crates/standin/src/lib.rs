//! A local stand-in for the services mapit talks to, answering from the
//! recorded fixtures in the real formats.
//!
//! Tests and the offline demo cannot reach Nominatim, Mapillary or
//! Overpass, so [`StandIn::start`] runs a small HTTP/1.1 server on
//! 127.0.0.1 that answers:
//!
//! | path | as | from |
//! |---|---|---|
//! | `/nominatim/search?city=…` | Nominatim search (JSON) | one place, "Grand Junction", covering the recorded tiles and sequence |
//! | `/tiles/maps/vtp/mly1_public/2/{z}/{x}/{y}` | Mapillary coverage tiles (MVT) | `mapillary/tiles/` |
//! | `/graph/{id}?fields=…`, `/graph/images?…`, `/graph/image_ids?sequence_id=…` | Graph API v4 | `mapillary/graph/` |
//! | `/cdn/{id}.jpg` | image bytes behind the Graph API's `thumb_*_url`s | `images/lund/*.jpg` |
//! | `/overpass/map?bbox=…`, `/overpass/interpreter`, `/overpass/status` | Overpass (OSM XML; the status page) | an OSM fixture, moved (see below) |
//! | `/hf/{owner}/{repo}/resolve/{rev}/{path}` | Hugging Face files, with `Range` (206, `Content-Range`), or as the Hub does, a 302 to a CDN on another port ([`HfMode`]) | [`Options::weights`] |
//!
//! **Pairings made for plumbing tests, not real data.** The recorded
//! Mapillary entities (Grand Junction, Colorado) have no pixels and no OSM
//! around them. The stand-in therefore serves each image id's
//! `thumb_*_url` as one of the real Lund street photos, and serves an OSM
//! fixture (Neukölln by default) *translated* so that its centre lies on
//! the recorded sequence. Pixels, poses and maps are each real, but they do
//! not belong together. With [`Options::replicas`] the recorded sequence is
//! also copied, shifted east 50 m per copy, under new ids: synthetic data for
//! scale tests, never mixed into the default answers.
//!
//! Mapillary requests need `Authorization: OAuth MLY…` (coverage tiles also
//! take `?access_token=`, or only one of the two: [`Modes::tile_auth`]);
//! anything else, and any token containing `revoked`, gets the recorded
//! invalid-token error.
//! Every answer carries `Access-Control-Allow-Origin: *` and CORS
//! preflights are answered, as the real services do, so the browser app can
//! be tested against it from another origin. Faults can be queued per service from
//! the API ([`StandIn::inject`]) or over HTTP (`POST
//! /_control/fault?service=graph&kind=429&times=2`, see [`Fault`]), and the
//! modes set with `POST /_control/mode?tile_auth=query&ranges=off`; `GET
//! /_control/counts` and `/_control/bytes` report requests and body bytes per
//! service. That is how an out-of-process run (`mapit fixtures serve`) is
//! driven.
//!
//! The services' refusals — Graph query timeouts, Mapillary's rate-limit
//! windows, Overpass's slots and out-of-memory remarks — are modes too
//! ([`AdmissionModes`], module `admission`), so a client is tested against
//! a server as rough as the real ones.
//!
//! The crate's modules, one job each: `standin` (the running server,
//! [`StandIn`]) started with `options` ([`Options`]) in `modes`
//! ([`Modes`]); `state` (what the connection threads share); `server` (the
//! connection loop, over `http`); `routes` (what each path answers, from
//! `fixtures`, with `osm_xml`, `hf` and `admission`); `fault` ([`Fault`]),
//! `service` ([`Service`]) and `urls` ([`ServiceUrls`]).
#![warn(missing_docs)]

mod admission;
mod fault;
mod fixtures;
mod hf;
mod http;
mod modes;
mod options;
mod osm_xml;
mod routes;
mod server;
mod service;
mod standin;
mod state;
mod urls;

pub use admission::AdmissionModes;
pub use fault::Fault;
#[doc(hidden)]
pub use http::parse_requests;
pub use modes::{HfMode, Modes, TileAuth};
pub use options::Options;
pub use service::Service;
pub use standin::StandIn;
pub use urls::{service_urls, ServiceUrls};
