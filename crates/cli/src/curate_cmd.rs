//! `mapit curate`: a list of places in, a MIA-compatible FPV/BEV dataset
//! out (`mapit-engine` does the work; this module reads the token and the
//! options, draws the progress bars and sets the exit code).

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use mapit_dataset::layout::{self, curate};
use mapit_engine::{Config, Engine, Mode, Progress, RunOptions, ShardSpec, Stage};
use mapit_mapillary::request::Token;

use crate::verbosity::Verbosity;

/// Arguments of `mapit curate`.
#[derive(Args, Debug)]
pub struct CurateArgs {
    /// The places and settings: mapit TOML, or a MIA config (`.yaml`, as in
    /// `mia/conf/*.yaml`).
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// Dataset folder (default: the config's `dataset_dir`), or an object
    /// store prefix, `s3://BUCKET/PREFIX` (S3 or any store speaking its
    /// API; credentials and endpoint from AWS_* variables, docs/scale.md).
    #[arg(long, value_name = "DIR|s3://BUCKET/PREFIX")]
    pub out: Option<PathBuf>,
    /// With an object store `--out`: the local folder this machine works
    /// in (default: under ~/.cache/mapit/work, one per store and shard).
    #[arg(long, value_name = "DIR")]
    pub work: Option<PathBuf>,
    /// File holding the Mapillary access token (else $MAPILLARY_TOKEN).
    #[arg(long, value_name = "FILE")]
    pub token_file: Option<PathBuf>,
    /// Stages to run: names or numbers, ranges allowed
    /// (`1-5`, `points,metadata`, `all`).
    #[arg(long, default_value = "all")]
    pub stages: String,
    /// Nominatim base URL (requests `<url>/search?…`).
    #[arg(long, value_name = "URL")]
    pub nominatim_url: Option<String>,
    /// Mapillary vector tiles base URL.
    #[arg(long, value_name = "URL")]
    pub mapillary_tiles_url: Option<String>,
    /// Mapillary Graph API base URL.
    #[arg(long, value_name = "URL")]
    pub mapillary_graph_url: Option<String>,
    /// Overpass API base URL (`<url>/interpreter`, `<url>/map`).
    #[arg(long, value_name = "URL")]
    pub overpass_url: Option<String>,
    /// Requests in flight at once (overrides the config).
    #[arg(long)]
    pub concurrency: Option<usize>,
    /// Do shard K of N of the job (`K/N`, from 0), or `env` for the shard
    /// of a Slurm array task or a Kubernetes Indexed Job pod. Runs the
    /// set-up (reusing what is there), then the shard's z14 tiles, at 1/N
    /// of the configured rates; `--finalize` completes the dataset
    /// (docs/scale.md).
    #[arg(long, value_name = "K/N|env", conflicts_with_all = ["setup", "finalize"])]
    pub shard: Option<String>,
    /// The job's shard count, where the config cannot say it (a MIA YAML
    /// config): what `--shard env` in a Kubernetes Indexed Job and
    /// `--finalize` take instead of the config's `shards`.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub shards: Option<u32>,
    /// Run only the set-up of a sharded job (boundaries, tiles, metadata,
    /// filters, keyframe selection), once, before the shards.
    #[arg(long, conflicts_with = "finalize")]
    pub setup: bool,
    /// Complete a sharded job once every shard is done: keyframes.json,
    /// dump.json, the processed table, failed.jsonl, the split. Refuses,
    /// naming them, while shards are missing or incomplete.
    #[arg(long)]
    pub finalize: bool,
}

/// The part of the job the arguments ask for.
fn mode(args: &CurateArgs, config: &Config) -> Result<Mode> {
    Ok(match (&args.shard, args.setup, args.finalize) {
        (Some(s), _, _) if s == "env" => Mode::Shard(ShardSpec::from_env(
            |k| std::env::var(k).ok(),
            config.shards,
        )?),
        (Some(s), _, _) => {
            let spec = ShardSpec::parse(s)?;
            if let Some(n) = config.shards.filter(|&n| n != spec.count) {
                bail!("--shard {s}: the config says shards = {n}");
            }
            Mode::Shard(spec)
        }
        (None, true, _) => Mode::Setup,
        (None, _, true) => Mode::Finalize,
        (None, false, false) => Mode::Whole,
    })
}

/// Reads the token from `--token-file` or `MAPILLARY_TOKEN` and validates
/// it before anything is sent. The messages never show the token.
fn read_token(args: &CurateArgs) -> Result<Option<Token>> {
    let raw = match &args.token_file {
        Some(p) => Some(
            std::fs::read_to_string(p)
                .with_context(|| format!("cannot read the token file {}", p.display()))?,
        ),
        None => std::env::var("MAPILLARY_TOKEN").ok(),
    };
    let from = match &args.token_file {
        Some(p) => format!("token file {}", p.display()),
        None => "MAPILLARY_TOKEN".to_owned(),
    };
    raw.map(|r| Token::new(&r).with_context(|| format!("{from}: rejected before any request")))
        .transpose()
}

/// indicatif bars, one per stage, plus messages above them.
struct Bars {
    quiet: bool,
    verbose: bool,
    bar: Mutex<Option<ProgressBar>>,
}

impl Progress for Bars {
    fn begin(&self, place: &str, stage: Stage, total: u64) {
        if self.quiet {
            return;
        }
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{prefix:>28} {bar:30} {pos}/{len} {per_sec} eta {eta}")
                .expect("valid template"),
        );
        bar.set_prefix(format!("{place}: {}/8 {stage}", stage.number()));
        if let Some(old) = self
            .bar
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .replace(bar)
        {
            old.finish_and_clear();
        }
    }
    fn advance(&self, n: u64) {
        if let Some(b) = &*self.bar.lock().unwrap_or_else(|p| p.into_inner()) {
            b.inc(n);
        }
    }
    fn end(&self, summary: &str) {
        if let Some(b) = self.bar.lock().unwrap_or_else(|p| p.into_inner()).take() {
            b.finish_and_clear();
        }
        if !self.quiet {
            eprintln!("{summary}");
        }
    }
    fn note(&self, message: &str) {
        let is_warning = message.starts_with("warning") || message.starts_with("error");
        if self.quiet && !is_warning {
            return;
        }
        if !is_warning && !self.verbose && !message.contains("yield") {
            return;
        }
        let guard = self.bar.lock().unwrap_or_else(|p| p.into_inner());
        match &*guard {
            Some(b) => b.suspend(|| eprintln!("{message}")),
            None => eprintln!("{message}"),
        }
    }
}

/// The outputs a run never reads back whole, left in the store: photos,
/// masks, OSM extracts (`<place>/<folder>/…`, [`layout::BULK_DIRS`]).
fn is_large_output(key: &str) -> bool {
    let mut parts = key.split('/');
    let (_place, folder) = (parts.next(), parts.next());
    folder.is_some_and(|f| layout::BULK_DIRS.contains(&f)) && parts.next().is_some()
}

/// A stage-6 view record (`<place>/cache/views/<id>.json`).
fn is_view_record(key: &str) -> bool {
    let parts: Vec<&str> = key.split('/').collect();
    matches!(parts.as_slice(), [_, cache, views, _]
        if *cache == curate::CACHE_DIR && *views == curate::VIEW_RECORDS_DIR)
}

/// `~/.cache/mapit/work/<store>/<part>`: a folder per store and part of
/// the job, so shards on one machine do not share one.
fn default_work_dir(url: &str, mode: &Mode) -> PathBuf {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    let store: String = url
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let part = match mode {
        Mode::Shard(s) => format!("shard-{}", s.name()),
        Mode::Setup => "setup".into(),
        Mode::Finalize => "finalize".into(),
        Mode::Whole => "whole".into(),
    };
    base.join("mapit/work").join(store).join(part)
}

/// The engine's [`mapit_engine::Mirror`] over an object store.
struct StoreMirror(mapit_store::ObjectDir);

impl mapit_engine::Mirror for StoreMirror {
    fn put(&self, key: &str, bytes: &[u8]) -> Result<(), String> {
        self.0.put(key, bytes).map_err(|e| e.to_string())
    }
    fn delete(&self, key: &str) -> Result<(), String> {
        self.0.delete(key).map_err(|e| e.to_string())
    }
    fn has(&self, key: &str) -> bool {
        self.0.has(key)
    }
    fn list(&self, key: &str) -> Vec<String> {
        self.0.list(key)
    }
    fn get(&self, key: &str) -> Result<Option<Vec<u8>>, String> {
        self.0.get(key).map_err(|e| e.to_string())
    }
}

/// Runs `mapit curate`.
pub fn run(args: CurateArgs, v: Verbosity) -> Result<bool> {
    let token = read_token(&args)?;
    let mut config = Config::load(&args.config)?;
    for (slot, v) in [
        (&mut config.services.nominatim, &args.nominatim_url),
        (&mut config.services.tiles, &args.mapillary_tiles_url),
        (&mut config.services.graph, &args.mapillary_graph_url),
        (&mut config.services.overpass, &args.overpass_url),
    ] {
        if let Some(v) = v {
            *slot = v.clone();
        }
    }
    if let Some(c) = args.concurrency {
        config.limits.concurrency = c;
    }
    let stages = Stage::parse_list(&args.stages).map_err(anyhow::Error::msg)?;
    if let Some(n) = args.shards {
        config.shards = Some(n);
    }
    let mode = mode(&args, &config)?;
    let out = match (&args.out, &config.dataset_dir) {
        (Some(o), _) => o.clone(),
        (None, Some(d)) => d.clone(),
        (None, None) => bail!("give --out (the config has no dataset_dir)"),
    };
    let out_text = out.to_string_lossy().into_owned();
    let engine = if mapit_store::is_store_url(&out_text) {
        let store = mapit_store::ObjectDir::open(&out_text)?;
        let work = match &args.work {
            Some(w) => w.clone(),
            None => default_work_dir(&out_text, &mode),
        };
        std::fs::create_dir_all(&work)
            .with_context(|| format!("cannot create the work folder {}", work.display()))?;
        // The store is the truth: bring what the run reads back, then send
        // what a killed run here wrote but never sent.
        // Records per image are many; a shard reads back only its own
        // (from the store, one by one), the finalize step all of them.
        let per_image_records = mode == Mode::Finalize;
        let pulled = store.pull(&work, |k| {
            !is_large_output(k) && (per_image_records || !is_view_record(k))
        })?;
        let pushed = store.push_missing(&work)?;
        if v.verbose > 0 {
            eprintln!(
                "{out_text}: {} objects; {pulled} copied to {}, {pushed} sent from it",
                store.keys().len(),
                work.display()
            );
        }
        Engine::new(config, work, token)?.with_mirror(Arc::new(StoreMirror(store)))
    } else {
        if args.work.is_some() {
            bail!("--work goes with an object store --out (s3://…)");
        }
        Engine::new(config, out, token)?
    };
    let bars = Bars {
        quiet: v.quiet,
        verbose: v.verbose > 0,
        bar: Mutex::new(None),
    };
    let options = RunOptions {
        stages,
        abort_after_writes: None,
        mode,
    };
    let report = match engine.run(&options, &bars) {
        // A spent daily budget is a clean stop, not a failure: exit 1, as
        // for items left to retry, so a scheduler runs the job again later.
        Err(mapit_engine::EngineError::Budget(why)) => {
            eprintln!("stopped: {why}");
            return Ok(false);
        }
        r => r?,
    };
    for p in &report.places {
        if let Some(e) = &p.error {
            eprintln!("error: {}: {e}", p.name);
        } else if p.failed > 0 && !v.quiet {
            eprintln!(
                "{}: {} items dropped by errors ({} of them waiting for a retry: run again), listed in {}",
                p.name,
                p.failed,
                p.to_retry,
                p.dir.join(curate::FAILED_FILE).display()
            );
        }
        if !v.quiet {
            eprintln!(
                "{}: {} FPV/BEV pairs in {}",
                p.name,
                p.kept_pairs,
                p.dir.display()
            );
        }
    }
    // Printed at the end of every run, the efficiency figure of the issue
    // (for --finalize: the whole job's, set-up and shards together).
    match mode {
        Mode::Shard(s) => println!("shard {s}: {}", report.request_line()),
        Mode::Finalize => println!("job: {}", report.request_line()),
        _ => println!("{}", report.request_line()),
    }
    if let Some(w) = report.wait_line() {
        println!("{w}");
    }
    if report.to_retry() > 0 {
        println!(
            "items waiting for a retry: {} (they failed for a transient reason): run the same command again",
            report.to_retry()
        );
    }
    Ok(report.all_ok())
}
