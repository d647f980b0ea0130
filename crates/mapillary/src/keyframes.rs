//! Sequences and MIA's "4 m" keyframe thinning, decided from metadata alone
//! (before any pixel download).
//!
//! [`group_by_sequence`] groups filtered images by their `sequence` in
//! sequence-id order (pandas `groupby`), each group stably sorted by
//! `captured_at`. [`sequence_positions`] places each image in the city's
//! [`Projection`], and [`select_keyframes`] walks the path: the first image is
//! a keyframe, then each image whose accumulated path length since the last
//! keyframe reaches `min_dist` (`utils_sfm.keyframe_selection`).

use std::collections::BTreeMap;

use crate::graph::ImageEntity;
use crate::projection::Projection;

/// MIA's `min_dist_between_keyframes`, metres.
pub const MIA_MIN_DIST_M: f64 = 4.0;

/// How to measure the step between consecutive positions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// 3-D Euclidean, MIA's choice (includes SfM altitude noise and the
    /// curvature drop of the topocentric `up`).
    Euclidean3d,
    /// East/north only: what MIA probably intended.
    Horizontal,
}

/// What a non-finite position does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NanPolicy {
    /// MIA: the running sum becomes NaN and no later image is ever selected.
    Poison,
    /// Skip the image (never a keyframe) and measure the next step from the
    /// last finite position.
    Skip,
}

/// Keyframe selection settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyframeOptions {
    /// Path length between keyframes, metres.
    pub min_dist: f64,
    /// Step metric.
    pub metric: Metric,
    /// Non-finite positions.
    pub nan: NanPolicy,
}

impl KeyframeOptions {
    /// Exactly MIA: 4 m, 3-D, NaN poisons the rest of the sequence.
    pub const fn mia() -> Self {
        KeyframeOptions {
            min_dist: MIA_MIN_DIST_M,
            metric: Metric::Euclidean3d,
            nan: NanPolicy::Poison,
        }
    }
}

impl Default for KeyframeOptions {
    /// MIA's 4 m and 3-D metric, but **deviating** on NaN: a position with a
    /// missing altitude is skipped instead of silently ending selection for
    /// the whole sequence.
    fn default() -> Self {
        KeyframeOptions {
            nan: NanPolicy::Skip,
            ..KeyframeOptions::mia()
        }
    }
}

/// Indices of the keyframes among `positions` (one sequence, in capture order).
pub fn select_keyframes(positions: &[[f64; 3]], opts: &KeyframeOptions) -> Vec<usize> {
    let finite = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
    let step = |a: &[f64; 3], b: &[f64; 3]| {
        let (dx, dy, dz) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
        match opts.metric {
            Metric::Euclidean3d => (dx * dx + dy * dy + dz * dz).sqrt(),
            Metric::Horizontal => (dx * dx + dy * dy).sqrt(),
        }
    };
    let mut out = Vec::new();
    let start = match opts.nan {
        NanPolicy::Poison => 0,
        NanPolicy::Skip => match positions.iter().position(finite) {
            Some(i) => i,
            None => return out,
        },
    };
    if positions.is_empty() {
        return out;
    }
    out.push(start);
    let mut last = positions[start];
    let mut cum = 0.0f64;
    for (i, p) in positions.iter().enumerate().skip(start + 1) {
        let d = match opts.nan {
            NanPolicy::Poison => step(&positions[i - 1], p),
            NanPolicy::Skip => {
                if !finite(p) {
                    continue;
                }
                let d = step(&last, p);
                last = *p;
                d
            }
        };
        cum += d;
        // NaN >= 4 is false, so a poisoned sum never selects again.
        if cum >= opts.min_dist {
            out.push(i);
            cum = 0.0;
        }
    }
    out
}

/// Groups images by `sequence` (sorted by sequence id; images without a
/// sequence are left out), each group's indices stably sorted by
/// `captured_at` (images without one last, as pandas sorts NaN).
pub fn group_by_sequence(images: &[ImageEntity]) -> BTreeMap<&str, Vec<usize>> {
    let mut groups: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, e) in images.iter().enumerate() {
        if let Some(s) = e.sequence.as_deref() {
            groups.entry(s).or_default().push(i);
        }
    }
    for idx in groups.values_mut() {
        idx.sort_by_key(|&i| (images[i].captured_at.is_none(), images[i].captured_at));
    }
    groups
}

/// The topocentric position `[e, n, u]` of each image, from
/// `computed_geometry` and `computed_altitude` (MIA's pose centre);
/// `[NaN; 3]` where either is missing. An image outside the projection's
/// bounds is an error, as in MIA (which then drops the sequence).
pub fn sequence_positions(
    images: &[&ImageEntity],
    projection: &Projection,
) -> Result<Vec<[f64; 3]>, crate::projection::OutOfBounds> {
    images
        .iter()
        .map(|e| {
            let ll = e.computed_geometry.as_ref().and_then(|g| g.lon_lat());
            match (ll, e.computed_altitude) {
                (Some((lon, lat)), Some(alt)) if alt.is_finite() => {
                    projection.project(lat, lon, alt)
                }
                (Some((lon, lat)), _) => projection.project(lat, lon, 0.0).map(|_| [f64::NAN; 3]),
                _ => Ok([f64::NAN; 3]),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(xs: &[f64]) -> Vec<[f64; 3]> {
        xs.iter().map(|&x| [x, 0.0, 0.0]).collect()
    }

    #[test]
    fn spec_vectors() {
        let mia = KeyframeOptions::mia();
        // MIA's own result.
        assert_eq!(
            select_keyframes(&line(&[0.0, 1.5, 3.0, 4.5, 6.0, 9.0, 9.5, 14.0]), &mia),
            [0, 3, 5, 7]
        );
        assert_eq!(
            select_keyframes(&line(&[0.0, 2.0, 0.0, 2.0, 0.0]), &mia),
            [0, 2, 4]
        );
        let nan = vec![[0.0; 3], [f64::NAN; 3], [10.0, 0.0, 0.0], [20.0, 0.0, 0.0]];
        assert_eq!(select_keyframes(&nan, &mia), [0]);
        // The fix: skip the NaN and carry on.
        assert_eq!(
            select_keyframes(&nan, &KeyframeOptions::default()),
            [0, 2, 3]
        );
        assert!(select_keyframes(&[], &mia).is_empty());
        assert_eq!(
            select_keyframes(&[[f64::NAN; 3], [1.0; 3]], &KeyframeOptions::default()),
            [1]
        );
    }

    #[test]
    fn metrics() {
        // 3 m east and 3 m up per step: 3-D steps are 4.24 m, horizontal 3 m.
        let p: Vec<[f64; 3]> = (0..5)
            .map(|i| [3.0 * i as f64, 0.0, 3.0 * i as f64])
            .collect();
        assert_eq!(
            select_keyframes(&p, &KeyframeOptions::mia()),
            [0, 1, 2, 3, 4]
        );
        let h = KeyframeOptions {
            metric: Metric::Horizontal,
            ..KeyframeOptions::mia()
        };
        assert_eq!(select_keyframes(&p, &h), [0, 2, 4]);
    }
}
