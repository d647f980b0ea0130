//! Counts by key, kept sorted for stable reports.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Occurrences of each key.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Histogram(pub BTreeMap<String, u64>);

impl Histogram {
    /// Counts one occurrence of `key`.
    pub fn add(&mut self, key: impl Into<String>) {
        *self.0.entry(key.into()).or_default() += 1;
    }

    /// Number of distinct keys.
    pub fn distinct(&self) -> usize {
        self.0.len()
    }

    /// Total of all counts.
    pub fn total(&self) -> u64 {
        self.0.values().sum()
    }

    /// Keys by decreasing count (ties by key).
    pub fn ranked(&self) -> Vec<(&str, u64)> {
        let mut v: Vec<(&str, u64)> = self.0.iter().map(|(k, c)| (k.as_str(), *c)).collect();
        v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        v
    }
}
