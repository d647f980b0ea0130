//! mapit-photo against Pillow: the photos Pillow makes the way a phone
//! stores them (pixels turned, EXIF Orientation, GPS and focal tags written
//! by Pillow's own EXIF writer) come out upright with the tags Pillow wrote,
//! and every fixture photo decodes to Pillow's (libjpeg's) pixels.
//! `tests/pillow_exif.py` is the Pillow side; `pip install pillow` (tests/run.sh).

use std::path::{Path, PathBuf};
use std::process::Command;

use mapit_fixtures::Scratch;
use mapit_photo::exif::North;
use mapit_photo::{decode, decode_rgb, orient, Orientation, Rgb8Image};

fn pillow(args: &[&str]) -> String {
    let script =
        Path::new(&*std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("tests/pillow_exif.py");
    let o = Command::new("python3")
        .arg(&script)
        .args(args)
        .output()
        .expect("python3 runs");
    assert!(
        o.status.success(),
        "{} {args:?} failed (Pillow missing? python3 -m pip install pillow): {}",
        script.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// A scratch folder, removed when the test passes: the decoded pixels
/// alone are 134 MB.
fn tmp(name: &str) -> Scratch {
    Scratch::new(&format!("photo-{name}"))
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Mean and largest absolute difference per sample.
fn diff(a: &[u8], b: &[u8]) -> (f64, u8) {
    assert_eq!(a.len(), b.len());
    let (mut sum, mut max) = (0u64, 0u8);
    for (x, y) in a.iter().zip(b) {
        let d = x.abs_diff(*y);
        sum += u64::from(d);
        max = max.max(d);
    }
    (sum as f64 / a.len() as f64, max)
}

/// A number out of Pillow's JSON (`"key": 1.5`), `None` for `null`.
fn json_number(json: &str, key: &str) -> Option<f64> {
    let at = json.find(&format!("\"{key}\": "))? + key.len() + 4;
    let v = json[at..].split([',', '}']).next()?.trim();
    (v != "null").then(|| v.parse().unwrap())
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn every_fixture_photo_decodes_to_exactly_pillows_pixels() {
    // Lund 18–29 carry the Adobe APP14 segment zune-jpeg 0.4 refused.
    // Sizes from the fixture README.
    let (names, sizes): (Vec<PathBuf>, Vec<(u32, u32)>) = (1..=29)
        .map(|n| (format!("images/lund/{n:02}.jpg"), (1024, 768)))
        .chain((1..=3).map(|n| (format!("images/berlin/{n:02}.jpg"), (3264, 2448))))
        .map(|(name, size)| (mapit_fixtures::path(&name), size))
        .unzip();
    let dir = tmp("pixels");
    let mut args = vec!["pixels", dir.to_str().unwrap()];
    args.extend(names.iter().map(|p| p.to_str().unwrap()));
    pillow(&args);
    for (i, name) in names.iter().enumerate() {
        let ours = decode_rgb(&read(name), 4096).unwrap_or_else(|e| panic!("{name:?}: {e}"));
        assert_eq!((ours.width, ours.height), sizes[i], "{name:?}");
        let theirs = read(&dir.join(format!("{i}.rgb")));
        // zune-jpeg from 0.5.19 computes libjpeg-turbo's IDCT and chroma
        // upsampling exactly (0.5.15 was off by up to 5, mean 0.21), so
        // mapit sees the pixels MIA's OpenCV and Pillow see.
        let (mean, max) = diff(&ours.data, &theirs);
        assert!(max == 0, "{name:?}: mean {mean}, max {max}");
    }
}

/// The tags the written photos carry.
const SPEC_6: &str = r#"{"orientation": 6, "lat_ref": "N", "lat": [55, 41, 53.28], "lon_ref": "E", "lon": [13, 11, 2.5], "altitude_ref": 0, "altitude": 12.5, "direction_ref": "T", "direction": 271.5, "focal_length": 4.25, "focal_length_35mm": 28}"#;
const SPEC_8: &str = r#"{"orientation": 8, "lat_ref": "S", "lat": [33, 52, 4.5], "lon_ref": "W", "lon": [70, 40, 30], "altitude_ref": 1, "altitude": 3.25, "direction_ref": "M", "direction": 12.75, "focal_length": 5.0, "focal_plane_x": 200.0, "focal_plane_y": 200.0, "focal_plane_unit": 4, "pixel_x": 768, "pixel_y": 1024}"#;

#[test]
fn an_orientation_6_photo_comes_out_upright_with_its_camera_turned() {
    let dir = tmp("orient6");
    let src = mapit_fixtures::path("images/lund/07.jpg");
    let out = dir.join("portrait.jpg");
    pillow(&[
        "write",
        src.to_str().unwrap(),
        out.to_str().unwrap(),
        SPEC_6,
    ]);

    let bytes = read(&out);
    let photo = decode(&bytes, 4096).unwrap();
    assert_eq!(photo.orientation, Orientation::Rotate90);
    // Stored as Pillow turned it (portrait), shown as the original.
    assert_eq!(photo.stored_size, (768, 1024));
    assert_eq!((photo.image.width, photo.image.height), (1024, 768));
    let original = decode_rgb(&read(&src), 4096).unwrap();
    let (mean, _) = diff(&photo.image.data, &original.data);
    assert!(mean < 3.0, "upright vs the original: mean {mean}");
    let shown_by_pillow = read(&out.with_extension("jpg.rgb"));
    // The same pixels, turned the same way.
    let (mean, max) = diff(&photo.image.data, &shown_by_pillow);
    assert!(
        max == 0,
        "upright vs Pillow's exif_transpose: mean {mean}, max {max}"
    );

    // A camera of the upright photo, off-centre and fx ≠ fy, as the stored
    // (portrait) buffer sees it: turning 90° counter-clockwise takes the
    // upright (x, y) to (y, 1024 − x), so fx, fy swap and cx = y0,
    // cy = 1024 − x0.
    let upright = [990.0, 1000.0, 500.0, 380.0];
    let stored = [1000.0, 990.0, 380.0, 1024.0 - 500.0];
    let raw = decode_rgb(&bytes, 4096).unwrap();
    assert_eq!((raw.width, raw.height), (768, 1024));
    let (img, k) = orient::orient(raw, photo.orientation, stored).unwrap();
    assert_eq!(img, photo.image);
    assert_eq!(k, upright);

    let exif = photo.exif;
    assert_eq!(photo.exif_error, None);
    let gps = exif.gps.unwrap();
    assert!(
        close(gps.lat, 55.0 + 41.0 / 60.0 + 53.28 / 3600.0, 1e-7),
        "{gps:?}"
    );
    assert!(
        close(gps.lon, 13.0 + 11.0 / 60.0 + 2.5 / 3600.0, 1e-7),
        "{gps:?}"
    );
    assert!(close(gps.altitude.unwrap(), 12.5, 1e-9), "{gps:?}");
    let dir = exif.direction.unwrap();
    assert!(close(dir.degrees, 271.5, 1e-9) && dir.north == North::True);
    assert!(close(exif.focal_length_mm.unwrap(), 4.25, 1e-9));
    assert_eq!(exif.focal_length_35mm, Some(28.0));
    assert!(close(
        exif.focal_ratio(photo.stored_size).unwrap(),
        28.0 / 36.0,
        1e-12
    ));
}

#[test]
fn an_orientation_8_photo_south_west_with_a_sensor_size() {
    let dir = tmp("orient8");
    let src = mapit_fixtures::path("images/lund/20.jpg");
    let out = dir.join("portrait.jpg");
    pillow(&[
        "write",
        src.to_str().unwrap(),
        out.to_str().unwrap(),
        SPEC_8,
    ]);
    let photo = decode(&read(&out), 4096).unwrap();
    assert_eq!(photo.orientation, Orientation::Rotate270);
    assert_eq!((photo.image.width, photo.image.height), (1024, 768));
    let shown_by_pillow = read(&out.with_extension("jpg.rgb"));
    // The same pixels, turned the same way.
    let (mean, max) = diff(&photo.image.data, &shown_by_pillow);
    assert!(
        max == 0,
        "upright vs Pillow's exif_transpose: mean {mean}, max {max}"
    );

    let exif = photo.exif;
    let gps = exif.gps.unwrap();
    assert!(
        close(gps.lat, -(33.0 + 52.0 / 60.0 + 4.5 / 3600.0), 1e-7),
        "{gps:?}"
    );
    assert!(
        close(gps.lon, -(70.0 + 40.0 / 60.0 + 30.0 / 3600.0), 1e-7),
        "{gps:?}"
    );
    assert!(close(gps.altitude.unwrap(), -3.25, 1e-9), "below sea level");
    let d = exif.direction.unwrap();
    assert!(close(d.degrees, 12.75, 1e-9) && d.north == North::Magnetic);
    assert_eq!(exif.focal_length_35mm, None);
    // 768 × 1024 px at 200 px/mm: a 3.84 × 5.12 mm sensor; 5 mm / 5.12 mm.
    let (w, h) = exif.sensor_size_mm(photo.stored_size).unwrap();
    assert!(close(w, 3.84, 1e-9) && close(h, 5.12, 1e-9), "{w} × {h}");
    assert!(close(
        exif.focal_ratio(photo.stored_size).unwrap(),
        5.0 / 5.12,
        1e-9
    ));
}

#[test]
fn a_real_phones_exif_reads_as_pillow_reads_it() {
    // An iPhone 4S photo (the fixture README), not one Pillow wrote.
    let src = mapit_fixtures::path("images/berlin/01.jpg");
    let theirs = pillow(&["read", src.to_str().unwrap()]);
    let photo = decode(&read(&src), 4096).unwrap();
    assert_eq!(photo.orientation, Orientation::NoTransforms);
    let gps = photo.exif.gps.unwrap();
    assert!(
        close(gps.lat, json_number(&theirs, "lat").unwrap(), 1e-9),
        "{theirs}"
    );
    assert!(
        close(gps.lon, json_number(&theirs, "lon").unwrap(), 1e-9),
        "{theirs}"
    );
    assert!(close(
        gps.altitude.unwrap(),
        json_number(&theirs, "altitude").unwrap(),
        1e-9
    ));
    assert_eq!(
        photo.exif.direction.is_none(),
        json_number(&theirs, "direction").is_none()
    );
    assert!(close(
        photo.exif.focal_length_mm.unwrap(),
        json_number(&theirs, "focal_length").unwrap(),
        1e-9
    ));
    assert_eq!(
        photo.exif.focal_length_35mm,
        json_number(&theirs, "focal_length_35mm")
    );
}

#[test]
fn a_photo_without_exif_has_none() {
    let png = {
        let img = Rgb8Image::new(3, 2, (0..18).collect()).unwrap();
        let mut out = Vec::new();
        image::RgbImage::from_raw(3, 2, img.data.clone())
            .unwrap()
            .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
            .unwrap();
        out
    };
    let photo = decode(&png, 16).unwrap();
    assert_eq!(photo.exif, mapit_photo::Exif::default());
    assert_eq!(photo.exif.focal_ratio((3, 2)), None);
    assert_eq!(photo.image.data, (0..18).collect::<Vec<u8>>());
}
