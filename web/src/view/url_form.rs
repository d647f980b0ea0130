//! A form of one URL field and a submit button, the markup the weights URL
//! and the tile server share.

use leptos::prelude::*;

/// The form; `on_submit` gets the field's text, trimmed.
#[component]
pub(crate) fn UrlForm(
    /// The label's text, before the field.
    label: &'static str,
    /// The submit button's text.
    button: &'static str,
    /// What the field starts with: the remembered URL, if any.
    initial: String,
    /// Shown while the field is empty: the configured default.
    placeholder: fn() -> String,
    /// Called with the field's trimmed text on submit.
    on_submit: Callback<String>,
) -> impl IntoView {
    let url = RwSignal::new(initial);
    let submit = move |ev: leptos::ev::SubmitEvent| {
        ev.prevent_default();
        on_submit.run(url.get_untracked().trim().to_string());
    };
    view! {
        <form on:submit=submit>
            <label>
                {label}
                <input
                    type="url"
                    placeholder=placeholder
                    prop:value=move || url.get()
                    on:input=move |ev| url.set(event_target_value(&ev))
                />
            </label>
            <button type="submit">{button}</button>
        </form>
    }
}
