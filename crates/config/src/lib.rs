//! What to curate and how: the typed [`Config`], read from our TOML format
//! (`toml`) or from MIA's YAML configs (`mia/conf/*.yaml`, `mia_yaml`), and
//! the filter pipeline it names (MIA's filter YAML, read by `mia_yaml` into
//! `mapit-mapillary`'s typed filters).
//!
//! Every section of the TOML is optional except `[[places]]`; unknown keys
//! are errors (a typo must not silently fall back to a default). The MIA
//! reader takes `dataset_dir`, `fpv_options.filter_pipeline_cfg`,
//! `fpv_options.stages` and `cities`, and ignores `bev_options` like MIA's
//! FPV stage does (the BEV options that matter here have mapit equivalents
//! under `[bev]`). YAML is read the way MIA's Python reads it ([`yaml`]).
//!
//! See `docs/curate.md` for the format with an example, and for the places
//! where the meaning deliberately differs from MIA (`custom_size`).
//!
//! Its own crate, apart from `mapit-engine`, so that reading and checking a
//! config (the CLI's `--dry-run`, the config fuzzer, a finalize step that
//! only needs the place list) links no HTTP, TLS or Parquet code. It does
//! no network I/O; [`Config::load`] and [`Config::pipeline`] read the files
//! they are given.
#![warn(missing_docs)]

mod mia_yaml;
pub mod service;
pub mod stage;
mod toml;
pub mod yaml;

pub use mia_yaml::pipeline_from_yaml;
pub use service::Service;
pub use stage::Stage;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mapit_mapillary::filters::Pipeline;
use mapit_mapillary::keyframes::Metric;
use mapit_mapillary::tiles::Bbox;

/// MIA's shipped filter pipeline (`mia/fpv/filter_pipelines/mia.yaml`),
/// written out in mapit's own file with MIA's filters and values.
pub const MIA_PIPELINE_YAML: &str = include_str!("../pipelines/mia.yaml");
/// MIA's rural pipeline: the same without the camera-model filter.
pub const MIA_RURAL_PIPELINE_YAML: &str = include_str!("../pipelines/mia_rural.yaml");

/// A config that cannot be used; every variant names the file and key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {}: {error}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error (said in the message, not chained, so a report
        /// with causes does not say it twice).
        error: std::io::Error,
    },
    /// TOML syntax or schema error.
    #[error("{}: {message}", path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message (it names the key and line).
        message: String,
    },
    /// YAML that cannot be read, or a MIA config value that is wrong: with
    /// line, column and key.
    #[error("{}: {error}", path.display())]
    Yaml {
        /// The file.
        path: PathBuf,
        /// Where and what (in the message, not chained: said once).
        error: yaml::YamlError,
    },
    /// A value that is present but wrong.
    #[error("{}: {key}: {message}", path.display())]
    Value {
        /// The file.
        path: PathBuf,
        /// The key, dotted (`places[2].bbox`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The filter pipeline could not be loaded.
    #[error("filter pipeline {source_name}: {message}")]
    Pipeline {
        /// Built-in name or file.
        source_name: String,
        /// What is wrong.
        message: String,
    },
}

/// How a place's boundary is found (MIA's `bound_type`).
#[derive(Debug, Clone, PartialEq)]
pub enum Bound {
    /// Nominatim's bounding box.
    AutoBbox,
    /// Nominatim's outline (Polygon or MultiPolygon); tiles are those the
    /// outline touches and points are clipped to it.
    AutoShape,
    /// A given box.
    CustomBbox(Bbox),
    /// A square of `side_km` around Nominatim's bbox centre.
    ///
    /// **Deviation:** MIA's `custom_size: 5` makes a 10 km box (it is used
    /// as a half side) while its own comment says 5 km × 5 km; here it
    /// is the side, as documented.
    CustomSize {
        /// Side of the square, km.
        side_km: f64,
    },
}

impl Bound {
    /// MIA's name of the bound type.
    pub fn mia_name(&self) -> &'static str {
        match self {
            Bound::AutoBbox => "auto_bbox",
            Bound::AutoShape => "auto_shape",
            Bound::CustomBbox(_) => "custom_bbox",
            Bound::CustomSize { .. } => "custom_size",
        }
    }

    /// Whether resolving it needs Nominatim.
    pub fn needs_nominatim(&self) -> bool {
        !matches!(self, Bound::CustomBbox(_))
    }
}

/// One place to curate.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaceSpec {
    /// Name (Nominatim's `city=`; also the folder, lower-cased with `_`).
    pub name: String,
    /// Optional state.
    pub state: Option<String>,
    /// Optional country.
    pub country: Option<String>,
    /// How the boundary is found.
    pub bound: Bound,
}

impl PlaceSpec {
    /// MIA's folder name: lower case, spaces to `_` (`"New York"` → `new_york`).
    /// Path separators and other odd characters also become `_`, so a name
    /// can never escape the output folder.
    pub fn dir_name(&self) -> String {
        self.name
            .to_lowercase()
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '-' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect::<String>()
            .trim_start_matches('.')
            .to_owned()
    }
}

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

impl Default for Services {
    fn default() -> Self {
        Services {
            nominatim: "https://nominatim.openstreetmap.org".into(),
            tiles: "https://tiles.mapillary.com".into(),
            graph: "https://graph.mapillary.com".into(),
            overpass: "https://overpass-api.de/api".into(),
        }
    }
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

impl Default for Limits {
    fn default() -> Self {
        Limits {
            concurrency: 8,
            rates: [
                // Nominatim's usage policy: at most one request per second.
                (Service::Nominatim, 1.0),
                (Service::Tiles, 20.0),
                // Mapillary's entity/search limits are per minute
                // (10k–60k); 20/s stays well inside.
                (Service::Graph, 20.0),
                (Service::Cdn, 50.0),
                // Overpass's public instances allow a couple of slots.
                (Service::Overpass, 1.0),
            ]
            .into_iter()
            .collect(),
            timeout_s: 120.0,
            overpass_timeout_s: 300.0,
            max_attempts: 6,
            backoff_base_ms: 500,
            backoff_max_ms: 60_000,
            seed: 0,
            windows_s: [
                (Service::Nominatim, 60.0),
                (Service::Tiles, 60.0),
                (Service::Graph, 60.0),
                (Service::Cdn, 60.0),
                (Service::Overpass, 30.0),
            ]
            .into_iter()
            .collect(),
            max_waits: 30,
            // Mapillary's documented daily limit for vector tiles.
            tiles_per_day: 50_000,
            state_dir: None,
        }
    }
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

impl Default for PointsOptions {
    fn default() -> Self {
        PointsOptions {
            drop_panoramas: true,
            push_down_filters: true,
        }
    }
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

impl Default for MetadataOptions {
    fn default() -> Self {
        MetadataOptions {
            max_cell_area_deg2: 0.0099,
            search_limit: 2000,
            max_depth: 16,
            presplit_points: 1800,
        }
    }
}

/// Stage 5 (keyframes) settings.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyframeConfig {
    /// Path length between keyframes, m.
    pub min_dist_m: f64,
    /// Step metric: horizontal by default, `3d` for MIA's.
    pub metric: Metric,
}

impl Default for KeyframeConfig {
    fn default() -> Self {
        KeyframeConfig {
            min_dist_m: 4.0,
            metric: Metric::Horizontal,
        }
    }
}

/// Stage 6 (images) settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageOptions {
    /// Longest side of the undistorted image (MIA: 512).
    pub max_size: u32,
    /// JPEG quality (OpenCV's default, which MIA uses: 95).
    pub quality: u8,
}

impl Default for ImageOptions {
    fn default() -> Self {
        ImageOptions {
            max_size: 512,
            quality: 95,
        }
    }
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

impl Default for BevOptions {
    fn default() -> Self {
        BevOptions {
            style: "mapit".into(),
            overpass_mode: OverpassMode::Interpreter,
            margin_m: 120.0,
        }
    }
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

impl Default for SplitOptions {
    fn default() -> Self {
        SplitOptions {
            fractions: [0.8, 0.1, 0.1],
            block_m: 400.0,
            buffer_m: 56.0 * std::f64::consts::SQRT_2,
            seed: 0,
        }
    }
}

/// A complete configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// The file it came from (for messages).
    pub path: PathBuf,
    /// MIA's `dataset_dir` (the CLI's `--out` wins).
    pub dataset_dir: Option<PathBuf>,
    /// The places.
    pub places: Vec<PlaceSpec>,
    /// The filter pipeline.
    pub filter_pipeline: PipelineSource,
    /// Base URLs.
    pub services: Services,
    /// `User-Agent` (Nominatim requires one naming the application).
    pub user_agent: Option<String>,
    /// HTTP limits.
    pub limits: Limits,
    /// Stage 2.
    pub points: PointsOptions,
    /// Stage 3.
    pub metadata: MetadataOptions,
    /// Stage 5.
    pub keyframes: KeyframeConfig,
    /// Stage 6.
    pub images: ImageOptions,
    /// Stage 7.
    pub bev: BevOptions,
    /// Stage 8.
    pub split: SplitOptions,
    /// Stages a MIA config switched off (`fpv_options.stages`).
    pub disabled_stages: Vec<Stage>,
    /// How many shards the job is cut into, for a shard index that comes
    /// from the environment without a count (Kubernetes'
    /// `JOB_COMPLETION_INDEX`). Top-level `shards = N`.
    pub shards: Option<u32>,
}

impl Config {
    /// A config for `places` with every default.
    pub fn new(places: Vec<PlaceSpec>) -> Config {
        Config {
            path: PathBuf::from("<inline>"),
            dataset_dir: None,
            places,
            filter_pipeline: PipelineSource::Builtin("mia".into()),
            services: Services::default(),
            user_agent: None,
            limits: Limits::default(),
            points: PointsOptions::default(),
            metadata: MetadataOptions::default(),
            keyframes: KeyframeConfig::default(),
            images: ImageOptions::default(),
            bev: BevOptions::default(),
            split: SplitOptions::default(),
            disabled_stages: Vec::new(),
            shards: None,
        }
    }

    /// Reads a config file: `.yaml`/`.yml` as MIA's format, anything else
    /// as mapit's TOML.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Read {
            path: path.to_path_buf(),
            error,
        })?;
        let is_yaml = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml"));
        if is_yaml {
            Config::from_mia_yaml(&text, path)
        } else {
            Config::from_toml(&text, path)
        }
    }

    /// Checks values that parse but cannot work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |key: String, message: String| ConfigError::Value {
            path: self.path.clone(),
            key,
            message,
        };
        if self.places.is_empty() {
            return Err(bad("places".into(), "no place to curate".into()));
        }
        if self.shards == Some(0) {
            return Err(bad("shards".into(), "must be at least 1".into()));
        }
        let mut dirs = BTreeMap::new();
        for (i, p) in self.places.iter().enumerate() {
            if p.name.trim().is_empty() || p.dir_name().is_empty() {
                return Err(bad(format!("places[{i}].name"), "is empty".into()));
            }
            if let Some(j) = dirs.insert(p.dir_name(), i) {
                return Err(bad(
                    format!("places[{i}].name"),
                    format!(
                        "{:?} uses the same folder {:?} as places[{j}]",
                        p.name,
                        p.dir_name()
                    ),
                ));
            }
            if let Bound::CustomSize { side_km } = p.bound {
                if !(side_km.is_finite() && side_km > 0.0 && side_km <= 200.0) {
                    return Err(bad(
                        format!("places[{i}].size_km"),
                        format!("{side_km} is not in (0, 200] km"),
                    ));
                }
            }
        }
        let l = &self.limits;
        if l.concurrency == 0
            || l.max_attempts == 0
            || !(l.timeout_s > 0.0 && l.timeout_s.is_finite())
            || !(l.overpass_timeout_s > 0.0 && l.overpass_timeout_s.is_finite())
        {
            return Err(bad(
                "limits".into(),
                "concurrency, max_attempts, timeout_s and overpass_timeout_s must be positive"
                    .into(),
            ));
        }
        if let Some((s, r)) = l.rates.iter().find(|(_, r)| r.is_nan() || **r <= 0.0) {
            return Err(bad(
                format!("limits.rates.{}", s.name()),
                format!("{r} is not a positive rate"),
            ));
        }
        if let Some((s, w)) = l
            .windows_s
            .iter()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
        {
            return Err(bad(
                format!("limits.windows_s.{}", s.name()),
                format!("{w} is not a length of time in seconds"),
            ));
        }
        let m = &self.metadata;
        if !(1..=mapit_mapillary::graph::MAX_SEARCH_LIMIT).contains(&m.search_limit) {
            return Err(bad(
                "metadata.search_limit".into(),
                format!("{} is outside 1..=2000", m.search_limit),
            ));
        }
        if !(m.max_cell_area_deg2 > 0.0 && m.max_cell_area_deg2 < 0.01) {
            return Err(bad(
                "metadata.max_cell_area_deg2".into(),
                "must be in (0, 0.01)".into(),
            ));
        }
        if self.keyframes.min_dist_m.is_nan() || self.keyframes.min_dist_m < 0.0 {
            return Err(bad("keyframes.min_dist_m".into(), "must be ≥ 0".into()));
        }
        if self.images.max_size == 0 || !(1..=100).contains(&self.images.quality) {
            return Err(bad(
                "images".into(),
                "max_size must be positive and quality in 1..=100".into(),
            ));
        }
        let f = self.split.fractions;
        // Every share must be positive: MIA's trainer loads the first sample
        // of each split, so an empty one makes the dataset unusable.
        if f.iter().any(|v| v.is_nan() || *v <= 0.0) || (f.iter().sum::<f64>() - 1.0).abs() > 1e-6 {
            return Err(bad(
                "split.fractions".into(),
                format!(
                    "{f:?} must be three positive numbers summing to 1 \
                     (MIA's trainer needs a non-empty train, val and test split)"
                ),
            ));
        }
        if !(self.split.block_m > 0.0 && self.split.buffer_m >= 0.0) {
            return Err(bad(
                "split".into(),
                "block_m must be positive and buffer_m ≥ 0".into(),
            ));
        }
        Ok(())
    }

    /// Loads the filter pipeline.
    pub fn pipeline(&self) -> Result<Pipeline, ConfigError> {
        let (name, text) = match &self.filter_pipeline {
            PipelineSource::Builtin(n) => (
                n.clone(),
                builtin_pipeline(n)
                    .ok_or_else(|| ConfigError::Pipeline {
                        source_name: n.clone(),
                        message: "unknown built-in pipeline (built in: mia, mia_rural)".into(),
                    })?
                    .to_owned(),
            ),
            PipelineSource::File(p) => (
                p.display().to_string(),
                std::fs::read_to_string(p).map_err(|e| ConfigError::Pipeline {
                    source_name: p.display().to_string(),
                    message: e.to_string(),
                })?,
            ),
        };
        pipeline_from_yaml(&text).map_err(|e| ConfigError::Pipeline {
            source_name: name,
            message: e.to_string(),
        })
    }
}

/// The built-in pipeline YAML called `name`.
pub fn builtin_pipeline(name: &str) -> Option<&'static str> {
    match name {
        "mia" => Some(MIA_PIPELINE_YAML),
        "mia_rural" => Some(MIA_RURAL_PIPELINE_YAML),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_pipelines_are_mias() {
        use mapit_mapillary::filters::FilterFn;
        let mut c = Config::new(vec![]);
        let mia = c.pipeline().unwrap();
        assert_eq!(mia.name, "mia");
        assert_eq!(mia.filters.len(), 7);
        match &mia.filters[2].function {
            FilterFn::ValueInList { list, exclude, .. } => {
                assert_eq!(list.len(), 20);
                assert!(!exclude);
            }
            other => panic!("{other:?}"),
        }
        c.filter_pipeline = PipelineSource::Builtin("mia_rural".into());
        let rural = c.pipeline().unwrap();
        assert_eq!(rural.filters.len(), 6);
        assert!(rural
            .filters
            .iter()
            .all(|f| f.name.as_deref() != Some("camera_model_filter")));
    }

    #[test]
    fn the_shipped_mia_yaml_is_the_pipeline_the_app_judges_with() {
        // The browser app carries no YAML reader and builds MIA's pipeline
        // in code; it must be this file, filter for filter.
        assert_eq!(
            pipeline_from_yaml(MIA_PIPELINE_YAML).unwrap(),
            mapit_mapillary::filters::mia_pipeline()
        );
    }

    #[test]
    fn dir_names_cannot_escape() {
        let p = |n: &str| PlaceSpec {
            name: n.into(),
            state: None,
            country: None,
            bound: Bound::AutoBbox,
        };
        assert_eq!(p("New York").dir_name(), "new_york");
        assert_eq!(p("../etc").dir_name(), "_etc");
    }
}
