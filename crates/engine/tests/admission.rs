//! The services' refusals, as the live ones give them (the stand-in's
//! admission modes): Graph query timeouts, Mapillary's rate-limit windows,
//! Overpass's slots and runtime-error remarks, the daily tile budget, and
//! the public Overpass instance a sharded job must not use. Each run with a
//! refusal switched on must end with the dataset of a fault-free run, byte
//! for byte, and lose nothing that a retry can recover.

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use common::*;
use mapit_engine::{EngineError, Mode, RunOptions, Service as EngineService, ShardSpec, Stage};
use mapit_standin::{AdmissionModes, Fault, Modes, Service, StandIn};

/// The dataset MIA reads (tables, masks, images, dump, keyframes, split):
/// everything but the caches and the failure records, which say how the
/// run got there.
fn dataset(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut t = tree(root);
    t.retain(|k, _| {
        !(k.contains("/cache/") || k.contains("osm_cache/") || k.ends_with("failed.jsonl"))
    });
    t
}

fn assert_same_dataset(reference: &Path, out: &Path) {
    let (a, b) = (dataset(reference), dataset(out));
    assert!(a.keys().any(|k| k.contains("semantic_masks/")), "no masks");
    let (ka, kb): (Vec<&String>, Vec<&String>) = (a.keys().collect(), b.keys().collect());
    assert_eq!(ka, kb, "file lists differ");
    for (k, v) in &a {
        assert!(v == &b[k], "{k} differs");
    }
}

fn failed_lines(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("grand_junction/failed.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn with(s: &StandIn, admission: AdmissionModes) {
    s.set_modes(Modes {
        admission,
        ..Modes::default()
    });
}

/// The place's box (W, S, E, N) from the places stage's summary line.
fn place_box(report: &mapit_engine::RunReport) -> [f64; 4] {
    let line = report.places[0]
        .summaries
        .iter()
        .find(|l| l.starts_with("places:"))
        .expect("a places summary");
    let num = |tag: &str| -> f64 {
        let rest = &line[line.find(tag).unwrap() + tag.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    [num(" W "), num(" S "), num(" E "), num(" N ")]
}

#[test]
fn searches_that_time_out_are_split_and_lose_nothing() {
    let s = standin();
    let reference = out_dir("qt-split-reference");
    let first = run(&config(&s), &reference);
    let [w, so, e, n] = place_box(&first);
    // The place's own box is "too dense"; its quarters are not.
    with(
        &s,
        AdmissionModes {
            search_timeout_above: Some((e - w) * (n - so) * 0.5),
            ..AdmissionModes::default()
        },
    );
    let before = s.counts().get(&Service::Graph).copied().unwrap_or(0);
    let out = out_dir("qt-split");
    let report = run(&config(&s), &out);
    assert!(report.all_ok(), "{:?}", report.places);
    assert_same_dataset(&reference, &out);
    // One timed-out search, then its four quarters: no retry of the same.
    assert_eq!(s.counts()[&Service::Graph] - before, 5);
    let meta = report.places[0]
        .summaries
        .iter()
        .find(|l| l.starts_with("metadata:"))
        .unwrap();
    assert!(meta.contains("1 for timing out"), "{meta}");
    assert!(failed_lines(&out).is_empty());
}

#[test]
fn a_search_that_cannot_be_split_is_retried_then_recorded_for_the_next_run() {
    let s = standin();
    let reference = out_dir("qt-deep-reference");
    run(&config(&s), &reference);
    let mut c = config(&s);
    // The place's one cell may not be split: timeouts are retried as they are.
    c.metadata.max_depth = 0;
    c.limits.max_attempts = 3;
    s.inject(Service::Graph, Fault::QueryTimeout, 2);
    let out = out_dir("qt-deep-retried");
    let report = run(&c, &out);
    assert!(report.all_ok(), "{:?}", report.places);
    assert_same_dataset(&reference, &out);
    assert_eq!(report.requests[&EngineService::Graph].retries, 2);

    // Three timeouts in a row: the cell is given up on for now, recorded
    // with the reason, and the run goes on to the end (the place then has
    // no images to split, which it says).
    s.inject(Service::Graph, Fault::QueryTimeout, 3);
    let out = out_dir("qt-deep");
    let report = engine(&c, &out)
        .run(&RunOptions::default(), &Capture::default())
        .expect("a timed-out search does not abort the run");
    let meta = report.places[0]
        .summaries
        .iter()
        .find(|l| l.starts_with("metadata:"))
        .unwrap();
    assert!(meta.contains("1 failed for now"), "{meta}");
    let failed = failed_lines(&out);
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert_eq!(failed[0]["stage"], "metadata");
    assert_eq!(failed[0]["id"], "search-cell-r");
    assert_eq!(failed[0]["transient"], true);
    assert!(
        failed[0]["reason"]
            .as_str()
            .unwrap()
            .contains("Query Timeout"),
        "{failed:?}"
    );
    assert_eq!(report.to_retry(), 1);

    // The next run searches the cell again: the same dataset, nothing left.
    let again = run(&c, &out);
    assert!(again.all_ok(), "{:?}", again.places);
    assert_eq!(again.to_retry(), 0);
    assert!(failed_lines(&out).is_empty());
    assert_same_dataset(&reference, &out);
}

#[test]
fn overpass_out_of_memory_asks_for_quarters_and_timeouts_are_retried() {
    let s = standin();
    let reference = out_dir("oom-reference");
    run(&config(&s), &reference);
    // A padded z14 tile here is about 0.00058 deg² (0.022° × 0.017° plus
    // 120 m on every side); a quarter of it is well under the limit.
    with(
        &s,
        AdmissionModes {
            overpass_max_area: Some(0.0003),
            ..AdmissionModes::default()
        },
    );
    // A busy moment first: a 504 from the proxy, then a timed-out remark;
    // both are asked again after a backoff.
    s.inject(Service::Overpass, Fault::GatewayTimeout, 1);
    s.inject(Service::Overpass, Fault::RemarkTimeout, 1);
    let out = out_dir("oom");
    let capture = Capture::default();
    let report = engine(&config(&s), &out)
        .run(&RunOptions::default(), &capture)
        .unwrap();
    assert!(report.all_ok(), "{:?}", report.places);
    assert_same_dataset(&reference, &out);
    assert_eq!(report.requests[&EngineService::Overpass].retries, 2);
    let lines = capture.lines.lock().unwrap();
    assert!(
        lines.iter().any(|l| l.contains("too large for Overpass")),
        "{lines:?}"
    );
    // The split is remembered: a rerun asks Overpass for nothing.
    let cache: Vec<String> = std::fs::read_dir(out.join("grand_junction/osm_cache"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(cache.iter().any(|n| n.ends_with(".split")), "{cache:?}");
    assert!(cache.iter().any(|n| n.ends_with("-3.osm")), "{cache:?}");
    std::fs::remove_dir_all(out.join("grand_junction/semantic_masks")).unwrap();
    let again = run(&config(&s), &out);
    assert_eq!(again.requests[&EngineService::Overpass].requests, 0);
    assert_same_dataset(&reference, &out);
}

#[test]
fn overpass_slots_are_waited_for_as_its_status_page_says() {
    let s = standin();
    let reference = out_dir("slots-reference");
    run(&config(&s), &reference);
    let out = out_dir("slots");
    // Everything but the OSM first, so that the BEV stage's first query
    // comes right after the slot was taken below.
    let before_bev = RunOptions {
        stages: Stage::ALL.into_iter().filter(|s| *s < Stage::Bev).collect(),
        ..RunOptions::default()
    };
    engine(&config(&s), &out)
        .run(&before_bev, &Capture::default())
        .unwrap();
    // One slot, held 2 s after each query; another client takes it now.
    with(
        &s,
        AdmissionModes {
            overpass_slots: Some((1, Duration::from_millis(2000))),
            ..AdmissionModes::default()
        },
    );
    let other = ureq::get(format!(
        "{}/map?bbox=-108.57,39.06,-108.569,39.061",
        s.urls().overpass
    ))
    .header("User-Agent", "another client")
    .call()
    .unwrap();
    assert_eq!(other.status(), 200);
    let report = run(&config(&s), &out);
    assert!(report.all_ok(), "{:?}", report.places);
    assert_same_dataset(&reference, &out);
    let (max_in_flight, refused) = s.overpass_counts();
    assert_eq!(max_in_flight, 1, "never two Overpass queries at once");
    assert_eq!(refused, 1, "one 429, then the slot the status page named");
    let waited = report.waited[&EngineService::Overpass];
    assert!(waited >= Duration::from_secs(2), "{waited:?}");
    let line = report.wait_line().unwrap();
    assert!(line.contains("for Overpass slots"), "{line}");
}

#[test]
fn mapillary_rate_limit_windows_are_waited_out() {
    let s = standin();
    let reference = out_dir("window-reference");
    run(&config(&s), &reference);
    with(
        &s,
        AdmissionModes {
            mapillary_window: Some((2, Duration::from_millis(400))),
            ..AdmissionModes::default()
        },
    );
    let mut c = config(&s);
    // Fewer attempts than windows to wait: windows are not attempts.
    c.limits.max_attempts = 2;
    for w in c.limits.windows_s.values_mut() {
        *w = 0.4;
    }
    let out = out_dir("window");
    let report = run(&c, &out);
    assert!(report.all_ok(), "{:?}", report.places);
    assert_same_dataset(&reference, &out);
    assert!(
        report.waited.contains_key(&EngineService::Tiles),
        "{:?}",
        report.waited
    );
}

#[test]
fn the_daily_tile_budget_stops_the_run_cleanly_and_it_resumes() {
    let s = standin();
    let reference = out_dir("budget-reference");
    run(&config(&s), &reference);
    let mut c = config(&s);
    c.limits.tiles_per_day = 2;
    c.limits.concurrency = 1;
    c.limits.state_dir = Some(out_dir("budget-state"));
    let out = out_dir("budget");
    match engine(&c, &out).run(&RunOptions::default(), &Capture::default()) {
        Err(EngineError::Budget(why)) => {
            assert!(why.contains("budget of 2 coverage tiles"), "{why}");
            assert!(why.contains("run again after"), "{why}");
        }
        other => panic!("expected a clean stop, got {:?}", other.map(|r| r.places)),
    }
    // Another run the same day stops at once, before any tile request.
    let tiles_before = s.counts()[&Service::Tiles];
    assert!(matches!(
        engine(&c, &out).run(&RunOptions::default(), &Capture::default()),
        Err(EngineError::Budget(_))
    ));
    assert_eq!(s.counts()[&Service::Tiles], tiles_before);
    // With budget left (a new day), it resumes to the same dataset.
    c.limits.tiles_per_day = 1000;
    let report = run(&c, &out);
    assert!(report.all_ok(), "{:?}", report.places);
    assert_same_dataset(&reference, &out);
}

#[test]
fn a_sharded_job_never_runs_parallel_workers_against_a_public_overpass() {
    let s = standin();
    let mut c = config(&s);
    c.services.overpass = "https://overpass-api.de/api".into();
    let out = out_dir("public-overpass");
    let opts = RunOptions {
        mode: Mode::Shard(ShardSpec { index: 0, count: 2 }),
        ..RunOptions::default()
    };
    match engine(&c, &out).run(&opts, &Capture::default()) {
        Err(EngineError::Shards(why)) => {
            assert!(why.contains("public Overpass instance"), "{why}");
            assert!(why.contains("overpass_url"), "{why}");
        }
        other => panic!("expected a refusal, got {:?}", other.map(|r| r.places)),
    }
    assert!(s.counts().is_empty(), "refused before any request");
    // Shards that never ask Overpass (no BEV stage) are not refused.
    c.disabled_stages = vec![Stage::Bev];
    let opts = RunOptions {
        mode: Mode::Shard(ShardSpec { index: 0, count: 2 }),
        ..RunOptions::default()
    };
    assert!(
        !matches!(engine(&c, &out).run(&opts, &Capture::default()), Err(EngineError::Shards(ref w)) if w.contains("public Overpass")),
        "without the BEV stage the shards never ask Overpass"
    );
}
