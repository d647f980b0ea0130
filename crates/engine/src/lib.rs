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
#![warn(missing_docs)]

/// The typed config lives in its own crate (`mapit-config`) so that reading
/// and validating one links none of the engine's network or storage code.
pub use mapit_config as config;
pub use mapit_fsio as fsio;
mod budget;
pub mod http;
pub mod shard;
pub mod stages;
mod state;
/// MIA's Parquet tables live with the rest of the layout, in `mapit-dataset`.
use mapit_dataset::tables;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use mapit_mapillary::request::Token;

pub use config::{Config, ConfigError};
pub use fsio::FsError;
pub use http::{HttpError, Service, ServiceCounts};
pub use shard::{ShardError, ShardSpec};
pub use stages::Stage;
pub use state::Failure;

/// Why a run (or a place) could not go on.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The configuration is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A file could not be read or written.
    #[error(transparent)]
    Fs(#[from] FsError),
    /// A request failed and the stage cannot do without it.
    #[error(transparent)]
    Http(#[from] HttpError),
    /// A place could not be curated (its name is in the message).
    #[error("place {place:?}: {message}")]
    Place {
        /// The place's name.
        place: String,
        /// What went wrong.
        message: String,
    },
    /// A checkpoint or output on disk is not what this engine wrote.
    #[error("{}: {message}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Mapillary needs a token and none was given.
    #[error("stage {0} needs a Mapillary token (--token-file or MAPILLARY_TOKEN)")]
    NoToken(&'static str),
    /// The run was stopped before it finished (an abort was requested).
    #[error("the run was stopped before it finished")]
    Aborted,
    /// A sharded job that cannot go on: a set-up that is incomplete, or a
    /// finalize step with shards missing or incomplete (all named).
    #[error("{0}")]
    Shards(String),
    /// A daily budget is spent: the run stopped cleanly and resumes on a
    /// later day (the message says when).
    #[error("{0}")]
    Budget(String),
}

impl EngineError {
    /// Whether a later run may succeed where this failed: a request whose
    /// failure was transient (its item is recorded for a retry).
    pub fn is_transient(&self) -> bool {
        matches!(self, EngineError::Http(h) if h.is_transient())
    }

    /// Whether the whole run must stop (not just the current place).
    pub fn is_fatal(&self) -> bool {
        matches!(
            self,
            EngineError::Aborted
                | EngineError::Shards(_)
                | EngineError::Budget(_)
                | EngineError::NoToken(_)
                | EngineError::Config(_)
                | EngineError::Http(HttpError::Fatal { .. } | HttpError::Stopped { .. })
        )
    }
}

/// Where progress and messages go.
pub trait Progress: Send + Sync {
    /// A stage of a place starts with `total` items (0 when unknown).
    fn begin(&self, place: &str, stage: Stage, total: u64);
    /// `n` more items of the current stage are done.
    fn advance(&self, n: u64);
    /// The current stage ended; `summary` is one line.
    fn end(&self, summary: &str);
    /// A message (a warning, the yield table); already redacted.
    fn note(&self, message: &str);
}

/// A [`Progress`] that shows nothing.
pub struct Silent;

impl Progress for Silent {
    fn begin(&self, _: &str, _: Stage, _: u64) {}
    fn advance(&self, _: u64) {}
    fn end(&self, _: &str) {}
    fn note(&self, _: &str) {}
}

/// Which part of a job a run does ([`shard`] says how the parts fit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Everything in one process: set-up, every unit, finalize.
    #[default]
    Whole,
    /// Only the set-up (stages 1–5 of every place), at the job's full
    /// rates: the job a cluster runs before the shards.
    Setup,
    /// The set-up (reusing whatever is there) and one shard's units, at
    /// 1/N of the job's rates.
    Shard(ShardSpec),
    /// The finalize step: refuses unless every shard's report is there and
    /// complete.
    Finalize,
}

/// Options of one run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Stages to run (in stage order, whatever the order given).
    pub stages: Vec<Stage>,
    /// Stop (as if killed) once this many files have been written: how
    /// tests check that a resumed run equals an uninterrupted one.
    pub abort_after_writes: Option<u64>,
    /// The part of the job.
    pub mode: Mode,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            stages: Stage::ALL.to_vec(),
            abort_after_writes: None,
            mode: Mode::Whole,
        }
    }
}

/// What one place ended with.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaceReport {
    /// The place's name.
    pub name: String,
    /// Its folder.
    pub dir: PathBuf,
    /// FPV/BEV pairs in the dataset (images with both masks).
    pub kept_pairs: usize,
    /// Entries in `failed.jsonl`.
    pub failed: usize,
    /// Of those, the ones that failed for a transient reason: the next
    /// run asks for them again.
    pub to_retry: usize,
    /// One line per stage run.
    pub summaries: Vec<String>,
    /// Why the place stopped early, if it did.
    pub error: Option<String>,
}

/// What a run ended with.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Per place, in config order.
    pub places: Vec<PlaceReport>,
    /// Requests this run made, per service.
    pub requests: BTreeMap<Service, ServiceCounts>,
    /// Wall time each service's rate-limit window kept this run waiting
    /// (only services that did).
    pub waited: BTreeMap<Service, Duration>,
}

impl RunReport {
    /// Requests this run made, all services.
    pub fn total_requests(&self) -> u64 {
        self.requests.values().map(|c| c.requests).sum()
    }

    /// FPV/BEV pairs in the datasets, all places.
    pub fn kept_pairs(&self) -> usize {
        self.places.iter().map(|p| p.kept_pairs).sum()
    }

    /// This run's requests per kept pair (`None` without any pair).
    pub fn requests_per_pair(&self) -> Option<f64> {
        let k = self.kept_pairs();
        (k > 0).then(|| self.total_requests() as f64 / k as f64)
    }

    /// Whether every place finished and nothing failed.
    pub fn all_ok(&self) -> bool {
        self.places
            .iter()
            .all(|p| p.error.is_none() && p.failed == 0)
    }

    /// What the run waited for, e.g. `waited 31 s for Overpass slots, 60 s
    /// for Graph rate-limit windows`; `None` when it never waited.
    pub fn wait_line(&self) -> Option<String> {
        let parts: Vec<String> = self
            .waited
            .iter()
            .map(|(s, d)| {
                let what = match s {
                    Service::Overpass => "Overpass slots".to_owned(),
                    s => format!("{} rate-limit windows", s.name()),
                };
                format!("{:.0} s for {what}", d.as_secs_f64())
            })
            .collect();
        (!parts.is_empty()).then(|| format!("waited {}", parts.join(", ")))
    }

    /// Items that failed for a transient reason, all places: the next run
    /// asks for them again.
    pub fn to_retry(&self) -> usize {
        self.places.iter().map(|p| p.to_retry).sum()
    }

    /// The one-line request summary printed at the end of every run.
    pub fn request_line(&self) -> String {
        let per = |s: Service| self.requests.get(&s).map_or(0, |c| c.requests);
        let ratio = self
            .requests_per_pair()
            .map_or("n/a (no pair)".to_owned(), |r| format!("{r:.3}"));
        format!(
            "requests: {} (nominatim {}, tiles {}, graph {}, cdn {}, overpass {}) for {} kept FPV/BEV pairs: {} requests per pair",
            self.total_requests(),
            per(Service::Nominatim),
            per(Service::Tiles),
            per(Service::Graph),
            per(Service::Cdn),
            per(Service::Overpass),
            self.kept_pairs(),
            ratio
        )
    }
}

/// A copy of the output folder somewhere else, kept in step with every
/// write and removal: how a dataset goes to an object store (the CLI's
/// `--out s3://…`, `mapit-store`). Keys are paths relative to the output
/// folder with `/` between names. The engine works in a local folder and
/// keeps there the small files it reads back (checkpoints, records); the
/// large outputs (photos, masks, OSM) may exist only in the mirror, which
/// is why existence is asked of it too.
pub trait Mirror: Send + Sync {
    /// Stores a complete file under `key` (one write: a reader never sees
    /// part of it).
    fn put(&self, key: &str, bytes: &[u8]) -> Result<(), String>;
    /// Removes `key` (absent is fine).
    fn delete(&self, key: &str) -> Result<(), String>;
    /// Whether `key` is there.
    fn has(&self, key: &str) -> bool;
    /// The file names directly under the folder `key` (no trailing `/`).
    fn list(&self, key: &str) -> Vec<String>;
    /// The bytes of `key`, if it is there.
    fn get(&self, key: &str) -> Result<Option<Vec<u8>>, String>;
}

/// Shared by every stage of a run: settings, the client, the write
/// counter that implements `abort_after_writes`, and the redactor.
pub(crate) struct Ctx<'a> {
    pub(crate) config: &'a Config,
    pub(crate) token: Option<&'a Token>,
    pub(crate) client: &'a http::Client,
    pub(crate) progress: &'a dyn Progress,
    pub(crate) redactor: &'a http::Redactor,
    pub(crate) stop: &'a AtomicBool,
    /// Set once the coverage tiles refused the header and took the token
    /// in `?access_token=`: every later tile request of the run uses that.
    pub(crate) tile_query: &'a AtomicBool,
    /// Today's coverage tiles left to this run.
    pub(crate) tiles: &'a budget::TileBudget,
    writes: &'a AtomicU64,
    abort_after: Option<u64>,
    out: &'a Path,
    mirror: Option<&'a dyn Mirror>,
}

impl Ctx<'_> {
    /// Writes a file atomically, counting it; once the abort threshold is
    /// reached every further write fails with [`EngineError::Aborted`].
    /// A file that already holds exactly these bytes is left alone (and not
    /// counted): stages that rebuild a summary file on every run then cost
    /// no writes, so each resumed run makes progress.
    pub(crate) fn write(&self, path: &Path, bytes: &[u8]) -> Result<(), EngineError> {
        self.write_parts(path, &[bytes])
    }

    /// [`Ctx::write`] of several parts.
    pub(crate) fn write_parts(&self, path: &Path, parts: &[&[u8]]) -> Result<(), EngineError> {
        if self.stop.load(Ordering::Relaxed) {
            return Err(EngineError::Aborted);
        }
        let len: usize = parts.iter().map(|p| p.len()).sum();
        if std::fs::metadata(path).is_ok_and(|m| m.len() == len as u64) {
            if let Ok(existing) = std::fs::read(path) {
                let mut off = 0;
                let same = parts.iter().all(|p| {
                    let ok = existing.get(off..off + p.len()) == Some(*p);
                    off += p.len();
                    ok
                });
                if same {
                    return Ok(());
                }
            }
        }
        let n = self.writes.fetch_add(1, Ordering::SeqCst);
        if self.abort_after.is_some_and(|max| n >= max) {
            self.stop.store(true, Ordering::SeqCst);
            return Err(EngineError::Aborted);
        }
        fsio::write_atomic_parts(path, parts)?;
        if let (Some(m), Some(key)) = (self.mirror, self.key(path)) {
            m.put(&key, &parts.concat())
                .map_err(|e| self.mirror_error(path, e))?;
        }
        Ok(())
    }

    /// The mirror's key of a path under the output folder.
    fn key(&self, path: &Path) -> Option<String> {
        let rel = path.strip_prefix(self.out).ok()?;
        let names: Vec<&str> = rel.iter().map(|c| c.to_str()).collect::<Option<_>>()?;
        Some(names.join("/"))
    }

    fn mirror_error(&self, path: &Path, message: String) -> EngineError {
        EngineError::Data {
            path: path.to_path_buf(),
            message: format!("copying to the store: {}", self.redactor.apply(&message)),
        }
    }

    /// Whether a file is there, here or in the mirror.
    pub(crate) fn exists(&self, path: &Path) -> bool {
        path.exists()
            || self
                .mirror
                .zip(self.key(path))
                .is_some_and(|(m, k)| m.has(&k))
    }

    /// Removes a file here and from the mirror.
    pub(crate) fn remove(&self, path: &Path) -> Result<(), EngineError> {
        fsio::remove_file(path)?;
        if let (Some(m), Some(key)) = (self.mirror, self.key(path)) {
            m.delete(&key).map_err(|e| self.mirror_error(path, e))?;
        }
        Ok(())
    }

    /// The files of a folder, here and in the mirror, sorted.
    pub(crate) fn list_files(&self, dir: &Path) -> Result<Vec<String>, EngineError> {
        let mut names = fsio::list_files(dir)?;
        if let (Some(m), Some(key)) = (self.mirror, self.key(dir)) {
            names.extend(m.list(&key));
        }
        names.sort();
        names.dedup();
        Ok(names)
    }

    /// A file's bytes, from here or else from the mirror (`None`: in
    /// neither).
    pub(crate) fn read_optional(&self, path: &Path) -> Result<Option<Vec<u8>>, EngineError> {
        if let Some(b) = fsio::read_optional(path)? {
            return Ok(Some(b));
        }
        match (self.mirror, self.key(path)) {
            (Some(m), Some(key)) => m.get(&key).map_err(|e| self.mirror_error(path, e)),
            _ => Ok(None),
        }
    }

    /// The token, or an error naming the stage that needs it.
    pub(crate) fn token(&self, stage: &'static str) -> Result<&Token, EngineError> {
        self.token.ok_or(EngineError::NoToken(stage))
    }

    /// Whether the run is stopping.
    pub(crate) fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// A redacted note.
    pub(crate) fn note(&self, message: &str) {
        self.progress.note(&self.redactor.apply(message));
    }

    /// The Mapillary endpoints of the config.
    pub(crate) fn endpoints(&self) -> mapit_mapillary::request::Endpoints {
        mapit_mapillary::request::Endpoints {
            graph: self.config.services.graph.clone(),
            tiles: self.config.services.tiles.clone(),
        }
    }
}

/// A configured engine, ready to run.
pub struct Engine {
    config: Config,
    out: PathBuf,
    token: Option<Token>,
    stop: Arc<AtomicBool>,
    mirror: Option<Arc<dyn Mirror>>,
}

impl Engine {
    /// An engine writing under `out`. The token (already validated: a
    /// malformed one never gets this far) is needed by the Mapillary stages.
    pub fn new(config: Config, out: PathBuf, token: Option<Token>) -> Result<Engine, EngineError> {
        config.validate()?;
        // Load the pipeline now, so a broken filter file fails before any request.
        config.pipeline()?;
        Ok(Engine {
            config,
            out,
            token,
            stop: Arc::new(AtomicBool::new(false)),
            mirror: None,
        })
    }

    /// Keeps `mirror` in step with the output folder (see [`Mirror`]).
    pub fn with_mirror(mut self, mirror: Arc<dyn Mirror>) -> Engine {
        self.mirror = Some(mirror);
        self
    }

    /// A flag that stops the run when set (a Ctrl-C handler can set it).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// The output folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Runs the stages over every place. A place that fails is reported
    /// and the next one runs; a fatal error (a rejected token, an abort)
    /// ends the run with `Err`.
    pub fn run(
        &self,
        options: &RunOptions,
        progress: &dyn Progress,
    ) -> Result<RunReport, EngineError> {
        let l = &self.config.limits;
        // The rates are the whole job's: each of N shards takes 1/N.
        let share = match options.mode {
            Mode::Shard(s) => f64::from(s.count),
            _ => 1.0,
        };
        let client_options = http::ClientOptions::for_job(&self.config, share);
        if let Mode::Shard(spec) = options.mode {
            refuse_parallel_public_overpass(&self.config, spec, &options.stages)?;
        }
        let client = Arc::new(http::Client::new(client_options, self.stop.clone()));
        let redactor = http::Redactor::new(self.token.iter().map(|t| t.expose().to_owned()));
        let writes = AtomicU64::new(0);
        let tile_query = AtomicBool::new(false);
        let tiles = budget::TileBudget::open(
            (l.tiles_per_day as f64 / share).floor() as u64,
            budget::state_dir(l.state_dir.as_deref()).as_deref(),
            self.token.as_ref().map(Token::expose),
        );
        let ctx = Ctx {
            config: &self.config,
            token: self.token.as_ref(),
            client: &client,
            progress,
            redactor: &redactor,
            stop: &self.stop,
            tile_query: &tile_query,
            tiles: &tiles,
            writes: &writes,
            abort_after: options.abort_after_writes,
            out: &self.out,
            mirror: self.mirror.as_deref(),
        };
        let mut stages: Vec<Stage> = options
            .stages
            .iter()
            .copied()
            .filter(|s| !self.config.disabled_stages.contains(s))
            .collect();
        stages.sort();
        stages.dedup();
        let mode = options.mode;
        let setup: Vec<Stage> = stages
            .iter()
            .copied()
            .filter(|s| *s <= Stage::Keyframes)
            .collect();
        let units: Vec<Stage> = stages
            .iter()
            .copied()
            .filter(|s| matches!(s, Stage::Images | Stage::Bev))
            .collect();
        // Refuse before the first request, not halfway through the run.
        if self.token.is_none() && mode != Mode::Finalize {
            let needs = |s: &&Stage| match mode {
                Mode::Setup => matches!(s, Stage::Points | Stage::Metadata),
                _ => matches!(s, Stage::Points | Stage::Metadata | Stage::Images),
            };
            if let Some(s) = stages.iter().find(needs) {
                return Err(EngineError::NoToken(s.name()));
            }
        }
        fsio::create_dir(&self.out)?;
        let fatal = |e: EngineError| {
            // Workers stopped by a rejected token report "stopped"; the
            // token error is the one to show.
            let e = match e {
                EngineError::Http(_) | EngineError::Aborted => {
                    client.fatal().map_or(e, EngineError::Http)
                }
                e => e,
            };
            redact_error(e, &redactor)
        };
        // A sharded job's parts log their requests every few seconds, so a
        // part killed with -9 still counts (all but its last seconds) in
        // the job's totals.
        let part = match mode {
            Mode::Setup => Some("setup".to_owned()),
            Mode::Shard(s) => Some(s.name()),
            _ => None,
        };
        let log = part
            .as_ref()
            .map(|p| RequestLog::start(self, p, client.clone()));
        let mut runs: Vec<stages::PlaceRun> = self
            .config
            .places
            .iter()
            .map(|p| stages::PlaceRun::new(&self.out, p))
            .collect();

        // Phase 1: the set-up.
        if mode != Mode::Finalize {
            for r in &mut runs {
                if mode == Mode::Whole {
                    // A killed run may have left temporaries; they are never
                    // outputs. (Shards leave them to the finalize step: one
                    // may be another shard's write in flight.)
                    fsio::sweep_temporaries(&r.dir.root).map_err(|e| fatal(e.into()))?;
                }
                if let Err(e) = r.setup(&ctx, &setup) {
                    r.fail(&ctx, e).map_err(fatal)?;
                }
            }
        }
        if mode == Mode::Setup {
            for r in &mut runs {
                r.close(&ctx).map_err(fatal)?;
            }
            if let Some(l) = &log {
                l.flush();
            }
            let report = RunReport {
                places: runs.into_iter().map(|r| r.report).collect(),
                requests: client.counts(),
                waited: client.waited(),
            };
            return Ok(report);
        }
        if let Mode::Shard(spec) = mode {
            let mut problems = Vec::new();
            for r in &runs {
                if let Some(e) = &r.report.error {
                    problems.push(format!("{}: {e}", r.spec.name));
                } else {
                    let n = r.setup_to_retry().map_err(fatal)?;
                    if n > 0 {
                        problems.push(format!(
                            "{}: {n} tiles or metadata items failed for now",
                            r.spec.name
                        ));
                    }
                }
            }
            if !problems.is_empty() {
                return Err(EngineError::Shards(format!(
                    "shard {spec}: the set-up is incomplete, and every shard must plan from the same complete set-up; rerun this shard (or the set-up job) once the cause is gone:\n  {}",
                    problems.join("\n  ")
                )));
            }
        }

        // Phase 2: the plan.
        let mut weights = BTreeMap::new();
        for r in &runs {
            if r.report.error.is_some() {
                continue;
            }
            match r.units() {
                Ok(u) => {
                    for (tile, w) in u {
                        weights.insert(
                            shard::Unit {
                                place: r.spec.dir_name(),
                                tile,
                            },
                            w,
                        );
                    }
                }
                Err(e) if mode == Mode::Finalize => {
                    return Err(EngineError::Shards(format!(
                        "cannot finalize: the set-up of {} is not there ({e})",
                        r.spec.name
                    )))
                }
                Err(_) => {}
            }
        }
        let plan_id = shard::fingerprint(&weights);
        let owner = match mode {
            Mode::Shard(spec) => shard::assign(&weights, spec.count),
            _ => weights.keys().map(|u| (u.clone(), 0)).collect(),
        };
        let me = match mode {
            Mode::Shard(spec) => spec.index,
            _ => 0,
        };
        let tiles_of = |place: &str| -> BTreeSet<mapit_mapillary::tiles::Tile> {
            owner
                .iter()
                .filter(|(u, &k)| u.place == place && k == me)
                .map(|(u, _)| u.tile)
                .collect()
        };

        // Phase 3: the units.
        if matches!(mode, Mode::Whole | Mode::Shard(_)) {
            for r in &mut runs {
                if r.report.error.is_some() {
                    continue;
                }
                let tiles = tiles_of(&r.spec.dir_name());
                if let Err(e) = r.units_work(&ctx, &units, &tiles) {
                    r.fail(&ctx, e).map_err(fatal)?;
                }
            }
        }
        if let Mode::Shard(spec) = mode {
            let mut to_retry = 0;
            let mut errors = Vec::new();
            for r in &mut runs {
                let tiles = tiles_of(&r.spec.dir_name());
                match &r.report.error {
                    Some(e) => errors.push(format!("{}: {e}", r.spec.name)),
                    None => {
                        let (t, kept) = r.units_state(&ctx, &tiles).map_err(fatal)?;
                        to_retry += t;
                        r.report.kept_pairs = kept;
                        // What is left to retry makes the run not ok (the
                        // CLI's exit code), so a scheduler reruns the shard.
                        r.report.failed = t;
                    }
                }
            }
            let report = RunReport {
                places: runs.into_iter().map(|r| r.report).collect(),
                requests: client.counts(),
                waited: client.waited(),
            };
            let mine: Vec<String> = owner
                .iter()
                .filter(|(_, &k)| k == me)
                .map(|(u, _)| u.key())
                .collect();
            let keyframes = owner
                .iter()
                .filter(|(_, &k)| k == me)
                .map(|(u, _)| weights[u])
                .sum();
            if let Some(l) = &log {
                l.flush();
            }
            let info = shard::ShardReport {
                shard: spec.index,
                shards: spec.count,
                plan: plan_id,
                units: mine,
                keyframes,
                kept_pairs: report.kept_pairs(),
                to_retry,
                errors,
                requests: self.logged_requests(|p| p == spec.name()).map_err(fatal)?,
            };
            let path = self
                .out
                .join(shard::SHARDS_DIR)
                .join(format!("{}.json", spec.name()));
            ctx.write(&path, &state::to_json(&info)).map_err(fatal)?;
            return Ok(report);
        }

        // Phase 4: finalize.
        let mut requests = client.counts();
        if mode == Mode::Finalize {
            requests = self.check_shards(&plan_id)?;
        }
        for r in &mut runs {
            if r.report.error.is_none() {
                if let Err(e) = r.finalize(&ctx, &stages) {
                    r.fail(&ctx, e).map_err(fatal)?;
                }
            }
            r.close(&ctx).map_err(fatal)?;
        }
        if stages.contains(&Stage::Split) {
            stages::split::write_combined(&ctx, &self.out, &self.config.places).map_err(fatal)?;
        }
        let report = RunReport {
            places: runs.into_iter().map(|r| r.report).collect(),
            requests,
            waited: client.waited(),
        };
        if mode == Mode::Finalize {
            let requests: BTreeMap<&str, ServiceCounts> = report
                .requests
                .iter()
                .map(|(s, c)| (s.name(), *c))
                .collect();
            let summary = serde_json::json!({
                "kept_pairs": report.kept_pairs(),
                "requests": requests.iter().map(|(s, c)| (s.to_string(), serde_json::json!({
                    "requests": c.requests, "retries": c.retries, "failures": c.failures,
                }))).collect::<serde_json::Map<_, _>>(),
                "requests_per_pair": report.requests_per_pair(),
            });
            let path = self.out.join(shard::SHARDS_DIR).join("summary.json");
            ctx.write(&path, &state::to_json(&summary)).map_err(fatal)?;
        }
        Ok(report)
    }

    /// The requests logged by the parts of the job `part` accepts
    /// (`shards/runs/<part>/<run>.json`), every run of each summed.
    fn logged_requests(
        &self,
        part: impl Fn(&str) -> bool,
    ) -> Result<BTreeMap<String, shard::Requests>, EngineError> {
        let runs = self.out.join(shard::SHARDS_DIR).join("runs");
        let mut totals: BTreeMap<String, shard::Requests> = BTreeMap::new();
        let mut parts: Vec<String> = match std::fs::read_dir(&runs) {
            Ok(d) => d
                .filter_map(|e| e.ok()?.file_name().into_string().ok())
                .collect(),
            Err(_) => Vec::new(),
        };
        parts.sort();
        for p in parts.into_iter().filter(|p| part(p)) {
            for name in fsio::list_files(&runs.join(&p))? {
                let v: serde_json::Value = state::read_json(&runs.join(&p).join(&name))?;
                let r: BTreeMap<String, shard::Requests> =
                    serde_json::from_value(v["requests"].clone()).unwrap_or_default();
                for (s, c) in r {
                    let t = totals.entry(s).or_default();
                    t.requests += c.requests;
                    t.retries += c.retries;
                    t.failures += c.failures;
                }
            }
        }
        Ok(totals)
    }

    /// The finalize step's check: every shard of the job reported, on the
    /// current plan, with nothing left to retry. Returns the job's requests
    /// (the set-up job's and every shard's).
    fn check_shards(&self, plan: &str) -> Result<BTreeMap<Service, ServiceCounts>, EngineError> {
        let dir = self.out.join(shard::SHARDS_DIR);
        let mut reports: BTreeMap<(u32, u32), shard::ShardReport> = BTreeMap::new();
        for name in fsio::list_files(&dir)? {
            let Some(stem) = name.strip_suffix(".json") else {
                continue;
            };
            let Some((k, n)) = stem.split_once("-of-") else {
                continue;
            };
            let (Ok(k), Ok(n)) = (k.parse::<u32>(), n.parse::<u32>()) else {
                continue;
            };
            let r: shard::ShardReport = state::read_json(&dir.join(&name))?;
            reports.insert((n, k), r);
        }
        let counts: BTreeSet<u32> = reports.keys().map(|(n, _)| *n).collect();
        let n = match (self.config.shards, counts.len()) {
            (Some(n), _) => n,
            (None, 1) => *counts.iter().next().unwrap_or(&1),
            (None, 0) => {
                return Err(EngineError::Shards(format!(
                    "cannot finalize: no shard report in {} (run `mapit curate --shard K/N` for every K first)",
                    dir.display()
                )))
            }
            (None, _) => {
                return Err(EngineError::Shards(format!(
                    "cannot finalize: {} holds reports of jobs with {counts:?} shards; say which with `shards = N` in the config",
                    dir.display()
                )))
            }
        };
        let mut missing = Vec::new();
        let mut incomplete = Vec::new();

        for k in 0..n {
            match reports.get(&(n, k)) {
                None => missing.push(format!("{k}")),
                Some(r) if r.plan != plan => incomplete.push(format!(
                    "{k} (worked from another set-up: plan {} is not the current {plan}; rerun it)",
                    r.plan
                )),
                Some(r) if !r.complete() => incomplete.push(format!(
                    "{k} ({} items to retry{}; rerun it)",
                    r.to_retry,
                    if r.errors.is_empty() {
                        String::new()
                    } else {
                        format!(", errors: {}", r.errors.join("; "))
                    }
                )),
                Some(_) => {}
            }
        }
        if !missing.is_empty() || !incomplete.is_empty() {
            let mut text = format!(
                "cannot finalize the {n}-shard job in {}:",
                self.out.display()
            );
            if !missing.is_empty() {
                text.push_str(&format!(
                    "\n  missing shards (no report): {}",
                    missing.join(", ")
                ));
            }
            for i in &incomplete {
                text.push_str(&format!("\n  incomplete shard {i}"));
            }
            return Err(EngineError::Shards(text));
        }
        // The job's requests: the set-up job's and every run of its shards
        // (killed ones included, up to their last log).
        let suffix = format!("-of-{n}");
        let logged = self.logged_requests(|p| p == "setup" || p.ends_with(&suffix))?;
        let mut totals: BTreeMap<Service, ServiceCounts> = BTreeMap::new();
        for (name, c) in logged {
            if let Some(s) = Service::ALL.iter().find(|s| s.name() == name) {
                totals.insert(
                    *s,
                    ServiceCounts {
                        requests: c.requests,
                        retries: c.retries,
                        failures: c.failures,
                    },
                );
            }
        }
        Ok(totals)
    }
}

/// A part's request counts, written every [`RequestLog::EVERY`] (when
/// they changed) and when it ends to `shards/runs/<part>/<run>.json` (and the mirror), from a
/// thread of its own; the run id keeps every run of a part apart.
struct RequestLog {
    done: Arc<AtomicBool>,
    writer: Arc<dyn Fn() + Send + Sync>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl RequestLog {
    const EVERY: Duration = Duration::from_millis(500);

    fn start(engine: &Engine, part: &str, client: Arc<http::Client>) -> RequestLog {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let run = format!("{nanos}-{}", std::process::id());
        let rel = format!("{}/runs/{part}/{run}.json", shard::SHARDS_DIR);
        let path = engine.out.join(&rel);
        let mirror = engine.mirror.clone();
        let counter = client.clone();
        let writer: Arc<dyn Fn() + Send + Sync> = Arc::new(move || {
            let requests: BTreeMap<&str, shard::Requests> = client
                .counts()
                .into_iter()
                .map(|(s, c)| {
                    (
                        s.name(),
                        shard::Requests {
                            requests: c.requests,
                            retries: c.retries,
                            failures: c.failures,
                        },
                    )
                })
                .collect();
            let bytes = state::to_json(&serde_json::json!({ "requests": requests }));
            // A log that cannot be written costs only its figures.
            if let Some(dir) = path.parent() {
                let _ = fsio::create_dir(dir);
            }
            let _ = fsio::write_atomic(&path, &bytes);
            if let Some(m) = &mirror {
                let _ = m.put(&rel, &bytes);
            }
        });
        writer();
        let done = Arc::new(AtomicBool::new(false));
        let (d, w) = (done.clone(), writer.clone());
        let thread = std::thread::spawn(move || {
            // Written only when a request was made since the last time.
            let mut last = client_total(&counter);
            while !d.load(Ordering::Relaxed) {
                std::thread::sleep(Self::EVERY);
                let now = client_total(&counter);
                if now != last {
                    last = now;
                    w();
                }
            }
        });
        RequestLog {
            done,
            writer,
            thread: Some(thread),
        }
    }

    /// Writes the counts now.
    fn flush(&self) {
        (self.writer)();
    }
}

/// Attempts and retries so far, all services: what changes with a request.
fn client_total(c: &http::Client) -> (u64, u64) {
    c.counts()
        .values()
        .fold((0, 0), |(r, t), c| (r + c.requests, t + c.retries))
}

impl Drop for RequestLog {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        (self.writer)();
    }
}

/// The public Overpass instances' operators ask for no parallel workers,
/// and N shards are N clients at once: a sharded job's BEV stage must use
/// an Overpass of its own.
fn refuse_parallel_public_overpass(
    config: &Config,
    spec: ShardSpec,
    stages: &[Stage],
) -> Result<(), EngineError> {
    let url = &config.services.overpass;
    let uses_overpass =
        stages.contains(&Stage::Bev) && !config.disabled_stages.contains(&Stage::Bev);
    if spec.count > 1 && uses_overpass && mapit_osm::overpass::is_public_instance(url) {
        return Err(EngineError::Shards(format!(
            "shard {spec}: {} shards would query the public Overpass instance {url} at once, and its operators ask clients not to run parallel workers against it. Point the config's overpass_url at an Overpass of your own (one loaded from a planet or Geofabrik extract takes the job's tile queries in minutes; docs/scale.md), or run the job unsharded",
            spec.count
        )));
    }
    Ok(())
}

/// An error whose text cannot hold the token (it is rebuilt as a
/// [`EngineError::Place`]-like message where it did).
fn redact_error(e: EngineError, r: &http::Redactor) -> EngineError {
    let text = e.to_string();
    let clean = r.apply(&text);
    if clean == text {
        e
    } else {
        EngineError::Place {
            place: String::new(),
            message: clean,
        }
    }
}
