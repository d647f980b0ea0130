//! The visitor's own photo: read in the page (nothing is uploaded), placed
//! from its EXIF or by the visitor (a click on the map places it, a drag
//! from the red camera dot or the heading slider turns it, a slider sets
//! the field of view), then the same pair as a Mapillary image: the photo
//! as Mapper sees it, the OSM mask at the pose (Overpass), the prediction
//! and its IoU. The address holds the pose and the field of view, never
//! the photo.

use std::rc::Rc;

use leptos::prelude::*;
use wasm_bindgen::JsValue;

use super::mask::render_mask;
use super::show::{clear_photo, fetch_area, free_pose, leave_own, show_photo};
use crate::app::{expose, with, MaskState, OwnInfo, Ui};
use crate::photo::{self, OwnPhoto, DEFAULT_FOV};
use crate::{draw, model};

/// Reads a dropped or picked file and shows it.
pub(crate) fn open_own_file(ui: Ui, file: web_sys::File) {
    let name = file.name();
    let generation = ui.begin(&format!("Reading {name} …"));
    leptos::task::spawn_local(async move {
        let bytes = match model::read_file(&file).await {
            Ok(b) => b,
            Err(e) => return ui.fail(generation, format!("{name}: {e}")),
        };
        if !ui.current(generation) {
            return;
        }
        match photo::own_photo(&bytes, &name) {
            Ok(own) => {
                ui.busy.set(String::new());
                open_own(ui, own);
            }
            Err(e) => ui.fail(generation, e),
        }
    });
}

fn notes(own: &OwnPhoto) -> Vec<String> {
    let mut n = Vec::new();
    n.push(match own.gps {
        Some((lat, lon)) => {
            format!("Position from EXIF GPS: {lat:.6}, {lon:.6}. Click the map to move it.")
        }
        None => "No GPS position in the file: click on the map where you took the photo.".into(),
    });
    n.push(match own.direction {
        Some((d, true)) => format!(
            "Heading from EXIF GPSImgDirection: {d:.0}° from magnetic north (not corrected for \
             declination). Drag the red dot on the map or use the heading slider to turn it."
        ),
        Some((d, false)) => format!(
            "Heading from EXIF GPSImgDirection: {d:.0}°. Drag the red dot on the map or use the \
             heading slider to turn it."
        ),
        None => "No direction in the file: drag from the red dot on the map towards where the \
                 camera looked, or use the heading slider."
            .into(),
    });
    n.push(match own.exif_fov {
        Some(f) => format!("Field of view from the EXIF focal length: {f:.1}°."),
        None => format!(
            "No focal length in the file: the field of view is a guess ({DEFAULT_FOV:.0}°); set it below."
        ),
    });
    if own.orientation != 1 {
        n.push(format!(
            "EXIF Orientation {} applied: the photo is shown upright.",
            own.orientation
        ));
    }
    n
}

fn open_own(ui: Ui, own: OwnPhoto) {
    leave_own(ui);
    expose(
        "ownPhoto",
        &JsValue::from_str(
            &serde_json::json!({
                "name": own.name,
                "width": own.image.width,
                "height": own.image.height,
                "orientation": own.orientation,
                "gps": own.gps,
                "direction": own.direction.map(|d| d.0),
                "exifFov": own.exif_fov,
            })
            .to_string(),
        ),
    );
    let fov = own.exif_fov.unwrap_or(DEFAULT_FOV);
    ui.own.set(Some(OwnInfo {
        name: own.name.clone(),
        fov,
        notes: notes(&own),
    }));
    let own = Rc::new(own);
    with(|h| {
        h.own = Some(own.clone());
        h.area = None;
        h.area_at = None;
        if let Some(m) = &h.map {
            m.set_turnable(true);
        }
    });
    match own.gps {
        Some((lat, lon)) => place(ui, lat, lon, own.direction.map(|d| d.0)),
        None => {
            // Until it is placed: the photo alone, no mask, no prediction.
            clear_photo(ui);
            let p = own.at(0.0, 0.0, 0.0, fov);
            if let Ok(input) = model::input(&p) {
                let _ = draw::photo(&input, p.image.width as usize, p.image.height as usize);
            }
            draw::clear(draw::MASK);
            ui.mask.set(MaskState::Unavailable(
                "Click on the map where you took the photo: the mask is drawn there.".into(),
            ));
        }
    }
}

/// Puts the visitor's photo at `(lat, lon)`, looking along `heading` (the
/// current heading when `None`), and shows its pair.
pub(crate) fn place(ui: Ui, lat: f64, lon: f64, heading: Option<f64>) {
    let Some(own) = with(|h| h.own.clone()) else {
        return;
    };
    let Some(info) = ui.own.get_untracked() else {
        return;
    };
    let heading = heading
        .or_else(|| with(|h| h.photo.as_ref().map(|p| p.heading)))
        .or(own.direction.map(|d| d.0))
        .unwrap_or(0.0);
    let generation = ui.begin("");
    show_photo(ui, own.at(lat, lon, heading, info.fov), None, None, None);
    leptos::task::spawn_local(fetch_area(ui, generation, lat, lon));
}

/// A new field of view: the photo's camera changes, so Mapper runs again;
/// the mask's wedge follows.
pub(crate) fn set_fov(ui: Ui, fov: f64) {
    let Some(info) = ui.own.get_untracked() else {
        return;
    };
    ui.own.set(Some(OwnInfo { fov, ..info }));
    let Some(own) = with(|h| h.own.clone()) else {
        return;
    };
    let Some((lat, lon, heading)) = with(|h| h.photo.as_ref().map(|p| (p.lat, p.lon, p.heading)))
    else {
        return;
    };
    show_photo(ui, own.at(lat, lon, heading, fov), None, None, None);
}

/// Closes the visitor's photo: the pose stays, as a free pose.
pub(crate) fn close_own(ui: Ui) {
    let fov = ui.own.get_untracked().map(|o| o.fov);
    match ui.pose.get_untracked() {
        // A free pose drops the photo and its prediction itself.
        Some((lat, lon, heading)) => free_pose(ui, lat, lon, heading, fov),
        None => {
            leave_own(ui);
            clear_photo(ui);
            render_mask(ui);
        }
    }
}
