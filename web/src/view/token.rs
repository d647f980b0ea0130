//! The Mapillary token: pasted, kept in localStorage, forgotten.

use leptos::prelude::*;
use mapit_mapillary::request::Token;

use crate::actions::refresh_coverage;
use crate::app::Ui;
use crate::config;

#[component]
pub(crate) fn TokenBox(ui: Ui) -> impl IntoView {
    let draft = RwSignal::new(String::new());
    let save = move |ev: leptos::ev::SubmitEvent| {
        ev.prevent_default();
        match Token::new(&draft.get_untracked()) {
            Ok(t) => {
                config::store_token(Some(t.expose()));
                draft.set(String::new());
                ui.token_error.set(None);
                ui.token_set.set(true);
                refresh_coverage(ui);
            }
            Err(e) => ui
                .token_error
                .set(Some(format!("That is not a Mapillary client token: {e}."))),
        }
    };
    let forget = move |_| {
        config::store_token(None);
        ui.token_set.set(false);
        refresh_coverage(ui);
    };
    view! {
        <section class="token">
            <Show
                when=move || ui.token_set.get()
                fallback=move || view! {
                    <form on:submit=save>
                        <label>
                            "Mapillary token "
                            <input
                                type="password"
                                autocomplete="off"
                                placeholder="MLY|…"
                                prop:value=move || draft.get()
                                on:input=move |ev| draft.set(event_target_value(&ev))
                            />
                        </label>
                        <button type="submit">"Use token"</button>
                        <p class="note">
                            "Optional. A client token from mapillary.com/dashboard/developers shows \
                             Mapillary's coverage and lets you pick photos anywhere. It stays in \
                             this browser (localStorage) and is sent only to Mapillary, in a header."
                        </p>
                    </form>
                }
            >
                <p>
                    "Mapillary token saved in this browser. "
                    <button class="forget" on:click=forget>"Forget token"</button>
                </p>
                <p class="note">"Click near a green line or dot to pick a photo."</p>
            </Show>
            {move || ui.token_error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
        </section>
    }
}
