//! The typed config: everything `mapit curate` is told to do, whichever
//! format it was read from.

use std::path::PathBuf;

use crate::place::PlaceSpec;
use crate::sections::{
    BevOptions, ImageOptions, KeyframeConfig, Limits, MetadataOptions, PipelineSource,
    PointsOptions, Services, SplitOptions,
};
use crate::stage::Stage;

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
