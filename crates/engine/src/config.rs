//! What to curate and how: our TOML format, and MIA's YAML configs
//! (`mia/conf/*.yaml`) read as they are.
//!
//! Both become one [`Config`]. Every section of the TOML is optional except
//! `[[places]]`; unknown keys are errors (a typo must not silently fall back
//! to a default). The MIA reader takes `dataset_dir`,
//! `fpv_options.filter_pipeline_cfg`, `fpv_options.stages` and `cities`, and
//! ignores `bev_options` like MIA's FPV stage does (the BEV options that
//! matter here have mapit equivalents under `[bev]`).
//!
//! See `docs/curate.md` for the format with an example, and for the places
//! where the meaning deliberately differs from MIA (`custom_size`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mapit_mapillary::filters::Pipeline;
use mapit_mapillary::keyframes::Metric;
use mapit_mapillary::tiles::Bbox;
use mapit_mapillary::yaml::{self, Yaml};
use serde::Deserialize;

use crate::http::Service;
use crate::stages::Stage;

/// MIA's shipped filter pipeline (`mia/fpv/filter_pipelines/mia.yaml`),
/// written out from the spec (§2.3).
pub const MIA_PIPELINE_YAML: &str = include_str!("../pipelines/mia.yaml");
/// MIA's rural pipeline: the same without the camera-model filter.
pub const MIA_RURAL_PIPELINE_YAML: &str = include_str!("../pipelines/mia_rural.yaml");

/// A config that cannot be used; every variant names the file and key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// TOML syntax or schema error.
    #[error("{}: {message}", path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message (it names the key and line).
        message: String,
    },
    /// YAML syntax error.
    #[error("{}: {source}", path.display())]
    Yaml {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        source: yaml::YamlError,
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
    /// as a half side) while its own comment says 5 km × 5 km (§6.1); here it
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
    /// Timeout of one request, s.
    pub timeout_s: f64,
    /// Attempts per request, the first included.
    pub max_attempts: u32,
    /// First backoff, ms (doubles per retry).
    pub backoff_base_ms: u64,
    /// Backoff cap, ms.
    pub backoff_max_ms: u64,
    /// Seed of the backoff jitter.
    pub seed: u64,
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
            max_attempts: 6,
            backoff_base_ms: 500,
            backoff_max_ms: 60_000,
            seed: 0,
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
    /// (`captured_at`, `is_pano`) to the points (§6.21).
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
    /// Step metric: horizontal by default (§6.6), `3d` for MIA's.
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
#[derive(Debug, Clone)]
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
        }
    }

    /// Reads a config file: `.yaml`/`.yml` as MIA's format, anything else
    /// as mapit's TOML.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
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

    /// Parses mapit's TOML format.
    pub fn from_toml(text: &str, path: &Path) -> Result<Config, ConfigError> {
        let raw: RawConfig = toml::from_str(text).map_err(|e| ConfigError::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        raw.into_config(path)
    }

    /// Parses a MIA config (`mia/conf/*.yaml`).
    pub fn from_mia_yaml(text: &str, path: &Path) -> Result<Config, ConfigError> {
        let doc = yaml::parse(text).map_err(|source| ConfigError::Yaml {
            path: path.to_path_buf(),
            source,
        })?;
        let bad = |key: &str, message: String| ConfigError::Value {
            path: path.to_path_buf(),
            key: key.to_owned(),
            message,
        };
        let mut config = Config::new(Vec::new());
        config.path = path.to_path_buf();
        if let Some(d) = doc.get("dataset_dir") {
            config.dataset_dir = Some(PathBuf::from(yaml_str(d).ok_or_else(|| {
                bad(
                    "dataset_dir",
                    format!("is {} (expected a string)", d.type_name()),
                )
            })?));
        }
        if let Some(fpv) = doc.get("fpv_options") {
            if let Some(p) = fpv.get("filter_pipeline_cfg") {
                let s = yaml_str(p).ok_or_else(|| {
                    bad(
                        "fpv_options.filter_pipeline_cfg",
                        format!("is {} (expected a path)", p.type_name()),
                    )
                })?;
                config.filter_pipeline = resolve_mia_pipeline(&s, path);
            }
            if let Some(Yaml::Map(stages)) = fpv.get("stages") {
                for (k, v) in stages {
                    let on = match v {
                        Yaml::Bool(b) => *b,
                        other => {
                            return Err(bad(
                                &format!("fpv_options.stages.{k}"),
                                format!("is {} (expected True or False)", other.type_name()),
                            ))
                        }
                    };
                    let stages: &[Stage] = match k.as_str() {
                        "get_image_points_from_tiles" => &[Stage::Points],
                        "get_metadata" => &[Stage::Metadata],
                        "run_filter" => &[Stage::Filter],
                        "download_images" => &[Stage::Images],
                        "to_process_sequence" => &[Stage::Keyframes],
                        other => {
                            return Err(bad(
                                &format!("fpv_options.stages.{other}"),
                                "is not one of MIA's five stages".into(),
                            ))
                        }
                    };
                    if !on {
                        config.disabled_stages.extend_from_slice(stages);
                    }
                }
            }
        }
        let cities = match doc.get("cities") {
            Some(Yaml::Seq(c)) => c,
            Some(other) => {
                return Err(bad(
                    "cities",
                    format!("is {} (expected a list)", other.type_name()),
                ))
            }
            None => return Err(bad("cities", "is missing".into())),
        };
        for (i, c) in cities.iter().enumerate() {
            let key = |k: &str| format!("cities[{i}].{k}");
            let get = |k: &str| -> Result<Option<String>, ConfigError> {
                match c.get(k) {
                    None | Some(Yaml::Null) => Ok(None),
                    Some(v) => yaml_str(v).map(Some).ok_or_else(|| {
                        bad(&key(k), format!("is {} (expected a string)", v.type_name()))
                    }),
                }
            };
            let name = get("name")?.ok_or_else(|| bad(&key("name"), "is missing".into()))?;
            let bound = match get("bound_type")?.as_deref() {
                Some("auto_bbox") => Bound::AutoBbox,
                Some("auto_shape") => Bound::AutoShape,
                Some("custom_bbox") => {
                    let s = get("custom_bbox")?
                        .ok_or_else(|| bad(&key("custom_bbox"), "is missing".into()))?;
                    Bound::CustomBbox(
                        Bbox::parse(&s).map_err(|e| bad(&key("custom_bbox"), e.to_string()))?,
                    )
                }
                Some("custom_size") => {
                    let v = c
                        .get("custom_size")
                        .ok_or_else(|| bad(&key("custom_size"), "is missing".into()))?;
                    let side_km = match v {
                        Yaml::Int(i) => *i as f64,
                        Yaml::Float(f) => *f,
                        other => {
                            return Err(bad(
                                &key("custom_size"),
                                format!("is {} (expected km)", other.type_name()),
                            ))
                        }
                    };
                    Bound::CustomSize { side_km }
                }
                Some(other) => {
                    return Err(bad(
                        &key("bound_type"),
                        format!(
                            "{other:?} is not auto_shape, auto_bbox, custom_size or custom_bbox"
                        ),
                    ))
                }
                // MIA asserts `sequence_ids` and raises NotImplementedError.
                None => {
                    return Err(bad(
                        &key("bound_type"),
                        "is missing (sequence-id input is not supported, as in MIA)".into(),
                    ))
                }
            };
            config.places.push(PlaceSpec {
                name,
                state: get("state")?.filter(|s| !s.is_empty()),
                country: get("country")?.filter(|s| !s.is_empty()),
                bound,
            });
        }
        config.validate()?;
        Ok(config)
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
        if l.concurrency == 0 || l.max_attempts == 0 || l.timeout_s.is_nan() || l.timeout_s <= 0.0 {
            return Err(bad(
                "limits".into(),
                "concurrency, max_attempts and timeout_s must be positive".into(),
            ));
        }
        if let Some((s, r)) = l.rates.iter().find(|(_, r)| r.is_nan() || **r <= 0.0) {
            return Err(bad(
                format!("limits.rates.{}", s.name()),
                format!("{r} is not a positive rate"),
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
        if f.iter().any(|v| v.is_nan() || *v < 0.0) || (f.iter().sum::<f64>() - 1.0).abs() > 1e-6 {
            return Err(bad(
                "split.fractions".into(),
                format!("{f:?} must be three non-negative numbers summing to 1"),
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
        Pipeline::from_yaml(&text).map_err(|e| ConfigError::Pipeline {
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

fn yaml_str(v: &Yaml) -> Option<String> {
    match v {
        Yaml::Str(s) => Some(s.clone()),
        Yaml::Int(i) => Some(i.to_string()),
        Yaml::Float(f) => Some(f.to_string()),
        _ => None,
    }
}

/// MIA resolves `filter_pipeline_cfg` against the working directory of a
/// checkout. Try that, then the config's folder and the checkout root above
/// `mia/conf/`; a MIA pipeline that is not on disk falls back to the
/// built-in copy of the same name.
fn resolve_mia_pipeline(s: &str, config_path: &Path) -> PipelineSource {
    let given = PathBuf::from(s);
    let dir = config_path.parent().unwrap_or_else(|| Path::new("."));
    let candidates = [
        given.clone(),
        dir.join(&given),
        dir.join("../..").join(&given),
    ];
    if let Some(found) = candidates.iter().find(|p| p.is_file()) {
        return PipelineSource::File(found.clone());
    }
    match given.file_stem().and_then(|n| n.to_str()) {
        Some(n @ ("mia" | "mia_rural")) => PipelineSource::Builtin(n.to_owned()),
        _ => PipelineSource::File(given),
    }
}

// ---- TOML schema (serde), converted into the typed config ----

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    dataset_dir: Option<PathBuf>,
    filter_pipeline: Option<String>,
    user_agent: Option<String>,
    #[serde(default)]
    places: Vec<RawPlace>,
    services: Option<RawServices>,
    limits: Option<RawLimits>,
    points: Option<RawPoints>,
    metadata: Option<RawMetadata>,
    keyframes: Option<RawKeyframes>,
    images: Option<RawImages>,
    bev: Option<RawBev>,
    split: Option<RawSplit>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlace {
    name: String,
    state: Option<String>,
    country: Option<String>,
    /// `auto_bbox` (default), `auto_shape`, `custom_bbox`, `custom_size`.
    bound: Option<String>,
    bbox: Option<[f64; 4]>,
    size_km: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawServices {
    nominatim_url: Option<String>,
    mapillary_tiles_url: Option<String>,
    mapillary_graph_url: Option<String>,
    overpass_url: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimits {
    concurrency: Option<usize>,
    timeout_s: Option<f64>,
    max_attempts: Option<u32>,
    backoff_base_ms: Option<u64>,
    backoff_max_ms: Option<u64>,
    seed: Option<u64>,
    rates: Option<BTreeMap<String, f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPoints {
    drop_panoramas: Option<bool>,
    push_down_filters: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMetadata {
    max_cell_area_deg2: Option<f64>,
    search_limit: Option<u32>,
    max_depth: Option<u32>,
    presplit_points: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKeyframes {
    min_dist_m: Option<f64>,
    metric: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawImages {
    max_size: Option<u32>,
    quality: Option<u8>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBev {
    style: Option<String>,
    overpass_mode: Option<String>,
    margin_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSplit {
    fractions: Option<[f64; 3]>,
    block_m: Option<f64>,
    buffer_m: Option<f64>,
    seed: Option<u64>,
}

impl RawConfig {
    fn into_config(self, path: &Path) -> Result<Config, ConfigError> {
        let bad = |key: String, message: String| ConfigError::Value {
            path: path.to_path_buf(),
            key,
            message,
        };
        let mut places = Vec::new();
        for (i, p) in self.places.into_iter().enumerate() {
            let bound = match p.bound.as_deref().unwrap_or(if p.bbox.is_some() {
                "custom_bbox"
            } else if p.size_km.is_some() {
                "custom_size"
            } else {
                "auto_bbox"
            }) {
                "auto_bbox" => Bound::AutoBbox,
                "auto_shape" => Bound::AutoShape,
                "custom_bbox" => {
                    let [w, s, e, n] = p.bbox.ok_or_else(|| {
                        bad(
                            format!("places[{i}].bbox"),
                            "is needed for custom_bbox ([W, S, E, N])".into(),
                        )
                    })?;
                    Bound::CustomBbox(
                        Bbox::new(w, s, e, n)
                            .map_err(|e| bad(format!("places[{i}].bbox"), e.to_string()))?,
                    )
                }
                "custom_size" => Bound::CustomSize {
                    side_km: p.size_km.ok_or_else(|| {
                        bad(
                            format!("places[{i}].size_km"),
                            "is needed for custom_size".into(),
                        )
                    })?,
                },
                other => {
                    return Err(bad(
                        format!("places[{i}].bound"),
                        format!(
                            "{other:?} is not auto_bbox, auto_shape, custom_bbox or custom_size"
                        ),
                    ))
                }
            };
            places.push(PlaceSpec {
                name: p.name,
                state: p.state.filter(|s| !s.is_empty()),
                country: p.country.filter(|s| !s.is_empty()),
                bound,
            });
        }
        let mut c = Config::new(places);
        c.path = path.to_path_buf();
        c.dataset_dir = self.dataset_dir;
        c.user_agent = self.user_agent;
        if let Some(p) = self.filter_pipeline {
            c.filter_pipeline = if builtin_pipeline(&p).is_some() {
                PipelineSource::Builtin(p)
            } else {
                let pp = PathBuf::from(&p);
                // Relative to the config file, so a config travels with its pipeline.
                PipelineSource::File(if pp.is_relative() {
                    path.parent().unwrap_or_else(|| Path::new(".")).join(pp)
                } else {
                    pp
                })
            };
        }
        if let Some(s) = self.services {
            let d = &mut c.services;
            for (slot, v) in [
                (&mut d.nominatim, s.nominatim_url),
                (&mut d.tiles, s.mapillary_tiles_url),
                (&mut d.graph, s.mapillary_graph_url),
                (&mut d.overpass, s.overpass_url),
            ] {
                if let Some(v) = v {
                    *slot = v;
                }
            }
        }
        if let Some(l) = self.limits {
            let d = &mut c.limits;
            d.concurrency = l.concurrency.unwrap_or(d.concurrency);
            d.timeout_s = l.timeout_s.unwrap_or(d.timeout_s);
            d.max_attempts = l.max_attempts.unwrap_or(d.max_attempts);
            d.backoff_base_ms = l.backoff_base_ms.unwrap_or(d.backoff_base_ms);
            d.backoff_max_ms = l.backoff_max_ms.unwrap_or(d.backoff_max_ms);
            d.seed = l.seed.unwrap_or(d.seed);
            for (k, v) in l.rates.unwrap_or_default() {
                let s = Service::ALL
                    .into_iter()
                    .find(|s| s.name() == k)
                    .ok_or_else(|| {
                        bad(
                            format!("limits.rates.{k}"),
                            "is not nominatim, tiles, graph, cdn or overpass".into(),
                        )
                    })?;
                d.rates.insert(s, v);
            }
        }
        if let Some(p) = self.points {
            c.points.drop_panoramas = p.drop_panoramas.unwrap_or(c.points.drop_panoramas);
            c.points.push_down_filters = p.push_down_filters.unwrap_or(c.points.push_down_filters);
        }
        if let Some(m) = self.metadata {
            let d = &mut c.metadata;
            d.max_cell_area_deg2 = m.max_cell_area_deg2.unwrap_or(d.max_cell_area_deg2);
            d.search_limit = m.search_limit.unwrap_or(d.search_limit);
            d.max_depth = m.max_depth.unwrap_or(d.max_depth);
            d.presplit_points = m.presplit_points.unwrap_or(d.presplit_points);
        }
        if let Some(k) = self.keyframes {
            c.keyframes.min_dist_m = k.min_dist_m.unwrap_or(c.keyframes.min_dist_m);
            if let Some(m) = k.metric {
                c.keyframes.metric = match m.as_str() {
                    "horizontal" => Metric::Horizontal,
                    "3d" => Metric::Euclidean3d,
                    other => {
                        return Err(bad(
                            "keyframes.metric".into(),
                            format!("{other:?} is not horizontal or 3d"),
                        ))
                    }
                };
            }
        }
        if let Some(i) = self.images {
            c.images.max_size = i.max_size.unwrap_or(c.images.max_size);
            c.images.quality = i.quality.unwrap_or(c.images.quality);
        }
        if let Some(b) = self.bev {
            c.bev.style = b.style.unwrap_or(c.bev.style);
            c.bev.margin_m = b.margin_m.unwrap_or(c.bev.margin_m);
            if let Some(m) = b.overpass_mode {
                c.bev.overpass_mode = match m.as_str() {
                    "interpreter" => OverpassMode::Interpreter,
                    "map" => OverpassMode::Map,
                    other => {
                        return Err(bad(
                            "bev.overpass_mode".into(),
                            format!("{other:?} is not interpreter or map"),
                        ))
                    }
                };
            }
        }
        if let Some(s) = self.split {
            let d = &mut c.split;
            d.fractions = s.fractions.unwrap_or(d.fractions);
            d.block_m = s.block_m.unwrap_or(d.block_m);
            d.buffer_m = s.buffer_m.unwrap_or(d.buffer_m);
            d.seed = s.seed.unwrap_or(d.seed);
        }
        c.validate()?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_with_every_section() {
        let text = r#"
filter_pipeline = "mia_rural"
[[places]]
name = "Grand Junction"
state = "Colorado"
[[places]]
name = "Frick Park"
bbox = [-79.9102, 40.4277, -79.9011, 40.4343]
[[places]]
name = "Greensburg"
size_km = 5
[limits]
concurrency = 2
rates = { graph = 5.0 }
[keyframes]
metric = "3d"
[bev]
style = "mia-2024"
overpass_mode = "map"
"#;
        let c = Config::from_toml(text, Path::new("x.toml")).unwrap();
        assert_eq!(c.places.len(), 3);
        assert_eq!(c.places[0].bound, Bound::AutoBbox);
        assert!(matches!(c.places[1].bound, Bound::CustomBbox(b) if b.west == -79.9102));
        assert_eq!(c.places[2].bound, Bound::CustomSize { side_km: 5.0 });
        assert_eq!(c.limits.concurrency, 2);
        assert_eq!(c.limits.rates[&Service::Graph], 5.0);
        assert_eq!(c.limits.rates[&Service::Nominatim], 1.0);
        assert_eq!(c.keyframes.metric, Metric::Euclidean3d);
        assert_eq!(c.bev.overpass_mode, OverpassMode::Map);
        assert_eq!(c.pipeline().unwrap().filters.len(), 6);
        assert_eq!(c.places[0].dir_name(), "grand_junction");
    }

    #[test]
    fn toml_errors_name_the_key() {
        let e = Config::from_toml(
            "[[places]]\nname = \"a\"\nbound = \"custom_bbox\"\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("c.toml") && e.contains("places[0].bbox"), "{e}");
        let e = Config::from_toml(
            "[[places]]\nname = \"a\"\ncolour = 1\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("colour"), "{e}");
        let e = Config::from_toml(
            "[[places]]\nname=\"A b\"\n[[places]]\nname=\"a B\"\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("same folder"), "{e}");
        assert!(Config::from_toml("", Path::new("c.toml")).is_err());
    }

    /// A config in MIA's `mia/conf/*.yaml` layout (written here, with
    /// every bound type, comments, the stage flags and BEV options).
    const MIA_STYLE: &str = r#"
# where the dataset goes
dataset_dir: "datasets/new_locations"

fpv_options:
  filter_pipeline_cfg: "mia/fpv/filter_pipelines/mia.yaml"
  metadata_download_chunk_size: 50000
  stages:
    get_image_points_from_tiles: True
    get_metadata: True
    run_filter: True
    download_images: False
    to_process_sequence: True

bev_options:
  osm_fp:
  one_big_osm: False
  padding: 50
  map_machine_scheme: "mia/bev/styles/mia.yml"
  map_length: 224
  meters_per_pixel: 0.5

cities:
  - name: "Mount Oliver"
    state: "Pennsylvania" # (Optional)
    country: "United States"
    bound_type: "auto_shape"
  - name: "Greensburg"
    state: "Pennsylvania"
    bound_type: "custom_size"
    custom_size: 5
  - name: "Frick Park"
    bound_type: "custom_bbox"
    custom_bbox: "-79.9102,40.4277,-79.9011,40.4343"
  - name: "Pittsburgh"
    bound_type: "auto_bbox"
"#;

    #[test]
    fn mia_yaml_configs_are_read_as_they_are() {
        let c = Config::from_mia_yaml(MIA_STYLE, Path::new("mia/conf/example.yaml")).unwrap();
        assert_eq!(
            c.dataset_dir.as_deref(),
            Some(Path::new("datasets/new_locations"))
        );
        // No MIA checkout here: the path falls back to the built-in copy.
        assert_eq!(c.filter_pipeline, PipelineSource::Builtin("mia".into()));
        assert_eq!(c.disabled_stages, [Stage::Images]);
        let names: Vec<&str> = c.places.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            ["Mount Oliver", "Greensburg", "Frick Park", "Pittsburgh"]
        );
        assert_eq!(c.places[0].bound, Bound::AutoShape);
        assert_eq!(c.places[0].state.as_deref(), Some("Pennsylvania"));
        assert_eq!(c.places[1].bound, Bound::CustomSize { side_km: 5.0 });
        assert_eq!(c.places[1].country, None);
        assert!(matches!(c.places[2].bound, Bound::CustomBbox(b) if b.north == 40.4343));
        assert_eq!(c.places[3].bound, Bound::AutoBbox);
        let e = Config::from_mia_yaml("cities:\n  - name: \"X\"\n", Path::new("m.yaml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cities[0].bound_type"), "{e}");
    }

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
