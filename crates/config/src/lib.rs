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
//!
//! One module per job: `config` (the typed [`Config`]), `place` (a place
//! and how its boundary is found), `sections` (the pipeline's source, the
//! services, the limits and the stage settings), `defaults` (every value
//! a file need not give), `validate` ([`Config::validate`]), `pipeline`
//! (loading the filter pipeline a config names), `load` (a file to a
//! config, by its extension), the two readers `toml` and `mia_yaml`,
//! [`yaml`] (YAML as MIA's Python reads it), and the names a config uses:
//! [`service`] and [`stage`]. `error` holds [`ConfigError`].
#![warn(missing_docs)]

mod config;
mod defaults;
mod error;
mod load;
mod mia_yaml;
mod pipeline;
mod place;
mod sections;
pub mod service;
pub mod stage;
mod toml;
mod validate;
pub mod yaml;

pub use config::Config;
pub use error::ConfigError;
pub use mia_yaml::pipeline_from_yaml;
pub use pipeline::{builtin_pipeline, MIA_PIPELINE_YAML, MIA_RURAL_PIPELINE_YAML};
pub use place::{Bound, PlaceSpec};
pub use sections::{
    BevOptions, ImageOptions, KeyframeConfig, Limits, MetadataOptions, OverpassMode,
    PipelineSource, PointsOptions, Services, SplitOptions,
};
pub use service::Service;
pub use stage::Stage;
