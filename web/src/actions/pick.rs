//! The pick actions: what a click on the map, a sample link, a step along
//! a sequence or an address names becomes — a sample photo, a Mapillary
//! image (with the OSM around it), or a free pose on the sample extract.

use std::rc::Rc;

use leptos::prelude::*;
use mapit_mapillary::graph::ImageEntity;
use mapit_mapillary::request::Token;
use mapit_osm::LatLon;
use wasm_bindgen::JsValue;

use super::mask::render_mask;
use super::predict::run_prediction;
use crate::app::{cfg, expose, with, MaskState, PhotoInfo, PredState, Ui, START};
use crate::city::City;
use crate::photo::{self, Origin, Photo};
use crate::{draw, map, model, net, services, state};

/// A click this close to a sample photo picks it.
const SAMPLE_PICK_M: f64 = 60.0;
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
    let scale = crate::photo::MAX_SIDE as f64 / p.image.width.max(p.image.height) as f64;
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

pub(crate) fn pick_sample_photo(ui: Ui, index: usize) {
    let Some(set) = with(|h| h.samples.clone()) else {
        ui.error
            .set(Some("The sample photos are not loaded.".into()));
        return;
    };
    let Some(s) = set.photos.get(index).cloned() else {
        return;
    };
    let generation = ui.begin(&format!("Loading sample photo {} …", index + 1));
    leptos::task::spawn_local(async move {
        let url = format!("sample/{}", s.file);
        let a = match net::send(&net::Call::get(&url)).await {
            Ok(a) if a.ok() => a,
            Ok(a) => {
                return ui.fail(
                    generation,
                    format!("Fetching {url} failed: HTTP {}.", a.status),
                )
            }
            Err(e) => return ui.fail(generation, net::network_error(&url, e)),
        };
        if !ui.current(generation) {
            return;
        }
        match photo::from_sample(&s, index, &a.body) {
            Ok(p) => {
                ui.busy.set(String::new());
                leave_own(ui);
                with(|h| h.area = None);
                let id = |i: usize| set.photos.get(i).map(|p| p.id.clone());
                let prev = index.checked_sub(1).and_then(id);
                show_photo(ui, p, prev, id(index + 1), Some(url));
            }
            Err(e) => ui.fail(generation, e),
        }
    });
}

/// Shows a Mapillary image: photo, OSM around it (Overpass), the sequence.
pub(crate) fn pick_entity(ui: Ui, generation: u64, e: ImageEntity, token: Token) {
    leptos::task::spawn_local(async move {
        let cfg = cfg();
        ui.busy
            .set(format!("Downloading the photo of image {} …", e.id));
        let jpeg = match services::thumbnail(&e).await {
            Ok(b) => b,
            Err(m) => return ui.fail(generation, m),
        };
        let p = match photo::from_entity(&e, &jpeg) {
            Ok(p) => p,
            Err(m) => return ui.fail(generation, m),
        };
        if !ui.current(generation) {
            return;
        }
        // The sequence (for previous/next) is a nicety: its failure is only
        // noted.
        let ids = match &e.sequence {
            Some(seq) => services::sequence(&cfg, &token, seq)
                .await
                .unwrap_or_default(),
            None => Vec::new(),
        };
        let pos = ids.iter().position(|i| *i == e.id);
        let prev = pos
            .and_then(|i| i.checked_sub(1))
            .and_then(|i| ids.get(i).cloned());
        let next = pos.and_then(|i| ids.get(i + 1).cloned());
        leave_own(ui);
        with(|h| h.area = None);
        let (lat, lon) = (p.lat, p.lon);
        show_photo(ui, p, prev, next, e.thumb_1024_url.clone());
        fetch_area(ui, generation, lat, lon).await;
    });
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

pub(crate) fn pick_image_id(ui: Ui, id: String) {
    if let Some(i) = with(|h| {
        h.samples
            .as_ref()
            .and_then(|s| s.photos.iter().position(|p| p.id == id))
    }) {
        return pick_sample_photo(ui, i);
    }
    let Some(token) = ui.token() else {
        ui.error.set(Some(format!(
            "This view shows Mapillary image {id}: paste a Mapillary token to see it."
        )));
        return;
    };
    let generation = ui.begin(&format!("Looking up image {id} …"));
    leptos::task::spawn_local(async move {
        match services::image(&cfg(), &token, &id).await {
            Ok(e) => {
                if ui.current(generation) {
                    pick_entity(ui, generation, e, token);
                }
            }
            Err(m) => ui.fail(generation, m),
        }
    });
}

/// A click on the map (or the overview).
pub(crate) fn pick_point(ui: Ui, lat: f64, lon: f64) {
    // With the visitor's own photo shown, a click says where it was taken.
    if with(|h| h.own.is_some()) {
        return super::own::place(ui, lat, lon, None);
    }
    // A bundled photo near the click wins: the sample works with or without
    // a token.
    let near_sample = with(|h| {
        h.samples.as_ref().and_then(|s| {
            s.photos
                .iter()
                .enumerate()
                .map(|(i, p)| (i, photo::distance_m((lat, lon), (p.lat, p.lon))))
                .filter(|(_, d)| *d <= SAMPLE_PICK_M)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i)
        })
    });
    if let Some(i) = near_sample {
        return pick_sample_photo(ui, i);
    }
    let in_sample = with(|h| {
        h.sample
            .as_ref()
            .is_some_and(|c| c.contains(LatLon::new(lat, lon)))
    });
    if let Some(token) = ui.token() {
        if !in_sample {
            let generation = ui.begin("Searching Mapillary for the nearest photo …");
            leptos::task::spawn_local(async move {
                match services::nearest_image(&cfg(), &token, lat, lon).await {
                    Ok(e) if ui.current(generation) => pick_entity(ui, generation, e, token),
                    Ok(_) => {}
                    Err(m) => ui.fail(generation, m),
                }
            });
            return;
        }
    }
    if !in_sample {
        ui.error.set(Some(format!(
            "{lat:.5}, {lon:.5} is outside the bundled sample (central Helsinki, and the Lund \
             photos). Paste a Mapillary token to pick photos anywhere."
        )));
        return;
    }
    let heading = ui.pose.get_untracked().map_or(START.2, |p| p.2);
    free_pose(ui, lat, lon, heading, None);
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
    with(|h| {
        if let Some(m) = &h.map {
            m.set_data(
                "camera",
                &map::camera_geojson(lat, lon, heading, fov.unwrap_or(0.0)),
            );
        }
    });
    if in_sample {
        render_mask(ui);
    } else {
        leptos::task::spawn_local(fetch_area(ui, generation, lat, lon));
    }
}

/// A drag on the map from the camera (a visitor's photo): the camera turns
/// to look at the pointer.
pub(crate) fn turn_towards(ui: Ui, lat: f64, lon: f64) {
    let Some((at_lat, at_lon, _)) = ui.pose.get_untracked() else {
        return;
    };
    if with(|h| h.own.is_none()) {
        return;
    }
    let east = (lon - at_lon) * at_lat.to_radians().cos();
    let north = lat - at_lat;
    if east.abs() + north.abs() > 0.0 {
        set_heading(ui, east.atan2(north).to_degrees());
    }
}

pub(crate) fn set_heading(ui: Ui, heading: f64) {
    let Some((lat, lon, _)) = ui.pose.get_untracked() else {
        return;
    };
    let heading = heading.rem_euclid(360.0);
    // A visitor's photo turns with its pose (the prediction, in the
    // camera's frame, stays; the mask and the scores follow).
    let own = with(|h| match (&h.own, &h.photo) {
        (Some(_), Some(p)) => {
            let mut p = (**p).clone();
            p.heading = heading;
            let fov = p.fov();
            h.photo = Some(Rc::new(p));
            Some(fov)
        }
        _ => None,
    });
    let fov = own.or(ui.view.get_untracked().fov);
    ui.pose.set(Some((lat, lon, heading)));
    ui.view.update(|v| v.at = Some((lat, lon, heading)));
    ui.update_url();
    with(|h| {
        if let Some(m) = &h.map {
            m.set_data(
                "camera",
                &map::camera_geojson(lat, lon, heading, fov.unwrap_or(0.0)),
            );
        }
    });
    render_mask(ui);
}
