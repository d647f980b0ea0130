//! The connection loop: reads requests (`http`), admits them (Overpass
//! slots, Mapillary windows: `admission`), asks `routes` for the answer,
//! counts it per service and applies the next queued fault.

use std::io::BufReader;
use std::net::TcpStream;
use std::time::Duration;

use crate::fault::Fault;
use crate::http::{read_request, write_preflight, write_response, Response};
use crate::service::Service;
use crate::state::State;
use crate::{admission, routes};

/// Serves one connection until the client closes it or asks to.
pub(crate) fn serve_connection(stream: TcpStream, state: &State) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(30)));
    let Ok(write_half) = stream.try_clone() else {
        return;
    };
    let mut reader = BufReader::new(stream);
    let mut out = write_half;
    while let Some(req) = read_request(&mut reader) {
        let close = req
            .header("connection")
            .is_some_and(|c| c.eq_ignore_ascii_case("close"));
        if req.method == "OPTIONS" {
            // A CORS preflight (the browser app sends `Authorization`, so
            // every Graph and tile request has one). It is no request to
            // the service: it neither counts nor consumes a fault.
            if crate::hf::refuses_preflight(state, &req) {
                let refusal = Response::text(403, "Forbidden").without_cors();
                write_response(&mut out, &refusal, true);
                break;
            }
            if !write_preflight(&mut out, close) || close {
                break;
            }
            continue;
        }
        let modes = state.modes.lock().expect("modes").admission;
        // An Overpass query holds a slot until its answer is written.
        let _slot = if matches!(req.path.as_str(), "/overpass/interpreter" | "/overpass/map") {
            match state.admission.overpass_begin(&modes) {
                Ok(g) => Some(g),
                Err(refusal) => {
                    *state
                        .counts
                        .lock()
                        .expect("counts")
                        .entry(Service::Overpass)
                        .or_default() += 1;
                    if !write_response(&mut out, &refusal, close) || close {
                        break;
                    }
                    continue;
                }
            }
        } else {
            None
        };
        let (service, mut response) = routes::handle(state, &req);
        if let Some(s @ (Service::Tiles | Service::Graph)) = service {
            if let Some(r) = state
                .admission
                .mapillary(&modes, s, &state.data.rate_limit_body)
            {
                response = r;
            }
        }
        if let Some(s) = service {
            *state.bytes.lock().expect("bytes").entry(s).or_default() += response.body.len() as u64;
        }
        let fault = service.and_then(|s| {
            *state.counts.lock().expect("counts").entry(s).or_default() += 1;
            let mut faults = state.faults.lock().expect("faults");
            let queue = faults.get_mut(&s)?;
            (!queue.is_empty()).then(|| queue.remove(0))
        });
        let keep = match fault {
            None => write_response(&mut out, &response, close),
            Some(Fault::Slow(ms)) => {
                std::thread::sleep(Duration::from_millis(ms));
                write_response(&mut out, &response, close)
            }
            Some(Fault::RateLimited) => {
                let body = state.data.rate_limit_body.clone();
                write_response(&mut out, &Response::json(429, body), close)
            }
            Some(Fault::ServerError) => write_response(
                &mut out,
                &Response::text(500, "Internal Server Error"),
                close,
            ),
            Some(Fault::QueryTimeout) => {
                write_response(&mut out, &admission::query_timeout(), close)
            }
            Some(Fault::RemarkTimeout) => write_response(
                &mut out,
                &admission::overpass_remark(admission::TIMEOUT_REMARK),
                close,
            ),
            Some(Fault::RemarkOutOfMemory) => write_response(
                &mut out,
                &admission::overpass_remark(admission::OOM_REMARK),
                close,
            ),
            // From a proxy in front of the service: no CORS headers.
            Some(Fault::GatewayTimeout) => write_response(
                &mut out,
                &Response::new(
                    504,
                    "text/html",
                    b"<html><head><title>504 Gateway Time-out</title></head><body><center><h1>504 Gateway Time-out</h1></center><hr><center>nginx</center></body></html>\n".to_vec(),
                )
                .without_cors(),
                close,
            ),
            Some(Fault::Truncated) => {
                // Promise at least one byte more than is sent, so even an
                // empty answer arrives truncated; the answer's own headers
                // are left out.
                response.head_length = Some(response.body.len().max(1) as u64);
                response.body.truncate(response.body.len() / 2);
                response.headers.clear();
                write_response(&mut out, &response, true);
                false
            }
        };
        if !keep || close {
            break;
        }
    }
}
