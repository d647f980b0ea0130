//! Stage 3: Graph API metadata with MIA's 23 fields, batched.
//!
//! MIA asked for one entity per image point — millions of requests for a
//! city. Here the place is covered by **cells**: boxes searched with
//! the documented `GET /images?bbox=…&fields=…&limit=2000` (plus
//! `start_captured_at` when the pipeline has a `date_filter`). A cell starts
//! as the place's box, is split in four while it is larger than the API
//! accepts (0.01 deg²) or holds more tile points than one answer can carry,
//! and is split again when an answer comes back full (`limit` images:
//! there may be more) or when the Graph API gives up on it ("Query
//! Timeout", HTTP 400: dense areas; a smaller box nearly always succeeds).
//! A cell that still fails after its retries (at the deepest level, or for
//! another transient reason) is recorded in `failed.jsonl` and the stage
//! goes on: its image points are then fetched one by one like any point no
//! search returned, and the next run searches it again. Each answer is
//! cached verbatim under `cache/search/`
//! (cell keys are quadtree paths, so the plan is the same on every run), and
//! a rerun fetches only missing cells.
//!
//! Image points that no search returned (a tile newer than the search
//! index, a point without `captured_at`) are fetched one by one
//! (`cache/entities/`); one that fails for good (deleted, private) goes to
//! `failed.jsonl`. Entities are kept when their position (SfM where there
//! is one, GPS otherwise) lies in the place.
//!
//! Outputs: `cache/entities.json` (what later stages read, every field) and
//! `image_metadata.parquet` (MIA's columns, make/model normalised). MIA's
//! `image_infos_chunked/` checkpoints are replaced by the cell cache.

use std::collections::{BTreeMap, BTreeSet};

use mapit_config::stage::Stage;
use mapit_core::time::year_start_ms;
use mapit_dataset::{tables, TableFile};
use mapit_mapillary::filters::FilterFn;
use mapit_mapillary::graph::{
    classify_error, image_request, image_search_request, parse_image, parse_image_list, ErrorKind,
    ImageEntity, ImageSearch, MIA_IMAGE_FIELDS,
};
use mapit_mapillary::tiles::Bbox;

use super::places::Boundary;
use super::points::KeptPoint;
use crate::config::PlaceSpec;
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::fsio;
use crate::http::{classify_mapillary, HttpError, Response, Service, Verdict};
use crate::state::{parallel_map, read_json, read_json_optional, to_json, PlaceDir};

/// Web Mercator's latitude limit; searches never need more.
const MAX_LAT: f64 = 85.051129;

/// One search box; `key` is its quadtree path (`r`, `r0`, `r03`, …).
#[derive(Debug, Clone)]
struct Cell {
    key: String,
    bbox: Bbox,
    depth: u32,
}

impl Cell {
    fn area(&self) -> f64 {
        (self.bbox.east - self.bbox.west) * (self.bbox.north - self.bbox.south)
    }

    /// South-west, south-east, north-west, north-east.
    fn children(&self) -> [Cell; 4] {
        let b = self.bbox;
        let (mx, my) = ((b.west + b.east) / 2.0, (b.south + b.north) / 2.0);
        let boxes = [
            (b.west, b.south, mx, my),
            (mx, b.south, b.east, my),
            (b.west, my, mx, b.north),
            (mx, my, b.east, b.north),
        ];
        let mut i = 0;
        boxes.map(|(w, s, e, n)| {
            let c = Cell {
                key: format!("{}{i}", self.key),
                bbox: Bbox {
                    west: w,
                    south: s,
                    east: e,
                    north: n,
                },
                depth: self.depth + 1,
            };
            i += 1;
            c
        })
    }

    fn contains(&self, lon: f64, lat: f64) -> bool {
        self.bbox.contains(lon, lat)
    }
}

fn roots(b: &Bbox) -> Vec<Cell> {
    let (s, n) = (b.south.max(-MAX_LAT), b.north.min(MAX_LAT));
    let mk = |key: &str, w: f64, e: f64| Cell {
        key: key.into(),
        bbox: Bbox {
            west: w,
            south: s,
            east: e,
            north: n,
        },
        depth: 0,
    };
    if b.west <= b.east {
        vec![mk("r", b.west, b.east)]
    } else {
        vec![mk("a", b.west, 180.0), mk("b", -180.0, b.east)]
    }
}

/// The leaves to search before any answer is known: split while too large
/// for the API or holding more tile points than fit one answer.
fn plan(ctx: &Ctx<'_>, b: &Bbox, points: &[KeptPoint]) -> Vec<Cell> {
    let m = &ctx.config.metadata;
    let mut leaves = Vec::new();
    let mut stack: Vec<(Cell, Vec<&KeptPoint>)> = roots(b)
        .into_iter()
        .map(|c| {
            let inside = points.iter().filter(|p| c.contains(p.lon, p.lat)).collect();
            (c, inside)
        })
        .collect();
    while let Some((cell, pts)) = stack.pop() {
        let full = pts.len() > m.presplit_points.min(m.search_limit as usize);
        if cell.depth < m.max_depth && (cell.area() > m.max_cell_area_deg2 || full) {
            for child in cell.children() {
                let inside = pts
                    .iter()
                    .copied()
                    .filter(|p| child.contains(p.lon, p.lat))
                    .collect();
                stack.push((child, inside));
            }
        } else {
            leaves.push(cell);
        }
    }
    leaves.sort_by(|a, b| a.key.cmp(&b.key));
    leaves
}

/// `start/end_captured_at` from the pipeline's `date_filter` (a superset:
/// the filter stage applies the exact bounds).
fn date_bounds(ctx: &Ctx<'_>) -> Result<(Option<i64>, Option<i64>), EngineError> {
    if !ctx.config.points.push_down_filters {
        return Ok((None, None));
    }
    let p = ctx.config.pipeline()?;
    let mut bounds = (None, None);
    for f in &p.filters {
        if let FilterFn::Date { from_year, to_year } = f.function {
            bounds.0 = from_year.map(year_start_ms).max(bounds.0);
            bounds.1 = to_year.map(year_start_ms).or(bounds.1);
        }
    }
    Ok(bounds)
}

/// A search answer is data once it parses; a query timeout on a cell that
/// can still be split asks for less instead of the same again.
fn classify_search(can_split: bool) -> impl Fn(&Response) -> Verdict {
    move |r: &Response| match classify_mapillary(r) {
        Verdict::Accept => match parse_image_list(r.status, &r.body) {
            Ok(_) => Verdict::Accept,
            Err(e) => Verdict::Retry(format!("search answer unreadable: {e}")),
        },
        Verdict::Retry(m)
            if can_split && classify_error(r.status, &r.body).kind == ErrorKind::QueryTimeout =>
        {
            Verdict::Shrink(m)
        }
        v => v,
    }
}

/// The failure-record id of a search cell (never an image id: those are
/// digits only).
fn cell_item(cell: &Cell) -> String {
    format!("search-cell-{}", cell.key)
}

fn search(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    cell: &Cell,
    dates: (Option<i64>, Option<i64>),
    can_split: bool,
) -> Result<(Vec<ImageEntity>, bool), EngineError> {
    let path = dir.cache("search").join(format!("{}.json", cell.key));
    if let Some(bytes) = fsio::read_optional(&path)? {
        if let Ok(list) = parse_image_list(200, &bytes) {
            return Ok((list, false));
        }
    }
    let token = ctx.token("metadata")?;
    let s = ImageSearch {
        bbox: Some(cell.bbox),
        start_captured_at_ms: dates.0,
        end_captured_at_ms: dates.1,
        limit: Some(ctx.config.metadata.search_limit),
        ..ImageSearch::default()
    };
    let req =
        image_search_request(&ctx.endpoints(), token, &s, &MIA_IMAGE_FIELDS).map_err(|e| {
            EngineError::Place {
                place: String::new(),
                message: format!("search cell {}: {e}", cell.key),
            }
        })?;
    let resp = ctx.client.get(
        Service::Graph,
        &req.url(),
        &req.headers,
        &classify_search(can_split),
    )?;
    let list = parse_image_list(resp.status, &resp.body).map_err(|e| EngineError::Data {
        path: path.clone(),
        message: e.to_string(),
    })?;
    ctx.write(&path, &resp.body)?;
    Ok((list, true))
}

fn fetch_entity(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    id: &str,
) -> Result<(ImageEntity, bool), EngineError> {
    let path = dir.cache("entities").join(format!("{id}.json"));
    if let Some(bytes) = fsio::read_optional(&path)? {
        if let Ok(e) = parse_image(200, &bytes, Some(id)) {
            return Ok((e, false));
        }
    }
    let token = ctx.token("metadata")?;
    let req = image_request(&ctx.endpoints(), token, id, &MIA_IMAGE_FIELDS).map_err(|e| {
        EngineError::Place {
            place: String::new(),
            message: e.to_string(),
        }
    })?;
    let want = id.to_owned();
    let classify = move |r: &Response| match classify_mapillary(r) {
        Verdict::Accept => match parse_image(r.status, &r.body, Some(&want)) {
            Ok(_) => Verdict::Accept,
            Err(e) => Verdict::Retry(format!("entity unreadable: {e}")),
        },
        v => v,
    };
    let resp = ctx
        .client
        .get(Service::Graph, &req.url(), &req.headers, &classify)?;
    let e = parse_image(resp.status, &resp.body, Some(id)).map_err(|e| EngineError::Data {
        path: path.clone(),
        message: e.to_string(),
    })?;
    ctx.write(&path, &resp.body)?;
    Ok((e, true))
}

/// Where an entity is: SfM position, else GPS.
pub(crate) fn position(e: &ImageEntity) -> Option<(f64, f64)> {
    e.computed_geometry
        .as_ref()
        .and_then(|g| g.lon_lat())
        .or_else(|| e.geometry.as_ref().and_then(|g| g.lon_lat()))
}

/// Runs stage 3; returns its summary line.
pub(crate) fn run(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    b: &Boundary,
) -> Result<String, EngineError> {
    let points: Vec<KeptPoint> =
        read_json_optional(&dir.cache("points_kept.json"))?.ok_or_else(|| EngineError::Place {
            place: spec.name.clone(),
            message: "cache/points_kept.json is missing: run stage 2 (points) first".into(),
        })?;
    fsio::create_dir(&dir.cache("search"))?;
    let dates = date_bounds(ctx)?;
    let mut todo = plan(ctx, &b.bbox, &points);
    ctx.progress
        .begin(&spec.name, Stage::Metadata, todo.len() as u64);
    let mut found: BTreeMap<String, Vec<ImageEntity>> = BTreeMap::new();
    let (mut searched, mut fetched, mut splits) = (0usize, 0usize, 0usize);
    let (mut timeout_splits, mut failed_cells) = (0usize, 0usize);
    let limit = ctx.config.metadata.search_limit as usize;
    let max_depth = ctx.config.metadata.max_depth;
    let mut backoff = 0u32;
    while !todo.is_empty() {
        if backoff > 0 {
            // The API just gave up on queries: let it breathe before the
            // smaller ones.
            ctx.client.pause(backoff);
        }
        let results = parallel_map(&todo, ctx.config.limits.concurrency, ctx.stop, |c| {
            let r = search(ctx, dir, c, dates, c.depth < max_depth);
            ctx.progress.advance(1);
            r
        });
        let mut next = Vec::new();
        let mut timed_out = false;
        for (cell, r) in todo.iter().zip(results) {
            let (list, was_fetched) = match r {
                None => return Err(EngineError::Aborted),
                Some(Ok(r)) => r,
                Some(Err(e)) if e.is_fatal() => return Err(e),
                Some(Err(EngineError::Http(HttpError::TooLarge { .. }))) => {
                    timeout_splits += 1;
                    timed_out = true;
                    next.extend(cell.children());
                    continue;
                }
                Some(Err(e @ EngineError::Http(_))) => {
                    // Given up on for now: the cell's points are fetched one
                    // by one below, and the next run searches it again.
                    failed_cells += 1;
                    let transient = e.is_transient();
                    dir.record_failure(
                        ctx,
                        Stage::Metadata,
                        &cell_item(cell),
                        &e.to_string(),
                        transient,
                    )?;
                    continue;
                }
                Some(Err(e)) => return Err(e),
            };
            dir.clear_failure(ctx, Stage::Metadata, &cell_item(cell))?;
            searched += 1;
            fetched += usize::from(was_fetched);
            if list.len() >= limit && cell.depth < ctx.config.metadata.max_depth {
                splits += 1;
                next.extend(cell.children());
            } else {
                if list.len() >= limit {
                    ctx.note(&format!(
                        "warning: {}: search cell {} is still full at depth {}; images beyond the first {limit} may be missing",
                        spec.name, cell.key, cell.depth
                    ));
                }
                found.insert(cell.key.clone(), list);
            }
        }
        next.sort_by(|a, b| a.key.cmp(&b.key));
        todo = next;
        backoff = if timed_out { backoff + 1 } else { 0 };
    }
    // One entity per id: the first cell (in key order) that returned it.
    let mut by_id: BTreeMap<String, ImageEntity> = BTreeMap::new();
    for list in found.into_values() {
        for e in list {
            by_id.entry(e.id.clone()).or_insert(e);
        }
    }
    let missing: Vec<String> = points
        .iter()
        .map(|p| p.id.clone())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .filter(|id| !by_id.contains_key(id))
        .collect();
    let results = parallel_map(&missing, ctx.config.limits.concurrency, ctx.stop, |id| {
        fetch_entity(ctx, dir, id)
    });
    let mut failed = 0;
    for (id, r) in missing.iter().zip(results) {
        match r {
            None => return Err(EngineError::Aborted),
            Some(Ok((e, was_fetched))) => {
                fetched += usize::from(was_fetched);
                dir.clear_failure(ctx, Stage::Metadata, id)?;
                by_id.insert(id.clone(), e);
            }
            Some(Err(e)) if e.is_fatal() => return Err(e),
            Some(Err(e)) => {
                failed += 1;
                let transient = e.is_transient();
                dir.record_failure(ctx, Stage::Metadata, id, &e.to_string(), transient)?;
            }
        }
    }
    let total = by_id.len();
    let entities: Vec<ImageEntity> = by_id
        .into_values()
        .filter(|e| position(e).is_some_and(|(lon, lat)| b.contains(lon, lat)))
        .collect();
    ctx.write(&dir.cache("entities.json"), &to_json(&entities))?;
    let table = tables::image_metadata(&entities, true).map_err(|e| EngineError::Data {
        path: dir.table(TableFile::ImageMetadata),
        message: e.to_string(),
    })?;
    ctx.write(&dir.table(TableFile::ImageMetadata), &table.to_parquet())?;
    Ok(format!(
        "metadata: {searched} search cells ({splits} split for being full, {timeout_splits} for timing out, {failed_cells} failed for now), {} one by one, {fetched} fetched now, {failed} failed; {} images in the place (of {total} returned)",
        missing.len(),
        entities.len()
    ))
}

/// The entities stage 3 kept.
pub(crate) fn load_entities(
    dir: &PlaceDir,
    spec: &PlaceSpec,
) -> Result<Vec<ImageEntity>, EngineError> {
    let path = dir.cache("entities.json");
    if !path.exists() {
        return Err(EngineError::Place {
            place: spec.name.clone(),
            message: "cache/entities.json is missing: run stage 3 (metadata) first".into(),
        });
    }
    read_json(&path)
}
