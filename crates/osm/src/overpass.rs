//! Overpass requests, sans I/O: the query mapit sends for a box and its
//! form encoding, and what the server's answers about itself mean (its
//! `/api/status` page, its runtime-error remarks). The data engine and the
//! browser app both send the query, so the OSM behind a mask is the same
//! whichever of them fetched it.

/// The server-side time limit the query asks for, seconds (`[timeout:…]`;
/// Overpass's own default). A client's deadline must be longer, plus the
/// download.
pub const QUERY_TIMEOUT_S: u32 = 180;

/// The Overpass QL for a box (degrees): everything in it, the member ways
/// of the multipolygons it touches (complete rings), and the nodes of all
/// ways, as OSM XML.
pub fn bbox_query(south: f64, west: f64, north: f64, east: f64) -> String {
    let bb = format!("{south:.7},{west:.7},{north:.7},{east:.7}");
    format!(
        "[out:xml][timeout:{QUERY_TIMEOUT_S}];\
         nwr({bb})->.a;\
         rel.a[type=multipolygon]->.m;\
         (.a;way(r.m);)->.b;\
         (.b;node(w.b););\
         out body;"
    )
}

/// The `application/x-www-form-urlencoded` body `data=<query>` for
/// `POST <overpass>/interpreter`.
pub fn form_body(query: &str) -> String {
    format!("data={}", mapit_core::url::encode_form_value(query))
}

/// Hosts of the public Overpass instances listed on the OSM wiki, whose
/// operators share them among all users and ask for no parallel workers.
const PUBLIC_HOSTS: [&str; 9] = [
    "overpass-api.de",
    "lz4.overpass-api.de",
    "z.overpass-api.de",
    "overpass.kumi.systems",
    "maps.mail.ru",
    "overpass.openstreetmap.ru",
    "overpass.osm.ch",
    "overpass.private.coffee",
    "overpass.osm.jp",
];

/// Whether `url` points at a public Overpass instance (not one of your
/// own): its host, any port and path.
pub fn is_public_instance(url: &str) -> bool {
    let rest = url.split_once("://").map_or(url, |(_, r)| r);
    let host = rest.split(['/', '?', '#']).next().unwrap_or("");
    let host = host.rsplit_once('@').map_or(host, |(_, h)| h);
    let host = host.split(':').next().unwrap_or("").to_ascii_lowercase();
    PUBLIC_HOSTS
        .iter()
        .any(|p| host == *p || host.ends_with(&format!(".{p}")))
}

/// When the server's next query slot for this client opens, as its
/// `/api/status` page says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlotStatus {
    /// "N slots available now." (N ≥ 1).
    FreeNow,
    /// The soonest "Slot available after: …, in N seconds."
    FreeIn(u32),
    /// The page names no slot (or is not the status page).
    Unknown,
}

/// Reads Overpass's `/api/status` text:
///
/// ```text
/// Connected as: 1752382935
/// Current time: 2024-01-08T10:41:40Z
/// Rate limit: 2
/// Slot available after: 2024-01-08T10:41:52Z, in 12 seconds.
/// Currently running queries (pid, space limit, time limit, start time):
/// ```
///
/// or `2 slots available now.` in place of the slot lines.
pub fn parse_status(text: &str) -> SlotStatus {
    let mut soonest: Option<u32> = None;
    for line in text.lines().map(str::trim) {
        if let Some(n) = line.strip_suffix(" slots available now.") {
            if n.trim().parse::<u32>().is_ok_and(|n| n > 0) {
                return SlotStatus::FreeNow;
            }
        }
        if line.starts_with("Slot available after:") {
            let secs = line
                .rsplit_once(", in ")
                .and_then(|(_, t)| t.strip_suffix(" seconds.").or(t.strip_suffix(" second.")))
                .and_then(|n| n.trim().parse::<i64>().ok());
            if let Some(s) = secs {
                // A slot "in -1 seconds" has opened already.
                let s = s.clamp(0, i64::from(u32::MAX)) as u32;
                soonest = Some(soonest.map_or(s, |m| m.min(s)));
            }
        }
    }
    soonest.map_or(SlotStatus::Unknown, SlotStatus::FreeIn)
}

/// What a runtime-error remark says about asking again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemarkKind {
    /// The server ran out of memory (or the answer would be too large):
    /// the same query fails the same way; only a smaller one can succeed.
    TooLarge,
    /// The query ran out of time: a busy server, worth asking again later.
    TimedOut,
    /// Anything else: treated as transient.
    Other,
}

/// Classifies a runtime-error remark, e.g. `runtime error: Query run out
/// of memory using about 2048 MB of RAM.` or `runtime error: Query timed
/// out in "query" at line 1 after 181 seconds.`
pub fn remark_kind(remark: &str) -> RemarkKind {
    let r = remark.to_ascii_lowercase();
    if r.contains("out of memory") || r.contains("bad_alloc") || r.contains("too large") {
        RemarkKind::TooLarge
    } else if r.contains("timed out") || r.contains("timeout") {
        RemarkKind::TimedOut
    } else {
        RemarkKind::Other
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_pages_name_the_next_slot() {
        let busy = "Connected as: 1752382935\nCurrent time: 2024-01-08T10:41:40Z\nAnnounced endpoint: none\nRate limit: 2\nSlot available after: 2024-01-08T10:42:31Z, in 51 seconds.\nSlot available after: 2024-01-08T10:41:52Z, in 12 seconds.\nCurrently running queries (pid, space limit, time limit, start time):\n";
        assert_eq!(parse_status(busy), SlotStatus::FreeIn(12));
        let free = "Connected as: 1\nCurrent time: 2024-01-08T10:41:40Z\nRate limit: 2\n2 slots available now.\nCurrently running queries (pid, space limit, time limit, start time):\n";
        assert_eq!(parse_status(free), SlotStatus::FreeNow);
        assert_eq!(
            parse_status("<html>502 Bad Gateway</html>"),
            SlotStatus::Unknown
        );
        assert_eq!(
            parse_status("0 slots available now.\n"),
            SlotStatus::Unknown
        );
        assert_eq!(
            parse_status("Slot available after: 2024-01-08T10:41:39Z, in -1 seconds.\n"),
            SlotStatus::FreeIn(0)
        );
    }

    #[test]
    fn public_instances_are_known_by_host() {
        assert!(is_public_instance("https://overpass-api.de/api"));
        assert!(is_public_instance(
            "https://Overpass-API.de:443/api/interpreter"
        ));
        assert!(is_public_instance(
            "https://maps.mail.ru/osm/tools/overpass/api"
        ));
        assert!(is_public_instance("https://gall.overpass-api.de/api"));
        assert!(!is_public_instance("http://127.0.0.1:8080/overpass"));
        assert!(!is_public_instance("https://overpass.example.org/api"));
        assert!(!is_public_instance("https://notoverpass-api.de/api"));
    }

    #[test]
    fn remarks_say_whether_to_ask_for_less() {
        assert_eq!(
            remark_kind("runtime error: Query run out of memory using about 2048 MB of RAM."),
            RemarkKind::TooLarge
        );
        assert_eq!(
            remark_kind("runtime error: Query timed out in \"query\" at line 1 after 181 seconds."),
            RemarkKind::TimedOut
        );
        assert_eq!(
            remark_kind("runtime error: something else"),
            RemarkKind::Other
        );
    }

    #[test]
    fn query_names_the_box_in_overpass_order_and_encodes() {
        let q = bbox_query(52.5, 13.4, 52.51, 13.41);
        assert!(q.contains("nwr(52.5000000,13.4000000,52.5100000,13.4100000)"));
        let body = form_body(&q);
        assert!(body.starts_with("data=%5Bout%3Axml%5D"));
        assert!(!body[5..].contains(['[', ';', ',', '(']));
    }
}
