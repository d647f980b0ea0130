//! The pick actions: what a click on the map, a sample link, a step along
//! a sequence or an address names becomes — a sample photo, a Mapillary
//! image (with the OSM around it), or a free pose on the sample extract.

use std::rc::Rc;

use leptos::prelude::*;
use mapit_mapillary::graph::ImageEntity;
use mapit_mapillary::request::Token;
use mapit_osm::LatLon;

use super::mask::render_mask;
use super::own;
use super::show::{draw_camera, fetch_area, free_pose, leave_own, show_photo};
use crate::app::{cfg, with, Ui, START};
use crate::photo;
use crate::{net, services};

/// A click this close to a sample photo picks it.
const SAMPLE_PICK_M: f64 = 60.0;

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
        return own::place(ui, lat, lon, None);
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
    draw_camera(lat, lon, heading, fov);
    render_mask(ui);
}
