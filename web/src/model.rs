//! Mapper from the page's side, beside its worker (`crate::worker`, where
//! the weights are fetched, parsed and run): the load generation, which
//! keeps a cancelled or superseded start from updating the page; Mapper's
//! input for a photo (its preprocessing runs here, since the photo canvas
//! shows that picture); and reading a file the visitor picked.

use mapit_mapper::{preprocess, Gravity, PreprocessOptions, Preprocessed};
use wasm_bindgen_futures::JsFuture;

use crate::net::js_text;
use crate::photo::Photo;

thread_local! {
    /// Bumped by [`cancel_loading`]: a worker's start begun under an older
    /// value no longer updates the page.
    static LOAD_GENERATION: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Stops the weights download in progress (the visitor's Cancel, or a new
/// load superseding it): the worker that is downloading or starting is
/// terminated, which also aborts its requests.
pub fn cancel_loading() {
    LOAD_GENERATION.with(|g| g.set(g.get() + 1));
    crate::worker::cancel_starting(CANCELLED_MESSAGE);
}

/// The current load generation (see [`cancel_loading`]).
pub fn generation() -> u64 {
    LOAD_GENERATION.with(|g| g.get())
}

/// The message of a download the visitor cancelled.
pub const CANCELLED_MESSAGE: &str =
    "Loading the weights was cancelled. Load them again from the URL, or pick a local file.";

/// Mapper's input for a photo (gravity alignment, resize, padding).
pub fn input(photo: &Photo) -> Result<Preprocessed, String> {
    preprocess(
        &photo.image.data,
        photo.image.width as usize,
        photo.image.height as usize,
        &photo.camera(),
        Some(Gravity {
            roll: photo.roll,
            pitch: photo.pitch,
        }),
        &PreprocessOptions::default(),
    )
    .map_err(|e| format!("The photo cannot be prepared for Mapper: {e}"))
}

/// Reads a file the visitor picked.
pub async fn read_file(file: &web_sys::File) -> Result<Vec<u8>, String> {
    Ok(read_array(file).await?.to_vec())
}

/// Reads a file the visitor picked into a JS array: for bytes the page
/// only hands on (a weights file, to the worker), never into its own
/// memory.
pub async fn read_array(file: &web_sys::File) -> Result<js_sys::Uint8Array, String> {
    let buf = JsFuture::from(file.array_buffer())
        .await
        .map_err(|e| format!("{} could not be read: {}", file.name(), js_text(e)))?;
    Ok(js_sys::Uint8Array::new(&buf))
}
