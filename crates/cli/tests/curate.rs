//! `mapit curate` as a user runs it, against the stand-in: a malformed
//! token stops everything before any request, a run killed with SIGKILL at
//! random moments and restarted ends with the same files as one that was
//! never interrupted, the datasets load with pandas/numpy as MIA reads
//! them, and the token appears in no output.

mod common;
use common::{browser_check, fixtures, mapit, tmp};

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use mapit_fixtures::tree;
use mapit_standin::{Options, StandIn};

const TOKEN: &str = "MLY|777000777|cliT0kenSecretPart0123456789";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A TOML config for the stand-in's place, with quick retries.
fn config(dir: &Path) -> PathBuf {
    config_with(dir, "", "")
}

/// [`config`] with more `[limits]` keys and more tables.
fn config_with(dir: &Path, limits: &str, tables: &str) -> PathBuf {
    write(
        dir,
        "curate.toml",
        &format!(
            r#"
filter_pipeline = "mia_rural"
[[places]]
name = "Grand Junction"
[limits]
backoff_base_ms = 5
backoff_max_ms = 50
rates = {{ nominatim = 1000.0, overpass = 1000.0 }}
{limits}
[split]
block_m = 60.0
buffer_m = 0.0
{tables}
"#
        ),
    )
}

fn curate_cmd(s: &StandIn, config: &Path, out: &Path, token_file: &Path) -> Command {
    let u = s.urls();
    let mut c = Command::new(env!("CARGO_BIN_EXE_mapit"));
    c.arg("curate")
        .arg("--config")
        .arg(config)
        .arg("--out")
        .arg(out)
        .arg("--token-file")
        .arg(token_file)
        .args(["--nominatim-url", &u.nominatim])
        .args(["--mapillary-tiles-url", &u.tiles])
        .args(["--mapillary-graph-url", &u.graph])
        .args(["--overpass-url", &u.overpass])
        .args(["--concurrency", "1"])
        .env_remove("MAPILLARY_TOKEN")
        // The daily tile count belongs to no dataset: keep the tests' own.
        .env("MAPIT_STATE_DIR", out.with_extension("state"));
    c
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn a_malformed_token_is_rejected_before_any_request() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let dir = tmp("curate-badtoken");
    let cfg = config(&dir);
    for bad in ["mapillary_key\n", "MLY|12 34|pasted with a space", ""] {
        let token = write(&dir, "token", bad);
        let o = curate_cmd(&s, &cfg, &dir.join("out"), &token)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        let t = text(&o);
        assert!(t.contains("token"), "{t}");
        assert!(
            !t.contains("pasted with a space") && !t.contains("mapillary_key"),
            "{t}"
        );
    }
    assert!(s.counts().values().all(|&n| n == 0), "{:?}", s.counts());
    assert!(!dir.join("out").exists());
}

#[test]
fn the_summary_says_what_was_waited_for_and_what_waits_for_a_retry() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let dir = tmp("curate-waits");
    let token = write(&dir, "token", TOKEN);
    // Mapillary's windows as the stand-in keeps them: two requests per
    // half second; the config waits out half a second.
    let cfg = config_with(
        &dir,
        "max_attempts = 2\nwindows_s = { tiles = 0.5, graph = 0.5 }",
        "[metadata]\nmax_depth = 0",
    );
    s.set_modes(mapit_standin::Modes {
        admission: mapit_standin::AdmissionModes {
            mapillary_window: Some((2, Duration::from_millis(500))),
            ..Default::default()
        },
        ..Default::default()
    });
    let o = curate_cmd(&s, &cfg, &dir.join("out"), &token)
        .output()
        .unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        t.contains("waited ") && t.contains("s for tiles rate-limit windows"),
        "{t}"
    );
    assert!(!t.contains("waiting for a retry"), "{t}");

    // The place's one search times out on every attempt: recorded, said,
    // and the exit code asks for another run.
    s.set_modes(mapit_standin::Modes::default());
    s.inject(
        mapit_standin::Service::Graph,
        mapit_standin::Fault::QueryTimeout,
        2,
    );
    let o = curate_cmd(&s, &cfg, &dir.join("out2"), &token)
        .output()
        .unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("items waiting for a retry: 1 "), "{t}");
    let failed = std::fs::read_to_string(dir.join("out2/grand_junction/failed.jsonl")).unwrap();
    assert!(
        failed.contains("search-cell-r") && failed.contains("Query Timeout"),
        "{failed}"
    );
    // Asked again, it completes.
    let o = curate_cmd(&s, &cfg, &dir.join("out2"), &token)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

#[test]
fn killed_runs_resume_to_the_same_dataset() {
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let dir = tmp("curate-kill");
    let cfg = config(&dir);
    let token = write(&dir, "token", &format!("{TOKEN}\n"));

    let reference = dir.join("reference");
    let o = curate_cmd(&s, &cfg, &reference, &token).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let line = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(line.contains("requests per pair"), "{line}");
    assert!(!text(&o).contains("cliT0kenSecretPart"), "token printed");

    // Kill at pseudo-random moments, later each time, until a run finishes.
    let out = dir.join("killed");
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut kills = 0;
    for attempt in 0..40 {
        let mut child = curate_cmd(&s, &cfg, &out, &token)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let ms = 40 + attempt * 60 + seed % 150;
        std::thread::sleep(Duration::from_millis(ms));
        if child.try_wait().unwrap().is_some() {
            break;
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
    }
    assert!(kills > 0, "the run finished before the first kill");
    eprintln!("killed {kills} times");
    // One last, uninterrupted run finishes whatever is left.
    let o = curate_cmd(&s, &cfg, &out, &token).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));

    let (a, b) = (tree(&reference), tree(&out));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(v == &b[k], "{k} differs after {kills} kills");
    }
    for (k, v) in &b {
        assert!(
            !String::from_utf8_lossy(v).contains("cliT0kenSecretPart"),
            "token in {k}"
        );
    }
    pandas_check(&reference.join("grand_junction"));
}

#[test]
fn sharded_processes_killed_with_sigkill_give_the_one_run_dataset() {
    // The recorded sequence copied over several z14 tiles, so both shards
    // have work.
    let mut o = Options::new(fixtures());
    o.replicas = 24;
    o.replica_step_m = 120.0;
    let s = StandIn::start(o).unwrap();
    let dir = tmp("curate-shard-kill");
    let cfg = config(&dir);
    let token = write(&dir, "token", &format!("{TOKEN}\n"));
    let reference = dir.join("reference");
    let o = curate_cmd(&s, &cfg, &reference, &token).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));

    let out = dir.join("sharded");
    let shard = |k: u32| {
        let mut c = curate_cmd(&s, &cfg, &out, &token);
        c.args(["--shard", &format!("{k}/2")]);
        c
    };
    // The finalize step names what is missing and exits with an error.
    let o = curate_cmd(&s, &cfg, &out, &token)
        .arg("--finalize")
        .output()
        .unwrap();
    assert_ne!(o.status.code(), Some(0), "{}", text(&o));
    // Shard 1, killed with SIGKILL at moments later each time until a run
    // of it finishes; shard 0 runs once.
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut kills = 0;
    for attempt in 0..60 {
        let mut child = shard(1)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        std::thread::sleep(Duration::from_millis(60 + attempt * 40 + seed % 120));
        if child.try_wait().unwrap().is_some() {
            break;
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
    }
    assert!(kills > 0, "shard 1 finished before the first kill");
    let o = shard(1).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("shard 1/2: requests"), "{}", text(&o));
    let o = curate_cmd(&s, &cfg, &out, &token)
        .arg("--finalize")
        .output()
        .unwrap();
    assert_ne!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("missing shards (no report): 0"),
        "{}",
        text(&o)
    );
    // Shard 0 as a Kubernetes Indexed Job pod runs it: the index from the
    // environment, the count from --shards (a config that cannot say it).
    let o = curate_cmd(&s, &cfg, &out, &token)
        .args(["--shard", "env", "--shards", "2"])
        .env("JOB_COMPLETION_INDEX", "0")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("shard 0/2: requests"), "{}", text(&o));
    let o = curate_cmd(&s, &cfg, &out, &token)
        .arg("--finalize")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("job: requests"), "{}", text(&o));

    let (a, mut b) = (tree(&reference), tree(&out));
    b.retain(|k, _| !k.starts_with("shards/"));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(v == &b[k], "{k} differs after {kills} kills of shard 1");
    }
}

#[test]
fn a_curated_dataset_gets_statistics_and_a_site() {
    // The issue's end-to-end path: the data engine against the stand-in,
    // then `mapit stats` and `mapit site` on what it made, checked in
    // headless Chromium.
    let s = StandIn::start(Options::new(fixtures())).unwrap();
    let dir = tmp("curate-site");
    let cfg = config(&dir);
    let token = write(&dir, "token", &format!("{TOKEN}\n"));
    let data = dir.join("data");
    let o = curate_cmd(&s, &cfg, &data, &token).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let masks = std::fs::read_dir(data.join("grand_junction/semantic_masks"))
        .unwrap()
        .count();
    assert!(masks > 0);

    let o = mapit(&["stats", data.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(data.join("stats.json")).unwrap()).unwrap();
    assert_eq!(stats["locations"], 1);
    assert_eq!(stats["pairs"].as_u64().unwrap() as usize, masks);
    assert!(stats["area_km2"].as_f64().unwrap() > 0.0);
    // Yields of every stage, from the files the engine left, in funnel order.
    let y = stats["places"][0]["yields"].as_object().unwrap();
    // (The stand-in's coverage tiles hold no usable image ids, so metadata
    // comes from the Graph searches alone and the funnel starts there.)
    let counts: Vec<u64> = y
        .iter()
        .filter(|(k, _)| !k.starts_with("1 "))
        .map(|(_, v)| v.as_u64().unwrap())
        .collect();
    assert!(counts.len() >= 6, "{y:?}");
    assert!(
        counts.windows(2).all(|w| w[0] >= w[1]),
        "a funnel never grows: {y:?}"
    );
    assert_eq!(y["6 BEV masks"].as_u64().unwrap() as usize, masks);

    let site = dir.join("site");
    let o = mapit(&[
        "site",
        data.to_str().unwrap(),
        "-o",
        site.to_str().unwrap(),
        "--no-tiles",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(site.join("index.html").is_file());
    browser_check(&site);
}

/// Reads the dataset as MIA's Python does (pandas, numpy, strict JSON),
/// when pandas is installed (CI installs it).
fn pandas_check(place: &Path) {
    let script = format!(
        r#"
import json, numpy as np, pandas as pd, os
d = "{place}"
def strict(s):
    raise ValueError("non-standard JSON constant " + s)
dump = json.load(open(d + "/dump.json"), parse_constant=strict)
views = [v for seq in dump.values() for v in seq["views"]]
meta = pd.read_parquet(d + "/image_metadata_filtered_processed.parquet")
assert sorted(meta["id"]) == sorted(v.split("_")[0] for v in views), (list(meta["id"]), views)
assert meta["computed_geometry.lat"].notna().all()
assert list(meta["computed_rotation"].iloc[0]) and len(meta["computed_rotation"].iloc[0]) == 3
pts = pd.read_parquet(d + "/image_points.parquet")
assert "geometry.long" in pts.columns
allm = pd.read_parquet(d + "/image_metadata.parquet")
assert len(allm) >= len(meta)
for v in views:
    i = v.split("_")[0]
    m = np.load(d + "/semantic_masks/" + i + ".npy")
    f = np.load(d + "/flood_fill/" + i + ".npy")
    assert m.shape == (224, 224, 9) and m.dtype == np.bool_
    assert f.shape == (224, 224) and f.dtype == np.uint8
    assert os.path.exists(d + "/images/" + v + ".jpg")
split = json.load(open(d + "/split.json"))
ids = [i for s in split.values() for l in s.values() for i in l]
assert sorted(str(i) for i in ids) == sorted(v.split("_")[0] for v in views)
print("pandas ok")
"#,
        place = place.display()
    );
    let r = Command::new("python3").args(["-c", &script]).output();
    match r {
        Ok(o) if o.status.success() => {
            assert!(String::from_utf8_lossy(&o.stdout).contains("pandas ok"))
        }
        Ok(o)
            if String::from_utf8_lossy(&o.stderr).contains("No module named")
                && std::env::var_os("CI").is_none() =>
        {
            eprintln!("pandas not installed: skipped the pandas check (CI runs it)")
        }
        Ok(o) => panic!("pandas check failed: {}", text(&o)),
        Err(e) if std::env::var_os("CI").is_none() => eprintln!("no python3: {e}"),
        Err(e) => panic!("no python3: {e}"),
    }
}
