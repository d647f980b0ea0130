//! The eight stages, one module each, and the loop that takes a place
//! through them.
//!
//! Each stage reads what the previous ones left on disk (never only what is
//! in memory), so any stage can be run alone on a folder an earlier run
//! filled, and a run killed in the middle of a stage picks up where that
//! stage's own checkpoints end.
//!
//! `PlaceRun` groups them into the phases a sharded run needs
//! ([`crate::shard`]): the set-up (stages 1–5), the work of some z14 tiles
//! (stages 6–7) and the finalize step (the final keyframes, `dump.json`,
//! the split, `failed.jsonl`).

pub mod bev;
pub mod dump;
pub mod filter;
pub mod images;
pub mod keyframes;
pub mod metadata;
pub mod places;
pub mod points;
pub mod split;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use mapit_mapillary::graph::ImageEntity;
use mapit_mapillary::tiles::Tile;

use crate::config::PlaceSpec;
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::fsio;
use crate::report::PlaceReport;
use crate::state::PlaceDir;
use places::Boundary;

/// The stages' names and order live in their own module (config, state and
/// progress name them too); re-exported here where the stages are.
pub use mapit_config::stage::Stage;

/// A place's folder and report, carried through the phases of a run.
pub(crate) struct PlaceRun<'a> {
    pub(crate) spec: &'a PlaceSpec,
    pub(crate) dir: PlaceDir,
    pub(crate) report: PlaceReport,
    pub(crate) boundary: Option<Boundary>,
    t0: std::time::Instant,
}

impl<'a> PlaceRun<'a> {
    pub(crate) fn new(out: &Path, spec: &'a PlaceSpec) -> PlaceRun<'a> {
        let dir = PlaceDir::new(out.join(spec.dir_name()));
        PlaceRun {
            report: PlaceReport {
                name: spec.name.clone(),
                dir: dir.root.clone(),
                kept_pairs: 0,
                failed: 0,
                to_retry: 0,
                summaries: Vec::new(),
                error: None,
            },
            spec,
            dir,
            boundary: None,
            t0: std::time::Instant::now(),
        }
    }

    fn summary(&mut self, ctx: &Ctx<'_>, line: String) {
        let line = format!(
            "{} ({:.2} s)",
            ctx.redactor.apply(&line),
            self.t0.elapsed().as_secs_f64()
        );
        self.t0 = std::time::Instant::now();
        ctx.progress.end(&line);
        self.report.summaries.push(line);
    }

    /// Records a place's error (a fatal one is passed on).
    pub(crate) fn fail(&mut self, ctx: &Ctx<'_>, e: EngineError) -> Result<(), EngineError> {
        let text = ctx.redactor.apply(&e.to_string());
        ctx.note(&format!("error: {}: {text}", self.spec.name));
        self.report.error = Some(text);
        if e.is_fatal() {
            Err(e)
        } else {
            Ok(())
        }
    }

    /// The set-up (stages 1–5 of `stages`): the boundary, points, metadata,
    /// filters and the keyframe selection.
    pub(crate) fn setup(&mut self, ctx: &Ctx<'_>, stages: &[Stage]) -> Result<(), EngineError> {
        let (dir, spec) = (&self.dir.clone(), self.spec);
        fsio::create_dir(&dir.root)?;
        let has = |s: Stage| stages.contains(&s);
        self.t0 = std::time::Instant::now();
        if has(Stage::Places) {
            ctx.progress.begin(&spec.name, Stage::Places, 1);
            let s = places::run(ctx, dir, spec)?;
            self.summary(ctx, s);
        }
        let boundary = places::load(dir, spec)?;
        self.boundary = Some(boundary.clone());
        if has(Stage::Points) {
            let s = points::run(ctx, dir, spec, &boundary)?;
            self.summary(ctx, s);
        }
        if has(Stage::Metadata) {
            let s = metadata::run(ctx, dir, spec, &boundary)?;
            self.summary(ctx, s);
        }
        if has(Stage::Filter) {
            let s = filter::run(ctx, dir, spec)?;
            self.summary(ctx, s);
        }
        if has(Stage::Keyframes) {
            let s = keyframes::run(ctx, dir, spec, &boundary)?;
            self.summary(ctx, s);
        }
        Ok(())
    }

    /// Items of the set-up stages left with a transient failure.
    pub(crate) fn setup_to_retry(&self) -> Result<usize, EngineError> {
        let mut n = 0;
        for s in [Stage::Points, Stage::Metadata] {
            n += self.dir.failures(s)?.iter().filter(|f| f.transient).count();
        }
        Ok(n)
    }

    /// The units of this place with their weights (keyframes): read from the
    /// set-up's selection.
    pub(crate) fn units(&self) -> Result<BTreeMap<Tile, u64>, EngineError> {
        let kf = keyframes::load_selected(&self.dir, self.spec)?;
        let filtered = filter::load_filtered(&self.dir, self.spec)?;
        let by_id: BTreeMap<&str, &ImageEntity> =
            filtered.iter().map(|e| (e.id.as_str(), e)).collect();
        let mut out = BTreeMap::new();
        for id in kf.ids() {
            if let Some(t) = by_id.get(id).and_then(|e| keyframes::unit_tile(e)) {
                *out.entry(t).or_insert(0) += 1;
            }
        }
        Ok(out)
    }

    /// Stages 6–7 of `stages` for the keyframes standing in `tiles`.
    pub(crate) fn units_work(
        &mut self,
        ctx: &Ctx<'_>,
        stages: &[Stage],
        tiles: &BTreeSet<Tile>,
    ) -> Result<(), EngineError> {
        let (dir, spec) = (&self.dir.clone(), self.spec);
        let boundary = match &self.boundary {
            Some(b) => b.clone(),
            None => places::load(dir, spec)?,
        };
        self.t0 = std::time::Instant::now();
        if stages.contains(&Stage::Images) {
            let s = images::run(ctx, dir, spec, &boundary, tiles)?;
            self.summary(ctx, s);
        }
        if stages.contains(&Stage::Bev) {
            // Only this part's keyframes: their records may have to come
            // from the store, and no other part's are needed.
            let filtered = filter::load_filtered(dir, spec)?;
            let kf = keyframes::restrict(&keyframes::current(dir, spec)?, &filtered, tiles);
            let s = bev::run(ctx, dir, spec, &kf, tiles)?;
            self.summary(ctx, s);
        }
        Ok(())
    }

    /// Transient failures left in stages 6–7 among `tiles`' keyframes, and
    /// the pairs there.
    pub(crate) fn units_state(
        &self,
        ctx: &Ctx<'_>,
        tiles: &BTreeSet<Tile>,
    ) -> Result<(usize, usize), EngineError> {
        let filtered = filter::load_filtered(&self.dir, self.spec)?;
        let by_id: BTreeMap<&str, &ImageEntity> =
            filtered.iter().map(|e| (e.id.as_str(), e)).collect();
        let mine = |id: &str| {
            by_id
                .get(id)
                .and_then(|e| keyframes::unit_tile(e))
                .is_some_and(|t| tiles.contains(&t))
        };
        let mut to_retry = 0;
        for s in [Stage::Images, Stage::Bev] {
            to_retry += self
                .dir
                .failures(s)?
                .iter()
                .filter(|f| f.transient && mine(&f.id))
                .count();
        }
        let pairs = split::pair_ids(ctx, &self.dir)?;
        let kf = keyframes::current(&self.dir, self.spec)?;
        let kept = kf
            .ids()
            .into_iter()
            .filter(|id| mine(id) && pairs.contains(*id))
            .count();
        Ok((to_retry, kept))
    }

    /// What only the whole dataset can give (stages 5–8 of `stages`):
    /// `keyframes.json`, `dump.json`, the processed table and the split;
    /// then `failed.jsonl`.
    pub(crate) fn finalize(&mut self, ctx: &Ctx<'_>, stages: &[Stage]) -> Result<(), EngineError> {
        let (dir, spec) = (&self.dir.clone(), self.spec);
        let has = |s: Stage| stages.contains(&s);
        self.t0 = std::time::Instant::now();
        // A killed run may have left temporaries; they are never outputs.
        // Only now: while shards run, a temporary may be another's write.
        fsio::sweep_temporaries(&dir.root)?;
        if has(Stage::Keyframes) || has(Stage::Images) || has(Stage::Bev) || has(Stage::Split) {
            let kf = keyframes::write_final(ctx, dir, spec)?;
            if has(Stage::Images) {
                dump::write_dump(ctx, dir, spec, &kf)?;
            }
            if has(Stage::Split) {
                let boundary = places::load(dir, spec)?;
                let s = split::run(ctx, dir, spec, &boundary, &kf)?;
                self.summary(ctx, s);
            }
        }
        Ok(())
    }

    /// Rebuilds `failed.jsonl` and counts the pairs (after whatever ran).
    pub(crate) fn close(&mut self, ctx: &Ctx<'_>) -> Result<(), EngineError> {
        if !ctx.stopped() && self.dir.root.exists() {
            self.report.failed = self.dir.write_failed_jsonl(ctx)?;
            self.report.to_retry = self.dir.transient_failures()?;
        }
        self.report.kept_pairs = split::count_pairs(ctx, &self.dir).unwrap_or(0);
        Ok(())
    }
}
