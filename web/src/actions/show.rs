//! What the pick actions and the visitor's own photo both end in: a photo
//! shown at its pose ([`show_photo`]), or a pose without one
//! ([`free_pose`]), with the OSM around it from Overpass ([`fetch_area`]),
//! and what clears them. A module of its own so that `own` needs nothing
//! of `pick` (which hands a click to `own::place` while the visitor's
//! photo is shown): the two never import each other.

use std::rc::Rc;

use leptos::prelude::*;
use mapit_osm::LatLon;
use wasm_bindgen::JsValue;

use super::mask::render_mask;
use super::predict::run_prediction;
use crate::app::{cfg, expose, with, MaskState, PhotoInfo, PredState, Ui};
use crate::city::City;
use crate::photo::{self, Origin, Photo};
use crate::{draw, map, model, services, state};

/// Half the side of the OSM box fetched around a photo: the mask's 112 m
/// square rotated by any heading fits in ±80 m; the rest is margin.
const AREA_HALF_M: f64 = 150.0;
/// How far from a pose the mask reaches (its 112 m square turned by any
/// heading): an area fetched within `AREA_HALF_M - AREA_NEED_M` of a new
/// pose still covers it.
const AREA_NEED_M: f64 = 80.0;

/// Shows a photo: the gravity-aligned image, its pose on the map and as the
/// mask's pose, and Mapper's prediction when weights are loaded.
pub(crate) fn show_photo(
    ui: Ui,
    p: Photo,
    prev: Option<String>,
    next: Option<String>,
    url: Option<String>,
) {
    let input = match model::input(&p) {
        Ok(i) => i,
        Err(e) => {
            ui.error.set(Some(e));
            return;
        }
    };
    let scale = photo::MAX_SIDE as f64 / p.image.width.max(p.image.height) as f64;
    let (w, h) = (
        (p.image.width as f64 * scale).round() as usize,
        (p.image.height as f64 * scale).round() as usize,
    );
    if let Err(e) = draw::photo(&input, w, h) {
        ui.error.set(Some(format!("Drawing the photo failed: {e}")));
    }
    let label = match &p.origin {
        Origin::Sample { index } => format!(
            "Sample photo {} of 8, Lund (OpenSfM test data, © 2014 Mapillary, BSD-2-Clause) — \
             heading {:.0}° from GPS, roll and pitch unknown (taken as 0).",
            index + 1,
            p.heading
        ),
        Origin::Own => format!(
            "Your photo {} (read in this page, never uploaded) — heading {:.0}°, field of view \
             {:.0}°, roll and pitch unknown (taken as 0).",
            p.id,
            p.heading,
            p.fov()
        ),
        Origin::Mapillary => format!(
            "Mapillary image {}{}{} — heading {:.0}°, roll {:.1}°, pitch {:.1}°.",
            p.id,
            p.sequence
                .as_deref()
                .map(|s| format!(" in sequence {s}"))
                .unwrap_or_default(),
            p.captured_at
                .map(|t| format!(", captured {}", state::date_of(t)))
                .unwrap_or_default(),
            p.heading,
            p.roll,
            p.pitch
        ),
    };
    ui.photo.set(Some(PhotoInfo {
        id: p.id.clone(),
        label,
        url,
        prev,
        next,
        fov: p.fov(),
        curate: p.verdict.clone(),
    }));
    with(|h| {
        if let Some(m) = &h.map {
            m.set_data(
                "camera",
                &map::camera_geojson(p.lat, p.lon, p.heading, p.fov()),
            );
            m.show(p.lat, p.lon);
        }
    });
    let own = p.origin == Origin::Own;
    expose("photoId", &JsValue::from_str(&p.id));
    // What Mapper is given, so a test can give `mapit predict` the same.
    expose(
        "photoRgb",
        &js_sys::Uint8Array::from(p.image.data.as_slice()).into(),
    );
    let camera = js_sys::Array::new();
    for v in [
        f64::from(p.image.width),
        f64::from(p.image.height),
        p.pinhole[0],
        p.pinhole[1],
        p.pinhole[2],
        p.pinhole[3],
        p.roll,
        p.pitch,
    ] {
        camera.push(&JsValue::from_f64(v));
    }
    expose("photoCamera", &camera.into());
    expose(
        "curateVerdict",
        &p.verdict
            .as_ref()
            .map_or(JsValue::NULL, |v| JsValue::from_str(&v.to_string())),
    );
    ui.view.update(|v| {
        if own {
            // The address reopens the pose, never the visitor's photo.
            v.image = None;
            v.at = Some((p.lat, p.lon, p.heading));
            v.fov = Some(p.fov());
        } else {
            v.image = Some(p.id.clone());
            v.at = None;
            v.fov = None;
        }
    });
    ui.update_url();
    // A visitor's photo is turned by the visitor; the others' heading is
    // their own.
    ui.photo_bound.set(!own);
    ui.pose.set(Some((p.lat, p.lon, p.heading)));
    with(|h| {
        h.photo = Some(Rc::new(p));
        h.input = Some(Rc::new(input));
        h.prediction = None;
    });
    draw::clear(draw::PRED);
    ui.prediction.set(PredState::None);
    render_mask(ui);
    run_prediction(ui);
}

/// The OSM around `(lat, lon)` from Overpass, as the mask's source, unless
/// the area already fetched covers the mask there; then the mask.
pub(crate) async fn fetch_area(ui: Ui, generation: u64, lat: f64, lon: f64) {
    let covered = with(|h| {
        h.area.is_some()
            && h.area_at
                .is_some_and(|a| photo::distance_m(a, (lat, lon)) <= AREA_HALF_M - AREA_NEED_M)
    });
    if covered {
        render_mask(ui);
        return;
    }
    with(|h| {
        h.area = None;
        h.area_at = None;
    });
    ui.busy
        .set("Fetching OSM around the photo (Overpass) …".into());
    let waiting = |m: String| {
        let wanted = ui.current(generation);
        if wanted {
            ui.busy.set(m);
        }
        wanted
    };
    let osm = services::overpass(&cfg(), lat, lon, AREA_HALF_M, &waiting).await;
    if !ui.current(generation) {
        return;
    }
    match osm.and_then(|b| City::parse(&b, "The Overpass answer").map(|c| (c, b))) {
        Ok((c, b)) => {
            expose("osm", &js_sys::Uint8Array::from(b.as_slice()).into());
            with(|h| {
                h.area = Some((c, b));
                h.area_at = Some((lat, lon));
            });
            ui.busy.set(String::new());
            render_mask(ui);
        }
        Err(m) => {
            ui.mask.set(MaskState::Failed(m.clone()));
            draw::clear(draw::MASK);
            ui.fail(generation, m);
        }
    }
}

/// No photo: its state, its prediction and both their canvases go.
pub(crate) fn clear_photo(ui: Ui) {
    with(|h| {
        h.photo = None;
        h.input = None;
        h.prediction = None;
    });
    ui.photo.set(None);
    ui.prediction.set(PredState::None);
    draw::clear(draw::PHOTO);
    draw::clear(draw::PRED);
}

/// Drops the visitor's own photo: another photo or pose replaces it.
pub(crate) fn leave_own(ui: Ui) {
    if with(|h| h.own.take().is_some()) {
        ui.own.set(None);
        with(|h| {
            if let Some(m) = &h.map {
                m.set_turnable(false);
            }
        });
    }
}

/// A pose without a photo: on the sample extract, or anywhere else with
/// the OSM around it from Overpass (an address that reopens a visitor's
/// photo's pose, with its field of view).
pub(crate) fn free_pose(ui: Ui, lat: f64, lon: f64, heading: f64, fov: Option<f64>) {
    let generation = ui.begin("");
    leave_own(ui);
    let in_sample = with(|h| {
        h.sample
            .as_ref()
            .is_some_and(|c| c.contains(LatLon::new(lat, lon)))
    });
    clear_photo(ui);
    if in_sample {
        with(|h| {
            h.area = None;
            h.area_at = None;
        });
    }
    ui.photo_bound.set(false);
    ui.pose.set(Some((lat, lon, heading)));
    ui.view.update(|v| {
        v.image = None;
        v.at = Some((lat, lon, heading));
        v.fov = fov;
    });
    ui.update_url();
    draw_camera(lat, lon, heading, fov);
    if in_sample {
        render_mask(ui);
    } else {
        leptos::task::spawn_local(fetch_area(ui, generation, lat, lon));
    }
}

/// The camera on the map at a pose: its wedge `fov` wide, or only its
/// heading without one.
pub(crate) fn draw_camera(lat: f64, lon: f64, heading: f64, fov: Option<f64>) {
    with(|h| {
        if let Some(m) = &h.map {
            m.set_data(
                "camera",
                &map::camera_geojson(lat, lon, heading, fov.unwrap_or(0.0)),
            );
        }
    });
}
