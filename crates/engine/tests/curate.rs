//! `mapit curate` end to end against the stand-in: a complete dataset, the
//! same dataset after any number of interruptions, faults survived or
//! reported, and the token nowhere.

mod common;

use std::collections::BTreeSet;

use common::*;
use mapit_engine::{RunOptions, Service as EngineService};
use mapit_standin::{Fault, Modes, Service, TileAuth};
use serde_json::Value;

fn json(p: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    // serde_json rejects NaN/Infinity: this is the strict-JSON check.
    serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not strict JSON: {e}", p.display()))
}

/// The recorded entities that MIA's rural pipeline keeps, computed here
/// from the raw fixture JSON with the spec's formulas, not with the
/// code under test.
fn expected_filtered() -> BTreeSet<String> {
    let dir = fixtures().join("mapillary/graph");
    let mut out = BTreeSet::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "json") {
            continue;
        }
        let v: Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
        if v.get("geometry").is_none() {
            continue; // a user, not an image
        }
        let f = |k: &str| v[k].as_f64();
        let has = |k: &str| !v[k].is_null();
        let required =
            has("thumb_2048_url") && has("computed_geometry") && !v["sfm_cluster"]["id"].is_null();
        let recent = f("captured_at").is_some_and(|t| t >= 1_483_228_800_000.0);
        let cam = matches!(v["camera_type"].as_str(), Some("perspective" | "fisheye"));
        let a = f("computed_compass_angle").unwrap() - f("compass_angle").unwrap();
        let angle = (((a + 180.0) % 360.0 + 360.0) % 360.0 - 180.0).abs() < 20.0;
        let (g, c) = (
            &v["geometry"]["coordinates"],
            &v["computed_geometry"]["coordinates"],
        );
        let (lon1, lat1, lon2, lat2) = (
            c[0].as_f64().unwrap().to_radians(),
            c[1].as_f64().unwrap().to_radians(),
            g[0].as_f64().unwrap().to_radians(),
            g[1].as_f64().unwrap().to_radians(),
        );
        let h = ((lat2 - lat1) / 2.0).sin().powi(2)
            + lat1.cos() * lat2.cos() * ((lon2 - lon1) / 2.0).sin().powi(2);
        let loc = 2.0 * h.sqrt().asin() * 6_378_137.0 < 3.0;
        let exif = f("exif_orientation") == Some(1.0);
        if required && recent && cam && angle && loc && exif {
            out.insert(v["id"].as_str().unwrap().to_owned());
        }
    }
    out
}

fn ids_of(v: &Value, key: &str) -> BTreeSet<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|e| e[key].as_str().unwrap().to_owned())
        .collect()
}

#[test]
fn a_small_place_becomes_a_complete_dataset() {
    let s = standin();
    let out = out_dir("complete");
    let report = run(&config(&s), &out);
    let place = out.join("grand_junction");

    // Stage 1: the boundary, in MIA's entry shape, holding the sequence.
    let b = json(&place.join("boundary_info.json"));
    assert_eq!(b["name"], "Grand Junction");
    assert_eq!(b["bound_type"], "auto_bbox");
    let bb = &b["bbox"];
    assert!(bb["south"].as_f64().unwrap() < 39.0657 && bb["north"].as_f64().unwrap() > 39.0692);

    // Stage 4: MIA's rural semantics on the recorded entities.
    let filtered = ids_of(&json(&place.join("cache/filtered.json")), "id");
    let expected = expected_filtered();
    assert!(!expected.is_empty());
    assert_eq!(filtered, expected);
    let table = mapit_table::Table::from_parquet(
        &std::fs::read(place.join("image_metadata_filtered.parquet")).unwrap(),
    )
    .unwrap();
    let parquet_ids: BTreeSet<String> = table
        .utf8("id")
        .unwrap()
        .iter()
        .map(|x| x.clone().unwrap())
        .collect();
    assert_eq!(parquet_ids, expected);
    let yields = std::fs::read_to_string(place.join("filter_report.txt")).unwrap();
    assert!(yields.contains("angle_discrip_filter keeps"), "{yields}");

    // Stages 5–6: every keyframe has a 512 px image and a view in dump.json.
    let dump = json(&place.join("dump.json"));
    let mut views = BTreeSet::new();
    for (_, seq) in dump.as_object().unwrap() {
        for (name, view) in seq["views"].as_object().unwrap() {
            let cam = &seq["cameras"][name];
            assert_eq!(cam["model"], "PINHOLE");
            assert_eq!(
                (cam["width"].as_u64(), cam["height"].as_u64()),
                (Some(512), Some(384))
            );
            assert_eq!(view["R_c2w"].as_array().unwrap().len(), 3);
            views.insert(name.strip_suffix("_undistorted").unwrap().to_owned());
        }
    }
    assert!(!views.is_empty());
    assert!(views.is_subset(&expected));
    let opencv = jpeg_layout(include_bytes!("golden/opencv-imwrite-default.jpg"));
    assert_eq!(opencv.sampling, [(2, 2), (1, 1), (1, 1)]);
    for id in &views {
        let jpg = std::fs::read(place.join(format!("images/{id}_undistorted.jpg"))).unwrap();
        let img = mapit_photo::decode_rgb(&jpg, 8192).unwrap();
        assert_eq!((img.width, img.height), (512, 384));
        // Encoded as MIA's `cv2.imwrite` encodes: OpenCV's defaults,
        // quality 95 and 4:2:0 chroma.
        assert_eq!(jpeg_layout(&jpg), opencv, "{id}");
        // Stage 7: both masks, in the shapes MIA's loader reads.
        let sem = mapit_core::npy::decode(
            &std::fs::read(place.join(format!("semantic_masks/{id}.npy"))).unwrap(),
        )
        .unwrap();
        assert_eq!(sem.shape, [224, 224, 9]);
        let flood = mapit_core::npy::decode(
            &std::fs::read(place.join(format!("flood_fill/{id}.npy"))).unwrap(),
        )
        .unwrap();
        assert_eq!(flood.shape, [224, 224]);
    }
    // Stage 8: every pair in exactly one split, ids as integers.
    let split = json(&place.join("split.json"));
    let mut listed = BTreeSet::new();
    for stage in ["train", "val", "test"] {
        for id in split[stage]["grand_junction"].as_array().unwrap() {
            assert!(
                listed.insert(id.as_u64().unwrap().to_string()),
                "{id} twice"
            );
        }
    }
    assert_eq!(listed, views);
    assert!(out.join("splits.json").exists());

    // Requests: one metadata search for the whole place, one Overpass
    // answer per z14 tile with images, one download per kept image.
    assert_eq!(report.kept_pairs(), views.len());
    let counts = s.counts();
    assert_eq!(counts.get(&Service::Nominatim), Some(&1));
    assert_eq!(counts.get(&Service::Cdn), Some(&views.len()));
    assert_eq!(counts.get(&Service::Graph), Some(&1));
    assert_eq!(report.requests[&EngineService::Graph].requests, 1);
    let line = report.request_line();
    assert!(line.contains("requests per pair"), "{line}");
    assert!(report.all_ok(), "{:?}", report.places);

    // A rerun fetches nothing and changes nothing.
    let before = tree(&out);
    let again = run(&config(&s), &out);
    assert_eq!(again.total_requests(), 0, "{}", again.request_line());
    assert_eq!(tree(&out), before);
}

#[test]
fn interrupted_runs_resume_to_the_same_dataset() {
    let s = standin();
    // One worker, so an abort wastes at most one image's work.
    let mut c = config(&s);
    c.limits.concurrency = 1;
    let reference = out_dir("resume-reference");
    run(&c, &reference);
    for every in [2u64, 7] {
        let out = out_dir(&format!("resume-every-{every}"));
        let mut runs = 0;
        loop {
            runs += 1;
            assert!(runs < 200, "never finished");
            let opts = RunOptions {
                abort_after_writes: Some(every),
                ..RunOptions::default()
            };
            match engine(&c, &out).run(&opts, &Capture::default()) {
                Ok(_) => break,
                Err(mapit_engine::EngineError::Aborted) => continue,
                Err(e) => panic!("{e}"),
            }
        }
        assert!(runs > 1);
        assert_same_tree(&reference, &out);
    }
}

/// The secret part of the token must appear in no file and no message.
fn assert_no_token(root: &std::path::Path, lines: &[String]) {
    let secret = TOKEN.rsplit('|').next().unwrap();
    for (path, bytes) in tree(root) {
        let text = String::from_utf8_lossy(&bytes);
        assert!(
            !text.contains(secret) && !text.contains(TOKEN),
            "token in {path}"
        );
    }
    for l in lines {
        assert!(!l.contains(secret), "token in message {l:?}");
    }
}

#[test]
fn transient_faults_at_every_stage_are_survived() {
    // One stand-in for both runs: its URLs (port included) are in the data.
    let s = standin();
    let reference = out_dir("faults-reference");
    run(&config(&s), &reference);

    s.inject(Service::Nominatim, Fault::ServerError, 1);
    s.inject(Service::Nominatim, Fault::RateLimited, 1);
    s.inject(Service::Tiles, Fault::RateLimited, 2);
    s.inject(Service::Tiles, Fault::Truncated, 1);
    s.inject(Service::Graph, Fault::RateLimited, 2);
    s.inject(Service::Graph, Fault::Truncated, 1);
    s.inject(Service::Cdn, Fault::Truncated, 1);
    s.inject(Service::Cdn, Fault::ServerError, 1);
    // Slower than the timeout: a timed-out request is retried.
    s.inject(Service::Overpass, Fault::Slow(2500), 1);
    s.inject(Service::Overpass, Fault::ServerError, 1);
    let mut c = config(&s);
    c.limits.timeout_s = 1.0;
    c.limits.overpass_timeout_s = 1.0;
    let out = out_dir("faults");
    let capture = Capture::default();
    let report = engine(&c, &out)
        .run(&RunOptions::default(), &capture)
        .unwrap();
    assert!(report.all_ok(), "{:?}", report.places);
    // Every fault cost a retry, and nothing else differs. (A truncated
    // answer for one of the empty tiles is a complete empty answer, so the
    // tiles may see one retry fewer than faults.)
    let retries = |s: EngineService| report.requests[&s].retries;
    assert_eq!(
        retries(EngineService::Nominatim),
        2,
        "{:?}",
        report.requests
    );
    assert!(
        (2..=3).contains(&retries(EngineService::Tiles)),
        "{:?}",
        report.requests
    );
    assert_eq!(retries(EngineService::Graph), 3, "{:?}", report.requests);
    assert_eq!(retries(EngineService::Cdn), 2, "{:?}", report.requests);
    assert_eq!(retries(EngineService::Overpass), 2, "{:?}", report.requests);
    assert_same_tree(&reference, &out);
    assert_eq!(
        std::fs::read(out.join("grand_junction/failed.jsonl")).unwrap(),
        b""
    );
    assert_no_token(&out, &capture.lines.lock().unwrap());
}

#[test]
fn downloads_that_keep_failing_are_reported_then_retried() {
    let s = standin();
    let mut c = config(&s);
    c.limits.concurrency = 1;
    c.limits.max_attempts = 3;
    // The first image's three attempts all fail.
    s.inject(Service::Cdn, Fault::ServerError, 3);
    let out = out_dir("failed-downloads");
    let capture = Capture::default();
    let report = engine(&c, &out)
        .run(&RunOptions::default(), &capture)
        .unwrap();
    let place = &report.places[0];
    assert_eq!(place.failed, 1);
    let failed = std::fs::read_to_string(out.join("grand_junction/failed.jsonl")).unwrap();
    let lines: Vec<Value> = failed
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 1, "{failed}");
    assert_eq!(lines[0]["stage"], "images");
    assert_eq!(lines[0]["transient"], true);
    assert!(
        lines[0]["reason"].as_str().unwrap().contains("500"),
        "{failed}"
    );
    let id = lines[0]["id"].as_str().unwrap();
    assert!(!out
        .join(format!("grand_junction/images/{id}_undistorted.jpg"))
        .exists());
    // The dump and the split hold only what exists.
    let dump = std::fs::read_to_string(out.join("grand_junction/dump.json")).unwrap();
    assert!(!dump.contains(&format!("\"{id}_undistorted\"")));
    assert_eq!(report.kept_pairs() + 1, expected_filtered().len());
    assert_no_token(&out, &capture.lines.lock().unwrap());

    // The next run retries it and completes the dataset.
    let report = run(&c, &out);
    assert!(report.all_ok(), "{:?}", report.places);
    assert!(out
        .join(format!("grand_junction/images/{id}_undistorted.jpg"))
        .exists());
    assert_eq!(
        std::fs::read(out.join("grand_junction/failed.jsonl")).unwrap(),
        b""
    );
}

#[test]
fn a_rejected_token_stops_the_run_and_is_never_printed() {
    let s = standin();
    let mut c = config(&s);
    c.limits.concurrency = 1;
    let out = out_dir("rejected-token");
    // Well formed, but the stand-in accepts only tokens longer than 10.
    let token = mapit_mapillary::request::Token::new("MLY|short").unwrap();
    let e = mapit_engine::Engine::new(c, out.clone(), Some(token))
        .unwrap()
        .run(&RunOptions::default(), &Capture::default())
        .unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("InvalidToken") && !text.contains("MLY|short"),
        "{text}"
    );
    // Stopped at the first tile: one try with the header and one with the
    // token in the query (a tile server may take only that form), no
    // retries of a bad token.
    assert_eq!(
        s.counts().get(&Service::Tiles),
        Some(&2),
        "{:?}",
        s.counts()
    );
}

#[test]
fn requests_per_kept_pair_stay_under_1_3_at_scale() {
    // The eight recorded images give 4 pairs, too few to amortise a place's
    // fixed requests (Nominatim, tiles, one search, Overpass). The stand-in
    // adds 24 synthetic copies of the recorded sequence, 50 m apart: the
    // engine must then need at most 1.3 requests per kept FPV/BEV pair.
    let mut o = mapit_standin::Options::new(fixtures());
    o.replicas = 24;
    let s = mapit_standin::StandIn::start(o).unwrap();
    let out = out_dir("scale");
    let report = run(&config(&s), &out);
    let per_pair = report.requests_per_pair().expect("pairs were kept");
    eprintln!("{}", report.request_line());
    assert!(
        report.kept_pairs() >= 50,
        "only {} pairs: {}",
        report.kept_pairs(),
        report.request_line()
    );
    assert!(per_pair <= 1.3, "{}", report.request_line());
}

#[test]
fn coverage_tiles_work_with_whichever_token_form_the_server_takes() {
    // Mapillary documents `?access_token=` for tiles; whether the tile
    // server takes the header is unverified. Either way the dataset is the
    // same, the Graph API still gets the header only (the stand-in refuses
    // a token in a Graph URL), and the token reaches no file or message.
    let s = standin();
    let reference = out_dir("tileauth-either");
    let first = run(&config(&s), &reference);
    let tiles = first.requests[&EngineService::Tiles].requests;
    for (mode, name) in [
        (TileAuth::QueryOnly, "query"),
        (TileAuth::HeaderOnly, "header"),
    ] {
        s.set_modes(Modes {
            tile_auth: mode,
            ranges: true,
            ..Modes::default()
        });
        let c = config(&s);
        let out = out_dir(&format!("tileauth-{name}"));
        let capture = Capture::default();
        let report = engine(&c, &out)
            .run(&RunOptions::default(), &capture)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(report.all_ok(), "{name}: {:?}", report.places);
        assert_same_tree(&reference, &out);
        let lines = capture.lines.lock().unwrap().clone();
        let switched = lines.iter().any(|l| l.contains("rest of the run"));
        let sent = report.requests[&EngineService::Tiles].requests;
        if mode == TileAuth::QueryOnly {
            // One refusal per worker at most before the switch sticks.
            assert!(switched, "{lines:?}");
            assert!(
                sent > tiles && sent <= tiles + c.limits.concurrency as u64,
                "{sent} vs {tiles}"
            );
        } else {
            assert!(!switched, "{lines:?}");
            assert_eq!(sent, tiles);
        }
        assert_no_token(&out, &lines);
    }
}
