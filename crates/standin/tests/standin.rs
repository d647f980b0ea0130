//! The stand-in answers in the real formats, refuses what the real
//! services refuse, and faults on demand.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;

use mapit_standin::{Fault, Options, Service, StandIn};

const TOKEN: &str = "MLY|1234567890|abcdef";

/// Overpass answers 406 to clients that do not identify themselves.
const UA: (&str, &str) = ("User-Agent", "mapit-test (+https://example.org)");

fn fixtures() -> PathBuf {
    mapit_fixtures::dir()
}

/// (status, body) of one request on a fresh connection.
fn get(s: &StandIn, path: &str, headers: &[(&str, &str)]) -> (u16, Vec<u8>) {
    request(s, "GET", path, headers, b"")
}

fn request(
    s: &StandIn,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> (u16, Vec<u8>) {
    let mut c = TcpStream::connect(s.addr()).unwrap();
    let mut req = format!(
        "{method} {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: {}\r\n",
        body.len()
    );
    for (k, v) in headers {
        req.push_str(&format!("{k}: {v}\r\n"));
    }
    req.push_str("\r\n");
    c.write_all(req.as_bytes()).unwrap();
    c.write_all(body).unwrap();
    let mut raw = Vec::new();
    let _ = c.read_to_end(&mut raw);
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a response head");
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let status: u16 = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (status, raw[split + 4..].to_vec())
}

fn auth() -> [(&'static str, &'static str); 1] {
    [("Authorization", "OAuth MLY|1234567890|abcdef")]
}

fn json(b: &[u8]) -> serde_json::Value {
    serde_json::from_slice(b).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(b)))
}

#[test]
fn nominatim_knows_grand_junction_and_wants_a_user_agent() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let (st, body) = get(&s, "/nominatim/search?city=Grand+Junction&state=&country=&format=json&limit=1&polygon_geojson=1", &[("User-Agent", "mapit-test")]);
    assert_eq!(st, 200);
    let v = json(&body);
    let bb: Vec<f64> = v[0]["boundingbox"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap().parse().unwrap())
        .collect();
    // [south, north, west, east] strings, as Nominatim writes them; z14
    // tiles x 3250–3252, y 6257–6258 (x = ⌊(lon + 180)/360 · 2¹⁴⌋).
    let lon = |x: f64| x / 16384.0 * 360.0 - 180.0;
    assert!(
        (bb[2] - lon(3250.0)).abs() < 1e-6 && (bb[3] - lon(3253.0)).abs() < 1e-6,
        "{bb:?}"
    );
    // It holds the recorded sequence (lat 39.0657–39.0692, lon −108.5708).
    assert!(
        bb[0] < 39.0657 && bb[1] > 39.0692 && bb[2] < -108.5708 && bb[3] > -108.5708,
        "{bb:?}"
    );
    assert_eq!(v[0]["geojson"]["type"], "Polygon");
    assert_eq!(
        json(
            &get(
                &s,
                "/nominatim/search?city=Atlantis&format=json",
                &[("User-Agent", "x")]
            )
            .1
        ),
        serde_json::json!([])
    );
    assert_eq!(get(&s, "/nominatim/search?city=Grand+Junction", &[]).0, 403);
}

#[test]
fn mapillary_wants_the_token_in_the_header_only() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let (st, body) = get(&s, "/graph/148137757289079?fields=id", &[]);
    assert_eq!(st, 401);
    assert_eq!(json(&body)["error"]["code"], 190);
    let (st, _) = get(
        &s,
        &format!("/graph/148137757289079?access_token={TOKEN}"),
        &auth(),
    );
    assert_eq!(st, 400);
    let (st, body) = get(&s, "/tiles/maps/vtp/mly1_public/2/14/3251/6257", &auth());
    assert_eq!(st, 200);
    let tile =
        std::fs::read(fixtures().join("mapillary/tiles/mly1_public/2/14/3251/6257.mvt")).unwrap();
    assert_eq!(body, tile);
    let (st, body) = get(&s, "/tiles/maps/vtp/mly1_public/2/14/1/1", &auth());
    assert_eq!((st, body.len()), (200, 0));
}

#[test]
fn graph_entities_searches_and_sequences() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let (st, body) = get(
        &s,
        "/graph/148137757289079?fields=computed_geometry,camera_type,thumb_2048_url",
        &auth(),
    );
    assert_eq!(st, 200);
    let v = json(&body);
    assert_eq!(v["camera_type"], "perspective");
    assert_eq!(v["id"], "148137757289079");
    assert!(v.get("altitude").is_none(), "only the fields asked for");
    let url = v["thumb_2048_url"].as_str().unwrap();
    assert!(url.starts_with(&s.base_url()) && url.ends_with("/cdn/148137757289079.jpg"));
    let (st, img) = get(&s, &url[s.base_url().len()..], &[]);
    assert_eq!((st, &img[..2]), (200, &[0xFF, 0xD8][..]));

    let (st, body) = get(&s, "/graph/999?fields=id", &auth());
    assert_eq!(st, 400);
    assert_eq!(json(&body)["error"]["code"], 100);

    let (_, body) = get(
        &s,
        "/graph/images?bbox=-108.571,39.066,-108.570,39.068&fields=id,captured_at&limit=100",
        &auth(),
    );
    let data = json(&body)["data"].as_array().unwrap().clone();
    // The recorded images whose original GPS lies in the box, read
    // independently from the fixture files.
    let expected: Vec<String> = std::fs::read_dir(fixtures().join("mapillary/graph"))
        .unwrap()
        .filter_map(|e| {
            let v: serde_json::Value =
                serde_json::from_slice(&std::fs::read(e.ok()?.path()).ok()?).ok()?;
            let c = v["geometry"]["coordinates"].as_array()?;
            let (lon, lat) = (c[0].as_f64()?, c[1].as_f64()?);
            ((-108.571..=-108.570).contains(&lon) && (39.066..=39.068).contains(&lat))
                .then(|| v["id"].as_str().unwrap().to_string())
        })
        .collect();
    assert!(!expected.is_empty());
    let mut got: Vec<String> = data
        .iter()
        .map(|d| d["id"].as_str().unwrap().to_string())
        .collect();
    got.sort();
    let mut expected = expected;
    expected.sort();
    assert_eq!(got, expected);
    assert!(data.iter().all(|d| d["captured_at"].is_number()));

    let (_, body) = get(&s, "/graph/images?bbox=-108.58,39.0,-108.56,39.1&sequence_ids=7nfcwfvjdtphz7yj6zat6a&start_captured_at=2019-07-21T00:00:00Z&end_captured_at=2019-07-21", &auth());
    // captured_at 1563721048460 is 2019-07-21T14:57Z: all eight images.
    assert_eq!(json(&body)["data"].as_array().unwrap().len(), 8);
    let (_, body) = get(
        &s,
        "/graph/images?bbox=-108.58,39.0,-108.56,39.1&start_captured_at=2019-07-22",
        &auth(),
    );
    assert_eq!(json(&body)["data"].as_array().unwrap().len(), 0);

    let (_, body) = get(
        &s,
        "/graph/image_ids?sequence_id=7nfcwfvjdtphz7yj6zat6a",
        &auth(),
    );
    assert_eq!(json(&body)["data"].as_array().unwrap().len(), 8);
}

#[test]
fn overpass_serves_the_moved_map_around_the_sequence() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let (st, body) = get(
        &s,
        "/overpass/map?bbox=-108.5725,39.0660,-108.5690,39.0690",
        &[UA],
    );
    assert_eq!(st, 200);
    let data = mapit_osm::read_osm_xml(&body).unwrap();
    assert!(
        data.ways.len() > 20 && data.nodes.len() > 100,
        "{} ways",
        data.ways.len()
    );
    assert!(data
        .ways
        .iter()
        .any(|w| w.tags.get("highway") == Some("residential")));
    // Every way has a node in the box; relations are not completed.
    for w in &data.ways {
        assert!(w
            .coords
            .iter()
            .any(|c| (39.0660..=39.0690).contains(&c.lat)
                && (-108.5725..=-108.5690).contains(&c.lon)));
    }
    let q = "data=%5Bout%3Axml%5D%3B%28nwr%2839.0660%2C-108.5725%2C39.0690%2C-108.5690%29%3B%29%3Bout+body%3B";
    let (st, body2) = request(
        &s,
        "POST",
        "/overpass/interpreter",
        &[("Content-Type", "application/x-www-form-urlencoded"), UA],
        q.as_bytes(),
    );
    assert_eq!(st, 200);
    assert_eq!(body2, body);
    assert_eq!(get(&s, "/overpass/map", &[UA]).0, 400);
}

#[test]
fn faults_are_served_in_order_then_the_real_answer() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    s.inject(Service::Graph, Fault::RateLimited, 1);
    s.inject(Service::Graph, Fault::ServerError, 1);
    s.inject(Service::Graph, Fault::Truncated, 1);
    let path = "/graph/148137757289079?fields=id,camera_type";
    let (st, body) = get(&s, path, &auth());
    assert_eq!(st, 429);
    assert_eq!(json(&body)["error"]["is_transient"], true);
    assert_eq!(get(&s, path, &auth()).0, 500);
    let (st, body) = get(&s, path, &auth());
    assert_eq!(st, 200);
    assert!(
        serde_json::from_slice::<serde_json::Value>(&body).is_err(),
        "truncated body"
    );
    assert_eq!(
        json(&get(&s, path, &auth()).1)["camera_type"],
        "perspective"
    );
    assert_eq!(s.counts()[&Service::Graph], 4);

    // Over HTTP, for out-of-process runs.
    assert_eq!(
        request(
            &s,
            "POST",
            "/_control/fault?service=cdn&kind=slow:300&times=1",
            &[],
            b""
        )
        .0,
        200
    );
    let t = std::time::Instant::now();
    assert_eq!(get(&s, "/cdn/148137757289079.jpg", &[]).0, 200);
    assert!(t.elapsed() >= std::time::Duration::from_millis(300));
    assert_eq!(get(&s, "/_control/fault?service=cdn&kind=500", &[]).0, 405);
    let counts = json(&get(&s, "/_control/counts", &[]).1);
    assert_eq!(counts["cdn"], 1);
}

/// The raw response head of one request.
fn head_of(s: &StandIn, raw_request: &str) -> String {
    let mut c = TcpStream::connect(s.addr()).unwrap();
    c.write_all(raw_request.as_bytes()).unwrap();
    let mut raw = Vec::new();
    let _ = c.read_to_end(&mut raw);
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    String::from_utf8_lossy(&raw[..split]).to_lowercase()
}

#[test]
fn browsers_get_cors_answers_and_preflights_cost_nothing() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let pre = head_of(
        &s,
        "OPTIONS /graph/images?bbox=1,2,3,4 HTTP/1.1\r\nHost: x\r\nOrigin: http://127.0.0.1:9\r\n\
         Access-Control-Request-Method: GET\r\nAccess-Control-Request-Headers: authorization\r\n\
         Connection: close\r\n\r\n",
    );
    assert!(pre.starts_with("http/1.1 204"), "{pre}");
    assert!(pre.contains("access-control-allow-origin: *"), "{pre}");
    assert!(
        pre.contains("access-control-allow-headers: authorization"),
        "{pre}"
    );
    // A preflight is no request: it neither counts nor eats a queued fault.
    s.inject(Service::Graph, Fault::RateLimited, 1);
    let _ = head_of(
        &s,
        "OPTIONS /graph/x HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n",
    );
    assert!(!s.counts().contains_key(&Service::Graph));
    let (st, _) = get(&s, "/graph/148137757289079?fields=id", &auth());
    assert_eq!(st, 429);
    let ok = head_of(
        &s,
        "GET /graph/148137757289079?fields=id HTTP/1.1\r\nHost: x\r\n\
         Authorization: OAuth MLY|1234567890|abcdef\r\nConnection: close\r\n\r\n",
    );
    assert!(
        ok.starts_with("http/1.1 200") && ok.contains("access-control-allow-origin: *"),
        "{ok}"
    );
}

#[test]
fn a_revoked_token_gets_the_recorded_token_error() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let (st, body) = get(
        &s,
        "/graph/148137757289079?fields=id",
        &[("Authorization", "OAuth MLY|revoked|1234567890")],
    );
    assert_eq!(st, 401);
    assert_eq!(json(&body)["error"]["code"], 190);
}

#[test]
fn overpass_refuses_anonymous_clients_and_busy_slots_as_the_real_one() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let q = "/overpass/map?bbox=-108.5725,39.0660,-108.5690,39.0690";
    let ua = [UA];
    assert_eq!(get(&s, q, &[]).0, 406);
    assert_eq!(get(&s, q, &ua).0, 200);
    // One slot, held 1.5 s after each query.
    let (st, _) = request(&s, "POST", "/_control/mode?overpass_slots=1/1500", &[], b"");
    assert_eq!(st, 200);
    assert_eq!(get(&s, q, &ua).0, 200);
    let (st, body) = get(&s, q, &ua);
    assert_eq!(st, 429, "{}", String::from_utf8_lossy(&body));
    let (st, page) = get(&s, "/overpass/status", &ua);
    assert_eq!(st, 200);
    let page = String::from_utf8(page).unwrap();
    assert!(page.contains("Rate limit: 1\n"), "{page}");
    assert!(page.contains(", in 2 seconds.\n"), "{page}");
    assert_eq!(
        mapit_osm::overpass::parse_status(&page),
        mapit_osm::overpass::SlotStatus::FreeIn(2)
    );
    std::thread::sleep(std::time::Duration::from_millis(1600));
    let (_, page) = get(&s, "/overpass/status", &ua);
    assert!(String::from_utf8(page)
        .unwrap()
        .contains("1 slots available now."));
    assert_eq!(get(&s, q, &ua).0, 200);
    assert_eq!(s.overpass_counts(), (1, 1));
    // Large boxes run out of memory, every time; small ones do not.
    request(
        &s,
        "POST",
        "/_control/mode?overpass_slots=off&overpass_max_area=0.000005",
        &[],
        b"",
    );
    for _ in 0..2 {
        let (st, body) = get(&s, q, &ua);
        assert_eq!(st, 200);
        let e = mapit_osm::read_any(&body).unwrap_err().to_string();
        assert!(e.contains("out of memory"), "{e}");
    }
    let small = "/overpass/map?bbox=-108.5725,39.0660,-108.5710,39.0675";
    let (st, body) = get(&s, small, &ua);
    assert_eq!(st, 200);
    assert!(mapit_osm::read_any(&body).is_ok());
}

#[test]
fn graph_searches_over_dense_boxes_time_out_and_windows_fill() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let big = "/graph/images?bbox=-108.6,39.0,-108.5,39.1&fields=id";
    let small = "/graph/images?bbox=-108.6,39.0,-108.59,39.01&fields=id";
    request(
        &s,
        "POST",
        "/_control/mode?search_timeout_above=0.001",
        &[],
        b"",
    );
    let (st, body) = get(&s, big, &auth());
    assert_eq!(st, 400);
    let e = mapit_mapillary::graph::classify_error(st, &body);
    assert_eq!(e.kind, mapit_mapillary::graph::ErrorKind::QueryTimeout);
    assert_eq!(get(&s, small, &auth()).0, 200);
    // A queued timeout hits an entity fetch as well.
    s.inject(Service::Graph, Fault::QueryTimeout, 1);
    assert_eq!(get(&s, "/graph/135511895288847?fields=id", &auth()).0, 400);
    assert_eq!(get(&s, "/graph/135511895288847?fields=id", &auth()).0, 200);
    // Two requests a window, then code 4 until it ends.
    request(
        &s,
        "POST",
        "/_control/mode?search_timeout_above=off&mapillary_window=2/60000",
        &[],
        b"",
    );
    assert_eq!(get(&s, small, &auth()).0, 200);
    assert_eq!(get(&s, small, &auth()).0, 200);
    let (st, body) = get(&s, small, &auth());
    assert_eq!(st, 429);
    assert_eq!(json(&body)["error"]["code"], 4);
}
