//! Stage 5: MIA's 4 m keyframes, chosen from metadata before any download
//! (MIA downloaded every image first and thinned afterwards).
//!
//! Per sequence (sequence-id order, capture-time order inside), positions
//! are the SfM centres in the place's topocentric frame, and a keyframe is
//! taken each time the path since the last one reaches `min_dist_m`.
//! Deviations: the step is horizontal by default (MIA's 3-D step counted
//! SfM altitude noise; `metric = "3d"` restores it); a position
//! outside the 50 km frame drops that image (recorded in `failed.jsonl`),
//! not its whole sequence; and images whose download failed for good are
//! left out before selecting, so the next image takes their place instead
//! of leaving a hole.
//!
//! That last point is where sharding shapes the design (docs/scale.md): a
//! shard owns the z14 tiles it downloads and renders, and a keyframe lost
//! in one tile must not move keyframes in a tile another shard owns. So the
//! selection is made once, from metadata only, and a lost keyframe is
//! replaced by the nearest image of its sequence between its neighbouring
//! keyframes *in the same tile* (`with_replacements`); every keyframe
//! after it stays where it was. MIA re-selected nothing (it left a hole).
//!
//! Outputs: `cache/keyframes_selected.json` (the selection, written by the
//! set-up) and, once the downloads are done, `keyframes.json`
//! (`{"sequences": {seq: [ids in capture order]}}`, the selection with its
//! replacements: what the dataset holds).

use std::collections::{BTreeMap, BTreeSet};

use mapit_mapillary::graph::ImageEntity;
use mapit_mapillary::keyframes::{
    group_by_sequence, select_keyframes, KeyframeOptions, Metric, NanPolicy,
};
use serde::{Deserialize, Serialize};

use mapit_config::stage::Stage;
use mapit_mapillary::pair::PairPose;
use mapit_mapillary::tiles::{Tile, COVERAGE_ZOOM};

use super::filter::load_filtered;
use super::places::Boundary;
use crate::config::PlaceSpec;
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::state::{read_json, to_json, PlaceDir};

/// `keyframes.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Keyframes {
    /// Path length between keyframes, m.
    pub(crate) min_dist_m: f64,
    /// `horizontal` or `3d`.
    pub(crate) metric: String,
    /// Keyframe ids per sequence, in capture order.
    pub(crate) sequences: BTreeMap<String, Vec<String>>,
}

impl Keyframes {
    pub(crate) fn ids(&self) -> BTreeSet<&str> {
        self.sequences
            .values()
            .flatten()
            .map(String::as_str)
            .collect()
    }
}

/// Runs stage 5; returns its summary line.
pub(crate) fn run(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    b: &Boundary,
) -> Result<String, EngineError> {
    let usable = load_filtered(dir, spec)?;
    ctx.progress
        .begin(&spec.name, Stage::Keyframes, usable.len() as u64);
    let projection = b.projection();
    let opts = KeyframeOptions {
        min_dist: ctx.config.keyframes.min_dist_m,
        metric: ctx.config.keyframes.metric,
        nan: NanPolicy::Skip,
    };
    let mut sequences = BTreeMap::new();
    let mut outside = 0;
    for (seq, idx) in group_by_sequence(&usable) {
        let mut ids = Vec::new();
        let mut positions = Vec::new();
        for &i in &idx {
            let e = &usable[i];
            let pos = super::metadata::position(e);
            let alt = e.computed_altitude.filter(|a| a.is_finite());
            let p = match (
                e.computed_geometry
                    .as_ref()
                    .and_then(|g| g.lon_lat())
                    .or(pos),
                alt,
            ) {
                (Some((lon, lat)), Some(alt)) => projection.project(lat, lon, alt),
                (Some((lon, lat)), None) => {
                    projection.project(lat, lon, 0.0).map(|_| [f64::NAN; 3])
                }
                _ => Ok([f64::NAN; 3]),
            };
            match p {
                Ok(p) => {
                    ids.push(e.id.clone());
                    positions.push(p);
                }
                Err(err) => {
                    outside += 1;
                    dir.record_failure(ctx, Stage::Keyframes, &e.id, &err.to_string(), false)?;
                }
            }
        }
        let keep = select_keyframes(&positions, &opts);
        if !keep.is_empty() {
            sequences.insert(
                seq.to_owned(),
                keep.into_iter().map(|i| ids[i].clone()).collect::<Vec<_>>(),
            );
        }
    }
    ctx.progress.advance(usable.len() as u64);
    let k = Keyframes {
        min_dist_m: opts.min_dist,
        metric: match opts.metric {
            Metric::Horizontal => "horizontal".into(),
            Metric::Euclidean3d => "3d".into(),
        },
        sequences,
    };
    ctx.write(&selected_path(dir), &to_json(&k))?;
    let n: usize = k.sequences.values().map(Vec::len).sum();
    Ok(format!(
        "keyframes: {n} of {} images in {} sequences ({} m, {}), {outside} outside the frame",
        usable.len(),
        k.sequences.len(),
        k.min_dist_m,
        k.metric,
    ))
}

fn selected_path(dir: &PlaceDir) -> std::path::PathBuf {
    dir.cache("keyframes_selected.json")
}

/// The selection stage 5 made (before any download).
pub(crate) fn load_selected(dir: &PlaceDir, spec: &PlaceSpec) -> Result<Keyframes, EngineError> {
    let path = selected_path(dir);
    if !path.exists() {
        return Err(EngineError::Place {
            place: spec.name.clone(),
            message: "cache/keyframes_selected.json is missing: run stage 5 (keyframes) first"
                .into(),
        });
    }
    read_json(&path)
}

/// The z14 tile an image's pair stands in: the unit a shard owns (the BEV
/// stage fetches OSM by the same tile). `None` for an image without a
/// usable position (it fails in stage 6 whoever owns it).
pub(crate) fn unit_tile(e: &ImageEntity) -> Option<Tile> {
    let (lon, lat) = PairPose::from_entity(e)
        .ok()
        .map(|p| (p.lon, p.lat))
        .or_else(|| super::metadata::position(e))?;
    Tile::containing(lon, lat, COVERAGE_ZOOM).ok()
}

/// The selection with every keyframe in `lost` replaced: by the image of
/// the same sequence nearest to it in capture order (the later one first
/// at equal distance), strictly between its neighbouring keyframes, in the
/// same z14 tile, neither lost nor already a keyframe; or by nothing when
/// no image qualifies. Keyframes that are not lost never move, so the
/// result in one tile depends only on the losses in that tile.
pub(crate) fn with_replacements(
    selected: &Keyframes,
    filtered: &[ImageEntity],
    lost: &BTreeSet<String>,
) -> Keyframes {
    let groups = group_by_sequence(filtered);
    let mut sequences = BTreeMap::new();
    for (seq, kfs) in &selected.sequences {
        if !kfs.iter().any(|id| lost.contains(id)) {
            sequences.insert(seq.clone(), kfs.clone());
            continue;
        }
        let order: Vec<&ImageEntity> = groups
            .get(seq.as_str())
            .map(|idx| idx.iter().map(|&i| &filtered[i]).collect())
            .unwrap_or_default();
        let pos: BTreeMap<&str, usize> = order
            .iter()
            .enumerate()
            .map(|(i, e)| (e.id.as_str(), i))
            .collect();
        let mut taken: BTreeSet<&str> = kfs.iter().map(String::as_str).collect();
        let mut chosen: Vec<(usize, String)> = Vec::new();
        for (j, x) in kfs.iter().enumerate() {
            let Some(&px) = pos.get(x.as_str()) else {
                continue;
            };
            if !lost.contains(x) {
                chosen.push((px, x.clone()));
                continue;
            }
            let lo = j
                .checked_sub(1)
                .and_then(|k| pos.get(kfs[k].as_str()).copied());
            let hi = kfs.get(j + 1).and_then(|k| pos.get(k.as_str()).copied());
            let tile = unit_tile(order[px]);
            let ok = |i: usize| {
                let c = order[i];
                !lost.contains(&c.id) && !taken.contains(c.id.as_str()) && unit_tile(c) == tile
            };
            let mut pick = None;
            for d in 1..order.len() {
                let after = px + d;
                let after_in = after < order.len() && hi.is_none_or(|h| after < h);
                let before_in = px >= d && lo.is_none_or(|l| px - d > l);
                if !after_in && !before_in {
                    break;
                }
                if after_in && ok(after) {
                    pick = Some(after);
                    break;
                }
                if before_in && ok(px - d) {
                    pick = Some(px - d);
                    break;
                }
            }
            if let Some(i) = pick {
                taken.insert(order[i].id.as_str());
                chosen.push((i, order[i].id.clone()));
            }
        }
        chosen.sort();
        if !chosen.is_empty() {
            sequences.insert(seq.clone(), chosen.into_iter().map(|(_, id)| id).collect());
        }
    }
    Keyframes {
        min_dist_m: selected.min_dist_m,
        metric: selected.metric.clone(),
        sequences,
    }
}

/// The keyframes of `kf` whose pair stands in one of `tiles`.
pub(crate) fn restrict(
    kf: &Keyframes,
    filtered: &[ImageEntity],
    tiles: &BTreeSet<Tile>,
) -> Keyframes {
    let by_id: BTreeMap<&str, &ImageEntity> = filtered.iter().map(|e| (e.id.as_str(), e)).collect();
    let mine = |id: &String| {
        by_id
            .get(id.as_str())
            .and_then(|e| unit_tile(e))
            .is_some_and(|t| tiles.contains(&t))
    };
    Keyframes {
        min_dist_m: kf.min_dist_m,
        metric: kf.metric.clone(),
        sequences: kf
            .sequences
            .iter()
            .map(|(s, ids)| {
                (
                    s.clone(),
                    ids.iter()
                        .filter(|id| mine(id))
                        .cloned()
                        .collect::<Vec<_>>(),
                )
            })
            .filter(|(_, ids)| !ids.is_empty())
            .collect(),
    }
}

/// The keyframes the dataset holds: the selection with the replacements
/// of every download lost for good (see [`with_replacements`]).
pub(crate) fn current(dir: &PlaceDir, spec: &PlaceSpec) -> Result<Keyframes, EngineError> {
    let selected = load_selected(dir, spec)?;
    let filtered = load_filtered(dir, spec)?;
    let lost: BTreeSet<String> = dir.permanent_failures(Stage::Images)?.into_iter().collect();
    Ok(with_replacements(&selected, &filtered, &lost))
}

/// Writes `keyframes.json`: [`current`], once the downloads are done.
pub(crate) fn write_final(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
) -> Result<Keyframes, EngineError> {
    let k = current(dir, spec)?;
    ctx.write(
        &dir.path(mapit_dataset::layout::curate::KEYFRAMES_FILE),
        &to_json(&k),
    )?;
    Ok(k)
}
