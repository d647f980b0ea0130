//! A dataset as MIA's own Python code writes it — `json.dump` (bare NaN),
//! `DataFrame.to_parquet` (pyarrow: snappy, dictionary columns, here two
//! row groups), `np.savez_compressed` masks for half the samples and
//! `np.save` for the rest — read by `mapit stats`, `mapit site` and
//! `mapit eval`: every pair counted, both formats read, the camera
//! metadata kept, and each command's summary saying what it read.

mod common;
use common::{mapit, tmp};

use std::path::Path;
use std::process::Command;

use serde_json::Value;

/// Writes the dataset with numpy, pandas and pyarrow, and predictions that
/// equal the ground truth in Mapper's window (MIA's crop: rows 12..112,
/// columns 62..162, channels 0, 1, 2, 4, 6, 7). Asserts in Python that the
/// table really is snappy-compressed, dictionary-encoded, in two row groups.
const SCRIPT: &str = r#"
import json, shutil, sys
import numpy as np, pandas as pd, pyarrow.parquet as pq
import os
root, photos, pred = sys.argv[1], sys.argv[2], sys.argv[3]
place = root + "/monaco"
for d in ["images", "semantic_masks", "flood_fill"]:
    os.makedirs(place + "/" + d)
os.makedirs(pred)
ids = [str(1001 + i) for i in range(6)]
views, cams, rows = {}, {}, []
r, k, c = np.meshgrid(np.arange(224), np.arange(224), np.arange(9), indexing="ij")
for i, id in enumerate(ids):
    seq = "seqA" if i < 3 else "seqB"
    name = id + "_undistorted"
    shutil.copy(f"{photos}/0{i + 1}.jpg", f"{place}/images/{name}.jpg")
    sem = (7 * r + 3 * k + c + i) % 5 == 0
    vis = np.zeros((224, 224), np.uint8)
    vis[:, 200:] = 127
    if i % 2 == 0:
        np.savez_compressed(f"{place}/semantic_masks/{id}", sem)
        np.savez_compressed(f"{place}/flood_fill/{id}", vis)
    else:
        np.save(f"{place}/semantic_masks/{id}.npy", sem)
        np.save(f"{place}/flood_fill/{id}.npy", vis)
    prob = sem[12:112, 62:162][:, :, [0, 1, 2, 4, 6, 7]].transpose(2, 0, 1).astype(np.float32)
    np.save(f"{pred}/{id}_prob.npy", prob)
    np.save(f"{pred}/{id}_valid.npy", np.ones((100, 100), bool))
    views.setdefault(seq, {})[name] = {
        "camera_id": name, "latlong": [43.7384 + i * 1e-3, 7.4246],
        "t_c2w": [0.0, 0.0, float("nan")], "roll_pitch_yaw": [0.0, 0.0, 90.0],
        "capture_time": 1625000000000 + i, "compass_angle": float("nan"), "index": i % 3}
    cams.setdefault(seq, {})[name] = {
        "id": name, "model": "PINHOLE", "width": 512, "height": 384,
        "params": [400.0, 400.0, 256.0, 192.0]}
    rows.append({"id": id, "make": "apple" if i < 4 else "gopro",
                 "model": "iphone12" if i < 4 else "max",
                 "camera_type": "perspective", "captured_at": 1625000000000 + i,
                 "width": 4032, "height": 3024, "creator.username": "someone",
                 "computed_compass_angle": 90.0 if i else float("nan")})
# A prediction without ground truth: eval skips it and says why.
np.save(f"{pred}/999_prob.npy", np.zeros((6, 100, 100), np.float32))
np.save(f"{pred}/999_valid.npy", np.ones((100, 100), bool))
dump = {s: {"views": views[s], "cameras": cams[s]} for s in views}
with open(place + "/dump.json", "w") as f:
    json.dump(dump, f)
assert "NaN" in open(place + "/dump.json").read()
df = pd.DataFrame(rows).set_index("id")
table = place + "/image_metadata_filtered_processed.parquet"
df.to_parquet(table, row_group_size=3)
meta = pq.ParquetFile(table).metadata
assert meta.num_row_groups == 2, meta.num_row_groups
col = meta.row_group(0).column(meta.schema.names.index("make"))
assert col.compression == "SNAPPY", col.compression
assert "RLE_DICTIONARY" in col.encodings or "PLAIN_DICTIONARY" in col.encodings, col.encodings
with open(root + "/splits.json", "w") as f:
    json.dump({"train": {"monaco": [1001, 1002, 1004, 1005]}, "val": {"monaco": [1003]},
               "test": {"monaco": [1006]}}, f)
"#;

fn make(ds: &Path, pred: &Path) {
    let photos = mapit_fixtures::path("images/lund");
    let out = Command::new("python3")
        .args(["-c", SCRIPT])
        .arg(ds)
        .arg(&photos)
        .arg(pred)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "python3 failed (numpy, pandas, pyarrow come with tests/run.sh): {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn json(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap()
}

#[test]
fn stats_site_and_eval_read_what_mia_writes() {
    let root = tmp("mia-dataset");
    let (ds, pred) = (root.join("ds"), root.join("pred"));
    std::fs::create_dir_all(&ds).unwrap();
    make(&ds, &pred);

    // stats: six pairs, three of each format, the camera models of the table.
    let o = mapit(&["stats", ds.to_str().unwrap()]);
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{text}");
    assert!(
        text.contains("read 6 samples (3 .npy, 3 .npz), skipped 0"),
        "{text}"
    );
    let s = json(&ds.join("stats.json"));
    assert_eq!(s["pairs"], 6, "{s}");
    assert_eq!(s["read"]["read"], serde_json::json!({".npy": 3, ".npz": 3}));
    assert_eq!(s["camera_models"], 2, "{s}");
    assert_eq!(s["camera_model_histogram"]["apple iphone12"], 4, "{s}");
    assert_eq!(s["camera_types"]["perspective"], 6, "{s}");
    assert_eq!(s["capture_year_histogram"]["2021"], 6, "{s}");

    // site: a page per sample, in its split, with its camera make and model.
    let site = root.join("site");
    let o = mapit(&[
        "site",
        ds.to_str().unwrap(),
        "-o",
        site.to_str().unwrap(),
        "--no-tiles",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("read 6 samples (3 .npy, 3 .npz), skipped 0"),
        "{stderr}"
    );
    for (i, id) in (1001..=1006).enumerate() {
        let page = std::fs::read_to_string(site.join(format!("samples/monaco/{id}.html")))
            .unwrap_or_else(|e| panic!("sample {id}: {e}"));
        let model = if i < 4 { "iphone12" } else { "max" };
        assert!(page.contains(model), "{id}: no camera model in\n{page}");
        assert!(page.contains("perspective"), "{id}");
        assert!(
            site.join(format!("img/monaco/{id}.mask.png")).is_file(),
            "{id}: no mask picture"
        );
    }
    let gallery = std::fs::read_to_string(site.join("gallery/monaco/test/1.html")).unwrap();
    assert!(gallery.contains("1006"), "{gallery}");

    // eval: the six predictions equal their ground truth, in either format;
    // the seventh has none and is skipped, which the exit status says.
    let o = mapit(&[
        "eval",
        "--pred",
        pred.to_str().unwrap(),
        "--gt",
        ds.join("monaco").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("read 6 samples (3 .npy, 3 .npz), skipped 1 (1 no ground truth)"),
        "{stderr}"
    );
    let r = json(&pred.join("eval.json"));
    assert_eq!(r["samples"], 6, "{r}");
    assert_eq!(r["missing_ground_truth"], serde_json::json!(["999"]));
    for (class, iou) in r["iou"].as_array().unwrap().iter().map(|p| (&p[0], &p[1])) {
        assert!((iou.as_f64().unwrap() - 1.0).abs() < 1e-6, "{class}: {r}");
    }
}
