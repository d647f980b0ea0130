//! The undistortion path against OpenCV itself.
//!
//! Expected hashes come from `opencv-python-headless` 4.10.0.84 (pip,
//! throwaway venv; the fixed-point remap MIA ran in 2024) running MIA's steps
//! on the same synthetic image: a numpy port of
//! the spec's `ComputeCameraMapping` formula cast to float32,
//! `cv2.remap(img, mx, my, cv2.INTER_LINEAR)`, then
//! `cv2.resize(..., interpolation=cv2.INTER_AREA)`. Hashes are FNV-1a 64 of
//! the raw bytes (f32 little-endian for maps, interleaved u8 for images).
//! The maps and `INTER_AREA` hashes are the same under OpenCV 5.1.0; its new
//! float remap differs by ±1 on some pixels, so remap hashes are 4.10's.

#![allow(clippy::needless_range_loop)]

use mapit_mapillary::camera::{scaled_size, undistort_and_scale, undistortion_map, CameraModel};
use mapit_photo::resample::{remap_bilinear, resize_area};
use mapit_photo::Rgb8Image;

fn fnv(bytes: impl IntoIterator<Item = u8>) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h = (h ^ u64::from(b)).wrapping_mul(0x100000001b3);
    }
    h
}

fn synth(w: u32, h: u32) -> Rgb8Image {
    let mut data = Vec::with_capacity((w * h * 3) as usize);
    for y in 0..i64::from(h) {
        for x in 0..i64::from(w) {
            for c in 0..3 {
                data.push(((x * 7 + y * 13 + c * 101 + (x * y) % 251) % 256) as u8);
            }
        }
    }
    Rgb8Image::new(w, h, data).unwrap()
}

struct Case {
    model: CameraModel,
    size: (u32, u32),
    max: u32,
    out: (u32, u32),
    map: (u64, u64),
    remap: u64,
    resize_raw: u64,
    last: u64,
}

#[test]
fn matches_opencv() {
    let cases = [
        Case {
            model: CameraModel::Perspective {
                focal: 0.7708,
                k1: -0.0357,
                k2: 0.0051,
            },
            size: (2048, 1536),
            max: 512,
            out: (512, 384),
            map: (1029061512361327252, 12413387909863472538),
            remap: 16484960646296844176,
            resize_raw: 5857154628741459733,
            last: 1372529775756237606,
        },
        Case {
            model: CameraModel::Fisheye {
                focal: 0.55,
                k1: 0.03,
                k2: -0.01,
            },
            size: (2048, 1365),
            max: 512,
            out: (512, 341),
            map: (705955199911710899, 16834386386890188655),
            remap: 3487695265573628106,
            resize_raw: 72569795086326836,
            last: 17313036487302665164,
        },
        Case {
            model: CameraModel::Perspective {
                focal: 0.9,
                k1: 0.08,
                k2: -0.2,
            },
            size: (1024, 768),
            max: 512,
            out: (512, 384),
            map: (2270658913484754020, 11993104498303114108),
            remap: 15896362492921852242,
            resize_raw: 8247856476014780479,
            last: 3856376273106121145,
        },
        Case {
            model: CameraModel::Perspective {
                focal: 0.8,
                k1: -0.01,
                k2: 0.0,
            },
            size: (101, 77),
            max: 64,
            out: (64, 49),
            map: (4946646254342324957, 1891934658271655548),
            remap: 2745926099637933743,
            resize_raw: 11083509438205610879,
            last: 9489640765791671014,
        },
    ];
    let mut report = Vec::new();
    for c in &cases {
        let (w, h) = c.size;
        let img = synth(w, h);
        assert_eq!(scaled_size(w, h, c.max), c.out);
        let map = undistortion_map(&c.model, w, h).unwrap();
        let mh = (
            fnv(map.map_x.iter().flat_map(|v| v.to_le_bytes())),
            fnv(map.map_y.iter().flat_map(|v| v.to_le_bytes())),
        );
        let und = remap_bilinear(&img, &map).unwrap();
        let raw = resize_area(&img, c.out.0, c.out.1).unwrap();
        let (last, k) = undistort_and_scale(&img, &c.model, c.max).unwrap();
        assert_eq!((k.width, k.height), c.out);
        report.push(format!(
            "{:?} map {} {:?} remap {} resize_raw {} last {}",
            c.size,
            mh == c.map,
            mh,
            fnv(und.data.iter().copied()) == c.remap,
            fnv(raw.data.iter().copied()) == c.resize_raw,
            fnv(last.data.iter().copied()) == c.last
        ));
    }
    let ok = report.iter().all(|r| !r.contains("false"));
    assert!(ok, "{report:#?}");
}
