//! mapit in the browser (issue 5): pick a place on a web map, see a street
//! photo, the BEV mask rendered from OSM around it by `mapit-bev`, and
//! Mapper's prediction from `mapit-mapper` — all as WebAssembly in the
//! visitor's browser, talking to Mapillary, Overpass, Nominatim and the tile
//! server directly.
//!
//! Without a token (or a network) the page runs on the bundled sample in
//! `sample/`: the Helsinki OSM extract, where a click renders a mask for
//! that point and heading, and eight real photos from Lund for Mapper.
//!
//! Module map. The app itself: `app` (its state: reactive signals and
//! the large non-reactive values), `actions` (pick, mask, predict), `boot`
//! (configuration, map, sample, the address), `view` (the components).
//! What they use: `config` (services, remembered settings), `net` (fetch),
//! `services` (Mapillary, Overpass, Nominatim calls and their messages),
//! `photo` (entity/sample → undistorted photo + camera + pose), `city`
//! (OSM → renderer), `model` (Mapper from the page: its input, the load
//! generation), `worker` (Mapper in a Web Worker, WebGPU or CPU: the
//! messages, the worker's side, the page's side), `weights` (the worker's
//! download of the weights: ranges, Cache API), `draw` (canvases),
//! `map` (MapLibre), `state` (URL hash). Everything reaches the DOM as
//! Leptos text nodes or attributes, never as HTML.

mod actions;
mod app;
mod boot;
pub mod city;
pub mod config;
pub mod draw;
pub mod map;
pub mod model;
pub mod net;
pub mod photo;
pub mod services;
pub mod state;
mod view;
pub mod weights;
pub mod worker;

/// The Mapper worker's entry point (the binary `mapit-worker`).
pub fn start_worker() {
    worker::run();
}

/// Mounts the app on the page's body (the binary's `main`).
pub fn start() {
    console_error_panic_hook::set_once();
    leptos::mount::mount_to_body(view::App);
}
