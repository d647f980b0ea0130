//! Settings: the map's tile server.

use leptos::prelude::*;

use super::url_form::UrlForm;
use crate::app::cfg;
use crate::config;

/// The tile server, remembered in localStorage; the page reloads to use it.
#[component]
pub(crate) fn Settings() -> impl IntoView {
    let save = Callback::new(|t: String| {
        config::store_tiles(Some(t.as_str()).filter(|t| !t.is_empty()));
        if let Some(l) = web_sys::window().map(|w| w.location()) {
            let _ = l.reload();
        }
    });
    view! {
        <details class="settings">
            <summary>"Settings"</summary>
            <UrlForm
                label="Map tiles URL ({z}/{x}/{y}) "
                button="Save and reload"
                initial=config::stored_tiles().unwrap_or_default()
                placeholder=|| cfg().osm_tiles
                on_submit=save
            />
            <p class="note">"Add ?cpu to the address to run Mapper on the CPU even where WebGPU exists."</p>
        </details>
    }
}
