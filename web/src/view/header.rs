//! The title and the place search (Nominatim).

use leptos::prelude::*;
use wasm_bindgen::JsValue;

use crate::app::{cfg, expose, with, Ui};
use crate::services;

#[component]
pub(crate) fn Header(ui: Ui) -> impl IntoView {
    let query = RwSignal::new(String::new());
    let search = move |ev: leptos::ev::SubmitEvent| {
        ev.prevent_default();
        let q = query.get_untracked();
        let generation = ui.begin(&format!("Searching for “{q}” …"));
        leptos::task::spawn_local(async move {
            match services::search_place(&cfg(), &q).await {
                Ok(p) => {
                    if !ui.current(generation) {
                        return;
                    }
                    ui.busy.set(String::new());
                    expose("place", &JsValue::from_str(&p.name));
                    with(|h| {
                        if let Some(m) = &h.map {
                            match p.bbox {
                                Some([s, n, w, e]) => m.fit_bounds(s, w, n, e),
                                None => m.fly_to(p.lat, p.lon, 15.0),
                            }
                        }
                    });
                }
                Err(m) => ui.fail(generation, m),
            }
        });
    };
    view! {
        <header>
            <h1>"mapit"</h1>
            <p class="tagline">"Street photo → bird's-eye-view map, in your browser."</p>
            <form class="search" on:submit=search role="search">
                <input
                    type="search"
                    placeholder="Fly to a city…"
                    aria-label="Place to fly to"
                    prop:value=move || query.get()
                    on:input=move |ev| query.set(event_target_value(&ev))
                />
                <button type="submit">"Search"</button>
            </form>
        </header>
    }
}
