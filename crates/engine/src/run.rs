//! [`Engine::run`]: a run's three phases, the set-up (stages 1–5 of every
//! place), the units (stages 6–7 of the z14 tiles the run does) and the
//! finalize step, one function each; the part of the job ([`Mode`]) picks
//! which of them run, once.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64};
use std::sync::Arc;

use mapit_mapillary::request::Token;

use crate::budget::{self, TileBudget};
use crate::config::Config;
use crate::ctx::{Ctx, Output};
use crate::engine::Engine;
use crate::error::EngineError;
use crate::fsio;
use crate::http::{self, ServiceCounts};
use crate::options::{Mode, RunOptions};
use crate::progress::Progress;
use crate::report::RunReport;
use crate::request_log::{logged_requests, RequestLog};
use crate::shard::{self, Plan, ShardSpec, Unit};
use crate::shard_check::check_shards;
use crate::stages::{self, PlaceRun, Stage};
use crate::state;

impl Engine {
    /// Runs the stages over every place. A place that fails is reported
    /// and the next one runs; a fatal error (a rejected token, an abort)
    /// ends the run with `Err`.
    pub fn run(
        &self,
        options: &RunOptions,
        progress: &dyn Progress,
    ) -> Result<RunReport, EngineError> {
        let mode = options.mode;
        let l = &self.config.limits;
        // The rates are the whole job's: each of N shards takes 1/N.
        let share = mode.rate_divisor();
        let client_options = http::ClientOptions::for_job(&self.config, share);
        if let Mode::Shard(spec) = mode {
            refuse_parallel_public_overpass(&self.config, spec, &options.stages)?;
        }
        let client = Arc::new(http::Client::new(client_options, self.stop.clone()));
        let redactor = http::Redactor::new(self.token.iter().map(|t| t.expose().to_owned()));
        let writes = AtomicU64::new(0);
        let tile_query = AtomicBool::new(false);
        let tiles = TileBudget::open(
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
            output: Output::new(
                &self.out,
                self.mirror.as_deref(),
                &writes,
                options.abort_after_writes,
            ),
        };
        let stages = Phases::new(&options.stages, &self.config.disabled_stages);
        // Refuse before the first request, not halfway through the run.
        if self.token.is_none() {
            if let Some(s) = stages.all.iter().find(|s| needs_token(mode, **s)) {
                return Err(EngineError::NoToken(s.name()));
            }
        }
        fsio::create_dir(&self.out)?;
        // A sharded job's parts log their requests every half second and
        // when the set-up ends, so a part killed with -9 still counts (all
        // but its last half second) in the job's totals.
        let log = mode
            .log_part()
            .map(|p| RequestLog::start(&self.out, self.mirror.clone(), &p, client.clone()));
        let mut job = Job {
            engine: self,
            runs: self
                .config
                .places
                .iter()
                .map(|p| PlaceRun::new(&self.out, p))
                .collect(),
            ctx,
            stages,
            log,
        };
        match mode {
            Mode::Whole => {
                job.setup(true)?;
                let plan = Plan::new(job.weights().0, None);
                job.units(&plan)?;
                let requests = job.ctx.client.counts();
                job.finalize(requests)
            }
            Mode::Setup => {
                job.setup(false)?;
                job.end_setup()
            }
            Mode::Shard(spec) => {
                job.setup(false)?;
                job.require_complete_setup(spec)?;
                let plan = Plan::new(job.weights().0, Some(spec));
                job.units(&plan)?;
                job.end_shard(spec, &plan)
            }
            Mode::Finalize => {
                let (weights, unplanned) = job.weights();
                if let Some((place, e)) = unplanned.first() {
                    return Err(EngineError::Shards(format!(
                        "cannot finalize: the set-up of {place} is not there ({e})"
                    )));
                }
                let plan = Plan::new(weights, None);
                let requests = check_shards(&self.out, self.config.shards, &plan.id)?;
                let report = job.finalize(requests)?;
                job.write_summary(&report)?;
                Ok(report)
            }
        }
    }
}

/// Whether `stage` sends requests that need the Mapillary token in a run
/// of `mode` (the finalize step sends none).
fn needs_token(mode: Mode, stage: Stage) -> bool {
    match stage {
        Stage::Points | Stage::Metadata => mode.runs_setup(),
        Stage::Images => mode.runs_units(),
        _ => false,
    }
}

/// The stages a run was asked for, less the disabled ones, in stage order;
/// and those of the set-up and of the units among them.
struct Phases {
    all: Vec<Stage>,
    setup: Vec<Stage>,
    units: Vec<Stage>,
}

impl Phases {
    fn new(asked: &[Stage], disabled: &[Stage]) -> Phases {
        let mut all: Vec<Stage> = asked
            .iter()
            .copied()
            .filter(|s| !disabled.contains(s))
            .collect();
        all.sort();
        all.dedup();
        let setup = all
            .iter()
            .copied()
            .filter(|s| *s <= Stage::Keyframes)
            .collect();
        let units = all
            .iter()
            .copied()
            .filter(|s| matches!(s, Stage::Images | Stage::Bev))
            .collect();
        Phases { all, setup, units }
    }
}

/// One run under way: what its phases share.
struct Job<'a> {
    engine: &'a Engine,
    ctx: Ctx<'a>,
    stages: Phases,
    log: Option<RequestLog>,
    runs: Vec<PlaceRun<'a>>,
}

/// The error that ends the run: where workers were stopped by a rejected
/// token they report "stopped", and the token error is the one to show;
/// never with the token in its text.
fn fatal(ctx: &Ctx<'_>, e: EngineError) -> EngineError {
    let e = match e {
        EngineError::Http(_) | EngineError::Aborted => {
            ctx.client.fatal().map_or(e, EngineError::Http)
        }
        e => e,
    };
    e.redacted(ctx.redactor)
}

impl Job<'_> {
    /// Phase 1, the set-up: stages 1–5 of every place. `sweep` first
    /// removes what a killed run left half-written; only a whole run may,
    /// as a shard's temporary may be another shard's write in flight.
    fn setup(&mut self, sweep: bool) -> Result<(), EngineError> {
        for r in &mut self.runs {
            if sweep {
                fsio::sweep_temporaries(&r.dir.root).map_err(|e| fatal(&self.ctx, e.into()))?;
            }
            if let Err(e) = r.setup(&self.ctx, &self.stages.setup) {
                r.fail(&self.ctx, e).map_err(|e| fatal(&self.ctx, e))?;
            }
        }
        // The set-up's requests are logged as soon as it ends: on a fast
        // machine it is over before the log's first tick, and a part
        // killed with -9 among its first photos would lose them all.
        if let Some(l) = &self.log {
            l.flush();
        }
        Ok(())
    }

    /// The end of a set-up job: `failed.jsonl` and the report.
    fn end_setup(&mut self) -> Result<RunReport, EngineError> {
        for r in &mut self.runs {
            r.close(&self.ctx).map_err(|e| fatal(&self.ctx, e))?;
        }
        Ok(self.report(self.ctx.client.counts()))
    }

    /// Every shard must plan from the same complete set-up: one with a
    /// place in error or items to retry is refused.
    fn require_complete_setup(&self, spec: ShardSpec) -> Result<(), EngineError> {
        let mut problems = Vec::new();
        for r in &self.runs {
            if let Some(e) = &r.report.error {
                problems.push(format!("{}: {e}", r.spec.name));
            } else {
                let n = r.setup_to_retry().map_err(|e| fatal(&self.ctx, e))?;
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
        Ok(())
    }

    /// The job's units and their weights, from each place's set-up; and
    /// the places (by name) whose set-up could not be read, with why.
    fn weights(&self) -> (BTreeMap<Unit, u64>, Vec<(String, EngineError)>) {
        let mut weights = BTreeMap::new();
        let mut unplanned = Vec::new();
        for r in &self.runs {
            if r.report.error.is_some() {
                continue;
            }
            match r.units() {
                Ok(u) => {
                    for (tile, w) in u {
                        let place = r.spec.dir_name();
                        weights.insert(Unit { place, tile }, w);
                    }
                }
                Err(e) => unplanned.push((r.spec.name.clone(), e)),
            }
        }
        (weights, unplanned)
    }

    /// Phase 2, the units: stages 6–7 for the tiles of `plan` this run
    /// does.
    fn units(&mut self, plan: &Plan) -> Result<(), EngineError> {
        for r in &mut self.runs {
            if r.report.error.is_some() {
                continue;
            }
            let tiles = plan.tiles_of(&r.spec.dir_name());
            if let Err(e) = r.units_work(&self.ctx, &self.stages.units, &tiles) {
                r.fail(&self.ctx, e).map_err(|e| fatal(&self.ctx, e))?;
            }
        }
        Ok(())
    }

    /// The end of a shard: its report (`shards/<K>-of-<N>.json`), which the
    /// finalize step checks.
    fn end_shard(&mut self, spec: ShardSpec, plan: &Plan) -> Result<RunReport, EngineError> {
        let mut to_retry = 0;
        let mut errors = Vec::new();
        for r in &mut self.runs {
            let tiles = plan.tiles_of(&r.spec.dir_name());
            match &r.report.error {
                Some(e) => errors.push(format!("{}: {e}", r.spec.name)),
                None => {
                    let (t, kept) = r
                        .units_state(&self.ctx, &tiles)
                        .map_err(|e| fatal(&self.ctx, e))?;
                    to_retry += t;
                    r.report.kept_pairs = kept;
                    // What is left to retry makes the run not ok (the
                    // CLI's exit code), so a scheduler reruns the shard.
                    r.report.failed = t;
                }
            }
        }
        let report = self.report(self.ctx.client.counts());
        if let Some(l) = &self.log {
            l.flush();
        }
        let out = &self.engine.out;
        let info = shard::ShardReport {
            shard: spec.index,
            shards: spec.count,
            plan: plan.id.clone(),
            units: plan.mine().map(Unit::key).collect(),
            keyframes: plan.keyframes(),
            kept_pairs: report.kept_pairs(),
            to_retry,
            errors,
            requests: logged_requests(out, |p| p == spec.name())
                .map_err(|e| fatal(&self.ctx, e))?,
        };
        let path = out
            .join(shard::SHARDS_DIR)
            .join(format!("{}.json", spec.name()));
        self.ctx
            .write(&path, &state::to_json(&info))
            .map_err(|e| fatal(&self.ctx, e))?;
        Ok(report)
    }

    /// Phase 3, the finalize step: what only the whole dataset can give
    /// (`keyframes.json`, `dump.json`, the processed table, the split),
    /// then `failed.jsonl`; the report counts `requests`.
    fn finalize(
        &mut self,
        requests: BTreeMap<http::Service, ServiceCounts>,
    ) -> Result<RunReport, EngineError> {
        for r in &mut self.runs {
            if r.report.error.is_none() {
                if let Err(e) = r.finalize(&self.ctx, &self.stages.all) {
                    r.fail(&self.ctx, e).map_err(|e| fatal(&self.ctx, e))?;
                }
            }
            r.close(&self.ctx).map_err(|e| fatal(&self.ctx, e))?;
        }
        if self.stages.all.contains(&Stage::Split) {
            let config = &self.engine.config;
            stages::split::write_combined(&self.ctx, &self.engine.out, &config.places)
                .map_err(|e| fatal(&self.ctx, e))?;
        }
        Ok(self.report(requests))
    }

    /// The sharded job's summary (`shards/summary.json`): its pairs and
    /// requests, set-up and shards together.
    fn write_summary(&self, report: &RunReport) -> Result<(), EngineError> {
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
        let path = self.engine.out.join(shard::SHARDS_DIR).join("summary.json");
        self.ctx
            .write(&path, &state::to_json(&summary))
            .map_err(|e| fatal(&self.ctx, e))
    }

    /// The run's report, the places' taken from the job.
    fn report(&mut self, requests: BTreeMap<http::Service, ServiceCounts>) -> RunReport {
        RunReport {
            places: std::mem::take(&mut self.runs)
                .into_iter()
                .map(|r| r.report)
                .collect(),
            requests,
            waited: self.ctx.client.waited(),
        }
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
