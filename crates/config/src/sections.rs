//! The sections of a config, one type each: where the filter pipeline
//! comes from, the services' base URLs, the HTTP limits and each stage's
//! settings. Their values when a file
//! does not give them are `defaults`'.

use std::collections::BTreeMap;
use std::path::PathBuf;

use mapit_mapillary::keyframes::Metric;

use crate::service::Service;

/// Where the filter pipeline comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum PipelineSource {
    /// `mia` or `mia_rural`.
    Builtin(String),
    /// A MIA filter YAML file.
    File(PathBuf),
}

/// Base URLs of the services.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Services {
    /// Nominatim (`<url>/search?…`).
    pub nominatim: String,
    /// Mapillary tiles (`<url>/maps/vtp/mly1_public/2/{z}/{x}/{y}`).
    pub tiles: String,
    /// Mapillary Graph API.
    pub graph: String,
    /// Overpass (`<url>/interpreter`, `<url>/map?bbox=`).
    pub overpass: String,
}

/// Concurrency, rates, retries.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Requests in flight at once, all services together.
    pub concurrency: usize,
    /// Requests per second per service.
    pub rates: BTreeMap<Service, f64>,
    /// Timeout of one request, s (Overpass: `overpass_timeout_s`).
    pub timeout_s: f64,
    /// Timeout of one Overpass request, s: longer than the `[timeout:180]`
    /// the query asks the server for, plus the download (tens of MB).
    pub overpass_timeout_s: f64,
    /// Attempts per request, the first included.
    pub max_attempts: u32,
    /// First backoff, ms (doubles per retry).
    pub backoff_base_ms: u64,
    /// Backoff cap, ms.
    pub backoff_max_ms: u64,
    /// Seed of the backoff jitter.
    pub seed: u64,
    /// Per service: how long a spent rate-limit window stays closed when
    /// the server names no time (no `Retry-After`, no slot in Overpass's
    /// status page), s. Mapillary's limits are per minute; Overpass's
    /// operators ask for at least 30 s after a 429.
    pub windows_s: BTreeMap<Service, f64>,
    /// Windows one request may wait for before it is given up (and
    /// recorded for the next run).
    pub max_waits: u32,
    /// Coverage tiles fetched per UTC day, all runs of the job on this
    /// machine together (Mapillary's vector tiles are limited per day);
    /// the run stops cleanly before it would pass the budget.
    pub tiles_per_day: u64,
    /// Where run-to-run state that belongs to no dataset is kept (the
    /// daily tile count); none: `$MAPIT_STATE_DIR`, `$XDG_STATE_HOME/mapit`
    /// or `~/.local/state/mapit`.
    pub state_dir: Option<PathBuf>,
}

/// Stage 2 (image points) settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PointsOptions {
    /// Drop tile points flagged `is_pano` before any metadata request
    /// (MIA's pipeline keeps only perspective and fisheye cameras anyway).
    pub drop_panoramas: bool,
    /// Apply the pipeline's filters that read only tile properties
    /// (`captured_at`, `is_pano`) to the points, before any metadata request.
    pub push_down_filters: bool,
}

/// Stage 3 (metadata) settings.
#[derive(Debug, Clone, PartialEq)]
pub struct MetadataOptions {
    /// Largest search box, square degrees (Mapillary refuses bboxes of
    /// 0.01 deg² and more).
    pub max_cell_area_deg2: f64,
    /// `limit` of each `/images` search (≤ 2000); a cell whose answer is
    /// this long is split in four and searched again.
    pub search_limit: u32,
    /// Deepest split; a cell still full there is reported.
    pub max_depth: u32,
    /// Split a cell before searching it when its tile points already
    /// number more than this (saves the full answer that would be thrown
    /// away).
    pub presplit_points: usize,
}

/// Stage 5 (keyframes) settings.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyframeConfig {
    /// Path length between keyframes, m.
    pub min_dist_m: f64,
    /// Step metric: horizontal by default, `3d` for MIA's.
    pub metric: Metric,
}

/// Stage 6 (images) settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageOptions {
    /// Longest side of the undistorted image (MIA: 512).
    pub max_size: u32,
    /// JPEG quality (OpenCV's default, which MIA uses: 95).
    pub quality: u8,
}

/// How Overpass is asked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OverpassMode {
    /// `POST <url>/interpreter` with a query that completes multipolygons.
    Interpreter,
    /// `GET <url>/map?bbox=` (the OSM API's `/map` call; relations incomplete).
    Map,
}

/// Stage 7 (BEV) settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BevOptions {
    /// `mapit`, `mia-2024`, or a style TOML file.
    pub style: String,
    /// Overpass query form.
    pub overpass_mode: OverpassMode,
    /// Margin around each z14 tile, m: the mask's half diagonal (79 m) plus
    /// the widest stroke, so images near a tile edge see all they should.
    pub margin_m: f64,
}

/// Stage 8 (split) settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitOptions {
    /// Train, val, test fractions.
    pub fractions: [f64; 3],
    /// Side of the square blocks that go to one split whole, m.
    pub block_m: f64,
    /// Images closer than this to a block of another split are left out of
    /// the split file, m (the mask's half diagonal: their masks would
    /// overlap across splits).
    pub buffer_m: f64,
    /// Seed of the block order.
    pub seed: u64,
}
