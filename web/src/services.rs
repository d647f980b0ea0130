//! The services the page talks to — Mapillary (Graph API, thumbnails),
//! Overpass and Nominatim — each call built by a sans-I/O crate, sent by
//! [`crate::net`], and every failure turned into a message a visitor can act
//! on. The token only ever travels in the `Authorization` header and never
//! appears in a message.

use mapit_core::url::encode_query_value;
use mapit_mapillary::graph::{
    classify_error, image_request, image_search_request, parse_image, parse_image_ids,
    parse_image_list, sequence_image_ids_request, ApiError, ErrorKind, ImageEntity, ImageSearch,
};
use mapit_mapillary::request::{Endpoints, Request, Token};
use mapit_mapillary::tiles::Bbox;

use crate::config::Config;
use crate::net::{self, Answer, Call};
use crate::photo::{self, FIELDS};

/// Search radii around a click, in metres: a tight box first (cheap), then
/// a wider one.
const RADII_M: [f64; 2] = [30.0, 120.0];

fn endpoints(cfg: &Config) -> Endpoints {
    Endpoints {
        graph: cfg.mapillary_graph.clone(),
        tiles: cfg.mapillary_tiles.clone(),
    }
}

/// The message for a failed Mapillary answer.
pub fn mapillary_message(e: &ApiError) -> String {
    match e.kind {
        ErrorKind::InvalidToken => format!(
            "Mapillary rejected the token (HTTP {}: {}). Paste a valid client token from \
             mapillary.com/dashboard/developers, or forget it to use the bundled sample.",
            e.status, e.message
        ),
        ErrorKind::RateLimited => format!(
            "Mapillary's rate limit was reached (HTTP {}: {}). Wait a minute, then try again.",
            e.status, e.message
        ),
        ErrorKind::Transient | ErrorKind::Server => format!(
            "Mapillary had a problem answering (HTTP {}: {}). Try again in a moment.",
            e.status, e.message
        ),
        ErrorKind::NotFound => format!("Mapillary has no such image ({}).", e.message),
        ErrorKind::QueryTimeout => format!(
            "Mapillary ran out of time for this search (HTTP {}: {}): the area is dense. Try again, or zoom in.",
            e.status, e.message
        ),
        _ => format!(
            "Mapillary refused the request (HTTP {}: {}).",
            e.status, e.message
        ),
    }
}

async fn graph(req: &Request) -> Result<Answer, String> {
    let url = req.url();
    let call = Call {
        headers: &req.headers,
        ..Call::get(&url)
    };
    net::send(&call)
        .await
        .map_err(|e| net::network_error("The Mapillary API", e))
}

fn box_around(lat: f64, lon: f64, r: f64) -> Result<Bbox, String> {
    Bbox::around(lat, lon, r).map_err(|e| e.to_string())
}

/// The usable image nearest to a click, searching a small box and then a
/// larger one.
pub async fn nearest_image(
    cfg: &Config,
    token: &Token,
    lat: f64,
    lon: f64,
) -> Result<ImageEntity, String> {
    for r in RADII_M {
        let search = ImageSearch {
            bbox: Some(box_around(lat, lon, r)?),
            limit: Some(200),
            ..ImageSearch::default()
        };
        let req = image_search_request(&endpoints(cfg), token, &search, FIELDS)
            .map_err(|e| e.to_string())?;
        let a = graph(&req).await?;
        let list = parse_image_list(a.status, &a.body).map_err(|e| mapillary_message(&e))?;
        if let Some((e, _)) = photo::nearest(&list, lat, lon) {
            return Ok(e.clone());
        }
    }
    Err(format!(
        "No Mapillary photos within {:.0} m of {lat:.5}, {lon:.5}. Click closer to a green \
         coverage line, or zoom in to see the photo dots.",
        RADII_M[1]
    ))
}

/// One image entity.
pub async fn image(cfg: &Config, token: &Token, id: &str) -> Result<ImageEntity, String> {
    let req = image_request(&endpoints(cfg), token, id, FIELDS).map_err(|e| e.to_string())?;
    let a = graph(&req).await?;
    parse_image(a.status, &a.body, Some(id)).map_err(|e| mapillary_message(&e))
}

/// The image ids of a sequence, in capture order.
pub async fn sequence(cfg: &Config, token: &Token, seq: &str) -> Result<Vec<String>, String> {
    let req = sequence_image_ids_request(&endpoints(cfg), token, seq).map_err(|e| e.to_string())?;
    let a = graph(&req).await?;
    parse_image_ids(a.status, &a.body).map_err(|e| mapillary_message(&e))
}

/// A thumbnail (a signed CDN URL: no token).
pub async fn thumbnail(e: &ImageEntity) -> Result<Vec<u8>, String> {
    let url = e
        .thumb_1024_url
        .as_deref()
        .ok_or_else(|| format!("Image {} has no thumbnail URL.", e.id))?;
    let a = net::send(&Call::get(url))
        .await
        .map_err(|err| net::network_error("Mapillary's image server", err))?;
    if !a.ok() {
        let err = classify_error(a.status, &a.body);
        return Err(format!(
            "The photo of image {} could not be downloaded (HTTP {}: {}).",
            e.id, a.status, err.message
        ));
    }
    Ok(a.body)
}

/// OSM around a point: the data engine's Overpass query for a box of
/// `half_m` around it, as OSM XML bytes.
///
/// A busy Overpass answers 429 or 504, and often without CORS headers, so
/// the page sees only a network error: both are taken for "busy" and asked
/// again after each of `cfg.overpass_retry_s`, telling the visitor through
/// `waiting` ("Overpass is busy; retrying in 30 s"), which returns false
/// when the answer is no longer wanted (another photo was picked).
pub async fn overpass(
    cfg: &Config,
    lat: f64,
    lon: f64,
    half_m: f64,
    waiting: &dyn Fn(String) -> bool,
) -> Result<Vec<u8>, String> {
    let b = box_around(lat, lon, half_m)?;
    let q = mapit_osm::overpass::bbox_query(b.south, b.west, b.north, b.east);
    let body = mapit_osm::overpass::form_body(&q);
    let url = format!("{}/interpreter", cfg.overpass.trim_end_matches('/'));
    let call = Call {
        method: "POST",
        body: Some(&body),
        content_type: Some("application/x-www-form-urlencoded"),
        timeout_ms: 1000 * (mapit_osm::overpass::QUERY_TIMEOUT_S + 60),
        ..Call::get(&url)
    };
    let mut delays = cfg.overpass_retry_s.iter().copied();
    loop {
        let busy = match net::send(&call).await {
            Ok(a) if (200..300).contains(&a.status) => return Ok(a.body),
            Ok(a) if matches!(a.status, 429 | 504) => format!("HTTP {}", a.status),
            Ok(a) => {
                return Err(format!(
                    "The Overpass API failed (HTTP {}: {}).",
                    a.status,
                    net::excerpt(&a.body)
                ))
            }
            // A 429 or 504 without CORS headers reads as a failed fetch.
            Err(_) => {
                "no answer the page may read: a 429 or 504 without CORS headers, or the network"
                    .into()
            }
        };
        let Some(s) = delays.next() else {
            return Err(format!(
                "The Overpass API is busy ({busy}) and stayed so after {} tries. Wait a minute and pick the photo again.",
                cfg.overpass_retry_s.len() + 1
            ));
        };
        if !waiting(format!("Overpass is busy; retrying in {s} s …")) {
            return Err("The Overpass answer is no longer wanted.".into());
        }
        sleep_ms(s.saturating_mul(1000)).await;
        if !waiting("Fetching OSM around the photo (Overpass) …".into()) {
            return Err("The Overpass answer is no longer wanted.".into());
        }
    }
}

/// Resolves after `ms` milliseconds, in a page or a worker (the global's
/// `setTimeout`).
async fn sleep_ms(ms: u32) {
    use wasm_bindgen::JsCast;
    let p = js_sys::Promise::new(&mut |resolve, _| {
        let g = js_sys::global();
        let set = js_sys::Reflect::get(&g, &"setTimeout".into())
            .ok()
            .and_then(|f| f.dyn_into::<js_sys::Function>().ok());
        match set {
            Some(f) => {
                let _ = f.call2(&g, &resolve, &ms.into());
            }
            None => {
                let _ = resolve.call0(&g);
            }
        }
    });
    let _ = wasm_bindgen_futures::JsFuture::from(p).await;
}

pub use mapit_osm::nominatim::Place;

/// Parses a Nominatim `search?format=jsonv2` answer (the engine's parser).
pub fn parse_places(body: &[u8]) -> Result<Vec<Place>, String> {
    mapit_osm::nominatim::parse_places(body).map_err(|e| format!("{e}."))
}

/// Looks a place up by name.
pub async fn search_place(cfg: &Config, query: &str) -> Result<Place, String> {
    let q = query.trim();
    if q.is_empty() {
        return Err("Type a place name to search for.".into());
    }
    let url = format!(
        "{}/search?format=jsonv2&limit=1&q={}",
        cfg.nominatim.trim_end_matches('/'),
        encode_query_value(q)
    );
    let a = net::send(&Call::get(&url))
        .await
        .map_err(|e| net::network_error("Nominatim (place search)", e))?;
    if !a.ok() {
        return Err(format!(
            "Nominatim (place search) failed (HTTP {}: {}).",
            a.status,
            net::excerpt(&a.body)
        ));
    }
    parse_places(&a.body)?
        .into_iter()
        .next()
        .ok_or_else(|| format!("Nominatim found no place called “{q}”."))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominatim_places_parse_with_string_numbers() {
        let body = br#"[{"display_name":"Grand Junction, Colorado","lat":"39.06","lon":"-108.55",
            "boundingbox":["39.0","39.1","-108.6","-108.5"]}]"#;
        let p = parse_places(body).unwrap();
        assert_eq!(p[0].name, "Grand Junction, Colorado");
        assert_eq!(p[0].bbox, Some([39.0, 39.1, -108.6, -108.5]));
        assert!(parse_places(b"[]").unwrap().is_empty());
        assert!(parse_places(b"<html>").is_err());
    }

    #[test]
    fn the_token_never_reaches_a_message() {
        let body = std::fs::read(mapit_fixtures::path(
            "mapillary/errors/application_request_limit_reached.json",
        ))
        .unwrap();
        let m = mapillary_message(&classify_error(429, &body));
        assert!(m.contains("rate limit"), "{m}");
        assert!(!m.contains("MLY"));
    }
}
