//! Stage 8: a geographically disjoint train/val/test split that MIA's
//! trainer can load, in its format `{stage: {scene: [ids]}}` (ids as JSON
//! integers; the format and MIA's rules for it are in `mapit_dataset::split`).
//!
//! Pairs are grouped into units that go to one split whole: square blocks
//! (`split.block_m`) of the place's metric frame, or, in a place too small
//! to have a block for every split, its sequences. Units are dealt out in a
//! seeded order, each to the split furthest below its target share (80/10/10
//! by image count), after the two rarer splits have each been given one of
//! the smallest units, so that no split is empty when the place has enough
//! units: MIA's data module fails on an empty list, and it needs `test` as
//! well as `train` and `val`. Units alone do not keep masks apart — two
//! images on either side of a block edge see the same street — so an image
//! closer than twice `split.buffer_m` (the mask's half diagonal: 79 m) to an
//! image of a rarer split is left out of the file (test beats val beats
//! train). Any two images of different splits are then far enough apart
//! that their masks cannot overlap.
//!
//! A place that cannot give every split an image (too few sequences and
//! blocks, or a buffer that swallows a whole split) stops with an error
//! that says what it has and what the split needs, and keeps no `split.json`:
//! a file MIA cannot load is worse than none.
//!
//! Outputs: `split.json` per place and `splits.json` for all places at the
//! dataset root (the file to pass as MIA's `data.split`).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use mapit_config::stage::Stage;
use mapit_dataset::layout::{self, Place};
use mapit_dataset::split::{Splits, STAGES};

use super::images::load_views;
use super::places::Boundary;
use crate::config::PlaceSpec;
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::fsio;
use crate::state::PlaceDir;

/// The split names, in MIA's order.
pub const SPLITS: [&str; 3] = STAGES;

fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A group of points that goes to one split whole, with the key that
/// places it in the seeded order.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    /// Seeded order key (ties broken by position in the list).
    pub key: u64,
    /// Indices into the points.
    pub members: Vec<usize>,
}

/// The square blocks of side `block_m` that hold points (east, north in
/// metres), as units.
pub fn blocks(points: &[[f64; 2]], block_m: f64, seed: u64) -> Vec<Unit> {
    let mut blocks: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
    for (i, p) in points.iter().enumerate() {
        let key = (
            (p[0] / block_m).floor() as i64,
            (p[1] / block_m).floor() as i64,
        );
        blocks.entry(key).or_default().push(i);
    }
    blocks
        .into_iter()
        .map(|((x, y), members)| Unit {
            key: mix(mix(seed ^ x as u64).wrapping_add(y as u64)),
            members,
        })
        .collect()
}

/// Groups of points by a label (a sequence id), as units.
pub fn groups<S: AsRef<str>>(labels: &[S], seed: u64) -> Vec<Unit> {
    let mut by: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, l) in labels.iter().enumerate() {
        by.entry(l.as_ref()).or_default().push(i);
    }
    by.into_iter()
        .map(|(label, members)| Unit {
            key: label.bytes().fold(mix(seed), |h, b| mix(h ^ u64::from(b))),
            members,
        })
        .collect()
}

/// Deals `units` out to the splits and applies the buffer: a split index per
/// point, or `None` when the buffer leaves it out. When there are at least
/// as many units as splits with a share, each of them gets one. Deterministic
/// in its inputs.
pub fn assign_units(
    points: &[[f64; 2]],
    units: &[Unit],
    fractions: [f64; 3],
    buffer_m: f64,
) -> Vec<Option<usize>> {
    let mut order: Vec<usize> = (0..units.len()).collect();
    order.sort_by_key(|&u| (units[u].key, u));
    let total = points.len() as f64;
    let mut assigned = [0usize; 3];
    let mut split = vec![0usize; points.len()];
    let mut give = |u: usize, s: usize, assigned: &mut [usize; 3]| {
        assigned[s] += units[u].members.len();
        for &i in &units[u].members {
            split[i] = s;
        }
    };
    // The rarer splits first take one of the smallest units each, so a
    // place with few units still fills every split, and train (the largest
    // share) keeps the big ones.
    let wanted: Vec<usize> = (0..3).rev().filter(|&s| fractions[s] > 0.0).collect();
    if units.len() >= wanted.len() {
        let mut by_size = order.clone();
        by_size.sort_by_key(|&u| units[u].members.len());
        for (&s, &u) in wanted.iter().filter(|&&s| s != 0).zip(&by_size) {
            give(u, s, &mut assigned);
            order.retain(|&x| x != u);
        }
    }
    for u in order {
        let best = (0..3)
            .filter(|&s| fractions[s] > 0.0)
            .max_by(|&a, &b| {
                let da = fractions[a] * total - assigned[a] as f64;
                let db = fractions[b] * total - assigned[b] as f64;
                da.total_cmp(&db).then(b.cmp(&a))
            })
            .unwrap_or(0);
        give(u, best, &mut assigned);
    }
    buffer(points, &split, buffer_m)
}

/// Leaves out every point closer than `2 · buffer_m` to a point of a rarer
/// split (test beats val beats train).
fn buffer(points: &[[f64; 2]], split: &[usize], buffer_m: f64) -> Vec<Option<usize>> {
    let d = 2.0 * buffer_m;
    if d <= 0.0 {
        return split.iter().copied().map(Some).collect();
    }
    // A grid of cells of the conflict distance finds neighbours.
    let cell = |p: &[f64; 2]| ((p[0] / d).floor() as i64, (p[1] / d).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in points.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i);
    }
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
                            split[j] > split[i]
                                && ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() < d
                        })
                    })
                })
            });
            (!conflict).then_some(split[i])
        })
        .collect()
}

/// Assigns each point (east, north in metres) a split index by blocks, or
/// `None` when it is left out by the buffer. Deterministic in its inputs.
pub fn assign(
    points: &[[f64; 2]],
    fractions: [f64; 3],
    block_m: f64,
    buffer_m: f64,
    seed: u64,
) -> Vec<Option<usize>> {
    assign_units(points, &blocks(points, block_m, seed), fractions, buffer_m)
}

/// Ids with an image and both masks.
pub(crate) fn pair_ids(ctx: &Ctx<'_>, dir: &PlaceDir) -> Result<BTreeSet<String>, EngineError> {
    let mut out = BTreeSet::new();
    for name in ctx.list_files(&dir.images())? {
        if let Some(id) = layout::id_of_image_file(&name) {
            if ctx.exists(&dir.semantic(id)) && ctx.exists(&dir.flood(id)) {
                out.insert(id.to_owned());
            }
        }
    }
    Ok(out)
}

/// FPV/BEV pairs in a place's folder.
pub(crate) fn count_pairs(ctx: &Ctx<'_>, dir: &PlaceDir) -> Result<usize, EngineError> {
    pair_ids(ctx, dir).map(|s| s.len())
}

/// Runs stage 8; returns its summary line.
pub(crate) fn run(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    b: &Boundary,
    kf: &super::keyframes::Keyframes,
) -> Result<String, EngineError> {
    let pairs = pair_ids(ctx, dir)?;
    let mut non_numeric = 0;
    let mut views = Vec::new();
    for (seq, vs) in load_views(ctx, dir, kf)? {
        for v in vs.into_iter().filter(|v| pairs.contains(&v.id)) {
            match v.id.parse::<u64>() {
                Ok(n) => views.push((seq.clone(), n, v)),
                Err(_) => non_numeric += 1,
            }
        }
    }
    if non_numeric > 0 {
        ctx.note(&format!(
            "warning: {}: {non_numeric} ids are not integers and cannot be listed in MIA's split format",
            spec.name
        ));
    }
    ctx.progress
        .begin(&spec.name, Stage::Split, views.len() as u64);
    let projection = b.projection();
    let points: Vec<[f64; 2]> = views
        .iter()
        .map(|(_, _, v)| {
            let t = projection.topocentric(v.lat, v.lon, 0.0);
            [t[0], t[1]]
        })
        .collect();
    let s = &ctx.config.split;
    let fail = |message: String| {
        // A split.json of an earlier run would outlive this one's verdict.
        let _ = ctx.remove(&dir.split());
        EngineError::Place {
            place: spec.name.clone(),
            message,
        }
    };
    if let Some(k) = (0..3).find(|&k| s.fractions[k] <= 0.0) {
        return Err(fail(format!(
            "split.fractions {:?} gives {} no share, but MIA's trainer loads train, val and test and fails on an empty one",
            s.fractions, SPLITS[k]
        )));
    }
    let sequences: Vec<&str> = views.iter().map(|(seq, _, _)| seq.as_str()).collect();
    let n_sequences = sequences.iter().collect::<BTreeSet<_>>().len();
    let mut units = blocks(&points, s.block_m, s.seed);
    let n_blocks = units.len();
    let by_sequence = n_blocks < SPLITS.len() && n_sequences > n_blocks;
    if by_sequence {
        units = groups(&sequences, s.seed);
    }
    let assignment = assign_units(&points, &units, s.fractions, s.buffer_m);
    let mut ids: [Vec<u64>; 3] = Default::default();
    let mut buffered = 0;
    for ((_, n, _), a) in views.iter().zip(&assignment) {
        match a {
            Some(k) => ids[*k].push(*n),
            None => buffered += 1,
        }
    }
    let unit_text = if by_sequence {
        format!(
            "{} (fewer than three {:.0} m blocks)",
            count(n_sequences, "sequence"),
            s.block_m
        )
    } else {
        format!("{} of {:.0} m", count(n_blocks, "block"), s.block_m)
    };
    let have = format!(
        "{} in {} and {} of {:.0} m",
        count(views.len(), "pair"),
        count(n_sequences, "sequence"),
        count(n_blocks, "block"),
        s.block_m
    );
    if units.len() < SPLITS.len() {
        return Err(fail(format!(
            "cannot split {have}: MIA's trainer needs at least one image in each of train, val and test, so the split needs at least 3 sequences or 3 blocks; add area to the place or lower split.block_m"
        )));
    }
    if let Some(k) = (0..3).find(|&k| ids[k].is_empty()) {
        return Err(fail(format!(
            "cannot split {have}: dealt out by {unit_text}, the {:.0} m buffer between splits leaves {} empty, and MIA's trainer needs at least one image in each of train, val and test; add area to the place or lower split.buffer_m",
            2.0 * s.buffer_m,
            SPLITS[k]
        )));
    }
    let scene = spec.dir_name();
    let file = Splits::of_place(&scene, &ids);
    let problems = file.check(|_, id| pairs.contains(id));
    if !problems.is_empty() {
        let list: Vec<String> = problems.iter().map(ToString::to_string).collect();
        return Err(fail(format!(
            "the split breaks MIA's rules: {}",
            list.join("; ")
        )));
    }
    ctx.write(&dir.split(), &file.to_json())?;
    ctx.progress.advance(views.len() as u64);
    Ok(format!(
        "split: {} pairs by {unit_text}: train {}, val {}, test {}, {buffered} left out by the {:.0} m buffer",
        views.len(),
        ids[0].len(),
        ids[1].len(),
        ids[2].len(),
        s.buffer_m
    ))
}

/// `n` and a noun, in the plural unless `n` is 1.
fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// Merges every place's `split.json` into `<out>/splits.json`.
pub(crate) fn write_combined(
    ctx: &Ctx<'_>,
    out: &Path,
    places: &[PlaceSpec],
) -> Result<(), EngineError> {
    let mut merged: Option<Splits> = None;
    for p in places {
        let path = Place::new(out.join(p.dir_name())).split();
        if !path.exists() {
            continue;
        }
        let s = Splits::parse(&fsio::read(&path)?).map_err(|e| EngineError::Data {
            path: path.clone(),
            message: e.to_string(),
        })?;
        match &mut merged {
            Some(m) => m.merge(s),
            None => merged = Some(s),
        }
    }
    if let Some(m) = merged {
        ctx.write(&out.join(layout::SPLIT_FILE), &m.to_json())?;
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

    /// Points in a row along a street, `step` metres apart, from `x0`.
    fn street(x0: f64, n: usize, step: f64) -> Vec<[f64; 2]> {
        (0..n).map(|i| [x0 + i as f64 * step, 10.0]).collect()
    }

    #[test]
    fn three_unequal_blocks_fill_all_three_splits_train_taking_the_big_one() {
        // 50 images in one block, 3 and 2 in two blocks far apart: shares
        // alone would give train everything.
        let mut pts = street(0.0, 50, 5.0);
        pts.extend(street(2000.0, 3, 5.0));
        pts.extend(street(4000.0, 2, 5.0));
        let a = assign(&pts, [0.8, 0.1, 0.1], 400.0, 79.2, 0);
        let of = |range: std::ops::Range<usize>| -> BTreeSet<Option<usize>> {
            a[range].iter().copied().collect()
        };
        assert_eq!(of(0..50), BTreeSet::from([Some(0)]));
        let small: BTreeSet<Option<usize>> = of(50..53).union(&of(53..55)).copied().collect();
        assert_eq!(small, BTreeSet::from([Some(1), Some(2)]));
    }

    #[test]
    fn sequences_are_units_when_blocks_are_too_few() {
        // Five sequences in one block, 300 m apart on parallel streets.
        let mut pts = Vec::new();
        let mut labels = Vec::new();
        for s in 0..5 {
            for p in street(0.0, 10, 3.0) {
                pts.push([p[0], s as f64 * 300.0]);
                labels.push(format!("seq{s}"));
            }
        }
        assert_eq!(blocks(&pts, 2000.0, 0).len(), 1);
        let a = assign_units(&pts, &groups(&labels, 7), [0.8, 0.1, 0.1], 79.2);
        let mut by_split: BTreeMap<usize, BTreeSet<&str>> = BTreeMap::new();
        for (s, l) in a.iter().zip(&labels) {
            by_split
                .entry(s.expect("300 m apart: nothing buffered"))
                .or_default()
                .insert(l);
        }
        assert_eq!(by_split.len(), 3, "{by_split:?}");
        let total: usize = by_split.values().map(BTreeSet::len).sum();
        assert_eq!(total, 5, "a sequence is in one split only: {by_split:?}");
        assert_eq!(by_split[&0].len(), 3);
    }
}
