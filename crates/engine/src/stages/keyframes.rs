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
//! of leaving a hole (the engine re-runs this stage after stage 6 when that
//! happens).
//!
//! Output: `keyframes.json` (`{"sequences": {seq: [ids in capture order]}}`).

use std::collections::{BTreeMap, BTreeSet};

use mapit_mapillary::graph::ImageEntity;
use mapit_mapillary::keyframes::{
    group_by_sequence, select_keyframes, KeyframeOptions, Metric, NanPolicy,
};
use serde::{Deserialize, Serialize};

use super::filter::load_filtered;
use super::places::Boundary;
use super::Stage;
use crate::config::PlaceSpec;
use crate::state::{read_json, to_json, PlaceDir};
use crate::{Ctx, EngineError};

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
    let filtered = load_filtered(dir, spec)?;
    let lost: BTreeSet<String> = dir.permanent_failures(Stage::Images)?.into_iter().collect();
    let usable: Vec<ImageEntity> = filtered
        .into_iter()
        .filter(|e| !lost.contains(&e.id))
        .collect();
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
    ctx.write(
        &dir.path(mapit_dataset::layout::curate::KEYFRAMES_FILE),
        &to_json(&k),
    )?;
    let n: usize = k.sequences.values().map(Vec::len).sum();
    Ok(format!(
        "keyframes: {n} of {} images in {} sequences ({} m, {}), {} lost downloads skipped, {outside} outside the frame",
        usable.len(),
        k.sequences.len(),
        k.min_dist_m,
        k.metric,
        lost.len()
    ))
}

/// The stored keyframes.
pub(crate) fn load(dir: &PlaceDir, spec: &PlaceSpec) -> Result<Keyframes, EngineError> {
    let path = dir.path(mapit_dataset::layout::curate::KEYFRAMES_FILE);
    if !path.exists() {
        return Err(EngineError::Place {
            place: spec.name.clone(),
            message: "keyframes.json is missing: run stage 5 (keyframes) first".into(),
        });
    }
    read_json(&path)
}
