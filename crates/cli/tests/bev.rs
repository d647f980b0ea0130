//! `mapit bev` end to end: real fixtures in, files numpy can read out.

mod common;
use common::{fixtures, mapit, tmp};

use std::path::{Path, PathBuf};
use std::process::Command;

/// `mapit bev --osm OSM --poses POSES --out OUT` plus `extra` arguments.
fn bev(osm: &Path, poses: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let (o, p, d) = (
        osm.to_str().unwrap(),
        poses.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let mut args = vec!["bev", "--osm", o, "--poses", p, "--out", d];
    args.extend_from_slice(extra);
    mapit(&args)
}

fn write_poses(dir: &Path, json: &str) -> PathBuf {
    let p = dir.join("poses.json");
    std::fs::write(&p, json).unwrap();
    p
}

/// Loads the outputs with NumPy, when it is installed (CI installs it).
fn numpy_check(out: &Path, ids: &[&str]) {
    let script = format!(
        r#"
import numpy as np, sys
for i in {ids:?}:
    m = np.load("{out}/semantic_masks/%s.npy" % i)
    f = np.load("{out}/flood_fill/%s.npy" % i)
    assert m.shape == (224, 224, 9) and m.dtype == np.bool_, (m.shape, m.dtype)
    assert f.shape == (224, 224) and f.dtype == np.uint8, (f.shape, f.dtype)
    assert set(np.unique(f)) <= {{0, 127}}
    assert m[..., 0].any()
print("numpy ok")
"#,
        out = out.display()
    );
    let r = Command::new("python3").args(["-c", &script]).output();
    match r {
        Ok(o) if o.status.success() => {
            assert!(String::from_utf8_lossy(&o.stdout).contains("numpy ok"))
        }
        Ok(o)
            if String::from_utf8_lossy(&o.stderr).contains("No module named 'numpy'")
                && std::env::var_os("CI").is_none() =>
        {
            eprintln!("numpy not installed: skipped the numpy.load check (CI runs it)")
        }
        Ok(o) => panic!("numpy check failed: {}", String::from_utf8_lossy(&o.stderr)),
        Err(e) => panic!("python3 not runnable: {e}"),
    }
}

#[test]
fn renders_masks_numpy_reads_and_resumes() {
    let dir = tmp("ok");
    let osm = fixtures().join("osm/overpass-xml/neukolln.osm");
    let poses = write_poses(
        &dir,
        r#"[{"id": "a", "lat": 52.4734, "lon": 13.44085, "heading": 60},
            {"id": "b", "lat": 52.4734, "lon": 13.44085, "heading": 240}]"#,
    );
    let out = dir.join("out");
    let args = [
        "bev",
        "--osm",
        osm.to_str().unwrap(),
        "--poses",
        poses.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--preview",
    ];
    let r = mapit(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for f in [
        "semantic_masks/a.npy",
        "flood_fill/a.npy",
        "preview/a.png",
        "semantic_masks/b.npy",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let png = std::fs::read(out.join("preview/a.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let m =
        mapit_core::npy::decode(&std::fs::read(out.join("semantic_masks/a.npy")).unwrap()).unwrap();
    assert_eq!(m.shape, vec![224, 224, 9]);
    numpy_check(&out, &["a", "b"]);

    // A rerun writes only what is missing.
    std::fs::remove_file(out.join("flood_fill/b.npy")).unwrap();
    let before = std::fs::metadata(out.join("semantic_masks/a.npy"))
        .unwrap()
        .modified()
        .unwrap();
    let r = mapit(&args);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.success() && err.contains("1 masks written, 1 already there"),
        "{err}"
    );
    assert_eq!(
        std::fs::metadata(out.join("semantic_masks/a.npy"))
            .unwrap()
            .modified()
            .unwrap(),
        before
    );
    assert!(out.join("flood_fill/b.npy").is_file());
    // No temporary files are left behind.
    for d in ["semantic_masks", "flood_fill", "preview"] {
        for e in std::fs::read_dir(out.join(d)).unwrap() {
            let name = e.unwrap().file_name().into_string().unwrap();
            assert!(!name.starts_with('.'), "leftover {name}");
        }
    }
}

#[test]
fn bad_poses_are_reported_one_by_one_and_the_rest_rendered() {
    let dir = tmp("bad");
    let osm = fixtures().join("osm/overpass-xml/tiny_loop.osm");
    let data = mapit_osm::read_any(&std::fs::read(&osm).unwrap()).unwrap();
    let street = data
        .ways
        .iter()
        .find(|w| w.tags.contains_key("highway"))
        .unwrap();
    let p = street.coords[0];
    let poses = write_poses(
        &dir,
        &format!(
            r#"[{{"id": "good", "lat": {}, "lon": {}, "heading": 10}},
                {{"id": "far", "lat": 0.5, "lon": 0.5, "heading": 0}},
                {{"id": "nolon", "lat": 1.0, "heading": 0}},
                {{"id": "../escape", "lat": {}, "lon": {}, "heading": 0}}]"#,
            p.lat, p.lon, p.lat, p.lon
        ),
    );
    let out = dir.join("out");
    let r = bev(&osm, &poses, &out, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("pose far") && err.contains("outside the OSM data"),
        "{err}"
    );
    assert!(err.contains("(nolon)") && err.contains("lon"), "{err}");
    assert!(err.contains("../escape"), "{err}");
    assert!(out.join("semantic_masks/good.npy").is_file());
    assert!(!dir.join("escape.npy").exists());
}

#[test]
fn unreadable_and_error_osm_files_fail_with_their_name() {
    let dir = tmp("osmerr");
    let poses = write_poses(&dir, "[]");
    let out = dir.join("out");
    let remark = fixtures().join("osm/overpass-edge/remark-runtime-error-01.xml");
    let r = bev(&remark, &poses, &out, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2));
    assert!(
        err.contains("remark-runtime-error-01.xml") && err.contains("Overpass"),
        "{err}"
    );
    let r = mapit(&[
        "bev",
        "--osm",
        "/nonexistent.osm",
        "--poses",
        poses.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&r.stderr).contains("/nonexistent.osm"));
}

#[test]
fn help_version_and_usage_errors_follow_clap_conventions() {
    let r = mapit(&["--version"]);
    assert!(r.status.success() && String::from_utf8_lossy(&r.stdout).starts_with("mapit "));
    let r = mapit(&["bev", "--help"]);
    assert!(String::from_utf8_lossy(&r.stdout).contains("--infer-sidewalks"));
    let r = mapit(&["bev"]);
    assert_eq!(r.status.code(), Some(2));
    let r = mapit(&["style", "mia-2024"]);
    assert!(String::from_utf8_lossy(&r.stdout).contains("name = \"mia-2024\""));
}

#[test]
fn the_demo_runs_on_its_embedded_data() {
    let dir = tmp("demo");
    let r = mapit(&["-q", "demo", "--out", dir.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for style in ["mapit", "mia-2024"] {
        let n = std::fs::read_dir(dir.join(style).join("preview"))
            .unwrap()
            .count();
        assert_eq!(n, 8, "{style}");
    }
}
