//! The finalize step's refusal: a sharded job is put together only from
//! every one of its shards, all done, all on the same plan; and the job's
//! requests, summed from every part's log.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::error::EngineError;
use crate::fsio;
use crate::http::{Service, ServiceCounts};
use crate::request_log::logged_requests;
use crate::shard::{ShardReport, SHARDS_DIR};
use crate::state::read_json;

/// The finalize step's check of the job under `out` (of `shards` shards,
/// when the config says): every shard reported, on the current `plan`, with nothing left to retry. Returns the job's requests
/// (the set-up job's and every shard's).
pub(crate) fn check_shards(
    out: &Path,
    shards: Option<u32>,
    plan: &str,
) -> Result<BTreeMap<Service, ServiceCounts>, EngineError> {
    let dir = out.join(SHARDS_DIR);
    let mut reports: BTreeMap<(u32, u32), ShardReport> = BTreeMap::new();
    for name in fsio::list_files(&dir)? {
        let Some(stem) = name.strip_suffix(".json") else {
            continue;
        };
        let Some((k, n)) = stem.split_once("-of-") else {
            continue;
        };
        let (Ok(k), Ok(n)) = (k.parse::<u32>(), n.parse::<u32>()) else {
            continue;
        };
        let r: ShardReport = read_json(&dir.join(&name))?;
        reports.insert((n, k), r);
    }
    let counts: BTreeSet<u32> = reports.keys().map(|(n, _)| *n).collect();
    let n = match (shards, counts.len()) {
        (Some(n), _) => n,
        (None, 1) => *counts.iter().next().unwrap_or(&1),
        (None, 0) => {
            return Err(EngineError::Shards(format!(
                "cannot finalize: no shard report in {} (run `mapit curate --shard K/N` for every K first)",
                dir.display()
            )))
        }
        (None, _) => {
            return Err(EngineError::Shards(format!(
                "cannot finalize: {} holds reports of jobs with {counts:?} shards; say which with `shards = N` in the config",
                dir.display()
            )))
        }
    };
    let mut missing = Vec::new();
    let mut incomplete = Vec::new();

    for k in 0..n {
        match reports.get(&(n, k)) {
            None => missing.push(format!("{k}")),
            Some(r) if r.plan != plan => incomplete.push(format!(
                "{k} (worked from another set-up: plan {} is not the current {plan}; rerun it)",
                r.plan
            )),
            Some(r) if !r.complete() => incomplete.push(format!(
                "{k} ({} items to retry{}; rerun it)",
                r.to_retry,
                if r.errors.is_empty() {
                    String::new()
                } else {
                    format!(", errors: {}", r.errors.join("; "))
                }
            )),
            Some(_) => {}
        }
    }
    if !missing.is_empty() || !incomplete.is_empty() {
        let mut text = format!("cannot finalize the {n}-shard job in {}:", out.display());
        if !missing.is_empty() {
            text.push_str(&format!(
                "\n  missing shards (no report): {}",
                missing.join(", ")
            ));
        }
        for i in &incomplete {
            text.push_str(&format!("\n  incomplete shard {i}"));
        }
        return Err(EngineError::Shards(text));
    }
    // The job's requests: the set-up job's and every run of its shards
    // (killed ones included, up to their last log).
    let suffix = format!("-of-{n}");
    let logged = logged_requests(out, |p| p == "setup" || p.ends_with(&suffix))?;
    let mut totals: BTreeMap<Service, ServiceCounts> = BTreeMap::new();
    for (name, c) in logged {
        if let Some(s) = Service::ALL.iter().find(|s| s.name() == name) {
            totals.insert(
                *s,
                ServiceCounts {
                    requests: c.requests,
                    retries: c.retries,
                    failures: c.failures,
                },
            );
        }
    }
    Ok(totals)
}
