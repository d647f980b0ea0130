//! Stage 8: a geographically disjoint train/val/test split in MIA's format,
//! `{stage: {scene: [ids]}}` (ids as JSON integers: MIA's loader compares
//! `int(view_name.rsplit("_", 1)[0])` with them).
//!
//! Pairs are grouped into square blocks (`split.block_m`) of the place's
//! metric frame; whole blocks go to one split, in a seeded order, each to
//! the split furthest below its target share (80/10/10 by image count).
//! Blocks alone do not keep masks apart — two images on either side of a
//! block edge see the same street — so an image closer than twice
//! `split.buffer_m` (the mask's half diagonal: 79 m) to an image of a rarer
//! split is left out of the file (test beats val beats train). Any two
//! images of different splits are then far enough apart that their masks
//! cannot overlap.
//!
//! Outputs: `split.json` per place and `splits.json` for all places at the
//! dataset root (the file to pass as MIA's `data.split`).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use serde_json::{json, Value};

use super::images::load_views;
use super::places::Boundary;
use super::Stage;
use crate::config::PlaceSpec;
use crate::state::{read_json_optional, to_json, PlaceDir};
use crate::{fsio, Ctx, EngineError};

/// The split names, in MIA's order.
pub const SPLITS: [&str; 3] = ["train", "val", "test"];

fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Assigns each point (east, north in metres) a split index, or `None`
/// when it is left out by the buffer. Deterministic in its inputs.
pub fn assign(
    points: &[[f64; 2]],
    fractions: [f64; 3],
    block_m: f64,
    buffer_m: f64,
    seed: u64,
) -> Vec<Option<usize>> {
    let block = |p: &[f64; 2]| {
        (
            (p[0] / block_m).floor() as i64,
            (p[1] / block_m).floor() as i64,
        )
    };
    let mut blocks: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
    for (i, p) in points.iter().enumerate() {
        blocks.entry(block(p)).or_default().push(i);
    }
    let mut order: Vec<(u64, (i64, i64))> = blocks
        .keys()
        .map(|&(x, y)| (mix(mix(seed ^ x as u64).wrapping_add(y as u64)), (x, y)))
        .collect();
    order.sort();
    let total = points.len() as f64;
    let mut assigned = [0usize; 3];
    let mut split_of_block = BTreeMap::new();
    for (_, key) in order {
        let n = blocks[&key].len();
        let best = (0..3)
            .filter(|&s| fractions[s] > 0.0)
            .max_by(|&a, &b| {
                let da = fractions[a] * total - assigned[a] as f64;
                let db = fractions[b] * total - assigned[b] as f64;
                da.total_cmp(&db).then(b.cmp(&a))
            })
            .unwrap_or(0);
        assigned[best] += n;
        split_of_block.insert(key, best);
    }
    let split: Vec<usize> = points.iter().map(|p| split_of_block[&block(p)]).collect();
    // Buffer: a grid of cells of the conflict distance finds neighbours.
    let d = 2.0 * buffer_m;
    if d <= 0.0 {
        return split.into_iter().map(Some).collect();
    }
    let cell = |p: &[f64; 2]| ((p[0] / d).floor() as i64, (p[1] / d).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in points.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i);
    }
    // Rarer splits win: val and test keep their images, train yields.
    let rank = |s: usize| match s {
        2 => 2,
        1 => 1,
        _ => 0,
    };
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (cx, cy) = cell(p);
            let conflict = (-1..=1).any(|dx| {
                (-1..=1).any(|dy| {
                    grid.get(&(cx + dx, cy + dy)).is_some_and(|js| {
                        js.iter().any(|&j| {
                            let q = &points[j];
                            split[j] != split[i]
                                && rank(split[j]) > rank(split[i])
                                && ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() < d
                        })
                    })
                })
            });
            (!conflict).then_some(split[i])
        })
        .collect()
}

/// Ids with an image and both masks.
pub(crate) fn pair_ids(dir: &PlaceDir) -> Result<BTreeSet<String>, EngineError> {
    let mut out = BTreeSet::new();
    for name in fsio::list_files(&dir.images())? {
        if let Some(id) = name.strip_suffix("_undistorted.jpg") {
            if dir.semantic(id).exists() && dir.flood(id).exists() {
                out.insert(id.to_owned());
            }
        }
    }
    Ok(out)
}

/// FPV/BEV pairs in a place's folder.
pub(crate) fn count_pairs(dir: &PlaceDir) -> Result<usize, EngineError> {
    pair_ids(dir).map(|s| s.len())
}

/// Runs stage 8; returns its summary line.
pub(crate) fn run(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    b: &Boundary,
) -> Result<String, EngineError> {
    let pairs = pair_ids(dir)?;
    let views: Vec<_> = load_views(dir, spec)?
        .into_values()
        .flatten()
        .filter(|v| pairs.contains(&v.id))
        .collect();
    ctx.progress
        .begin(&spec.name, Stage::Split, views.len() as u64);
    let projection = b.projection();
    let points: Vec<[f64; 2]> = views
        .iter()
        .map(|v| {
            let t = projection.topocentric(v.lat, v.lon, 0.0);
            [t[0], t[1]]
        })
        .collect();
    let s = &ctx.config.split;
    let assignment = assign(&points, s.fractions, s.block_m, s.buffer_m, s.seed);
    let mut ids: [Vec<u64>; 3] = Default::default();
    let (mut buffered, mut non_numeric) = (0, 0);
    for (v, a) in views.iter().zip(&assignment) {
        match (a, v.id.parse::<u64>()) {
            (Some(k), Ok(n)) => ids[*k].push(n),
            (None, _) => buffered += 1,
            (Some(_), Err(_)) => non_numeric += 1,
        }
    }
    let scene = spec.dir_name();
    let mut out = serde_json::Map::new();
    for (k, name) in SPLITS.iter().enumerate() {
        ids[k].sort_unstable();
        out.insert((*name).into(), json!({ scene.clone(): ids[k] }));
    }
    if non_numeric > 0 {
        ctx.note(&format!(
            "warning: {}: {non_numeric} ids are not integers and cannot be listed in MIA's split format",
            spec.name
        ));
    }
    ctx.write(&dir.path("split.json"), &to_json(&Value::Object(out)))?;
    ctx.progress.advance(views.len() as u64);
    Ok(format!(
        "split: {} pairs: train {}, val {}, test {}, {buffered} left out by the {:.0} m buffer",
        views.len(),
        ids[0].len(),
        ids[1].len(),
        ids[2].len(),
        s.buffer_m
    ))
}

/// Merges every place's `split.json` into `<out>/splits.json`.
pub(crate) fn write_combined(
    ctx: &Ctx<'_>,
    out: &Path,
    places: &[PlaceSpec],
) -> Result<(), EngineError> {
    let mut merged: BTreeMap<String, serde_json::Map<String, Value>> = SPLITS
        .iter()
        .map(|s| ((*s).to_owned(), serde_json::Map::new()))
        .collect();
    let mut any = false;
    for p in places {
        let path = out.join(p.dir_name()).join("split.json");
        if let Some(Value::Object(m)) = read_json_optional::<Value>(&path)? {
            any = true;
            for (stage, scenes) in m {
                if let (Some(slot), Value::Object(scenes)) = (merged.get_mut(&stage), scenes) {
                    slot.extend(scenes);
                }
            }
        }
    }
    if any {
        ctx.write(&out.join("splits.json"), &to_json(&merged))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_are_disjoint_and_near_their_targets() {
        // A 2 km × 2 km grid of points every 20 m.
        let pts: Vec<[f64; 2]> = (0..100)
            .flat_map(|i| (0..100).map(move |j| [i as f64 * 20.0, j as f64 * 20.0]))
            .collect();
        let a = assign(&pts, [0.8, 0.1, 0.1], 200.0, 79.2, 3);
        assert_eq!(a, assign(&pts, [0.8, 0.1, 0.1], 200.0, 79.2, 3));
        let kept: Vec<(usize, [f64; 2])> = a
            .iter()
            .zip(&pts)
            .filter_map(|(s, p)| s.map(|s| (s, *p)))
            .collect();
        for (i, (si, pi)) in kept.iter().enumerate() {
            for (sj, pj) in &kept[i + 1..] {
                if si != sj {
                    let d = ((pi[0] - pj[0]).powi(2) + (pi[1] - pj[1]).powi(2)).sqrt();
                    assert!(
                        d >= 158.4,
                        "{pi:?} and {pj:?} in different splits are {d} m apart"
                    );
                }
            }
        }
        // Before the buffer, blocks hit the shares closely (100 blocks).
        let raw = assign(&pts, [0.8, 0.1, 0.1], 200.0, 0.0, 3);
        let count = |k| raw.iter().filter(|s| **s == Some(k)).count() as f64 / pts.len() as f64;
        assert!(
            (count(0) - 0.8).abs() < 0.02 && (count(1) - 0.1).abs() < 0.02,
            "{} {}",
            count(0),
            count(1)
        );
    }
}
