//! Stage 2: image points from the z14 coverage tiles (`mly1_public`,
//! layer `image`).
//!
//! Differences from MIA, each a fix: for a shape only the tiles the outline
//! touches are fetched, and for boxes the points are clipped
//! to the box; raw tiles are cached (`cache/tiles/`), so a rerun
//! fetches only the missing ones; a bad token stops the run instead
//! of being retried; and the filters that read only tile properties
//! (`captured_at`, `is_pano`) run here, before any metadata request.
//! A point whose tile lacks the property is kept for the metadata stage to
//! judge.
//!
//! Outputs: `image_points.parquet` (every unique point of the place, MIA's
//! columns) and `cache/points_kept.json` (the ids and positions that
//! survive the pushed-down filters, which the metadata stage plans with).

use std::sync::atomic::Ordering;

use mapit_config::stage::Stage;
use mapit_dataset::{tables, TableFile};
use mapit_mapillary::filters::{Cell, Column, Columns, FilterFn, Pipeline};
use mapit_mapillary::mvt::{dedup_image_points, ImagePoint, ImagePoints};
use mapit_mapillary::request::{coverage_tile, TileAuth, Token};
use mapit_mapillary::tiles::{self, Tile, COVERAGE_ZOOM};
use serde::{Deserialize, Serialize};

use super::places::Boundary;
use crate::config::PlaceSpec;
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::fsio;
use crate::http::{classify_mapillary, HttpError, Response, Service, Verdict};
use crate::state::{parallel_map, to_json, PlaceDir};

/// A point that survived stage 2, as the metadata stage needs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct KeptPoint {
    pub(crate) id: String,
    pub(crate) lon: f64,
    pub(crate) lat: f64,
}

/// How far a box edge may lie past a tile edge without pulling in the
/// next row or column of tiles: Nominatim writes boxes with 7 decimals, so
/// a place that ends on a tile edge ends up to 0.5e-7° beyond it; a sliver
/// that thin (about 1 cm) cannot hold a point of its own at the tiles'
/// 0.6 m quantisation.
const EDGE_TOLERANCE_DEG: f64 = 1.5e-7;

/// The z14 tiles of a place.
pub(crate) fn place_tiles(b: &Boundary) -> Result<Vec<Tile>, tiles::TileError> {
    let mut t = match &b.polygons {
        Some(p) => tiles::tiles_in_polygons(p, COVERAGE_ZOOM)?,
        None => {
            let bb = b.bbox;
            let shrunk = tiles::Bbox::new(
                bb.west + EDGE_TOLERANCE_DEG,
                bb.south + EDGE_TOLERANCE_DEG,
                bb.east - EDGE_TOLERANCE_DEG,
                bb.north - EDGE_TOLERANCE_DEG,
            );
            match shrunk {
                Ok(s) if (s.west <= s.east) == (bb.west <= bb.east) => {
                    tiles::tiles_in_bbox(&s, COVERAGE_ZOOM)?
                }
                _ => tiles::tiles_in_bbox(&bb, COVERAGE_ZOOM)?,
            }
        }
    };
    t.sort();
    t.dedup();
    Ok(t)
}

/// The pipeline's filters that read only tile properties, for pushdown.
pub(crate) fn tile_filters(p: &Pipeline) -> Vec<FilterFn> {
    p.filters
        .iter()
        .map(|f| &f.function)
        .filter(|f| match f {
            FilterFn::Date { .. } => true,
            FilterFn::ValueRange { key, .. } | FilterFn::ValueInList { key, .. } => {
                matches!(key, Column::CapturedAt | Column::IsPano)
            }
            _ => false,
        })
        .cloned()
        .collect()
}

fn filter_column(f: &FilterFn) -> Column {
    match f {
        FilterFn::ValueRange { key, .. } | FilterFn::ValueInList { key, .. } => *key,
        _ => Column::CapturedAt,
    }
}

/// Whether a point passes the pushed-down filters; a missing property
/// passes (the metadata decides).
fn passes(p: &ImagePoint, filters: &[FilterFn], drop_panoramas: bool) -> bool {
    if drop_panoramas && p.is_pano == Some(true) {
        return false;
    }
    filters
        .iter()
        .all(|f| p.column(filter_column(f)) == Cell::Missing || f.keep(p))
}

/// Tile bytes are data only if they decode: a body cut short or mangled on
/// the way is retried, never cached. A 401/403 to the header form is a
/// plain failure, not the end of the run: the query form may still work.
fn classify_tile(tile: Tile, auth: TileAuth) -> impl Fn(&Response) -> Verdict {
    move |r: &Response| match classify_mapillary(r) {
        Verdict::Accept => match ImagePoints::from_tile_bytes(&r.body, tile) {
            Ok(_) => Verdict::Accept,
            Err(e) => Verdict::Retry(format!("tile {tile} does not decode: {e}")),
        },
        Verdict::Fatal(why) if auth == TileAuth::Header && matches!(r.status, 401 | 403) => {
            Verdict::Fail(why)
        }
        v => v,
    }
}

/// One tile request. Errors name the URL without the token, whichever
/// form carried it.
fn fetch_tile(
    ctx: &Ctx<'_>,
    token: &Token,
    tile: Tile,
    auth: TileAuth,
) -> Result<Response, EngineError> {
    let req =
        coverage_tile(&ctx.endpoints(), token, tile, auth).map_err(|e| EngineError::Place {
            place: String::new(),
            message: e.to_string(),
        })?;
    ctx.client
        .get(
            Service::Tiles,
            req.url_to_send().expose(),
            &req.headers,
            &classify_tile(tile, auth),
        )
        .map_err(|e: HttpError| EngineError::Http(e.with_url(&req.url())))
}

fn tile_cache(dir: &PlaceDir, t: Tile) -> std::path::PathBuf {
    dir.cache("tiles")
        .join(format!("{}_{}_{}.mvt", t.z, t.x, t.y))
}

/// Fetches (or reads from the cache) one tile and decodes its points.
fn tile_points(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    tile: Tile,
) -> Result<(ImagePoints, bool), EngineError> {
    let path = tile_cache(dir, tile);
    if let Some(bytes) = fsio::read_optional(&path)? {
        if let Ok(p) = ImagePoints::from_tile_bytes(&bytes, tile) {
            return Ok((p, false));
        }
        // Not ours (we cache only tiles that decode): fetch it again.
    }
    let token = ctx.token("points")?;
    ctx.tiles.spend()?;
    let query = ctx.tile_query.load(Ordering::Relaxed);
    let auth = if query {
        TileAuth::Query
    } else {
        TileAuth::Header
    };
    let resp = match fetch_tile(ctx, token, tile, auth) {
        // The tile server refused the header: ask again with the token in
        // the query, the form Mapillary documents for tiles, and keep that
        // for the rest of the run. A refusal of that too is the token's.
        Err(EngineError::Http(e)) if !query && matches!(e.status(), Some(401 | 403)) => {
            let r = fetch_tile(ctx, token, tile, TileAuth::Query)?;
            if !ctx.tile_query.swap(true, Ordering::SeqCst) {
                ctx.note(&format!(
                    "coverage tiles refused the Authorization header ({e}); the token goes in \
                     ?access_token= for the rest of the run"
                ));
            }
            r
        }
        r => r?,
    };
    let points = ImagePoints::from_tile_bytes(&resp.body, tile).map_err(|e| EngineError::Data {
        path: path.clone(),
        message: e.to_string(),
    })?;
    ctx.write(&path, &resp.body)?;
    Ok((points, true))
}

/// Runs stage 2; returns its summary line.
pub(crate) fn run(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    b: &Boundary,
) -> Result<String, EngineError> {
    let tiles = place_tiles(b).map_err(|e| EngineError::Place {
        place: spec.name.clone(),
        message: format!("tiles: {e}"),
    })?;
    fsio::create_dir(&dir.cache("tiles"))?;
    ctx.progress
        .begin(&spec.name, Stage::Points, tiles.len() as u64);
    // Decoding a city's tiles again is the slow part of a rerun; a stamp of
    // the inputs (tiles and pushed-down filters) written after the outputs
    // says the outputs are current.
    let filters = if ctx.config.points.push_down_filters {
        tile_filters(&ctx.config.pipeline()?)
    } else {
        Vec::new()
    };
    let stamp = serde_json::json!({
        "tiles": tiles.iter().map(|t| t.key()).collect::<Vec<_>>(),
        "filters": format!("{filters:?}"),
        "drop_panoramas": ctx.config.points.drop_panoramas,
        "bbox": [b.bbox.west, b.bbox.south, b.bbox.east, b.bbox.north],
    });
    let stamp_path = dir.cache("points_stamp.json");
    let outputs_there =
        dir.table(TableFile::ImagePoints).exists() && dir.cache("points_kept.json").exists();
    if outputs_there && dir.failures(Stage::Points)?.is_empty() {
        if let Some(old) = crate::state::read_json_optional::<serde_json::Value>(&stamp_path)? {
            if old == stamp {
                ctx.progress.advance(tiles.len() as u64);
                return Ok(format!("points: {} tiles, outputs current", tiles.len()));
            }
        }
    }
    let results = parallel_map(&tiles, ctx.config.limits.concurrency, ctx.stop, |&t| {
        let r = tile_points(ctx, dir, t);
        ctx.progress.advance(1);
        r
    });
    let mut all = Vec::new();
    let (mut fetched, mut rejected, mut failed) = (0usize, 0usize, 0usize);
    for (tile, r) in tiles.iter().zip(results) {
        match r {
            None => return Err(EngineError::Aborted),
            Some(Ok((p, was_fetched))) => {
                fetched += usize::from(was_fetched);
                rejected += p.rejected.len();
                all.extend(p.points);
                dir.clear_failure(ctx, Stage::Points, &tile.key())?;
            }
            Some(Err(e)) if e.is_fatal() => return Err(e),
            Some(Err(e)) => {
                failed += 1;
                let transient = e.is_transient();
                dir.record_failure(ctx, Stage::Points, &tile.key(), &e.to_string(), transient)?;
            }
        }
    }
    let decoded = all.len();
    let inside: Vec<ImagePoint> = all
        .into_iter()
        .filter(|p| b.contains(p.lon, p.lat))
        .collect();
    let clipped = decoded - inside.len();
    let unique = dedup_image_points(inside);
    let duplicates = decoded - clipped - unique.len();
    let table = tables::image_points(&unique).map_err(|e| EngineError::Data {
        path: dir.table(TableFile::ImagePoints),
        message: e.to_string(),
    })?;
    ctx.write(&dir.table(TableFile::ImagePoints), &table.to_parquet())?;
    let mut kept: Vec<KeptPoint> = unique
        .iter()
        .filter(|p| passes(p, &filters, ctx.config.points.drop_panoramas))
        .map(|p| KeptPoint {
            id: p.id.clone(),
            lon: p.lon,
            lat: p.lat,
        })
        .collect();
    kept.sort_by(|a, b| a.id.cmp(&b.id));
    ctx.write(&dir.cache("points_kept.json"), &to_json(&kept))?;
    if failed == 0 {
        ctx.write(&stamp_path, &to_json(&stamp))?;
    }
    Ok(format!(
        "points: {} tiles ({} fetched, {} failed), {} points decoded ({} without a usable id), {} outside the place, {} duplicates, {} unique, {} pass the tile-property filters",
        tiles.len(),
        fetched,
        failed,
        decoded + rejected,
        rejected,
        clipped,
        duplicates,
        unique.len(),
        kept.len()
    ))
}
