//! Shortcuts to the bundled sample, and what the page is doing or what
//! went wrong with the latest pick.

use leptos::prelude::*;

use crate::actions::{pick_point, pick_sample_photo, set_heading};
use crate::app::{with, Ui, START, START_ZOOM};

/// Shortcuts to the bundled sample.
#[component]
pub(crate) fn SampleLinks(ui: Ui) -> impl IntoView {
    let helsinki = move |_| {
        with(|h| {
            if let Some(m) = &h.map {
                m.fly_to(START.0, START.1, START_ZOOM);
            }
        });
        pick_point(ui, START.0, START.1);
        set_heading(ui, START.2);
    };
    view! {
        <p class="samples">
            "Bundled sample: "
            <button class="link" id="go-helsinki" on:click=helsinki>"OSM masks in Helsinki"</button>
            " · "
            <button class="link" id="go-lund" on:click=move |_| pick_sample_photo(ui, 0)>"street photos in Lund"</button>
        </p>
    }
}

#[component]
pub(crate) fn Status(ui: Ui) -> impl IntoView {
    view! {
        <div class="status" aria-live="polite">
            {move || {
                let b = ui.busy.get();
                (!b.is_empty()).then(|| view! { <p class="busy">{b}</p> })
            }}
            {move || ui.error.get().map(|e| view! { <p class="error" role="alert" id="pick-error">{e}</p> })}
        </div>
    }
}
