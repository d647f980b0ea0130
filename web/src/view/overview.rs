//! The sample's SVG overview: the map's stand-in where WebGL is missing.

use leptos::prelude::*;
use mapit_osm::LatLon;
use wasm_bindgen::JsCast;

use crate::actions::pick_point;
use crate::app::{with, Ui, START};

/// The sample's SVG overview: the map's stand-in where WebGL is missing.
#[component]
pub(crate) fn Overview(ui: Ui) -> impl IntoView {
    move || {
        ui.map_note.get()?;
        with(|h| h.map.is_none()).then_some(())?;
        let (proj, layers) = ui.overview.get()?;
        let on_click = move |ev: web_sys::MouseEvent| {
            let Some(target) = ev
                .current_target()
                .and_then(|t| t.dyn_into::<web_sys::Element>().ok())
            else {
                return;
            };
            let rect = target.get_bounding_client_rect();
            if rect.width() <= 0.0 || rect.height() <= 0.0 {
                return;
            }
            let x = (ev.client_x() as f64 - rect.left()) * proj.width / rect.width();
            let y = (ev.client_y() as f64 - rect.top()) * proj.height / rect.height();
            let p = proj.to_latlon(x, y);
            pick_point(ui, p.lat, p.lon);
        };
        let marker = move || {
            let (lat, lon, h) = ui.pose.get().unwrap_or(START);
            let (x, y) = proj.to_px(LatLon::new(lat, lon));
            let h = h.to_radians();
            (x, y, x + 30.0 * h.sin(), y - 30.0 * h.cos())
        };
        Some(view! {
            <svg
                class="overview"
                width=proj.width
                height=proj.height
                viewBox=format!("0 0 {} {}", proj.width, proj.height)
                on:click=on_click
            >
                <title>"Roads of the sample extract: click to place the camera"</title>
                <rect class="ground" x="0" y="0" width=proj.width height=proj.height></rect>
                {layers
                    .into_iter()
                    .map(|l| view! { <path class=l.class d=l.d></path> })
                    .collect_view()}
                <line class="heading" x1=move || marker().0 y1=move || marker().1 x2=move || marker().2 y2=move || marker().3></line>
                <circle class="camera" r="5" cx=move || marker().0 cy=move || marker().1></circle>
            </svg>
        })
    }
}
