//! Every value a config has when its file does not say: the services'
//! public instances, the limits their operators ask for, and MIA's
//! settings for each stage. The one place each default is written down.

use std::path::PathBuf;

use mapit_mapillary::keyframes::Metric;

use crate::config::Config;
use crate::place::PlaceSpec;
use crate::sections::{
    BevOptions, ImageOptions, KeyframeConfig, Limits, MetadataOptions, OverpassMode,
    PipelineSource, PointsOptions, Services, SplitOptions,
};
use crate::service::Service;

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

impl Default for PointsOptions {
    fn default() -> Self {
        PointsOptions {
            drop_panoramas: true,
            push_down_filters: true,
        }
    }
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

impl Default for KeyframeConfig {
    fn default() -> Self {
        KeyframeConfig {
            min_dist_m: 4.0,
            metric: Metric::Horizontal,
        }
    }
}

impl Default for ImageOptions {
    fn default() -> Self {
        ImageOptions {
            max_size: 512,
            quality: 95,
        }
    }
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
