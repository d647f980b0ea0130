//! Helpers shared by the integration tests: reading the golden files that
//! `tests/mapper_reference/reference.py` wrote.

#![allow(dead_code)]

use std::ops::Range;
use std::path::{Path, PathBuf};

use mapit_mapper::{Camera, Gravity, PreprocessOptions, RangedCheckpoint, Weights};

pub fn golden_dir() -> PathBuf {
    Path::new(&*std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("tests/golden")
}

pub fn read(name: &str) -> Vec<u8> {
    std::fs::read(golden_dir().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A `.npy` array: shape and values as f32 (little-endian `<f4` or `|u1`).
pub struct Npy {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

pub fn npy(name: &str) -> Npy {
    let b = read(&format!("{name}.npy"));
    assert_eq!(&b[..6], b"\x93NUMPY", "{name}: not npy");
    let (hlen, start) = if b[6] == 1 {
        (u16::from_le_bytes([b[8], b[9]]) as usize, 10)
    } else {
        (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12)
    };
    let header = std::str::from_utf8(&b[start..start + hlen]).unwrap();
    assert!(
        header.contains("'fortran_order': False"),
        "{name}: {header}"
    );
    let shape_s = &header[header.find("'shape': (").unwrap() + 10..];
    let shape: Vec<usize> = shape_s[..shape_s.find(')').unwrap()]
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let body = &b[start + hlen..];
    let data: Vec<f32> = if header.contains("'<f4'") {
        body.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    } else if header.contains("'|u1'") {
        body.iter().map(|&v| f32::from(v)).collect()
    } else {
        panic!("{name}: unsupported dtype in {header}")
    };
    assert_eq!(data.len(), shape.iter().product::<usize>(), "{name}: size");
    Npy { shape, data }
}

pub fn meta() -> serde_json::Value {
    serde_json::from_slice(&read("meta.json")).unwrap()
}

/// Largest |got − want| after checking shapes; prints it with the
/// reference's magnitude.
pub fn max_abs_diff(name: &str, got: &[f32], want: &Npy, shape: &[usize]) -> f32 {
    assert_eq!(shape, want.shape.as_slice(), "{name}: shape");
    assert_eq!(got.len(), want.data.len(), "{name}: length");
    let d = got
        .iter()
        .zip(&want.data)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    let scale = want.data.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
    eprintln!("{name:>18}: max |Δ| = {d:.3e} (max |ref| = {scale:.3e})");
    d
}

/// The photo, its camera and angles, and the preprocessing options.
pub fn input() -> (Vec<u8>, usize, usize, Camera, Gravity, PreprocessOptions) {
    let m = meta();
    let rgb = npy("input_rgb");
    let (h, w) = (rgb.shape[0], rgb.shape[1]);
    let f = |k: &str| m[k].as_f64().unwrap();
    let cam = Camera {
        width: w,
        height: h,
        fx: f("fx"),
        fy: f("fy"),
        cx: f("cx"),
        cy: f("cy"),
    };
    let opts = PreprocessOptions {
        target_size: m["target_size"].as_u64().unwrap() as usize,
        ..Default::default()
    };
    let bytes = rgb.data.iter().map(|&v| v as u8).collect();
    (
        bytes,
        w,
        h,
        cam,
        Gravity {
            roll: f("roll"),
            pitch: f("pitch"),
        },
        opts,
    )
}

/// Drives the reader from `file`, as a server that honours every range
/// would; returns the weights and the ranges asked for, in order.
pub fn read_ranged(file: &[u8]) -> (Weights, Vec<Range<u64>>, u64, u64) {
    let mut r = RangedCheckpoint::new(file.len() as u64);
    let mut asked = Vec::new();
    let mut state_dict = 0;
    while !r.is_complete() {
        let wanted = r.wanted().to_vec();
        assert!(!wanted.is_empty(), "nothing wanted before completion");
        for w in wanted {
            assert!(w.start < w.end && w.end <= file.len() as u64, "{w:?}");
            r.supply(w.clone(), file[w.start as usize..w.end as usize].to_vec())
                .unwrap_or_else(|e| panic!("{w:?}: {e}"));
            asked.push(w);
        }
        state_dict = state_dict.max(r.state_dict_bytes());
    }
    let transferred = r.transferred();
    (r.finish().unwrap(), asked, transferred, state_dict)
}

pub fn assert_same(a: &Weights, b: &Weights, what: &str) {
    assert_eq!(a.config(), b.config(), "{what}");
    assert_eq!(
        a.tensors().keys().collect::<Vec<_>>(),
        b.tensors().keys().collect::<Vec<_>>(),
        "{what}"
    );
    for (k, t) in a.tensors() {
        let u = b.get(k).unwrap();
        assert_eq!(t.shape(), u.shape(), "{what}: {k}");
        assert_eq!(t.data(), u.data(), "{what}: {k}");
    }
}
