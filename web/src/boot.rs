//! Boot: the service configuration, the web map, the bundled sample, and
//! the view the address names (or the start pose); afterwards the address
//! bar is followed as the visitor edits it.

use leptos::prelude::*;
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use crate::actions::{
    free_pose, load_weights, pick_image_id, pick_point, refresh_coverage, turn_towards,
};
use crate::app::{cfg, with, Ui, START, START_ZOOM};
use crate::city::{self, overview_layers, City, Projection, STYLES};
use crate::config::{self, Config};
use crate::photo::SampleSet;
use crate::state::{self, ViewState};
use crate::{map, net};

const SAMPLE_OSM: &str = "sample/helsinki.osm.pbf";
const SAMPLE_PHOTOS: &str = "sample/lund.json";

pub(crate) fn start_map(ui: Ui, container: web_sys::HtmlElement) {
    let cfg = cfg();
    let tiles = config::stored_tiles().unwrap_or(cfg.osm_tiles.clone());
    let v = ui.view.get_untracked();
    let (lat, lon, zoom) = v.map.unwrap_or((START.0, START.1, START_ZOOM));
    let on_click = Closure::<dyn FnMut(f64, f64)>::new(move |lat, lon| pick_point(ui, lat, lon));
    let on_move = Closure::<dyn FnMut(f64, f64, f64)>::new(move |lat, lon, zoom| {
        ui.view.update(|v| v.map = Some((lat, lon, zoom)));
        ui.update_url();
    });
    match map::WebMap::new(&container, &tiles, lat, lon, zoom, &on_click, &on_move) {
        Ok(m) => {
            let on_error = Closure::<dyn FnMut(String)>::new(move |e: String| {
                ui.map_note.set(Some(format!(
                    "Some map tiles did not load ({e}). The map still works; without a network \
                     it shows the sample's own roads."
                )));
            });
            m.set_error_handler(&on_error);
            on_error.forget();
            on_click.forget();
            on_move.forget();
            let on_turn =
                Closure::<dyn FnMut(f64, f64)>::new(move |lat, lon| turn_towards(ui, lat, lon));
            m.set_turn_handler(&on_turn);
            on_turn.forget();
            with(|h| h.map = Some(m));
            refresh_coverage(ui);
        }
        Err(e) => {
            ui.map_note.set(Some(format!(
                "The web map needs WebGL, which this browser does not offer ({}). The sample's \
                 overview below works without it.",
                net::js_text(e)
            )));
        }
    }
}

pub(crate) async fn load_sample(ui: Ui) {
    match net::send(&net::Call::get(SAMPLE_PHOTOS)).await {
        Ok(a) if a.ok() => match SampleSet::parse(&a.body) {
            Ok(s) => {
                let pts: Vec<(String, f64, f64)> = s
                    .photos
                    .iter()
                    .map(|p| (p.id.clone(), p.lat, p.lon))
                    .collect();
                with(|h| {
                    if let Some(m) = &h.map {
                        m.set_data("photos", &map::points_geojson(&pts));
                    }
                    h.samples = Some(s);
                });
            }
            Err(e) => ui.error.set(Some(e)),
        },
        Ok(a) => ui.error.set(Some(format!(
            "Fetching {SAMPLE_PHOTOS} failed: HTTP {}.",
            a.status
        ))),
        Err(e) => ui.error.set(Some(net::network_error(SAMPLE_PHOTOS, e))),
    }
    ui.busy.set(format!("Loading {SAMPLE_OSM} …"));
    let bytes = match net::send(&net::Call::get(SAMPLE_OSM)).await {
        Ok(a) if a.ok() => a.body,
        Ok(a) => {
            ui.busy.set(String::new());
            ui.error.set(Some(format!(
                "Fetching {SAMPLE_OSM} failed: HTTP {}.",
                a.status
            )));
            return;
        }
        Err(e) => {
            ui.busy.set(String::new());
            ui.error.set(Some(net::network_error(SAMPLE_OSM, e)));
            return;
        }
    };
    match City::parse(&bytes, "The sample extract") {
        Ok(c) => {
            let proj = Projection::fit(c.bounds(), 560.0, 620.0);
            ui.overview
                .set(Some((proj, overview_layers(c.data(), &proj))));
            let lines = city::lines_geojson(c.data());
            with(|h| {
                if let Some(m) = &h.map {
                    m.set_data("sample", &lines);
                }
                h.sample = Some(c);
            });
            ui.busy.set(String::new());
        }
        Err(e) => {
            ui.busy.set(String::new());
            ui.error.set(Some(e));
        }
    }
}

/// Goes to the view the address now holds, where it differs from ours.
pub(crate) fn follow_hash(ui: Ui) {
    let v = state::read();
    let cur = ui.view.get_untracked();
    // The address is the truth now: what it no longer names is dropped.
    ui.view.set(ViewState {
        cpu: cur.cpu,
        threads: cur.threads,
        ..v.clone()
    });
    if let Some((lat, lon, zoom)) = v.map.filter(|m| Some(*m) != cur.map) {
        with(|h| {
            if let Some(m) = &h.map {
                m.fly_to(lat, lon, zoom);
            }
        });
    }
    if let Some(s) = v
        .style
        .as_deref()
        .and_then(|s| STYLES.into_iter().find(|x| *x == s))
    {
        ui.style.set(s);
    }
    if let Some(id) = v.image.clone().filter(|i| Some(i) != cur.image.as_ref()) {
        pick_image_id(ui, id);
    } else if let Some((lat, lon, heading)) = v.at.filter(|a| Some(*a) != cur.at) {
        free_pose(ui, lat, lon, heading, v.fov);
    }
}

pub(crate) async fn boot(ui: Ui) {
    // config.json is optional: without it the real services are used.
    match net::send(&net::Call::get("config.json")).await {
        Ok(a) if a.ok() => match Config::parse(&a.body) {
            Ok(c) => with(|h| h.cfg = c),
            Err(e) => ui.error.set(Some(e)),
        },
        _ => {}
    }
    if let Some(container) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("map"))
        .and_then(|e| e.dyn_into::<web_sys::HtmlElement>().ok())
    {
        start_map(ui, container);
    }
    load_sample(ui).await;
    // A hash typed or pasted into the address bar (our own updates use
    // replaceState, which fires no event).
    let on_hash = Closure::<dyn FnMut()>::new(move || follow_hash(ui));
    if let Some(w) = web_sys::window() {
        let _ = w.add_event_listener_with_callback("hashchange", on_hash.as_ref().unchecked_ref());
    }
    on_hash.forget();
    // The view in the URL, else the start pose.
    let v = ui.view.get_untracked();
    if let Some(s) = v.style.and_then(|s| STYLES.into_iter().find(|x| *x == s)) {
        ui.style.set(s);
    }
    if let Some(id) = v.image.clone() {
        pick_image_id(ui, id);
    } else {
        let (lat, lon, heading) = v.at.unwrap_or(START);
        ui.pose.set(Some((lat, lon, heading)));
        free_pose(ui, lat, lon, heading, v.fov);
    }
    let weights = config::stored_weights().unwrap_or(cfg().weights);
    if !weights.is_empty() {
        load_weights(ui, weights);
    }
}
