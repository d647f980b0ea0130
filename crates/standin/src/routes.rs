//! What each path answers, from the fixtures loaded once at start.

use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};

use mapit_core::{LatLon, LocalFrame};
use mapit_osm::OsmData;
use serde_json::{json, Value};

use crate::http::{Request, Response};
use crate::{admission, osm_xml, Fault, Options, State};

/// The services, for fault injection and request counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Service {
    /// Nominatim search.
    Nominatim,
    /// Mapillary vector tiles.
    Tiles,
    /// Mapillary Graph API.
    Graph,
    /// Image bytes.
    Cdn,
    /// Overpass API.
    Overpass,
    /// Model weights at Hugging Face-shaped paths.
    Weights,
}

impl Service {
    /// Parses `nominatim`, `tiles`, `graph`, `cdn`, `overpass`, `weights`.
    pub fn parse(s: &str) -> Option<Service> {
        Some(match s {
            "nominatim" => Service::Nominatim,
            "tiles" => Service::Tiles,
            "graph" => Service::Graph,
            "cdn" => Service::Cdn,
            "overpass" => Service::Overpass,
            "weights" => Service::Weights,
            _ => return None,
        })
    }
}

/// The place Nominatim knows, "Grand Junction": z14 tiles x 3250–3252,
/// y 6257–6258 — the four recorded coverage tiles (x 3251–3252) and the
/// tiles west of them where the recorded Graph sequence lies (served
/// empty, as no coverage was recorded there).
const PLACE_TILES: (u32, u32, u32, u32) = (3250, 3252, 6257, 6258);

fn tile_lon(x: u32) -> f64 {
    x as f64 / 16384.0 * 360.0 - 180.0
}
fn tile_lat(y: u32) -> f64 {
    (std::f64::consts::PI * (1.0 - 2.0 * y as f64 / 16384.0))
        .sinh()
        .atan()
        .to_degrees()
}

/// Fixtures in memory.
pub(crate) struct Data {
    fixtures: PathBuf,
    /// Image entities by id, thumb URLs pointing at the stand-in's CDN.
    images: BTreeMap<String, Value>,
    /// Other Graph objects (users) by id.
    others: BTreeMap<String, Value>,
    sequences: BTreeMap<String, Vec<u8>>,
    photos: Vec<PathBuf>,
    pub(crate) rate_limit_body: Vec<u8>,
    bad_token_body: Vec<u8>,
    osm: OsmData,
    place_bbox: [f64; 4],
    weights: Option<PathBuf>,
}

fn read(p: &Path) -> io::Result<Vec<u8>> {
    std::fs::read(p).map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", p.display())))
}

impl Data {
    pub(crate) fn load(o: &Options, base: &str) -> io::Result<Data> {
        let f = &o.fixtures;
        let mut images = BTreeMap::new();
        let mut others = BTreeMap::new();
        let graph = f.join("mapillary/graph");
        for e in std::fs::read_dir(&graph)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", graph.display())))?
        {
            let p = e?.path();
            if p.extension().is_some_and(|x| x == "json") {
                let mut v: Value = serde_json::from_slice(&read(&p)?).map_err(|e| {
                    io::Error::new(io::ErrorKind::InvalidData, format!("{}: {e}", p.display()))
                })?;
                let id = v["id"].as_str().unwrap_or_default().to_string();
                if v.get("geometry").is_some() {
                    for key in [
                        "thumb_256_url",
                        "thumb_1024_url",
                        "thumb_2048_url",
                        "thumb_original_url",
                    ] {
                        if v.get(key).is_some() {
                            v[key] = json!(format!("{base}/cdn/{id}.jpg"));
                        }
                    }
                    images.insert(id, v);
                } else {
                    others.insert(id, v);
                }
            }
        }
        // Synthetic copies (Options::replicas), each 50 m further east.
        let originals: Vec<Value> = images.values().cloned().collect();
        for r in 1..=o.replicas {
            for v in &originals {
                let mut c = v.clone();
                let id = format!("{r}{}", v["id"].as_str().unwrap_or_default());
                c["id"] = json!(id);
                if let Some(seq) = v["sequence"].as_str() {
                    c["sequence"] = json!(format!("{seq}r{r}"));
                }
                for key in ["geometry", "computed_geometry"] {
                    let coords = &mut c[key]["coordinates"];
                    if let (Some(lon), Some(lat)) = (coords[0].as_f64(), coords[1].as_f64()) {
                        let dlon =
                            o.replica_step_m * r as f64 / (111_320.0 * lat.to_radians().cos());
                        coords[0] = json!(lon + dlon);
                    }
                }
                for key in [
                    "thumb_256_url",
                    "thumb_1024_url",
                    "thumb_2048_url",
                    "thumb_original_url",
                ] {
                    if c.get(key).is_some() {
                        c[key] = json!(format!("{base}/cdn/{id}.jpg"));
                    }
                }
                images.insert(id, c);
            }
        }
        let mut sequences = BTreeMap::new();
        for e in std::fs::read_dir(graph.join("image_ids"))? {
            let p = e?.path();
            if let Some(seq) = p.file_stem().and_then(|s| s.to_str()) {
                sequences.insert(seq.to_string(), read(&p)?);
            }
        }
        let mut photos: Vec<PathBuf> = std::fs::read_dir(f.join("images/lund"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "jpg"))
            .collect();
        photos.sort();

        // Move the OSM fixture onto the recorded sequence, keeping metric
        // geometry: through the source's and the target's tangent planes.
        let bytes = read(&f.join(&o.osm))?;
        let mut osm = mapit_osm::read_any(&bytes)
            .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, format!("{}: {e}", o.osm)))?;
        let target = {
            let pts: Vec<(f64, f64)> = images
                .values()
                .filter_map(|v| {
                    let c = v["computed_geometry"]["coordinates"].as_array()?;
                    Some((c[1].as_f64()?, c[0].as_f64()?))
                })
                .collect();
            let n = pts.len().max(1) as f64;
            LatLon::new(
                pts.iter().map(|p| p.0).sum::<f64>() / n,
                pts.iter().map(|p| p.1).sum::<f64>() / n,
            )
        };
        // The neighbourhood's centre: the median vertex (extents are skewed
        // by whole ways and relations reaching far out).
        let mut lats: Vec<f64> = osm
            .ways
            .iter()
            .flat_map(|w| w.coords.iter().map(|c| c.lat))
            .collect();
        let mut lons: Vec<f64> = osm
            .ways
            .iter()
            .flat_map(|w| w.coords.iter().map(|c| c.lon))
            .collect();
        if !lats.is_empty() {
            lats.sort_by(f64::total_cmp);
            lons.sort_by(f64::total_cmp);
            let src = LocalFrame::new(LatLon::new(lats[lats.len() / 2], lons[lons.len() / 2]));
            let dst = LocalFrame::new(target);
            let mv = |p: &mut mapit_osm::LatLon| {
                let q = dst.to_latlon(src.to_local(LatLon::new(p.lat, p.lon)));
                *p = mapit_osm::LatLon::new(q.lat, q.lon);
            };
            osm.nodes.iter_mut().for_each(|n| mv(&mut n.pos));
            osm.ways
                .iter_mut()
                .for_each(|w| w.coords.iter_mut().for_each(&mv));
            osm.bounds = None;
            osm.rebuild_index();
        }
        let (x0, x1, y0, y1) = PLACE_TILES;
        Ok(Data {
            fixtures: f.clone(),
            images,
            others,
            sequences,
            photos,
            rate_limit_body: read(
                &f.join("mapillary/errors/application_request_limit_reached.json"),
            )?,
            bad_token_body: read(&f.join("mapillary/errors/internal_server_error.json"))?,
            osm,
            // west, south, east, north
            place_bbox: [
                tile_lon(x0),
                tile_lat(y1 + 1),
                tile_lon(x1 + 1),
                tile_lat(y0),
            ],
            weights: o.weights.clone(),
        })
    }
}

/// How the coverage tiles accept the token. Mapillary documents
/// `?access_token=` for tiles and the header for the Graph API; which of
/// the two the tile server takes in practice cannot be checked from here,
/// so a client must work with either ([`crate::Modes::tile_auth`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TileAuth {
    /// The header or the query parameter (the default).
    Either,
    /// Only `Authorization: OAuth …`; a token in the URL is ignored.
    HeaderOnly,
    /// Only `?access_token=…`; the header is ignored, as by a server that
    /// never looks at it.
    QueryOnly,
}

impl TileAuth {
    /// Parses `either`, `header`, `query`.
    pub fn parse(s: &str) -> Option<TileAuth> {
        match s {
            "either" => Some(TileAuth::Either),
            "header" => Some(TileAuth::HeaderOnly),
            "query" => Some(TileAuth::QueryOnly),
            _ => None,
        }
    }
}

fn valid_token(t: &str) -> bool {
    // A well-formed token the server has revoked, for clients' error
    // paths: anything with "revoked" in it.
    t.starts_with("MLY") && t.len() > 10 && !t.contains("revoked")
}

/// `None` when the request may go on, else the refusal.
fn mapillary_auth(state: &State, req: &Request, service: Service) -> Option<Response> {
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
        let (y, m, dd): (i64, i64, i64) = (
            d.get(..4)?.parse().ok()?,
            d.get(5..7)?.parse().ok()?,
            d.get(8..10)?.parse().ok()?,
        );
        // Days from civil (proleptic Gregorian), then ms.
        let y2 = if m <= 2 { y - 1 } else { y };
        let era = y2.div_euclid(400);
        let yoe = y2 - era * 400;
        let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + dd - 1;
        let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
        Some((era * 146_097 + doe - 719_468) * 86_400_000)
    };
    start.and_then(day).is_none_or(|s| ms >= s)
        && end.and_then(day).is_none_or(|e| ms < e + 86_400_000)
}

fn parse_bbox(s: &str) -> Option<[f64; 4]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse().ok())
        .collect::<Option<_>>()?;
    (v.len() == 4 && v[0] <= v[2] && v[1] <= v[3]).then(|| [v[0], v[1], v[2], v[3]])
}

/// Answers `req`; the service is `None` for control and unknown paths.
pub(crate) fn handle(state: &State, req: &Request) -> (Option<Service>, Response) {
    let d = &state.data;
    let path = req.path.as_str();
    if let Some(rest) = path.strip_prefix("/_control/") {
        return (None, control(state, rest, req));
    }
    if let Some(_rest) = path.strip_prefix("/nominatim/search") {
        return (Some(Service::Nominatim), nominatim(d, req));
    }
    if let Some(rest) = path.strip_prefix("/tiles/maps/vtp/mly1_public/2/") {
        if let Some(r) = mapillary_auth(state, req, Service::Tiles) {
            return (Some(Service::Tiles), r);
        }
        let parts: Vec<u32> = rest.split('/').filter_map(|p| p.parse().ok()).collect();
        let r = match parts.as_slice() {
            [z, x, y] => {
                let p = d
                    .fixtures
                    .join(format!("mapillary/tiles/mly1_public/2/{z}/{x}/{y}.mvt"));
                // Tiles without recorded data are empty, as on the real
                // server for places without imagery.
                let body = std::fs::read(p).unwrap_or_default();
                Response::new(200, "application/x-protobuf", body)
            }
            _ => Response::text(404, "no such tile"),
        };
        return (Some(Service::Tiles), r);
    }
    if let Some(rest) = path.strip_prefix("/graph/") {
        if let Some(r) = mapillary_auth(state, req, Service::Graph) {
            return (Some(Service::Graph), r);
        }
        let modes = state.modes.lock().expect("modes").admission;
        if rest == "images" {
            let too_big = modes.search_timeout_above.is_some_and(|limit| {
                req.param("bbox")
                    .and_then(parse_bbox)
                    .is_some_and(|b| admission::area(b) > limit)
            });
            if too_big {
                return (Some(Service::Graph), admission::query_timeout());
            }
        }
        return (Some(Service::Graph), graph(d, rest, req));
    }
    if let Some(rest) = path.strip_prefix("/cdn/") {
        let id = rest.trim_end_matches(".jpg");
        let gone = state.gone.lock().expect("gone").contains(id);
        let r = match d.images.keys().position(|k| k == id).filter(|_| !gone) {
            Some(i) if !d.photos.is_empty() => match std::fs::read(&d.photos[i % d.photos.len()]) {
                Ok(body) => Response::new(200, "image/jpeg", body),
                Err(_) => Response::text(500, "photo unreadable"),
            },
            _ => Response::text(404, "Not Found"),
        };
        return (Some(Service::Cdn), r);
    }
    if let Some(rest) = path.strip_prefix("/overpass/") {
        if let Some(r) = admission::overpass_user_agent(req) {
            return (Some(Service::Overpass), r);
        }
        let modes = state.modes.lock().expect("modes").admission;
        if rest == "status" {
            return (
                Some(Service::Overpass),
                state.admission.overpass_status(&modes),
            );
        }
        return (Some(Service::Overpass), overpass(d, rest, req, &modes));
    }
    if let Some(rest) = path.strip_prefix("/hf/") {
        return (Some(Service::Weights), weights(state, rest, req));
    }
    if let Some(rest) = path.strip_prefix(crate::hf::CDN_PREFIX) {
        let r = crate::hf::cdn_path(rest, req).and_then(|rest| {
            let bytes = weights_file(state, &rest)?;
            let mut r = serve_bytes(state, &bytes, req);
            crate::hf::cdn_headers(&mut r, &bytes, &rest);
            Ok(r)
        });
        return (Some(Service::Weights), r.unwrap_or_else(|e| e));
    }
    (None, Response::text(404, "stand-in: unknown path"))
}

fn control(state: &State, what: &str, req: &Request) -> Response {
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
                    state.faults.lock().expect("faults").entry(s).or_default().extend(std::iter::repeat_n(f, times));
                    Response::text(200, "ok")
                }
                _ => Response::text(400, "need service=nominatim|tiles|graph|cdn|overpass|weights and kind=429|500|504|truncate|slow:<ms>|query-timeout|remark-timeout|remark-oom"),
            }
        }
        "counts" => {
            let counts = state.counts.lock().expect("counts");
            let m: serde_json::Map<String, Value> = counts
                .iter()
                .map(|(k, v)| (format!("{k:?}").to_lowercase(), json!(v)))
                .collect();
            Response::json(200, Value::Object(m).to_string())
        }
        "bytes" => {
            let bytes = state.bytes.lock().expect("bytes");
            let m: serde_json::Map<String, Value> = bytes
                .iter()
                .map(|(k, v)| (format!("{k:?}").to_lowercase(), json!(v)))
                .collect();
            Response::json(200, Value::Object(m).to_string())
        }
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
                match crate::hf::HfMode::parse(h) {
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

/// `/hf/{owner}/{repo}/resolve/{revision}/{path}`, as Hugging Face serves
/// a repository's files: from `{weights}/{owner}/{repo}/{path}`, with
/// `Range` requests answered 206 (one range: `bytes=a-b`, `bytes=a-`,
/// `bytes=-n`) unless [`crate::Modes::ranges`] is off, when the whole file
/// comes back with 200 as from a server that ignores the header. HEAD gets
/// the same headers without the body. In the Hub's redirect modes
/// (`crate::hf`) the answer is a 302 to the CDN instead.
fn weights(state: &State, rest: &str, req: &Request) -> Response {
    let bytes = match weights_file(state, rest) {
        Ok(b) => b,
        Err(r) => return r,
    };
    if let Some(r) = crate::hf::resolve(state, rest, &bytes) {
        return r;
    }
    serve_bytes(state, &bytes, req)
}

/// The file `{owner}/{repo}/resolve/{revision}/{path}` names, or the 404.
fn weights_file(state: &State, rest: &str) -> Result<Vec<u8>, Response> {
    let Some(dir) = &state.data.weights else {
        return Err(Response::text(
            404,
            "stand-in: no weights folder (Options::weights)",
        ));
    };
    let parts: Vec<&str> = rest.splitn(5, '/').collect();
    let [owner, repo, "resolve", _revision, file] = parts.as_slice() else {
        return Err(Response::text(404, "Entry not found"));
    };
    if [owner, repo].iter().any(|p| p.contains("..")) || file.split('/').any(|p| p == "..") {
        return Err(Response::text(400, "bad path"));
    }
    std::fs::read(dir.join(owner).join(repo).join(file))
        .map_err(|_| Response::text(404, "Entry not found"))
}

/// A file's bytes as answer to `req`: whole, or the range asked for.
fn serve_bytes(state: &State, bytes: &[u8], req: &Request) -> Response {
    let total = bytes.len() as u64;
    let ranges = state.modes.lock().expect("modes").ranges;
    let range = req.header("range").filter(|_| ranges);
    let mut r = match range.map(|h| parse_range(h, total)) {
        None => Response::new(200, "application/octet-stream", bytes.to_vec()),
        Some(Some((a, b))) => {
            let mut r = Response::new(
                206,
                "application/octet-stream",
                bytes[a as usize..=b as usize].to_vec(),
            );
            r.headers
                .push(("Content-Range", format!("bytes {a}-{b}/{total}")));
            r
        }
        Some(None) => {
            let mut r = Response::text(416, "Range Not Satisfiable");
            r.headers
                .push(("Content-Range", format!("bytes */{total}")));
            r
        }
    };
    if ranges {
        r.headers.push(("Accept-Ranges", "bytes".into()));
    }
    if req.method == "HEAD" {
        r.head_length = Some(r.body.len() as u64);
        r.body.clear();
    }
    r
}

/// One `bytes=` range of a `total`-byte file, as inclusive offsets; `None`
/// when it cannot be satisfied.
fn parse_range(header: &str, total: u64) -> Option<(u64, u64)> {
    let spec = header.trim().strip_prefix("bytes=")?;
    let (a, b) = spec.split_once('-')?;
    let (a, b) = match (a.trim(), b.trim()) {
        ("", n) => {
            let n: u64 = n.parse().ok()?;
            (total.checked_sub(n.min(total))?, total.checked_sub(1)?)
        }
        (a, "") => (a.parse().ok()?, total.checked_sub(1)?),
        (a, b) => (
            a.parse().ok()?,
            b.parse::<u64>().ok()?.min(total.checked_sub(1)?),
        ),
    };
    (a <= b && b < total).then_some((a, b))
}

fn nominatim(d: &Data, req: &Request) -> Response {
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

fn graph_error_missing(id: &str) -> Response {
    let body = json!({"error": {
        "message": format!("Unsupported get request. Object with ID '{id}' does not exist, cannot be loaded due to missing permissions, or does not support this operation"),
        "type": "MLYApiException", "code": 100, "error_subcode": 33, "fbtrace_id": "standin"}});
    Response::json(400, body.to_string())
}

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

#[cfg(test)]
mod tests {
    use super::parse_range;

    #[test]
    fn ranges_are_read_as_rfc_9110_writes_them() {
        assert_eq!(parse_range("bytes=0-99", 1000), Some((0, 99)));
        assert_eq!(parse_range("bytes=990-", 1000), Some((990, 999)));
        assert_eq!(parse_range("bytes=-10", 1000), Some((990, 999)));
        // A suffix longer than the file is the whole file; an end past it
        // is cut at the end.
        assert_eq!(parse_range("bytes=-5000", 1000), Some((0, 999)));
        assert_eq!(parse_range("bytes=900-5000", 1000), Some((900, 999)));
        for bad in [
            "bytes=1000-",
            "bytes=5-2",
            "items=0-1",
            "bytes=x-y",
            "bytes=-0",
        ] {
            assert_eq!(parse_range(bad, 1000), None, "{bad}");
        }
        assert_eq!(parse_range("bytes=0-0", 0), None);
    }
}
