//! `mapit stats` on a small hand-made dataset in MIA's layout, checked
//! against values computed independently here.

mod common;
use common::{mapit, tmp};

use std::path::Path;

use mapit_core::npy::{encode, Dtype};

/// Haversine distance on a sphere of the mean Earth radius (an independent,
/// slightly different model than the tool's ellipsoid: fine at 0.5 %).
fn haversine(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (la, lb) = (a.0.to_radians(), b.0.to_radians());
    let dl = (b.1 - a.1).to_radians();
    let h = ((lb - la) / 2.0).sin().powi(2) + la.cos() * lb.cos() * (dl / 2.0).sin().powi(2);
    2.0 * 6_371_008.8 * h.sqrt().asin()
}

fn write_sample(dir: &Path, id: &str, road_cols: usize) {
    std::fs::create_dir_all(dir.join("semantic_masks")).unwrap();
    std::fs::create_dir_all(dir.join("flood_fill")).unwrap();
    std::fs::create_dir_all(dir.join("images")).unwrap();
    let mut m = vec![0u8; 224 * 224 * 9];
    for r in 0..224 {
        for c in 0..road_cols {
            m[(r * 224 + c) * 9] = 1;
        }
    }
    std::fs::write(
        dir.join(format!("semantic_masks/{id}.npy")),
        encode(Dtype::Bool, &[224, 224, 9], &m),
    )
    .unwrap();
    std::fs::write(
        dir.join(format!("flood_fill/{id}.npy")),
        encode(Dtype::U8, &[224, 224], &vec![0; 224 * 224]),
    )
    .unwrap();
    std::fs::write(
        dir.join(format!("images/{id}_undistorted.jpg")),
        b"\xFF\xD8",
    )
    .unwrap();
}

#[test]
fn table_one_row_and_class_frequencies() {
    let ds = tmp("stats-ds");
    let place = ds.join("lund");
    // Three images: a and b 100 m apart (overlapping discs of 112 m), c far away.
    let a = (55.6982, 13.1945);
    let b = (55.6982 + 100.0 / 111_200.0, 13.1945);
    let c = (55.72, 13.25);
    write_sample(&place, "1", 62 + 50); // road on the left half of Mapper's window
    write_sample(&place, "2", 0);
    write_sample(&place, "3", 0);
    // An image without a mask is not a pair.
    std::fs::write(place.join("images/4_undistorted.jpg"), b"\xFF\xD8").unwrap();
    let view = |id: &str, p: (f64, f64), t: i64| serde_json::json!({"camera_id": format!("{id}_undistorted"), "latlong": [p.0, p.1], "capture_time": t});
    let cam = serde_json::json!({"model": "PINHOLE", "width": 512, "height": 384, "params": [10000.0, 10000.0, 256.0, 192.0]});
    let dump = serde_json::json!({"seq": {
        "views": {"1_undistorted": view("1", a, 1_563_721_048_460), "2_undistorted": view("2", b, 1_600_000_000_000),
                  "3_undistorted": view("3", c, 1_600_000_000_000), "4_undistorted": view("4", c, 0)},
        "cameras": {"1_undistorted": cam, "2_undistorted": cam, "3_undistorted": cam, "4_undistorted": cam}}});
    // MIA writes Python's bare NaN into dump.json (json.dump's allow_nan).
    let text = dump.to_string().replace(
        r#""capture_time":0"#,
        r#""capture_time":0,"compass_angle":NaN"#,
    );
    std::fs::write(place.join("dump.json"), text).unwrap();
    // A second place whose only mask is corrupt: counted as a pair, left out
    // of the class counts, reported.
    let broken = ds.join("broken");
    write_sample(&broken, "9", 0);
    std::fs::write(broken.join("semantic_masks/9.npy"), b"not a npy").unwrap();
    let dump9 =
        serde_json::json!({"s": {"views": {"9_undistorted": view("9", c, 0)}, "cameras": {}}});
    std::fs::write(broken.join("dump.json"), dump9.to_string()).unwrap();

    let out = mapit(&["stats", ds.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ds.join("stats.json")).unwrap()).unwrap();
    assert_eq!(s["locations"], 2);
    assert_eq!(s["pairs"], 4);
    let skipped = s["skipped"].as_array().unwrap();
    assert!(
        skipped.len() == 1 && skipped[0].as_str().unwrap().contains("9.npy"),
        "{skipped:?}"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("9.npy"));

    // Two overlapping discs (a, b) and a lone one (c): 3πr² − lens(d).
    let r: f64 = 112.0;
    let d = haversine(a, b);
    let lens = 2.0 * r * r * (d / (2.0 * r)).acos() - 0.5 * d * (4.0 * r * r - d * d).sqrt();
    let want = (3.0 * std::f64::consts::PI * r * r - lens) / 1e6;
    let lund = s["places"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "lund")
        .unwrap();
    let got = lund["area_km2"].as_f64().unwrap();
    assert!(
        (got - want).abs() < 0.005 * want,
        "area {got} km², expected {want}"
    );

    // Road fills the left half of one mask's window; the narrow, symmetric
    // field of view (fx 10000) keeps a thin wedge, half of it road: the
    // frequency is ≈ 1/6 and road is present in one mask of three.
    let f = s["class_frequency"]["road"].as_f64().unwrap();
    assert!((f - 1.0 / 6.0).abs() < 0.02, "{f}");
    assert!((s["class_weights"]["presence"][0].as_f64().unwrap() - 3.0).abs() < 1e-9);
    assert_eq!(s["capture_year_histogram"]["2019"], 1);
    assert_eq!(s["capture_year_histogram"]["2020"], 2);
}
