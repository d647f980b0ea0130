//! One curate job cut into shards that Slurm array tasks or a Kubernetes
//! Indexed Job run on many machines over one shared output folder.
//!
//! A run has three phases (see [`crate::Mode`] and docs/scale.md):
//!
//! 1. **Set-up**, per place: boundary, coverage tiles, metadata, filters
//!    and the keyframe selection. It costs about one request per thousand
//!    images and every later decision depends on all of it (a sequence
//!    crosses tiles), so it is not cut: a set-up job runs it once, or each
//!    shard runs it and finds the checkpoints of the others.
//! 2. **Units**: a unit is a place × z14 tile (the tile the BEV stage
//!    fetches OSM by), holding the keyframes whose pair stands in it. Its
//!    downloads, replacements of lost keyframes and masks touch nothing
//!    outside it, so units are what shards divide. [`assign`] deals them out
//!    by weight (the keyframes they hold: the image points that become
//!    pairs) so that shards end at about the same time.
//! 3. **Finalize**, once every shard is done: `keyframes.json`,
//!    `dump.json`, the processed table, `failed.jsonl`, the split.
//!
//! An unsharded run is the same three phases in one process with every
//! unit its own, which is why N shards give the same bytes as one run.
//!
//! Each shard ends by writing its report (`shards/<K>-of-<N>.json`): the
//! units it did, whether any is left with a transient failure, its requests
//! per service, and the fingerprint of the plan it worked from, so that the
//! finalize step can refuse a dataset put together from different plans.

use std::collections::{BTreeMap, BTreeSet};

use mapit_core::fnv::Fnv1a;
use mapit_mapillary::tiles::Tile;
use serde::{Deserialize, Serialize};

/// Shard `index` of `count` (`0 <= index < count`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardSpec {
    /// Which shard, from 0.
    pub index: u32,
    /// How many.
    pub count: u32,
}

/// A shard that cannot be worked out.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// `--shard` is not `K/N`.
    #[error("--shard {0:?}: expected K/N with 0 <= K < N (for example 0/4), or env")]
    Syntax(String),
    /// An environment variable that does not fit.
    #[error("{var}={value:?}: {message}")]
    Env {
        /// The variable.
        var: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        message: String,
    },
    /// `--shard env` outside an array job.
    #[error(
        "--shard env: no shard in the environment (SLURM_ARRAY_TASK_ID with \
         SLURM_ARRAY_TASK_COUNT in a Slurm array job, or JOB_COMPLETION_INDEX in a \
         Kubernetes Indexed Job with `shards = N` in the config)"
    )]
    NoEnv,
}

impl ShardSpec {
    /// Parses `K/N`.
    pub fn parse(s: &str) -> Result<ShardSpec, ShardError> {
        let bad = || ShardError::Syntax(s.to_owned());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = k.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(ShardSpec { index, count })
    }

    /// The shard of a Slurm array task (`SLURM_ARRAY_TASK_ID` counted from
    /// `SLURM_ARRAY_TASK_MIN`, of `SLURM_ARRAY_TASK_COUNT`) or of a
    /// Kubernetes Indexed Job pod (`JOB_COMPLETION_INDEX`, of the config's
    /// `shards`). `config_count`, when given, must agree with Slurm's count.
    pub fn from_env(
        get: impl Fn(&str) -> Option<String>,
        config_count: Option<u32>,
    ) -> Result<ShardSpec, ShardError> {
        let num = |var: &'static str| -> Result<Option<u32>, ShardError> {
            get(var)
                .map(|v| {
                    v.trim().parse::<u32>().map_err(|_| ShardError::Env {
                        var,
                        value: v.clone(),
                        message: "not a non-negative integer".into(),
                    })
                })
                .transpose()
        };
        let spec = if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or(ShardError::Env {
                var: "SLURM_ARRAY_TASK_COUNT",
                value: String::new(),
                message: "missing beside SLURM_ARRAY_TASK_ID".into(),
            })?;
            if let Some(c) = config_count.filter(|&c| c != count) {
                return Err(ShardError::Env {
                    var: "SLURM_ARRAY_TASK_COUNT",
                    value: count.to_string(),
                    message: format!("the config says shards = {c}"),
                });
            }
            let index = id.checked_sub(min).ok_or(ShardError::Env {
                var: "SLURM_ARRAY_TASK_ID",
                value: id.to_string(),
                message: format!("below SLURM_ARRAY_TASK_MIN={min}"),
            })?;
            ShardSpec { index, count }
        } else if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let count = config_count.ok_or(ShardError::Env {
                var: "JOB_COMPLETION_INDEX",
                value: index.to_string(),
                message: "the shard count must come from the config (`shards = N`), as the \
                          Job's `completions`"
                    .into(),
            })?;
            ShardSpec { index, count }
        } else {
            return Err(ShardError::NoEnv);
        };
        if spec.index >= spec.count {
            return Err(ShardError::Env {
                var: "shard index",
                value: spec.index.to_string(),
                message: format!(
                    "not below the shard count {} (an array of 0-{} is expected)",
                    spec.count,
                    spec.count - 1
                ),
            });
        }
        Ok(spec)
    }

    /// `K-of-N`, the name of its report.
    pub fn name(&self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }
}

impl std::fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A place × z14 tile: what one shard downloads and renders whole.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Unit {
    /// The place's folder name.
    pub place: String,
    /// The tile.
    pub tile: Tile,
}

impl Unit {
    /// `place/z_14_x…_y…`.
    pub fn key(&self) -> String {
        format!("{}/{}", self.place, self.tile.key())
    }
}

/// Deals `units` (with their weights) out to `count` shards: heaviest
/// first, each to the least loaded shard (the lower index on a tie), so no
/// shard ends far behind the others. Deterministic in its inputs: every
/// shard computes the same plan from the same set-up.
pub fn assign(units: &BTreeMap<Unit, u64>, count: u32) -> BTreeMap<Unit, u32> {
    let mut order: Vec<(&Unit, u64)> = units.iter().map(|(u, &w)| (u, w)).collect();
    order.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(b.0)));
    let mut load = vec![0u64; count.max(1) as usize];
    let mut out = BTreeMap::new();
    for (u, w) in order {
        let (k, _) = load
            .iter()
            .enumerate()
            .min_by_key(|&(k, &l)| (l, k))
            .unwrap_or((0, &0));
        load[k] += w;
        out.insert(u.clone(), k as u32);
    }
    out
}

/// A stable fingerprint of a plan (FNV-1a over the units and weights):
/// reports from shards that worked from different set-ups differ in it.
pub fn fingerprint(units: &BTreeMap<Unit, u64>) -> String {
    let mut h = Fnv1a::new();
    for (u, w) in units {
        h.write(u.key().as_bytes());
        h.write(&w.to_le_bytes());
        h.write(&[0xff]);
    }
    format!("{:016x}", h.finish())
}

/// The job's units with their weights, who does each, and the plan's
/// [`fingerprint`]: what every part of the job works out alike from the
/// same set-up.
pub(crate) struct Plan {
    pub(crate) id: String,
    weights: BTreeMap<Unit, u64>,
    owner: BTreeMap<Unit, u32>,
    me: u32,
}

impl Plan {
    /// The plan of `weights`, seen from `shard` (`None`: one run that does
    /// every unit).
    pub(crate) fn new(weights: BTreeMap<Unit, u64>, shard: Option<ShardSpec>) -> Plan {
        let owner = match shard {
            Some(spec) => assign(&weights, spec.count),
            None => weights.keys().map(|u| (u.clone(), 0)).collect(),
        };
        Plan {
            id: fingerprint(&weights),
            me: shard.map_or(0, |s| s.index),
            weights,
            owner,
        }
    }

    /// The units this run does.
    pub(crate) fn mine(&self) -> impl Iterator<Item = &Unit> {
        self.owner
            .iter()
            .filter(|(_, &k)| k == self.me)
            .map(|(u, _)| u)
    }

    /// The tiles of `place` (a folder name) this run does.
    pub(crate) fn tiles_of(&self, place: &str) -> BTreeSet<Tile> {
        self.mine()
            .filter(|u| u.place == place)
            .map(|u| u.tile)
            .collect()
    }

    /// The keyframes in the units this run does.
    pub(crate) fn keyframes(&self) -> u64 {
        self.mine().map(|u| self.weights[u]).sum()
    }
}

/// Requests to one service, as a shard reports them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Requests {
    /// Requests sent (each attempt).
    pub requests: u64,
    /// Attempts retried.
    pub retries: u64,
    /// Requests that failed in the end.
    pub failures: u64,
}

/// `shards/<K>-of-<N>.json`: what a shard did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardReport {
    /// Its index.
    pub shard: u32,
    /// The shard count.
    pub shards: u32,
    /// [`fingerprint`] of the plan.
    pub plan: String,
    /// The units it owns ([`Unit::key`]), sorted.
    pub units: Vec<String>,
    /// Keyframes in those units.
    pub keyframes: u64,
    /// FPV/BEV pairs in those units.
    pub kept_pairs: usize,
    /// Items of its units left with a transient failure (a rerun of the
    /// shard retries them); the finalize step refuses while any is left.
    pub to_retry: usize,
    /// Errors that stopped a place.
    pub errors: Vec<String>,
    /// Requests per service (name), summed over the shard's runs.
    pub requests: BTreeMap<String, Requests>,
}

impl ShardReport {
    /// Whether the finalize step may use it.
    pub fn complete(&self) -> bool {
        self.to_retry == 0 && self.errors.is_empty()
    }
}

/// The folder of shard reports, under the output folder.
pub const SHARDS_DIR: &str = "shards";

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn shard_syntax() {
        assert_eq!(
            ShardSpec::parse("2/3"),
            Ok(ShardSpec { index: 2, count: 3 })
        );
        for bad in ["3/3", "0/0", "1", "a/b", "-1/2", "1/2/3"] {
            assert!(ShardSpec::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn shard_from_slurm_and_kubernetes() {
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(
            ShardSpec::from_env(env(&slurm), None),
            Ok(ShardSpec { index: 1, count: 3 })
        );
        assert!(ShardSpec::from_env(env(&slurm), Some(4)).is_err());
        let k8s = [("JOB_COMPLETION_INDEX", "2")];
        assert_eq!(
            ShardSpec::from_env(env(&k8s), Some(3)),
            Ok(ShardSpec { index: 2, count: 3 })
        );
        let e = ShardSpec::from_env(env(&k8s), None).unwrap_err();
        assert!(e.to_string().contains("shards = N"), "{e}");
        assert!(ShardSpec::from_env(env(&k8s), Some(2)).is_err());
        assert_eq!(
            ShardSpec::from_env(env(&[]), Some(2)),
            Err(ShardError::NoEnv)
        );
        let bad = [("JOB_COMPLETION_INDEX", "x")];
        assert!(ShardSpec::from_env(env(&bad), Some(2)).is_err());
    }

    #[test]
    fn assignment_balances_weights_and_is_deterministic() {
        let unit = |x: u32| Unit {
            place: "p".into(),
            tile: Tile { x, y: 0, z: 14 },
        };
        let units: BTreeMap<Unit, u64> = [(1, 50), (2, 40), (3, 30), (4, 20), (5, 10), (6, 10)]
            .into_iter()
            .map(|(x, w)| (unit(x), w))
            .collect();
        let plan = assign(&units, 3);
        let mut load = [0u64; 3];
        for (u, k) in &plan {
            load[*k as usize] += units[u];
        }
        assert_eq!(load, [60, 50, 50]);
        assert_eq!(plan, assign(&units, 3));
        // More shards than units: some get none, none gets two.
        let many = assign(&units, 10);
        let mut seen: Vec<u32> = many.values().copied().collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), 6);
    }
}
