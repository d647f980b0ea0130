//! Stage 7: OSM once per z14 tile, and the BEV masks of every kept image.
//!
//! MIA asked Overpass once per image (a 0.001°-rounded box, so the cache
//! rarely hit), cached whatever started with `<?xml` — runtime-error
//! answers included, which then failed forever — and used `/api/map`, whose
//! relations lack members outside the box. Here each z14 tile holding kept images is fetched once, with a
//! margin (`bev.margin_m`, default 120 m: the mask's 79 m half diagonal
//! plus the widest stroke) so images near its edge see everything; by
//! default through `/interpreter` with a query that completes every
//! multipolygon's member ways. An answer is cached (`osm_cache/14_x_y.osm`)
//! only once it parses, and an Overpass runtime-error remark is an error,
//! never data: a timed-out query is asked again after a backoff; one the
//! server ran out of memory for would fail the same way again, so its box
//! is asked for in quarters instead (`14_x_y-0.osm` … `-3`, quartered again
//! up to three times, `MAX_OSM_SPLITS`; an empty `14_x_y.split` marks the split
//! so a rerun does not ask for the whole box again), and the pieces are
//! merged into the tile's data (each element once, in id order — the
//! order of a whole answer).
//!
//! Masks come from `mapit_bev::BevRenderer` with the configured style
//! (`mapit` by default, `mia-2024` selectable): `semantic_masks/<id>.npy`
//! (bool 224×224×9) and `flood_fill/<id>.npy` (uint8 224×224), as MIA's
//! Mapper loader reads them.

use std::collections::{BTreeMap, BTreeSet};

use mapit_bev::{visibility_mask, BevRenderer, Scratch, Style};
use mapit_config::stage::Stage;
use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
use mapit_core::npy::{self, Dtype};
use mapit_core::{BevMask, Pose};
use mapit_dataset::MaskKind;
use mapit_mapillary::tiles::{Bbox, Tile, COVERAGE_ZOOM};

use super::images::{load_views, ViewRecord};
use super::keyframes::Keyframes;
use crate::config::{OverpassMode, PlaceSpec};
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::fsio;
use crate::http::{classify_plain, HttpError, Method, Response, Service, Verdict};
use crate::state::{parallel_map, PlaceDir};

/// The Overpass QL for a box (see [`mapit_osm::overpass::bbox_query`]).
pub fn overpass_query(b: &Bbox) -> String {
    mapit_osm::overpass::bbox_query(b.south, b.west, b.north, b.east)
}

/// A tile's box grown by `margin_m` on every side.
fn padded_bounds(t: Tile, margin_m: f64) -> Bbox {
    let b = t.bounds();
    let lat_c = (b.south + b.north) / 2.0;
    let dlat = margin_m / 111_320.0;
    let dlon = margin_m / (111_320.0 * lat_c.to_radians().cos().max(0.01));
    Bbox {
        west: (b.west - dlon).max(-180.0),
        south: (b.south - dlat).max(-85.06),
        east: (b.east + dlon).min(180.0),
        north: (b.north + dlat).min(85.06),
    }
}

/// How many times a tile's box may be quartered when Overpass cannot
/// afford it (3: pieces down to 1/64 of a padded z14 tile, ≈ 0.06 km²).
pub(crate) const MAX_OSM_SPLITS: u32 = 3;

/// Overpass answers are data only when they parse. A runtime-error remark
/// that the server ran out of memory asks for a smaller box; any other
/// (a timeout: the server was busy) is retried.
fn classify_osm(r: &Response) -> Verdict {
    use mapit_osm::overpass::{remark_kind, RemarkKind};
    match classify_plain(r) {
        Verdict::Accept => match mapit_osm::read_any(&r.body) {
            Ok(_) => Verdict::Accept,
            Err(mapit_osm::OsmError::OverpassRemark(remark)) => match remark_kind(&remark) {
                RemarkKind::TooLarge => Verdict::Shrink(remark),
                RemarkKind::TimedOut | RemarkKind::Other => Verdict::Retry(remark),
            },
            Err(e) => Verdict::Retry(format!("Overpass answer is not usable OSM data: {e}")),
        },
        v => v,
    }
}

fn load_osm(ctx: &Ctx<'_>, dir: &PlaceDir, tile: Tile) -> Result<mapit_osm::OsmData, EngineError> {
    let key = format!("{}_{}_{}", tile.z, tile.x, tile.y);
    load_box(
        ctx,
        dir,
        &key,
        padded_bounds(tile, ctx.config.bev.margin_m),
        0,
    )
}

/// The OSM of box `b`, cached as `osm_cache/{key}.osm`, or merged from its
/// quarters' when Overpass could not afford it whole.
fn load_box(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    key: &str,
    b: Bbox,
    depth: u32,
) -> Result<mapit_osm::OsmData, EngineError> {
    let cache = dir.osm_cache();
    let path = cache.join(format!("{key}.osm"));
    let marker = cache.join(format!("{key}.split"));
    if !ctx.exists(&marker) {
        if let Some(bytes) = ctx.read_optional(&path)? {
            if let Ok(d) = mapit_osm::read_any(&bytes) {
                return Ok(d);
            }
        }
        match fetch_box(ctx, &b) {
            Ok(body) => {
                let data = mapit_osm::read_any(&body).map_err(|e| EngineError::Data {
                    path: path.clone(),
                    message: e.to_string(),
                })?;
                fsio::create_dir(&cache)?;
                ctx.write(&path, &body)?;
                return Ok(data);
            }
            Err(HttpError::TooLarge { reason, .. }) if depth < MAX_OSM_SPLITS => {
                ctx.note(&format!(
                    "OSM box {key} is too large for Overpass ({reason}): asking for it in quarters"
                ));
                fsio::create_dir(&cache)?;
                ctx.write(&marker, b"")?;
            }
            Err(e) => return Err(e.into()),
        }
    }
    let mut parts = Vec::with_capacity(4);
    for (i, q) in quarters(&b).into_iter().enumerate() {
        parts.push(load_box(ctx, dir, &format!("{key}-{i}"), q, depth + 1)?);
    }
    Ok(mapit_osm::OsmData::merge(parts))
}

/// `b` cut in four at its middle (west-south, east-south, west-north,
/// east-north): together exactly `b`, so every element a query for `b`
/// selects is selected by a query for one of them.
fn quarters(b: &Bbox) -> [Bbox; 4] {
    let (mx, my) = ((b.west + b.east) / 2.0, (b.south + b.north) / 2.0);
    let q = |west, south, east, north| Bbox {
        west,
        south,
        east,
        north,
    };
    [
        q(b.west, b.south, mx, my),
        q(mx, b.south, b.east, my),
        q(b.west, my, mx, b.north),
        q(mx, my, b.east, b.north),
    ]
}

/// One Overpass request for box `b`; the body of a usable answer.
fn fetch_box(ctx: &Ctx<'_>, b: &Bbox) -> Result<Vec<u8>, HttpError> {
    let base = ctx.config.services.overpass.trim_end_matches('/');
    let resp = match ctx.config.bev.overpass_mode {
        OverpassMode::Interpreter => {
            let body = mapit_osm::overpass::form_body(&overpass_query(b));
            ctx.client.request(
                Service::Overpass,
                Method::PostForm(body.as_bytes()),
                &format!("{base}/interpreter"),
                &[],
                &classify_osm,
            )?
        }
        OverpassMode::Map => ctx.client.get(
            Service::Overpass,
            &format!(
                "{base}/map?bbox={:.7},{:.7},{:.7},{:.7}",
                b.west, b.south, b.east, b.north
            ),
            &[],
            &classify_osm,
        )?,
    };
    Ok(resp.body)
}

fn load_style(spec: &str) -> Result<Style, EngineError> {
    Style::load(spec, |p| std::fs::read_to_string(p)).map_err(|e| EngineError::Place {
        place: String::new(),
        message: e.to_string(),
    })
}

fn render_one(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    renderer: &BevRenderer,
    v: &ViewRecord,
    scratch: &mut Scratch,
    mask: &mut BevMask,
) -> Result<(), EngineError> {
    let pose = Pose {
        id: v.id.clone(),
        lat: v.lat,
        lon: v.lon,
        heading: v.heading,
    };
    renderer
        .render_into(&pose, scratch, mask)
        .map_err(|e| EngineError::Place {
            place: String::new(),
            message: e.to_string(),
        })?;
    let vis = visibility_mask(mask, renderer.style().visibility_seed);
    let sem_header = npy::header(Dtype::Bool, &[MASK_SIZE, MASK_SIZE, NUM_CLASSES]);
    ctx.write_parts(&dir.semantic(&v.id), &[&sem_header, mask.as_bytes()])?;
    let flood_header = npy::header(Dtype::U8, &[MASK_SIZE, MASK_SIZE]);
    ctx.write_parts(&dir.flood(&v.id), &[&flood_header, &vis.data])?;
    Ok(())
}

/// Runs stage 7 for the downloaded keyframes of `kf` that stand in
/// `tiles`; returns its summary line.
pub(crate) fn run(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    kf: &Keyframes,
    tiles: &BTreeSet<Tile>,
) -> Result<String, EngineError> {
    let views: Vec<ViewRecord> = load_views(ctx, dir, kf)?
        .into_values()
        .flatten()
        .filter(|v| Tile::containing(v.lon, v.lat, COVERAGE_ZOOM).is_ok_and(|t| tiles.contains(&t)))
        .collect();
    let style = load_style(&ctx.config.bev.style)?;
    fsio::create_dir(&dir.mask_dir(MaskKind::Semantic))?;
    fsio::create_dir(&dir.mask_dir(MaskKind::Visibility))?;
    let mut by_tile: BTreeMap<Tile, Vec<&ViewRecord>> = BTreeMap::new();
    for v in &views {
        match Tile::containing(v.lon, v.lat, COVERAGE_ZOOM) {
            Ok(t) => by_tile.entry(t).or_default().push(v),
            Err(e) => dir.record_failure(ctx, Stage::Bev, &v.id, &e.to_string(), false)?,
        }
    }
    ctx.progress
        .begin(&spec.name, Stage::Bev, views.len() as u64);
    let (mut rendered, mut already, mut failed, mut fetched_tiles) = (0, 0, 0, 0);
    for (tile, vs) in &by_tile {
        let todo: Vec<&ViewRecord> = vs
            .iter()
            .copied()
            .filter(|v| !(ctx.exists(&dir.semantic(&v.id)) && ctx.exists(&dir.flood(&v.id))))
            .collect();
        already += vs.len() - todo.len();
        ctx.progress.advance((vs.len() - todo.len()) as u64);
        if todo.is_empty() {
            continue;
        }
        let data = match load_osm(ctx, dir, *tile) {
            Ok(d) => d,
            Err(e) if e.is_fatal() => return Err(e),
            Err(e) => {
                let transient = e.is_transient();
                for v in &todo {
                    failed += 1;
                    dir.record_failure(
                        ctx,
                        Stage::Bev,
                        &v.id,
                        &format!("OSM of tile {}: {e}", tile.key()),
                        transient,
                    )?;
                }
                ctx.progress.advance(todo.len() as u64);
                continue;
            }
        };
        fetched_tiles += 1;
        let renderer = match BevRenderer::new(&data, style.clone(), None) {
            Ok(r) => r,
            Err(e) => {
                for v in &todo {
                    failed += 1;
                    dir.record_failure(
                        ctx,
                        Stage::Bev,
                        &v.id,
                        &format!("OSM of tile {}: {e}", tile.key()),
                        false,
                    )?;
                }
                ctx.progress.advance(todo.len() as u64);
                continue;
            }
        };
        drop(data);
        let workers = ctx
            .config
            .limits
            .concurrency
            .min(std::thread::available_parallelism().map_or(1, |n| n.get()));
        let results = parallel_map(&todo, workers, ctx.stop, |v| {
            let mut scratch = Scratch::default();
            let mut mask = BevMask::new();
            let r = render_one(ctx, dir, &renderer, v, &mut scratch, &mut mask);
            ctx.progress.advance(1);
            r
        });
        for (v, r) in todo.iter().zip(results) {
            match r {
                None => return Err(EngineError::Aborted),
                Some(Ok(())) => {
                    rendered += 1;
                    dir.clear_failure(ctx, Stage::Bev, &v.id)?;
                }
                Some(Err(e)) if e.is_fatal() => return Err(e),
                Some(Err(e)) => {
                    failed += 1;
                    dir.record_failure(ctx, Stage::Bev, &v.id, &e.to_string(), false)?;
                }
            }
        }
    }
    Ok(format!(
        "bev: {} images in {} z14 tiles ({fetched_tiles} loaded): {rendered} rendered, {already} already there, {failed} failed (style {})",
        views.len(),
        by_tile.len(),
        style.name
    ))
}
