//! Mapper's weights: progress, from a URL or a local file, the cache.

use leptos::prelude::*;
use wasm_bindgen::JsCast;

use super::url_form::UrlForm;
use crate::actions::{load_file, load_weights};
use crate::app::{cfg, Ui, WeightsState};
use crate::{config, model, weights};

/// The weights panel: loading progress or outcome, the URL form, a local
/// file, and the cache.
#[component]
pub(crate) fn ModelBox(ui: Ui) -> impl IntoView {
    let load_url = Callback::new(move |u: String| {
        let u = if u.is_empty() { cfg().weights } else { u };
        config::store_weights(
            Some(&u)
                .filter(|u| **u != cfg().weights)
                .map(|s| s.as_str()),
        );
        load_weights(ui, u);
    });
    let picked = move |ev: leptos::ev::Event| {
        let Some(input) = ev
            .target()
            .and_then(|t| t.dyn_into::<web_sys::HtmlInputElement>().ok())
        else {
            return;
        };
        let Some(file) = input.files().and_then(|f| f.get(0)) else {
            return;
        };
        load_file(ui, file);
    };
    let clear = move |_| {
        leptos::task::spawn_local(async move {
            weights::clear_cache().await;
            ui.backend_note.set(Some("Cached weights deleted.".into()));
        });
    };
    view! {
        <section class="model">
            <h2>"Mapper weights"</h2>
            {move || match ui.weights.get() {
                WeightsState::None => None,
                WeightsState::Loading { got, total } => Some(view! {
                    <div class="progress">
                        <progress max=total.unwrap_or(0) as f64 value=got as f64></progress>
                        <button type="button" id="weights-cancel" on:click=move |_| {
                            model::cancel_loading();
                            ui.weights.set(WeightsState::Failed(model::CANCELLED_MESSAGE.into()));
                        }>"Cancel"</button>
                        <span>{match total {
                            Some(t) => format!("{:.1} / {:.1} MB", got as f64 / 1e6, t as f64 / 1e6),
                            None => format!("{:.1} MB", got as f64 / 1e6),
                        }}</span>
                    </div>
                }.into_any()),
                WeightsState::Ready(s) => Some(view! { <p class="note" id="weights-ready">{s}</p> }.into_any()),
                WeightsState::Failed(e) => Some(view! { <p class="error" role="alert" id="weights-error">{e}</p> }.into_any()),
            }}
            <UrlForm
                label="URL "
                button="Load"
                initial=config::stored_weights().unwrap_or_default()
                placeholder=|| cfg().weights
                on_submit=load_url
            />
            <label class="file">
                "or a local file (.safetensors, .ckpt) "
                <input type="file" accept=".safetensors,.ckpt" on:change=picked/>
            </label>
            <p class="note">
                "Downloaded weights are kept in this browser's cache for the next visit. "
                <button class="link" on:click=clear>"Delete cached weights"</button>
            </p>
        </section>
    }
}
