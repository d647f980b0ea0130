//! `mapit site` end to end: a small dataset in MIA's layout (real masks
//! rendered over the Helsinki extract, real photos from Lund, a dump.json,
//! a metadata table, a split file, and two broken samples), the site built
//! from it, checked here for files, escaping, sizes, idempotence and stale
//! files, and then in headless Chromium (`tests/site/check-site.mjs`) for
//! console errors, broken links and images, over HTTP and `file://`.
//!
//! The dataset is made here because `mapit curate` cannot make one offline
//! yet; once it can, this test can take its output instead.

mod common;
use common::{browser_check, browser_check_served, fixtures, mapit, tmp, Scratch};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mapit_bev::{visibility_mask, BevRenderer, Style};
use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
use mapit_core::npy::{encode, Dtype};
use mapit_core::{BevClass, BevMask, Pose, VisibilityMask};
use mapit_site::escape::slug;
use mapit_site::mapdata::{place_points, MapPoint, TILE_POINTS};
use mapit_site::urls::{points_path, points_tile_path, points_tiles_dir};
use mapit_table::{Column, Table};

/// A make that would run script if a page printed it as HTML.
const HOSTILE_MAKE: &str = "<script>alert(\"make\")</script>";
/// A place whose name needs escaping in HTML and in file names.
const ODD_PLACE: &str = "espoo & <co>";

struct Made {
    dataset: PathBuf,
    /// Per place, the ids that must get pages, with their masks.
    good: BTreeMap<String, Vec<(String, BevMask, VisibilityMask)>>,
    corrupt_jpeg: PathBuf,
    missing_mask: PathBuf,
}

/// Renders masks for poses along central Helsinki streets and writes a
/// dataset in MIA's layout.
fn make_dataset(root: &Path) -> Made {
    let osm = std::fs::read(fixtures().join("osm/pbf/helsinki.osm.pbf")).unwrap();
    let data = mapit_osm::read_any(&osm).unwrap();
    let renderer = BevRenderer::new(&data, Style::builtin("mapit").unwrap(), None).unwrap();
    let lund = fixtures().join("images/lund");
    let dataset = root.join("dataset");
    let mut good = BTreeMap::new();
    let mut splits: BTreeMap<&str, BTreeMap<String, Vec<String>>> = BTreeMap::new();
    let (mut corrupt_jpeg, mut missing_mask) = (PathBuf::new(), PathBuf::new());
    let mut photo = 0;
    for (place, n) in [("helsinki", 9usize), (ODD_PLACE, 3)] {
        let dir = dataset.join(place);
        for sub in ["images", "semantic_masks", "flood_fill"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        let mut views = serde_json::Map::new();
        let mut cameras = serde_json::Map::new();
        let mut rows: Vec<(String, i64)> = Vec::new();
        let mut kept = Vec::new();
        for i in 0..n {
            let id = format!(
                "{}",
                if place == "helsinki" {
                    1_000_000_000_000_000u64
                } else {
                    2_000_000_000_000_000
                } + i as u64 * 7919
            );
            let (lat, lon) = (60.1668 + i as f64 * 0.00045, 24.9405 + i as f64 * 0.0006);
            let pose = Pose {
                id: id.clone(),
                lat,
                lon,
                heading: (i * 40) as f64,
            };
            let mask = renderer.render(&pose).unwrap();
            let vis = visibility_mask(&mask, 7);
            let view = format!("{id}_undistorted");
            // Capture times from 2019 to 2023.
            let t = 1_546_300_800_000 + i as i64 * 200 * 86_400_000;
            views.insert(
                view.clone(),
                serde_json::json!({
                    "camera_id": view, "latlong": [lat, lon], "t_c2w": [i as f64 * 30.0, i as f64 * 40.0, 1.5],
                    "R_c2w": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "roll_pitch_yaw": [0.5, -1.0, (i * 40) as f64],
                    "capture_time": t, "gps_position": [lat, lon, 12.0], "compass_angle": (i * 40) as f64,
                    "chunk_id": 1, "index": i
                }),
            );
            cameras.insert(
                view.clone(),
                serde_json::json!({"id": view, "model": "PINHOLE", "width": 1024, "height": 768, "params": [995.5, 995.5, 512.0, 384.0]}),
            );
            rows.push((id.clone(), t));
            photo += 1;
            let jpeg = dir.join(format!("images/{view}.jpg"));
            let mask_path = dir.join(format!("semantic_masks/{id}.npy"));
            if place == "helsinki" && i == 3 {
                // A photo that is not a JPEG: reported, sample left out.
                std::fs::write(&jpeg, b"\xFF\xD8\xFF\xE0 this is not a JPEG").unwrap();
                corrupt_jpeg = jpeg;
            } else {
                std::fs::copy(lund.join(format!("{photo:02}.jpg")), &jpeg).unwrap();
            }
            if place == "helsinki" && i == 5 {
                // No mask: reported, sample left out.
                missing_mask = mask_path;
            } else {
                std::fs::write(
                    &mask_path,
                    encode(
                        Dtype::Bool,
                        &[MASK_SIZE, MASK_SIZE, NUM_CLASSES],
                        mask.as_bytes(),
                    ),
                )
                .unwrap();
            }
            std::fs::write(
                dir.join(format!("flood_fill/{id}.npy")),
                encode(Dtype::U8, &[MASK_SIZE, MASK_SIZE], &vis.data),
            )
            .unwrap();
            if !(place == "helsinki" && (i == 3 || i == 5)) {
                kept.push((id.clone(), mask, vis));
            }
            // Helsinki: 0–4 train (3 broken), 5–6 val (5 broken), 7 test, 8 not in the file.
            let stage = match (place, i) {
                ("helsinki", 0..=4) => Some("train"),
                ("helsinki", 5..=6) => Some("val"),
                ("helsinki", 7) => Some("test"),
                ("helsinki", _) => None,
                _ => Some("train"),
            };
            if let Some(stage) = stage {
                splits
                    .entry(stage)
                    .or_default()
                    .entry(place.to_string())
                    .or_default()
                    .push(id);
            }
        }
        let dump =
            serde_json::json!({ format!("seq-{place}"): {"views": views, "cameras": cameras} });
        std::fs::write(
            dir.join("dump.json"),
            serde_json::to_vec_pretty(&dump).unwrap(),
        )
        .unwrap();
        std::fs::write(dir.join("boundary_info.json"), br#"{"name": "test"}"#).unwrap();
        let n = rows.len();
        let table = Table::new(vec![
            Column::utf8("id", rows.iter().map(|r| Some(r.0.clone())).collect()),
            Column::utf8(
                "make",
                (0..n)
                    .map(|i| {
                        Some(if i == 0 {
                            HOSTILE_MAKE.to_string()
                        } else {
                            "GoPro".to_string()
                        })
                    })
                    .collect(),
            ),
            Column::utf8(
                "model",
                (0..n)
                    .map(|i| Some(if i % 2 == 0 { "Max" } else { "HERO9 <Black>" }.to_string()))
                    .collect(),
            ),
            Column::utf8("camera_type", vec![Some("perspective".into()); n]),
            Column::int64("captured_at", rows.iter().map(|r| Some(r.1)).collect()),
            Column::float64(
                "computed_compass_angle",
                (0..n).map(|i| Some(i as f64 * 40.0)).collect(),
            ),
            Column::utf8("creator.username", vec![Some("tester".into()); n]),
        ])
        .unwrap();
        std::fs::write(
            dir.join("image_metadata_filtered_processed.parquet"),
            table.to_parquet(),
        )
        .unwrap();
        if place == "helsinki" {
            std::fs::write(
                dir.join("yields.json"),
                br#"{"image_points": 120, "metadata": 100, "filtered": 40, "keyframes": 12, "pairs": 7}"#,
            )
            .unwrap();
        }
        good.insert(place.to_string(), kept);
    }
    std::fs::write(
        dataset.join("splits.json"),
        serde_json::to_vec(&splits).unwrap(),
    )
    .unwrap();
    Made {
        dataset,
        good,
        corrupt_jpeg,
        missing_mask,
    }
}

/// Every file under `dir`, relative, with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

fn mtimes(dir: &Path, files: &BTreeMap<String, Vec<u8>>) -> Vec<std::time::SystemTime> {
    files
        .keys()
        .map(|k| std::fs::metadata(dir.join(k)).unwrap().modified().unwrap())
        .collect()
}

/// The values of `attr="…"` attributes in an HTML page.
fn attr_values<'a>(html: &'a str, attr: &str) -> Vec<&'a str> {
    let pat = format!(" {attr}=\"");
    html.match_indices(&pat)
        .map(|(i, _)| {
            let rest = &html[i + pat.len()..];
            &rest[..rest.find('"').unwrap()]
        })
        .collect()
}

/// The `href` and `src` values of a page that name files of the site or
/// its dataset: fragments, `data:` and other hosts' URLs left out.
fn local_urls(html: &str) -> Vec<&str> {
    attr_values(html, "href")
        .into_iter()
        .chain(attr_values(html, "src"))
        .filter(|u| !(u.starts_with('#') || u.starts_with("data:") || u.contains("://")))
        .collect()
}

/// The site-relative file a relative URL on page `page` points to.
fn resolve(page: &str, url: &str) -> String {
    let url = url.split(['#', '?']).next().unwrap();
    let mut parts: Vec<&str> = page.split('/').collect();
    parts.pop();
    for seg in url.split('/') {
        match seg {
            ".." => {
                parts.pop();
            }
            "." | "" => {}
            s => parts.push(s),
        }
    }
    parts.join("/").replace("&amp;", "&")
}

fn decode_png(bytes: &[u8]) -> (usize, usize, Vec<u8>) {
    let d = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut r = d.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let f = r.next_frame(&mut buf).unwrap();
    let ch = f.color_type.samples();
    let px = buf[..f.buffer_size()]
        .chunks(ch)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (f.width as usize, f.height as usize, px)
}

/// `mapit site DATASET -o OUT EXTRA…`.
fn run_site(dataset: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "site",
        dataset.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    mapit(&args)
}

#[test]
fn site_of_a_small_dataset() {
    let root = tmp("site");
    let made = make_dataset(&root);
    let out = root.join("site");
    let run = |per_page: &str, extra: &[&str]| {
        let mut args = vec![
            "--no-tiles",
            "--per-page",
            per_page,
            "--title",
            "Test <dataset> & co",
        ];
        args.extend_from_slice(extra);
        run_site(&made.dataset, &out, &args)
    };
    let o = run("3", &[]);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    // Two samples are left out, each reported by its file: exit status 1.
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&made.corrupt_jpeg.display().to_string()),
        "{stderr}"
    );
    assert!(
        stderr.contains(&made.missing_mask.display().to_string()),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");

    let files = snapshot(&out);
    let html_of = |rel: &str| {
        String::from_utf8(
            files
                .get(rel)
                .unwrap_or_else(|| panic!("{rel} not written"))
                .clone(),
        )
        .unwrap()
    };
    let odd = mapit_site::escape::slug(ODD_PLACE);
    assert_eq!(odd, "espoo~20~26~20~3Cco~3E");

    // Pages: overview, map, galleries (helsinki train has 4 good samples
    // of 5 → 2 pages of 3; val, test, unassigned 1 each; espoo train 3), a page per good
    // sample, and no page for the two broken ones.
    for rel in [
        "index.html",
        "map.html",
        "gallery/helsinki/train/1.html",
        "gallery/helsinki/val/1.html",
        "gallery/helsinki/test/1.html",
        "gallery/helsinki/unassigned/1.html",
        &format!("gallery/{odd}/train/1.html"),
    ] {
        assert!(files.contains_key(rel), "{rel} missing");
    }
    assert!(files.contains_key("gallery/helsinki/train/2.html"));
    for (place, samples) in &made.good {
        for (id, mask, vis) in samples {
            let ps = mapit_site::escape::slug(place);
            assert!(
                files.contains_key(&format!("samples/{ps}/{id}.html")),
                "page of {place} {id}"
            );
            // The gallery mask picture: the palette, hidden pixels shaded.
            let (w, h, px) = decode_png(&files[&format!("img/{ps}/{id}.mask.png")]);
            assert_eq!((w, h), (224, 224));
            let mut checked = 0;
            for r in (0..224).step_by(7) {
                for c in (0..224).step_by(7) {
                    let top = BevClass::PAINT_ORDER
                        .iter()
                        .rev()
                        .find(|k| mask.get(r, c, **k));
                    let mut want = top.map(|k| k.color()).unwrap_or([255, 255, 255]);
                    if !vis.is_visible(r, c) {
                        want = want.map(|v| ((v as u16 + 150) / 2) as u8);
                    }
                    assert_eq!(px[(r * 224 + c) * 3..][..3], want, "{id} pixel ({r}, {c})");
                    checked += 1;
                }
            }
            assert!(checked > 1000);
            // Thumbnails: 320 × 240 JPEGs of the 1024 × 768 photos.
            let t = &files[&format!("img/{ps}/{id}.thumb.jpg")];
            let img = mapit_photo::decode_rgb(t, 8192).unwrap();
            assert_eq!((img.width, img.height), (320, 240));
            assert!(files.contains_key(&format!("img/{ps}/{id}.preview.png")));
            assert!(files.contains_key(&format!("img/{ps}/{id}.vis.png")));
        }
    }
    let bad_ids: Vec<String> = [&made.corrupt_jpeg, &made.missing_mask]
        .iter()
        .map(|p| {
            p.file_name()
                .unwrap()
                .to_str()
                .unwrap()
                .split(['_', '.'])
                .next()
                .unwrap()
                .to_string()
        })
        .collect();
    for id in &bad_ids {
        assert!(
            !files.keys().any(|k| k.contains(id.as_str())),
            "a file of left-out sample {id}"
        );
    }

    // Every page: CSP, attribution, scripts only by src, links and
    // pictures that exist, a page weight (HTML + pictures) under 2 MB.
    let pages: Vec<&String> = files.keys().filter(|k| k.ends_with(".html")).collect();
    assert_eq!(
        pages.len(),
        2 + 6 + made.good.values().map(Vec::len).sum::<usize>()
    );
    for rel in &pages {
        let html = html_of(rel);
        assert!(html.contains(r#"<meta http-equiv="Content-Security-Policy" content="default-src &#39;none&#39;; script-src &#39;self&#39;; style-src &#39;self&#39;; img-src &#39;self&#39; data:"#), "{rel}");
        assert!(
            html.contains("Imagery © Mapillary contributors (<a"),
            "{rel}"
        );
        assert!(html.contains("Map data © <a href=\"https://www.openstreetmap.org/copyright\">OpenStreetMap contributors</a> (ODbL)"), "{rel}");
        assert!(
            !html.contains("tile.openstreetmap.org"),
            "--no-tiles leaves tiles out of {rel}"
        );
        assert!(!html.contains(" style="), "{rel}");
        assert!(
            !html.contains(HOSTILE_MAKE)
                && !html.contains("<co>")
                && !html.contains("<dataset>")
                && !html.contains("<Black>"),
            "{rel}"
        );
        for (i, _) in html.match_indices("<script") {
            assert!(
                html[i..].starts_with("<script src="),
                "inline script in {rel}"
            );
        }
        let mut weight = html.len();
        for src in attr_values(&html, "src") {
            let f = resolve(rel, src);
            let bytes = files
                .get(&f)
                .unwrap_or_else(|| panic!("{rel}: {src} → {f} missing"));
            if !f.ends_with(".js") {
                weight += bytes.len();
            }
        }
        for href in attr_values(&html, "href") {
            if href.starts_with("https://") || href.starts_with('#') {
                continue;
            }
            let f = resolve(rel, href);
            assert!(files.contains_key(&f), "{rel}: link {href} → {f} missing");
        }
        if rel.starts_with("gallery/") {
            assert!(weight < 2_000_000, "{rel} weighs {weight} bytes");
        }
    }
    // Escaped, not dropped.
    let first = &made.good["helsinki"][0].0;
    let sample = html_of(&format!("samples/helsinki/{first}.html"));
    assert!(
        sample.contains("&lt;script&gt;alert(&quot;make&quot;)&lt;/script&gt; Max"),
        "{sample}"
    );
    assert!(sample.contains(&format!("https://www.mapillary.com/app/?pKey={first}")));
    // Neither --app nor --app-url: no app to link to, so no link.
    assert!(!sample.contains("app-link"), "{sample}");
    assert!(sample.contains("2019-01-01 00:00:00 UTC"));
    assert!(sample.contains("995.50, 995.50, 512.00, 384.00"));

    // The overview has `mapit stats`' tables and the charts.
    let index = html_of("index.html");
    assert!(index.contains("<h2>Table 1</h2>"));
    assert!(index.contains("Test &lt;dataset&gt; &amp; co"));
    assert!(
        index.contains(r#"<th class="num">image_points</th>"#),
        "yields columns"
    );
    assert!(index.contains("espoo &amp; &lt;co&gt;"));
    assert!(index.matches("<svg").count() >= 6, "charts");
    assert!(index.contains("2 samples left out"));
    // Years 2019 to 2023 in the capture-year chart.
    for y in 2019..=2023 {
        assert!(index.contains(&format!(">{y}</text>")), "year {y}");
    }
    // The map points carry every good sample with a position.
    let pts = String::from_utf8(files["data/points-helsinki.js"].clone()).unwrap();
    for (id, _, _) in &made.good["helsinki"] {
        assert!(pts.contains(&format!("\"{id}\"")));
    }
    for id in &bad_ids {
        assert!(!pts.contains(id.as_str()));
    }
    assert!(files.contains_key("assets/vendor/maplibre-gl/maplibre-gl.js"));
    assert!(files.contains_key("assets/vendor/maplibre-gl/LICENSE.txt"));

    // A rerun over the same data changes nothing and rewrites nothing,
    // and removes what a run killed mid-write left at the top.
    let before = mtimes(&out, &files);
    std::thread::sleep(std::time::Duration::from_millis(20));
    for t in [".mapit-site-state.json.4242.tmp", ".index.html.4242.tmp"] {
        std::fs::write(out.join(t), b"half").unwrap();
    }
    let o2 = run("3", &[]);
    assert_eq!(o2.status.code(), Some(1));
    let again = snapshot(&out);
    assert_eq!(
        again.keys().collect::<Vec<_>>(),
        files.keys().collect::<Vec<_>>()
    );
    assert!(again == files, "a rerun changed bytes");
    assert_eq!(mtimes(&out, &again), before, "a rerun touched files");

    // Fewer pages (48 a page): the old page 2s and nothing else go; the
    // result is what a fresh run writes. Every place gets new pages from
    // its record: its statistics are kept, and masks are read only for
    // pictures that are not fresh (the two samples left out have none).
    let o3 = run("48", &[]);
    assert_eq!(o3.status.code(), Some(1));
    let report = String::from_utf8_lossy(&o3.stderr);
    let n = made.good.len();
    assert!(
        report.contains(&format!(
            "0 of {n} places unchanged, {n} given new pages from their records"
        )),
        "{report}"
    );
    let fresh_out = root.join("fresh");
    let o4 = run_site(
        &made.dataset,
        &fresh_out,
        &[
            "--no-tiles",
            "--per-page",
            "48",
            "--title",
            "Test <dataset> & co",
            "-q",
        ],
    );
    assert_eq!(o4.status.code(), Some(1));
    assert!(
        snapshot(&out) == snapshot(&fresh_out),
        "a rerun differs from a fresh run"
    );

    // A non-empty directory that is not a site is refused, untouched.
    let o5 = run_site(&made.dataset, &made.dataset, &[]);
    assert_eq!(o5.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o5.stderr).contains("is not a mapit site"));
    assert!(!made.dataset.join("index.html").exists());

    browser_check(&out);
}

/// A mask that does not decode: `mapit stats` cannot count the dataset,
/// so the overview says so, and the site is written without that sample.
#[test]
fn unreadable_mask_leaves_the_sample_out() {
    let root = tmp("site-badmask");
    let dataset = two_sample_dataset(&root);
    let bad = dataset.join("lund/semantic_masks/22.npy");
    std::fs::write(&bad, b"\x93NUMPY garbage").unwrap();
    let out = root.join("site");
    let o = run_site(&root.join("dataset"), &out, &["--no-tiles"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(&format!("{}", bad.display())), "{stderr}");
    // The statistics leave the unreadable sample out instead of failing.
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(!index.contains("Statistics unavailable"));
    assert!(index.contains("1 sample left out"));
    assert!(out.join("samples/lund/11.html").is_file());
    assert!(out.join("img/lund/11.mask.png").is_file());
    assert!(!out.join("samples/lund/22.html").exists());
    assert!(
        !out.join("img/lund/22.thumb.jpg").exists(),
        "nothing of a failed sample is written"
    );
    // No visibility masks in this dataset: the page says so instead of
    // showing a broken picture.
    let page = std::fs::read_to_string(out.join("samples/lund/11.html")).unwrap();
    assert!(page.contains("No visibility mask"));
    assert!(!out.join("img/lund/11.vis.png").exists());
}

/// Every local `href` and `src` on every HTML page under `site` (the copied
/// app's pages included), resolved against its page, that names no file.
/// Absolute URLs are left to the browser check; a root-relative link is
/// broken by definition, since the site may be put below any path.
fn broken_links(site: &Path) -> Vec<String> {
    let files = snapshot(site);
    let mut broken = Vec::new();
    let mut checked = 0;
    for rel in files.keys().filter(|k| k.ends_with(".html")) {
        let html = String::from_utf8_lossy(&files[rel]).into_owned();
        for url in local_urls(&html) {
            checked += 1;
            let target = resolve(rel, url);
            if url.starts_with('/') || !site.join(&target).is_file() {
                broken.push(format!("{rel}: {url} → {target}"));
            }
        }
    }
    assert!(
        checked > 20,
        "only {checked} local links: the walk is broken"
    );
    broken
}

/// Two good samples (Lund photos, empty masks) in MIA's layout.
fn two_sample_dataset(root: &Path) -> PathBuf {
    let dataset = root.join("dataset");
    let dir = dataset.join("lund");
    for sub in ["images", "semantic_masks"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    let mut views = serde_json::Map::new();
    for (i, id) in ["11", "22"].iter().enumerate() {
        std::fs::copy(
            fixtures().join(format!("images/lund/{:02}.jpg", i + 1)),
            dir.join(format!("images/{id}_undistorted.jpg")),
        )
        .unwrap();
        std::fs::write(
            dir.join(format!("semantic_masks/{id}.npy")),
            encode(
                Dtype::Bool,
                &[MASK_SIZE, MASK_SIZE, NUM_CLASSES],
                &vec![0; MASK_SIZE * MASK_SIZE * NUM_CLASSES],
            ),
        )
        .unwrap();
        views.insert(
            format!("{id}_undistorted"),
            serde_json::json!({"latlong": [55.6982 + i as f64 * 1e-4, 13.1945], "capture_time": 1_625_000_000_000i64}),
        );
    }
    std::fs::write(
        dir.join("dump.json"),
        serde_json::json!({"s": {"views": views}}).to_string(),
    )
    .unwrap();
    dataset
}

/// A stand-in for trunk's `dist/`: a page and the script it loads, in a
/// sub-folder as trunk's copied folders are.
fn fake_app(root: &Path) -> PathBuf {
    let app = root.join("dist");
    std::fs::create_dir_all(app.join("sample")).unwrap();
    std::fs::write(
        app.join("index.html"),
        r#"<!doctype html><html><head><script type="module" src="./mapit-web-1a2b.js"></script></head><body><a href="sample/lund.json">sample</a></body></html>"#,
    )
    .unwrap();
    std::fs::write(app.join("mapit-web-1a2b.js"), b"export default 1;\n").unwrap();
    std::fs::write(app.join("sample/lund.json"), b"{}\n").unwrap();
    // The app's own headers file, as trunk copies it into dist/.
    let headers = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../web/_headers");
    std::fs::copy(headers, app.join("_headers")).unwrap();
    app
}

/// The site of [`two_sample_dataset`] in a fresh folder named after
/// `name` (removed when the first value is dropped), made without tiles.
fn two_sample_site(name: &str) -> (Scratch, PathBuf) {
    let root = tmp(name);
    let dataset = two_sample_dataset(&root);
    let out = root.join("site");
    let o = run_site(&dataset, &out, &["--no-tiles", "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (root, out)
}

/// `mapit site` without `--app` or `--app-url`: sample pages carry no app
/// link, and no local link on any page is broken.
#[test]
fn no_app_no_app_link_and_no_broken_link() {
    let (_root, out) = two_sample_site("site-noapp");
    let page = std::fs::read_to_string(out.join("samples/lund/11.html")).unwrap();
    assert!(!page.contains("app-link") && !page.contains("app/index.html"));
    assert!(!out.join("app").exists());
    assert_eq!(broken_links(&out), Vec::<String>::new());
}

/// A place of more positions than one points file takes
/// ([`TILE_POINTS`]): its script carries an overview and names tiles, which
/// the map loads as its view takes them in. The two-sample site's points
/// are replaced by what `mapit_site::mapdata` makes of 45,000 positions
/// around Lund (the site's own generator, with its own split names); the
/// browser check waits until the map shows every one of them.
#[test]
fn the_map_loads_a_big_places_tiles() {
    let (_root, out) = two_sample_site("site-tiles");
    let script = std::fs::read_to_string(out.join(points_path("lund"))).unwrap();
    let json = script
        .split_once(".push(")
        .and_then(|(_, j)| j.trim_end().strip_suffix(");"))
        .expect("a points script");
    let data: serde_json::Value = serde_json::from_str(json).unwrap();
    let splits: Vec<String> = serde_json::from_value(data["splits"].clone()).unwrap();
    let n = 45_000;
    let points: Vec<MapPoint> = (0..n)
        .map(|i| MapPoint {
            id_slug: ["11", "22"][i % 2].into(),
            split: i % splits.len().max(1),
            lat: 55.69 + (i / 300) as f64 * 1e-4,
            lon: 13.18 + (i % 300) as f64 * 1e-4,
        })
        .collect();
    let dir = points_tiles_dir("lund");
    let made = place_points("lund", &slug("lund"), &splits, &points, &format!("{dir}/"));
    assert!(made.tiles.len() >= 3, "{} tiles", made.tiles.len());
    assert!(made.tiles.len() * TILE_POINTS >= n);
    std::fs::write(out.join(points_path("lund")), &made.script).unwrap();
    std::fs::create_dir_all(out.join(&dir)).unwrap();
    for (i, tile) in made.tiles.iter().enumerate() {
        std::fs::write(out.join(points_tile_path("lund", i)), tile).unwrap();
    }
    browser_check(&out);
}

/// `mapit site --app DIR` copies the app into the site; the sample pages'
/// links reach it and nothing on any page (the app's included) is broken.
/// A rerun without `--app` removes it again, and a folder without an
/// `index.html` is refused before anything is written.
#[test]
fn app_copied_into_the_site_is_linked_and_nothing_is_broken() {
    let root = tmp("site-app");
    let dataset = two_sample_dataset(&root);
    let app = fake_app(&root);
    let out = root.join("site");
    let run = |extra: &[&str]| {
        let mut args = vec!["--no-tiles", "-q"];
        args.extend_from_slice(extra);
        run_site(&dataset, &out, &args)
    };
    let o = run(&["--app", app.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["index.html", "mapit-web-1a2b.js", "sample/lund.json"] {
        assert_eq!(
            std::fs::read(out.join("app").join(f)).unwrap(),
            std::fs::read(app.join(f)).unwrap(),
            "app/{f}"
        );
    }
    for id in ["11", "22"] {
        let page = std::fs::read_to_string(out.join(format!("samples/lund/{id}.html"))).unwrap();
        let link = format!(r#"<a class="app-link" href="../../app/index.html#image={id}">"#);
        assert!(page.contains(&link), "{page}");
    }
    // The app's COOP/COEP for hosts that read a `_headers` file: at the
    // site's root, for the app's folder only.
    let headers = std::fs::read_to_string(out.join("_headers")).unwrap();
    let rule = headers
        .lines()
        .skip_while(|l| *l != "/app/*")
        .collect::<Vec<_>>();
    assert!(
        rule.contains(&"  Cross-Origin-Opener-Policy: same-origin")
            && rule
                .iter()
                .any(|l| l.starts_with("  Cross-Origin-Embedder-Policy: ")),
        "{headers}"
    );
    assert!(!headers.lines().any(|l| l == "/*"), "{headers}");
    assert_eq!(broken_links(&out), Vec::<String>::new());

    // An absolute --app-url wins over the copied app for the link.
    let o = run(&[
        "--app",
        app.to_str().unwrap(),
        "--app-url",
        "https://app.example/#image={id}",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = std::fs::read_to_string(out.join("samples/lund/11.html")).unwrap();
    assert!(page.contains(r#"href="https://app.example/#image=11""#));

    // Without --app the app goes with the rest of the earlier run's files.
    let o = run(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("app").exists(), "the earlier app is swept");
    assert!(!out.join("_headers").exists(), "its headers too");
    let page = std::fs::read_to_string(out.join("samples/lund/11.html")).unwrap();
    assert!(!page.contains("app-link"));
    assert_eq!(broken_links(&out), Vec::<String>::new());

    // A host's own `_headers` is never overwritten nor swept.
    let own = "/*\n  X-Frame-Options: DENY\n";
    std::fs::write(out.join("_headers"), own).unwrap();
    let o = run(&["--app", app.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && err.contains("is not mapit's"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(out.join("_headers")).unwrap(), own);
    assert!(run(&[]).status.success());
    assert_eq!(std::fs::read_to_string(out.join("_headers")).unwrap(), own);

    // Not an app folder: refused, naming it, and nothing is written.
    let empty = root.join("not-an-app");
    std::fs::create_dir_all(&empty).unwrap();
    let fresh = root.join("fresh");
    let o = run_site(&dataset, &fresh, &["--app", empty.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("not-an-app") && stderr.contains("index.html"),
        "{stderr}"
    );
    assert!(!fresh.exists());
}

/// The file a relative URL on the page at `page` (a path on disk) names,
/// wherever it leads, inside the site or out of it, as a browser resolves
/// it (percent-escapes decoded: the links to a dataset's files encode its
/// real names).
fn target_of(page: &Path, url: &str) -> PathBuf {
    url::Url::from_file_path(page)
        .unwrap()
        .join(&url.replace("&amp;", "&"))
        .unwrap()
        .to_file_path()
        .unwrap()
}

/// `mapit site --link-dataset` with the site inside the dataset: sample
/// pages show the dataset's own photo and link its mask files (every
/// local link and picture names a file, of the site or of the dataset),
/// the site makes only gallery-sized thumbnails and palette mask pictures,
/// a fraction of the bytes of a site that copies, and a rerun writes
/// nothing. A site that shares no folder with the dataset is refused
/// before anything is written.
#[test]
fn linked_site_inside_the_dataset() {
    let root = tmp("site-link");
    let made = make_dataset(&root);
    let site = made.dataset.join("site");
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec!["--no-tiles"];
        args.extend_from_slice(extra);
        run_site(&made.dataset, out, &args)
    };
    // Not quiet: `-q` would hide the note whether or not it is due.
    let o = run(&site, &["--link-dataset"]);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    // The two broken samples are left out as before.
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        !stderr.contains("note: sample pages link"),
        "inside the dataset: {stderr}"
    );
    let files = snapshot(&site);
    let good: usize = made.good.values().map(Vec::len).sum();
    assert!(!files
        .keys()
        .any(|k| k.ends_with(".photo.jpg") || k.ends_with(".preview.png")));
    let mut picture_bytes = 0;
    for (place, samples) in &made.good {
        let ps = mapit_site::escape::slug(place);
        for (id, _, _) in samples {
            let thumb = &files[&format!("img/{ps}/{id}.thumb.jpg")];
            let img = mapit_photo::decode_rgb(thumb, 8192).unwrap();
            assert_eq!((img.width, img.height), (256, 192));
            let mask = &files[&format!("img/{ps}/{id}.mask.png")];
            // An 8-bit palette PNG (colour type 3 in IHDR).
            assert_eq!((mask[24], mask[25]), (8, 3), "{place} {id}");
            let vis = &files[&format!("img/{ps}/{id}.vis.png")];
            picture_bytes += thumb.len() + mask.len() + vis.len();
            // The page shows the dataset's photo and links its masks.
            let rel = format!("samples/{ps}/{id}.html");
            let page = String::from_utf8(files[&rel].clone()).unwrap();
            let photo = attr_values(&page, "src")
                .into_iter()
                .find(|u| u.contains("/images/"))
                .unwrap_or_else(|| panic!("{rel}: no photo of the dataset"));
            assert_eq!(
                target_of(&site.join(&rel), photo),
                made.dataset
                    .join(place)
                    .join(format!("images/{id}_undistorted.jpg")),
                "{rel}"
            );
            for dir in ["semantic_masks", "flood_fill"] {
                let link = attr_values(&page, "href")
                    .into_iter()
                    .find(|u| u.contains(&format!("/{dir}/")))
                    .unwrap_or_else(|| panic!("{rel}: no link to {dir}"));
                assert_eq!(
                    target_of(&site.join(&rel), link),
                    made.dataset.join(place).join(format!("{dir}/{id}.npy"))
                );
            }
        }
    }
    // Thumbnail and mask pictures: a few kilobytes a pair.
    assert!(
        picture_bytes / good < 25_000,
        "{} bytes of pictures a pair",
        picture_bytes / good
    );
    // Every local link and picture on every page names a file.
    let mut checked = 0;
    for rel in files.keys().filter(|k| k.ends_with(".html")) {
        let html = String::from_utf8(files[rel].clone()).unwrap();
        for url in local_urls(&html) {
            checked += 1;
            let t = target_of(&site.join(rel), url);
            assert!(t.is_file(), "{rel}: {url} → {} missing", t.display());
        }
    }
    assert!(checked > 100, "{checked} links");

    // A rerun over the same dataset keeps every place and writes nothing.
    let before = mtimes(&site, &files);
    std::thread::sleep(std::time::Duration::from_millis(20));
    let o = run(&site, &["--link-dataset"]);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("2 of 2 places unchanged"), "{stderr}");
    // The left-out samples are reported again, naming their files.
    assert!(
        stderr.contains(&made.corrupt_jpeg.display().to_string()),
        "{stderr}"
    );
    assert!(snapshot(&site) == files, "a rerun changed bytes");
    assert_eq!(mtimes(&site, &files), before, "a rerun touched files");

    // The same site copying its pictures takes several times the bytes.
    let alone = root.join("alone");
    assert_eq!(run(&alone, &["-q"]).status.code(), Some(1));
    let copied: usize = snapshot(&alone)
        .iter()
        .filter(|(k, _)| k.starts_with("img/"))
        .map(|(_, v)| v.len())
        .sum();
    assert!(copied > 3 * picture_bytes, "{copied} vs {picture_bytes}");

    // Beside the dataset: allowed, with a note on what must be published.
    let beside = root.join("beside");
    let o = run(&beside, &["--link-dataset"]);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("note: sample pages link the dataset's files through ../dataset/"),
        "{stderr}"
    );

    // No folder in common but the root: refused, nothing written.
    let shm = Path::new("/dev/shm");
    if shm.is_dir() && !root.starts_with(shm) {
        let far = shm.join(format!("mapit-site-far-{}", std::process::id()));
        let o = run(&far, &["--link-dataset"]);
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains("share no folder but /"), "{stderr}");
        assert!(!far.exists(), "nothing is written");
    }

    browser_check_served(&site, Some(&made.dataset));
}

/// Copies a folder and everything in it.
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

/// Adding a place to the dataset rewrites that place's files and the two
/// site-wide pages (overview and map) only: every other file keeps its
/// bytes and its modification time.
#[test]
fn adding_a_place_rewrites_only_its_files_and_the_overview() {
    let root = tmp("site-add");
    let dataset = two_sample_dataset(&root);
    let out = root.join("site");
    let run = || run_site(&dataset, &out, &["--no-tiles"]);
    let o = run();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let files = snapshot(&out);
    let before: BTreeMap<String, std::time::SystemTime> =
        files.keys().cloned().zip(mtimes(&out, &files)).collect();
    copy_dir(&dataset.join("lund"), &dataset.join("malmo"));
    std::thread::sleep(std::time::Duration::from_millis(20));
    let o = run();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("1 of 2 places unchanged"), "{stderr}");
    let after = snapshot(&out);
    let own = |k: &str| {
        ["gallery/malmo/", "samples/malmo/", "img/malmo/"]
            .iter()
            .any(|d| k.starts_with(d))
            || k == "data/points-malmo.js"
            || k == "data/plot-malmo.svg"
    };
    let site_wide = ["index.html", "map.html", ".mapit-site-state.json"];
    let mut rewritten = Vec::new();
    for (k, bytes) in &after {
        let t = std::fs::metadata(out.join(k)).unwrap().modified().unwrap();
        match before.get(k) {
            Some(t0) if *t0 == t => assert_eq!(&files[k], bytes, "{k}"),
            _ => rewritten.push(k.clone()),
        }
    }
    let stray: Vec<&String> = rewritten
        .iter()
        .filter(|k| !own(k) && !site_wide.contains(&k.as_str()))
        .collect();
    assert!(
        stray.is_empty(),
        "rewritten beyond the new place: {stray:?}"
    );
    assert!(rewritten.iter().any(|k| k == "samples/malmo/11.html"));
    assert!(rewritten.contains(&"index.html".to_string()));
    assert!(files.keys().all(|k| after.contains_key(k)), "nothing went");
    let index = String::from_utf8(after["index.html"].clone()).unwrap();
    assert!(index.contains(r#"href="gallery/malmo/unassigned/1.html""#));
    assert_eq!(broken_links(&out), Vec::<String>::new());
}
