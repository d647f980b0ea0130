//! How the real services turn requests away when they are busy or the
//! query is too much for them, so that clients are tested against the
//! refusals they will meet, not only against a polite server.
//!
//! Each behaviour is a switch in [`AdmissionModes`] (all off by default):
//!
//! - **Graph query timeouts** (`search_timeout_above`): a `/images?bbox=`
//!   search over a box larger than the threshold (deg²) is answered as the
//!   Graph API answers dense areas — HTTP 400, `"Query Timeout"`, code −2,
//!   subcode 3404014, `"is_transient": false` — every time; a smaller box
//!   succeeds. (The queued [`crate::Fault::QueryTimeout`] answers any one
//!   Graph request that way: an entity fetch, or a search that succeeds
//!   when asked again.)
//! - **Mapillary rate-limit windows** (`mapillary_window`): at most N
//!   requests per window of T per service (tiles, Graph); beyond that the
//!   recorded code-4 error with HTTP 429 until the window ends, and no
//!   `Retry-After` (the real API sends none).
//! - **Overpass slots** (`overpass_slots`): K slots per client; a query
//!   holds one while it runs and for a cool-down after it, as Overpass's
//!   dispatcher does; a query with no free slot gets 429 at once, and
//!   `/overpass/status` names when each busy slot frees, in the real
//!   page's words.
//! - **Overpass memory** (`overpass_max_area`): a query over a larger box
//!   (deg²) gets 200 with an "out of memory" runtime-error remark, every
//!   time; a smaller one succeeds.
//!
//! Overpass also answers 406 to a request without a `User-Agent`, always.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

use crate::http::{Request, Response};
use crate::service::Service;

/// The refusals a stand-in may make (see the module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AdmissionModes {
    /// Searches over boxes larger than this (deg²) time out.
    pub search_timeout_above: Option<f64>,
    /// Requests per window and the window's length, per Mapillary service.
    pub mapillary_window: Option<(u32, Duration)>,
    /// Slots per client and the cool-down a query holds its slot for after
    /// it ends.
    pub overpass_slots: Option<(u32, Duration)>,
    /// Overpass queries over boxes larger than this (deg²) run out of
    /// memory.
    pub overpass_max_area: Option<f64>,
}

impl AdmissionModes {
    /// Reads one `/_control/mode` parameter; `Ok(false)` when the name is
    /// not one of these.
    pub(crate) fn set(&mut self, name: &str, value: &str) -> Result<bool, String> {
        let off = value == "off";
        let area = |v: &str| {
            v.parse::<f64>()
                .ok()
                .filter(|a| a.is_finite() && *a >= 0.0)
                .ok_or_else(|| format!("{name}=<deg²>|off"))
        };
        let per = |v: &str| -> Result<(u32, Duration), String> {
            let (n, ms) = v
                .split_once('/')
                .ok_or_else(|| format!("{name}=<count>/<ms>|off"))?;
            match (n.parse::<u32>(), ms.parse::<u64>()) {
                (Ok(n), Ok(ms)) if n > 0 => Ok((n, Duration::from_millis(ms))),
                _ => Err(format!("{name}=<count>/<ms>|off")),
            }
        };
        match name {
            "search_timeout_above" => {
                self.search_timeout_above = if off { None } else { Some(area(value)?) }
            }
            "overpass_max_area" => {
                self.overpass_max_area = if off { None } else { Some(area(value)?) }
            }
            "mapillary_window" => {
                self.mapillary_window = if off { None } else { Some(per(value)?) }
            }
            "overpass_slots" => self.overpass_slots = if off { None } else { Some(per(value)?) },
            _ => return Ok(false),
        }
        Ok(true)
    }
}

/// What the stand-in remembers to refuse by.
#[derive(Default)]
pub(crate) struct Admission {
    /// Per Mapillary service: when its window began, requests in it.
    windows: Mutex<HashMap<Service, (Instant, u32)>>,
    slots: Mutex<Slots>,
}

#[derive(Default)]
struct Slots {
    /// Per slot: busy (a query running) or free from an instant on.
    busy_until: Vec<SlotState>,
    in_flight: usize,
    max_in_flight: usize,
    refused: usize,
}

#[derive(Clone, Copy)]
enum SlotState {
    Running,
    FreeFrom(Instant),
}

/// Holds an Overpass query's slot (and its place in the in-flight count)
/// until the answer is written.
pub(crate) struct SlotGuard<'a> {
    admission: &'a Admission,
    slot: Option<usize>,
    cooldown: Duration,
}

impl Drop for SlotGuard<'_> {
    fn drop(&mut self) {
        let mut s = self.admission.slots.lock().expect("slots");
        s.in_flight -= 1;
        if let Some(i) = self.slot {
            s.busy_until[i] = SlotState::FreeFrom(Instant::now() + self.cooldown);
        }
    }
}

/// Graph's answer to a query it gave up on.
pub(crate) fn query_timeout() -> Response {
    Response::json(
        400,
        r#"{"error":{"message":"Query Timeout","type":"MLYApiException","code":-2,"error_subcode":3404014,"is_transient":false,"error_user_title":"Query Timeout","error_user_msg":"","fbtrace_id":"AStandInTimeout"}}"#,
    )
}

/// An Overpass answer carrying a runtime-error remark (status 200, as the
/// real server sends them).
pub(crate) fn overpass_remark(text: &str) -> Response {
    let xml = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<osm version=\"0.6\" generator=\"Overpass API 0.7.62.1 084b4234\">\n<note>The data included in this document is from www.openstreetmap.org. The data is made available under ODbL.</note>\n<meta osm_base=\"2024-01-08T10:41:02Z\"/>\n\n  <remark> {text} </remark>\n\n</osm>\n"
    );
    Response::new(200, "application/osm3s+xml", xml.into_bytes())
}

/// The remark Overpass sends when a query ran out of memory.
pub(crate) const OOM_REMARK: &str =
    "runtime error: Query run out of memory using about 2048 MB of RAM.";
/// The remark Overpass sends when a query ran out of time.
pub(crate) const TIMEOUT_REMARK: &str =
    "runtime error: Query timed out in \"query\" at line 1 after 181 seconds.";

fn iso(t: SystemTime) -> String {
    let ms = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64);
    mapit_core::time::iso8601_utc(ms)
}

impl Admission {
    /// A Mapillary request past its service's window: the recorded code-4
    /// body with 429.
    pub(crate) fn mapillary(
        &self,
        modes: &AdmissionModes,
        service: Service,
        rate_limit_body: &[u8],
    ) -> Option<Response> {
        let (limit, window) = modes.mapillary_window?;
        let mut w = self.windows.lock().expect("windows");
        let now = Instant::now();
        let entry = w.entry(service).or_insert((now, 0));
        if now.duration_since(entry.0) >= window {
            *entry = (now, 0);
        }
        entry.1 += 1;
        (entry.1 > limit).then(|| Response::json(429, rate_limit_body.to_vec()))
    }

    /// Admits an Overpass query (`Err`: the 429 to send instead).
    pub(crate) fn overpass_begin(&self, modes: &AdmissionModes) -> Result<SlotGuard<'_>, Response> {
        let mut s = self.slots.lock().expect("slots");
        let (mut slot, mut cooldown) = (None, Duration::ZERO);
        if let Some((n, c)) = modes.overpass_slots {
            let now = Instant::now();
            s.busy_until.resize(n as usize, SlotState::FreeFrom(now));
            let free = s
                .busy_until
                .iter()
                .position(|b| matches!(b, SlotState::FreeFrom(t) if *t <= now));
            let Some(i) = free else {
                s.refused += 1;
                return Err(Response::new(
                    429,
                    "text/html; charset=utf-8",
                    b"<!DOCTYPE html>\n<html><head><title>429 Too Many Requests</title></head><body><h1>Too Many Requests</h1><p>The server is probably too busy to handle your request, or you have exceeded your rate limit. Please check /api/status.</p></body></html>\n".to_vec(),
                ));
            };
            s.busy_until[i] = SlotState::Running;
            (slot, cooldown) = (Some(i), c);
        }
        s.in_flight += 1;
        s.max_in_flight = s.max_in_flight.max(s.in_flight);
        Ok(SlotGuard {
            admission: self,
            slot,
            cooldown,
        })
    }

    /// `/overpass/status`, as the real page words it.
    pub(crate) fn overpass_status(&self, modes: &AdmissionModes) -> Response {
        let s = self.slots.lock().expect("slots");
        let now = SystemTime::now();
        let (limit, _) = modes.overpass_slots.unwrap_or((2, Duration::ZERO));
        let mut text = format!(
            "Connected as: 2130706433\nCurrent time: {}\nAnnounced endpoint: none\nRate limit: {limit}\n",
            iso(now)
        );
        let instant_now = Instant::now();
        let mut free = limit as usize - s.busy_until.len().min(limit as usize);
        let mut lines = Vec::new();
        for b in &s.busy_until {
            match *b {
                SlotState::FreeFrom(t) if t <= instant_now => free += 1,
                SlotState::FreeFrom(t) => {
                    let d = t - instant_now;
                    // The page rounds up to whole seconds.
                    let secs = d.as_millis().div_ceil(1000) as u64;
                    lines.push(format!(
                        "Slot available after: {}, in {secs} seconds.\n",
                        iso(now + Duration::from_secs(secs))
                    ));
                }
                // A running query's slot has no time yet; the page lists
                // the query below instead.
                SlotState::Running => {}
            }
        }
        if free > 0 {
            text.push_str(&format!("{free} slots available now.\n"));
        }
        for l in lines {
            text.push_str(&l);
        }
        text.push_str("Currently running queries (pid, space limit, time limit, start time):\n");
        Response::new(200, "text/plain; charset=utf-8", text.into_bytes())
    }

    /// The most Overpass queries in flight at once so far, and the queries
    /// refused for want of a slot.
    pub(crate) fn overpass_counts(&self) -> (usize, usize) {
        let s = self.slots.lock().expect("slots");
        (s.max_in_flight, s.refused)
    }

    /// Forgets windows, slots and counts (`/_control/reset`).
    pub(crate) fn reset(&self) {
        self.windows.lock().expect("windows").clear();
        *self.slots.lock().expect("slots") = Slots::default();
    }
}

/// Overpass answers 406 to clients that do not say who they are.
pub(crate) fn overpass_user_agent(req: &Request) -> Option<Response> {
    req.header("user-agent")
        .is_none_or(|u| u.trim().is_empty())
        .then(|| {
            Response::text(
                406,
                "Not Acceptable: please send a User-Agent that identifies your application and a contact",
            )
        })
}

/// The area of a `[w, s, e, n]` box, deg².
pub(crate) fn area([w, s, e, n]: [f64; 4]) -> f64 {
    (e - w).max(0.0) * (n - s).max(0.0)
}
