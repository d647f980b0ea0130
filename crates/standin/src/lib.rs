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
#![warn(missing_docs)]

mod admission;
mod hf;
mod http;
mod osm_xml;
mod routes;
mod server;

use std::collections::HashMap;
use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

pub use admission::AdmissionModes;
pub use hf::HfMode;
#[doc(hidden)]
pub use http::parse_requests;
pub use routes::{Service, TileAuth};

/// A fault to answer a request with instead of the real answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// HTTP 429 with Mapillary's recorded transient error body
    /// (`"is_transient": true`, code 4).
    RateLimited,
    /// HTTP 500 with a plain-text body.
    ServerError,
    /// The right status and `Content-Length`, then only half the body and a
    /// closed connection.
    Truncated,
    /// The right answer after a delay (milliseconds).
    Slow(u64),
    /// The Graph API's "Query Timeout" (HTTP 400, code −2, subcode
    /// 3404014, `"is_transient": false`).
    QueryTimeout,
    /// HTTP 200 with an Overpass "Query timed out" runtime-error remark.
    RemarkTimeout,
    /// HTTP 200 with an Overpass "out of memory" runtime-error remark.
    RemarkOutOfMemory,
    /// HTTP 504 from a gateway in front of the service, without CORS
    /// headers (a browser sees a network error).
    GatewayTimeout,
}

impl Fault {
    /// Parses `429`, `500`, `504`, `truncate`, `slow:<ms>`,
    /// `query-timeout`, `remark-timeout`, `remark-oom`.
    pub fn parse(s: &str) -> Option<Fault> {
        match s {
            "429" => Some(Fault::RateLimited),
            "500" => Some(Fault::ServerError),
            "504" => Some(Fault::GatewayTimeout),
            "truncate" => Some(Fault::Truncated),
            "query-timeout" => Some(Fault::QueryTimeout),
            "remark-timeout" => Some(Fault::RemarkTimeout),
            "remark-oom" => Some(Fault::RemarkOutOfMemory),
            _ => s
                .strip_prefix("slow:")
                .and_then(|ms| ms.parse().ok())
                .map(Fault::Slow),
        }
    }
}

/// How to start a stand-in.
#[derive(Clone, Debug)]
pub struct Options {
    /// The shared fixtures folder.
    pub fixtures: PathBuf,
    /// Port on 127.0.0.1; 0 picks a free one.
    pub port: u16,
    /// The OSM fixture Overpass answers from, relative to `fixtures`.
    pub osm: String,
    /// Synthetic copies of the recorded sequence to add, each shifted 50 m
    /// further east with its own image and sequence ids (0: none). For
    /// measuring the engine at a scale the eight recorded images cannot
    /// give; the copies are not real data.
    pub replicas: usize,
    /// How far east each copy lies from the previous one, metres (50 by
    /// default; more spreads the copies over more z14 tiles).
    pub replica_step_m: f64,
    /// A folder served at Hugging Face-shaped paths,
    /// `/hf/{owner}/{repo}/resolve/{revision}/{path}` from
    /// `{weights}/{owner}/{repo}/{path}` (none: those paths answer 404).
    pub weights: Option<PathBuf>,
    /// How the services behave at start ([`StandIn::set_modes`] and
    /// `POST /_control/mode?…` change it later).
    pub modes: Modes,
}

/// Behaviours the real services may have that a client must cope with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Modes {
    /// How the coverage tiles take the token.
    pub tile_auth: TileAuth,
    /// Whether the weights answer `Range` requests (206) or ignore the
    /// header and send the whole file (200).
    pub ranges: bool,
    /// How the services turn requests away (all off by default).
    pub admission: AdmissionModes,
    /// How Hugging Face's `resolve/` URLs answer: the file itself, or a
    /// redirect to a CDN on another origin (module `hf`).
    pub hf: HfMode,
}

impl Default for Modes {
    fn default() -> Self {
        Modes {
            tile_auth: TileAuth::Either,
            ranges: true,
            admission: AdmissionModes::default(),
            hf: HfMode::default(),
        }
    }
}

impl Options {
    /// Defaults for a fixtures folder: any free port, Neukölln as the map.
    pub fn new(fixtures: impl Into<PathBuf>) -> Options {
        Options {
            fixtures: fixtures.into(),
            port: 0,
            osm: "osm/overpass-xml/neukolln.osm".into(),
            replicas: 0,
            replica_step_m: 50.0,
            weights: None,
            modes: Modes::default(),
        }
    }
}

/// Shared by the connection threads.
pub(crate) struct State {
    pub(crate) data: routes::Data,
    pub(crate) faults: Mutex<HashMap<Service, Vec<Fault>>>,
    pub(crate) counts: Mutex<HashMap<Service, usize>>,
    /// Body bytes sent, per service.
    pub(crate) bytes: Mutex<HashMap<Service, u64>>,
    pub(crate) modes: Mutex<Modes>,
    pub(crate) base: String,
    /// Image ids whose photo the CDN no longer has (404, for good).
    pub(crate) gone: Mutex<std::collections::BTreeSet<String>>,
    /// Windows and slots the services refuse by.
    pub(crate) admission: admission::Admission,
    /// The Hugging Face CDN's base URL (another port: another origin).
    pub(crate) hf_cdn_base: String,
}

/// A running stand-in server; stops when dropped.
pub struct StandIn {
    addr: SocketAddr,
    state: Arc<State>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    cdn: (SocketAddr, Option<JoinHandle<()>>),
}

/// The base URL of each service, for the engine's `--*-url` options.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServiceUrls {
    /// Nominatim (`…/search`).
    pub nominatim: String,
    /// Mapillary tiles (`…/maps/vtp/mly1_public/2/{z}/{x}/{y}`).
    pub tiles: String,
    /// Mapillary Graph API.
    pub graph: String,
    /// Overpass API (`…/map`, `…/interpreter`).
    pub overpass: String,
    /// Hugging Face file URLs (`…/{owner}/{repo}/resolve/{revision}/{path}`).
    pub weights: String,
}

impl StandIn {
    /// Loads the fixtures and starts serving.
    pub fn start(options: Options) -> io::Result<StandIn> {
        let listener = TcpListener::bind(("127.0.0.1", options.port))?;
        let addr = listener.local_addr()?;
        let base = format!("http://{addr}");
        let data = routes::Data::load(&options, &base)?;
        // The Hugging Face CDN's port: another origin than `base`.
        let cdn_listener = TcpListener::bind(("127.0.0.1", 0))?;
        let cdn_addr = cdn_listener.local_addr()?;
        let hf_cdn_base = format!("http://{cdn_addr}");
        let state = Arc::new(State {
            data,
            faults: Mutex::new(HashMap::new()),
            counts: Mutex::new(HashMap::new()),
            bytes: Mutex::new(HashMap::new()),
            modes: Mutex::new(options.modes),
            base,
            gone: Mutex::new(Default::default()),
            admission: admission::Admission::default(),
            hf_cdn_base,
        });
        let stop = Arc::new(AtomicBool::new(false));
        let cdn = accept(cdn_listener, state.clone(), stop.clone());
        let thread = accept(listener, state.clone(), stop.clone());
        Ok(StandIn {
            addr,
            state,
            stop,
            thread: Some(thread),
            cdn: (cdn_addr, Some(cdn)),
        })
    }

    /// `http://127.0.0.1:<port>`.
    pub fn base_url(&self) -> String {
        self.state.base.clone()
    }

    /// The address served.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The base URL of every service.
    pub fn urls(&self) -> ServiceUrls {
        service_urls(&self.state.base)
    }

    /// Answers the next `times` requests to `service` with `fault`.
    pub fn inject(&self, service: Service, fault: Fault, times: usize) {
        let mut f = self.state.faults.lock().expect("fault queue");
        f.entry(service)
            .or_default()
            .extend(std::iter::repeat_n(fault, times));
    }

    /// Makes the CDN answer 404 for `id`'s photo from now on, as for an
    /// image deleted after its metadata was read (a permanent failure).
    pub fn remove_photo(&self, id: &str) {
        self.state.gone.lock().expect("gone").insert(id.to_owned());
    }

    /// Requests answered so far, per service (faults included).
    pub fn counts(&self) -> HashMap<Service, usize> {
        self.state.counts.lock().expect("counts").clone()
    }

    /// Body bytes sent so far, per service.
    pub fn bytes(&self) -> HashMap<Service, u64> {
        self.state.bytes.lock().expect("bytes").clone()
    }

    /// The most Overpass queries that were in flight at once, and how many
    /// were refused for want of a slot.
    pub fn overpass_counts(&self) -> (usize, usize) {
        self.state.admission.overpass_counts()
    }

    /// Changes how the services behave from the next request on.
    pub fn set_modes(&self, modes: Modes) {
        *self.state.modes.lock().expect("modes") = modes;
    }

    /// Blocks serving until the process is killed (for `mapit fixtures serve`).
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Serves `listener`'s connections, each on its own thread, until `stop`.
fn accept(listener: TcpListener, state: Arc<State>, stop: Arc<AtomicBool>) -> JoinHandle<()> {
    std::thread::spawn(move || {
        for conn in listener.incoming() {
            if stop.load(Ordering::SeqCst) {
                break;
            }
            if let Ok(stream) = conn {
                let st = state.clone();
                std::thread::spawn(move || server::serve_connection(stream, &st));
            }
        }
    })
}

/// The service URLs under a base URL.
pub fn service_urls(base: &str) -> ServiceUrls {
    ServiceUrls {
        nominatim: format!("{base}/nominatim"),
        tiles: format!("{base}/tiles"),
        graph: format!("{base}/graph"),
        overpass: format!("{base}/overpass"),
        weights: format!("{base}/hf"),
    }
}

impl Drop for StandIn {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake the accept loop so it sees the flag.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
        let _ = TcpStream::connect_timeout(&self.cdn.0, Duration::from_millis(200));
        for t in [self.thread.take(), self.cdn.1.take()]
            .into_iter()
            .flatten()
        {
            let _ = t.join();
        }
    }
}
