//! The I/O half of `mapit curate`: from a list of places to a MIA-compatible
//! FPV/BEV dataset, resumable at any moment.
//!
//! `mapit-mapillary` knows the formats (tiles, Graph entities, filters,
//! keyframes, cameras) and `mapit-bev` renders masks; neither touches the
//! network or the disk. This crate does, under three rules:
//!
//! 1. **Every file is written atomically** ([`fsio::write_atomic`]), so a
//!    run killed at any instant (`kill -9`) leaves only complete files, and
//!    each stage treats "the output exists" as "done". Rerunning produces
//!    the same dataset as an uninterrupted run: outputs are deterministic
//!    (sorted ids, no timestamps) and checkpoints hold only raw answers.
//! 2. **Every request goes through [`http::Client`]**: per-service rate
//!    limits, one concurrency cap, retries with seeded backoff for what is
//!    transient, none for what is not, and a counter per service, so each
//!    run reports its requests per kept FPV/BEV pair.
//! 3. **The token travels in the `Authorization: OAuth` header.** It is
//!    validated before any request ([`mapit_mapillary::request::Token`]),
//!    never sent to the CDN, and [`http::Redactor`] scrubs it (as written
//!    and percent-encoded) from every message and file. The one exception
//!    is documented by Mapillary: when the coverage tiles refuse the header
//!    with 401/403, that tile is asked for again with `?access_token=` and
//!    every later tile of the run too; those URLs are sent and never
//!    named (errors carry the token-free URL, caches are keyed by tile).
//!
//! # Stages
//!
//! [`Engine::run`] takes each place through the [`Stage`]s in order (see
//! [`stages`]): places (Nominatim, boundary stored once), image points
//! (z14 coverage tiles), metadata (batched `/images` searches over cells),
//! filters (MIA's pipeline), keyframes (4 m, from metadata), images
//! (download, undistort, 512 px), BEV (Overpass per z14 tile, masks) and
//! split (geographically disjoint train/val/test). Images dropped by an
//! error are listed in each place's `failed.jsonl`.
//!
//! Progress goes to a [`Progress`] the caller provides (the CLI draws
//! indicatif bars from it).
//!
//! # Where things are
//!
//! [`Engine`] (`engine.rs`) holds a checked config; `run.rs` is
//! [`Engine::run`]: the set-up, the units and the finalize step, which
//! [`Mode`] (`options.rs`) picks from. Every stage reaches the output
//! folder, the client and the settings through one shared context
//! (`ctx.rs`), which also keeps the [`Mirror`] in step. A sharded job's
//! parts log their requests as they go (`request_log.rs`), and the
//! finalize step refuses an incomplete job (`shard_check.rs`);
//! [`shard`] plans the units. What a run ends with is a [`RunReport`]
//! (`report.rs`); why it stops, an [`EngineError`] (`error.rs`). The
//! dataset's file names and formats are `mapit-dataset`'s.
#![warn(missing_docs)]

/// The typed config lives in its own crate (`mapit-config`) so that reading
/// and validating one links none of the engine's network or storage code.
pub use mapit_config as config;
pub use mapit_fsio as fsio;

mod budget;
mod ctx;
mod engine;
mod error;
pub mod http;
mod mirror;
mod options;
mod progress;
mod report;
mod request_log;
mod run;
pub mod shard;
mod shard_check;
pub mod stages;
mod state;

pub use config::{Config, ConfigError};
pub use engine::Engine;
pub use error::EngineError;
pub use fsio::FsError;
pub use http::{HttpError, Service, ServiceCounts};
pub use mirror::Mirror;
pub use options::{Mode, RunOptions};
pub use progress::{Progress, Silent};
pub use report::{PlaceReport, RunReport};
pub use shard::{ShardError, ShardSpec};
pub use stages::Stage;
pub use state::Failure;
