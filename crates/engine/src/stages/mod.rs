//! The eight stages, one module each, and the loop that takes a place
//! through them.
//!
//! Each stage reads what the previous ones left on disk (never only what is
//! in memory), so any stage can be run alone on a folder an earlier run
//! filled, and a run killed in the middle of a stage picks up where that
//! stage's own checkpoints end.

pub mod bev;
pub mod filter;
pub mod images;
pub mod keyframes;
pub mod metadata;
pub mod places;
pub mod points;
pub mod split;

use std::path::Path;

use crate::config::PlaceSpec;
use crate::state::PlaceDir;
use crate::{fsio, Ctx, EngineError, PlaceReport};

/// One stage of `mapit curate`, in run order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// 1: resolve the boundary (Nominatim), store it once.
    Places,
    /// 2: image points from z14 coverage tiles.
    Points,
    /// 3: Graph metadata, batched by `/images` searches.
    Metadata,
    /// 4: MIA's filter pipeline.
    Filter,
    /// 5: 4 m keyframes from metadata.
    Keyframes,
    /// 6: download, undistort, scale to 512 px.
    Images,
    /// 7: Overpass per z14 tile, BEV masks.
    Bev,
    /// 8: geographically disjoint train/val/test.
    Split,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 8] = [
        Stage::Places,
        Stage::Points,
        Stage::Metadata,
        Stage::Filter,
        Stage::Keyframes,
        Stage::Images,
        Stage::Bev,
        Stage::Split,
    ];

    /// The stage's name, as `--stages` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Places => "places",
            Stage::Points => "points",
            Stage::Metadata => "metadata",
            Stage::Filter => "filter",
            Stage::Keyframes => "keyframes",
            Stage::Images => "images",
            Stage::Bev => "bev",
            Stage::Split => "split",
        }
    }

    /// Its 1-based number.
    pub fn number(self) -> usize {
        self as usize + 1
    }

    /// Parses `--stages`: names or numbers, comma separated, with ranges
    /// (`1-5`, `points-filter`) and `all`.
    pub fn parse_list(s: &str) -> Result<Vec<Stage>, String> {
        let one = |t: &str| -> Result<Stage, String> {
            let t = t.trim();
            Stage::ALL
                .into_iter()
                .find(|st| st.name() == t || t.parse::<usize>().ok() == Some(st.number()))
                .ok_or_else(|| {
                    format!("unknown stage {t:?} (stages: 1-8 or places, points, metadata, filter, keyframes, images, bev, split)")
                })
        };
        let mut out = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            if part == "all" {
                out.extend(Stage::ALL);
            } else if let Some((a, b)) = part.split_once('-') {
                let (a, b) = (one(a)?, one(b)?);
                if a > b {
                    return Err(format!("stage range {part:?} runs backwards"));
                }
                out.extend(Stage::ALL.into_iter().filter(|s| *s >= a && *s <= b));
            } else {
                out.push(one(part)?);
            }
        }
        if out.is_empty() {
            return Err("no stage given".into());
        }
        out.sort();
        out.dedup();
        Ok(out)
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Takes one place through `stages`: the report, and how it ended.
pub(crate) fn run_place(
    ctx: &Ctx<'_>,
    out: &Path,
    spec: &PlaceSpec,
    stages: &[Stage],
) -> (PlaceReport, Result<(), EngineError>) {
    let dir = PlaceDir::new(out.join(spec.dir_name()));
    let mut report = PlaceReport {
        name: spec.name.clone(),
        dir: dir.root.clone(),
        kept_pairs: 0,
        failed: 0,
        summaries: Vec::new(),
        error: None,
    };
    let result = run_stages(ctx, &dir, spec, stages, &mut report);
    // Whatever happened, failed.jsonl reflects the records (unless the run
    // is being stopped: then the next run rebuilds it).
    let mut result = result;
    if !ctx.stopped() && dir.root.exists() {
        match dir.write_failed_jsonl(ctx) {
            Ok(n) => report.failed = n,
            Err(e) if result.is_ok() => result = Err(e),
            Err(_) => {}
        }
    }
    report.kept_pairs = split::count_pairs(&dir).unwrap_or(0);
    if let Err(e) = &result {
        let text = ctx.redactor.apply(&e.to_string());
        ctx.note(&format!("error: {}: {text}", spec.name));
        report.error = Some(text);
    }
    (report, result)
}

fn run_stages(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    stages: &[Stage],
    report: &mut PlaceReport,
) -> Result<(), EngineError> {
    fsio::create_dir(&dir.root)?;
    // A killed run may have left temporaries; they are never outputs.
    fsio::sweep_temporaries(&dir.root)?;
    let has = |s: Stage| stages.contains(&s);
    let mut t0 = std::time::Instant::now();
    let mut summary = |ctx: &Ctx<'_>, line: String| {
        let line = format!(
            "{} ({:.2} s)",
            ctx.redactor.apply(&line),
            t0.elapsed().as_secs_f64()
        );
        t0 = std::time::Instant::now();
        ctx.progress.end(&line);
        report.summaries.push(line);
    };
    if has(Stage::Places) {
        ctx.progress.begin(&spec.name, Stage::Places, 1);
        let s = places::run(ctx, dir, spec)?;
        summary(ctx, s);
    }
    let boundary = places::load(dir, spec)?;
    if has(Stage::Points) {
        let s = points::run(ctx, dir, spec, &boundary)?;
        summary(ctx, s);
    }
    if has(Stage::Metadata) {
        let s = metadata::run(ctx, dir, spec, &boundary)?;
        summary(ctx, s);
    }
    if has(Stage::Filter) {
        let s = filter::run(ctx, dir, spec)?;
        summary(ctx, s);
    }
    // Keyframes and images alternate until no keyframe fails to download
    // for good: a keyframe lost to a permanent download error is replaced
    // by re-running selection without it (MIA left a hole, §6.6).
    let mut rounds = 0;
    loop {
        rounds += 1;
        if has(Stage::Keyframes) {
            let s = keyframes::run(ctx, dir, spec, &boundary)?;
            summary(ctx, s);
        }
        if !has(Stage::Images) {
            break;
        }
        let (s, newly_failed) = images::run(ctx, dir, spec, &boundary)?;
        summary(ctx, s);
        if newly_failed == 0 || !has(Stage::Keyframes) || rounds > 20 {
            break;
        }
    }
    if has(Stage::Images) {
        images::write_dump(ctx, dir, spec)?;
    }
    if has(Stage::Bev) {
        let s = bev::run(ctx, dir, spec)?;
        summary(ctx, s);
    }
    if has(Stage::Split) {
        let s = split::run(ctx, dir, spec, &boundary)?;
        summary(ctx, s);
    }
    Ok(())
}
