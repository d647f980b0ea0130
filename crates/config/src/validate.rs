//! The checks of values that parse but cannot work (no place, two places
//! in one folder, a rate of zero, split fractions that leave a split
//! empty…), made before any request so that a run never fails half-way
//! on its config.

use std::collections::BTreeMap;

use crate::config::Config;
use crate::error::ConfigError;
use crate::place::Bound;

impl Config {
    /// Checks values that parse but cannot work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |key: String, message: String| ConfigError::Value {
            path: self.path.clone(),
            key,
            message,
        };
        if self.places.is_empty() {
            return Err(bad("places".into(), "no place to curate".into()));
        }
        if self.shards == Some(0) {
            return Err(bad("shards".into(), "must be at least 1".into()));
        }
        let mut dirs = BTreeMap::new();
        for (i, p) in self.places.iter().enumerate() {
            if p.name.trim().is_empty() || p.dir_name().is_empty() {
                return Err(bad(format!("places[{i}].name"), "is empty".into()));
            }
            if let Some(j) = dirs.insert(p.dir_name(), i) {
                return Err(bad(
                    format!("places[{i}].name"),
                    format!(
                        "{:?} uses the same folder {:?} as places[{j}]",
                        p.name,
                        p.dir_name()
                    ),
                ));
            }
            if let Bound::CustomSize { side_km } = p.bound {
                if !(side_km.is_finite() && side_km > 0.0 && side_km <= 200.0) {
                    return Err(bad(
                        format!("places[{i}].size_km"),
                        format!("{side_km} is not in (0, 200] km"),
                    ));
                }
            }
        }
        let l = &self.limits;
        if l.concurrency == 0
            || l.max_attempts == 0
            || !(l.timeout_s > 0.0 && l.timeout_s.is_finite())
            || !(l.overpass_timeout_s > 0.0 && l.overpass_timeout_s.is_finite())
        {
            return Err(bad(
                "limits".into(),
                "concurrency, max_attempts, timeout_s and overpass_timeout_s must be positive"
                    .into(),
            ));
        }
        if let Some((s, r)) = l.rates.iter().find(|(_, r)| r.is_nan() || **r <= 0.0) {
            return Err(bad(
                format!("limits.rates.{}", s.name()),
                format!("{r} is not a positive rate"),
            ));
        }
        if let Some((s, w)) = l
            .windows_s
            .iter()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
        {
            return Err(bad(
                format!("limits.windows_s.{}", s.name()),
                format!("{w} is not a length of time in seconds"),
            ));
        }
        let m = &self.metadata;
        if !(1..=mapit_mapillary::graph::MAX_SEARCH_LIMIT).contains(&m.search_limit) {
            return Err(bad(
                "metadata.search_limit".into(),
                format!(
                    "{} is outside 1..={}",
                    m.search_limit,
                    mapit_mapillary::graph::MAX_SEARCH_LIMIT
                ),
            ));
        }
        if !(m.max_cell_area_deg2 > 0.0 && m.max_cell_area_deg2 < 0.01) {
            return Err(bad(
                "metadata.max_cell_area_deg2".into(),
                "must be in (0, 0.01)".into(),
            ));
        }
        if self.keyframes.min_dist_m.is_nan() || self.keyframes.min_dist_m < 0.0 {
            return Err(bad("keyframes.min_dist_m".into(), "must be ≥ 0".into()));
        }
        if self.images.max_size == 0 || !(1..=100).contains(&self.images.quality) {
            return Err(bad(
                "images".into(),
                "max_size must be positive and quality in 1..=100".into(),
            ));
        }
        let f = self.split.fractions;
        // Every share must be positive: MIA's trainer loads the first sample
        // of each split, so an empty one makes the dataset unusable.
        if f.iter().any(|v| v.is_nan() || *v <= 0.0) || (f.iter().sum::<f64>() - 1.0).abs() > 1e-6 {
            return Err(bad(
                "split.fractions".into(),
                format!(
                    "{f:?} must be three positive numbers summing to 1 \
                     (MIA's trainer needs a non-empty train, val and test split)"
                ),
            ));
        }
        if !(self.split.block_m > 0.0 && self.split.buffer_m >= 0.0) {
            return Err(bad(
                "split".into(),
                "block_m must be positive and buffer_m ≥ 0".into(),
            ));
        }
        Ok(())
    }
}
