//! Shared by the engine's tests: a stand-in, a config pointing at it, a
//! progress sink that keeps every message, and tree comparison.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use mapit_engine::config::{Bound, Config, PipelineSource, PlaceSpec};
use mapit_engine::{Engine, Progress, RunOptions, RunReport, Stage};
use mapit_mapillary::request::Token;
use mapit_standin::{Options, StandIn};

/// A token the stand-in accepts; tests look for it in every output.
pub const TOKEN: &str = "MLY|4242424242|s3cr3tT0kenValue0123456789abcdef";

pub fn fixtures() -> PathBuf {
    mapit_fixtures::dir()
}

pub fn standin() -> StandIn {
    StandIn::start(Options::new(fixtures())).expect("stand-in starts")
}

/// A fresh, empty folder under the target directory.
pub fn out_dir(name: &str) -> PathBuf {
    let base = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    base
}

/// "Grand Junction" from Nominatim, MIA's rural pipeline (the recorded
/// entities carry no make/model, so the urban camera-model filter would
/// keep nothing), quick retries.
pub fn config(s: &StandIn) -> Config {
    let mut c = Config::new(vec![PlaceSpec {
        name: "Grand Junction".into(),
        state: None,
        country: None,
        bound: Bound::AutoBbox,
    }]);
    let u = s.urls();
    c.services.nominatim = u.nominatim;
    c.services.tiles = u.tiles;
    c.services.graph = u.graph;
    c.services.overpass = u.overpass;
    c.filter_pipeline = PipelineSource::Builtin("mia_rural".into());
    c.limits.backoff_base_ms = 5;
    c.limits.backoff_max_ms = 50;
    c.limits.timeout_s = 10.0;
    c.limits.concurrency = 4;
    for r in c.limits.rates.values_mut() {
        *r = 1000.0;
    }
    // The stand-in's rate-limit windows are short; the real ones last a
    // minute (30 s for Overpass).
    for w in c.limits.windows_s.values_mut() {
        *w = 0.05;
    }
    // The daily tile count belongs to no dataset; keep the tests' apart
    // from the machine's.
    c.limits.state_dir = Some(PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("state"));
    // Small blocks so the 400 m recorded sequence spans several.
    c.split.block_m = 60.0;
    c.split.buffer_m = 0.0;
    c
}

/// Keeps every message, for the token check.
#[derive(Default)]
pub struct Capture {
    pub lines: Mutex<Vec<String>>,
}

impl Progress for Capture {
    fn begin(&self, place: &str, stage: Stage, total: u64) {
        self.lines
            .lock()
            .unwrap()
            .push(format!("begin {place} {stage} {total}"));
    }
    fn advance(&self, _: u64) {}
    fn end(&self, summary: &str) {
        if std::env::var_os("MAPIT_TEST_VERBOSE").is_some() {
            eprintln!("{summary}");
        }
        self.lines.lock().unwrap().push(summary.to_owned());
    }
    fn note(&self, message: &str) {
        self.lines.lock().unwrap().push(message.to_owned());
    }
}

pub fn engine(c: &Config, out: &Path) -> Engine {
    Engine::new(
        c.clone(),
        out.to_path_buf(),
        Some(Token::new(TOKEN).unwrap()),
    )
    .unwrap()
}

pub fn run(c: &Config, out: &Path) -> RunReport {
    engine(c, out)
        .run(&RunOptions::default(), &Capture::default())
        .expect("run completes")
}

/// Every file under `root` (relative path → bytes).
pub use mapit_fixtures::tree;

/// Asserts two trees hold the same files with the same bytes.
pub fn assert_same_tree(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    let ka: Vec<&String> = ta.keys().collect();
    let kb: Vec<&String> = tb.keys().collect();
    assert_eq!(ka, kb, "file lists differ");
    for (k, v) in &ta {
        assert!(v == &tb[k], "{k} differs");
    }
}

/// How a baseline JPEG was encoded, from its markers: each component's
/// sampling factors (SOF0) and the quantisation tables (DQT) in file
/// order. Two encoders that agree on these wrote the same kind of file at
/// the same quality.
#[derive(Debug, PartialEq)]
pub struct JpegLayout {
    pub sampling: Vec<(u8, u8)>,
    pub tables: Vec<Vec<u8>>,
}

/// Walks the markers up to the scan (test code: only for files written by
/// an encoder, so a malformed one may panic).
pub fn jpeg_layout(jpeg: &[u8]) -> JpegLayout {
    assert_eq!(&jpeg[..2], [0xFF, 0xD8], "a JPEG starts with SOI");
    let (mut at, mut sampling, mut tables) = (2, Vec::new(), Vec::new());
    loop {
        assert_eq!(jpeg[at], 0xFF, "a marker at byte {at}");
        let marker = jpeg[at + 1];
        let len = u16::from_be_bytes([jpeg[at + 2], jpeg[at + 3]]) as usize;
        let body = &jpeg[at + 4..at + 2 + len];
        match marker {
            0xDA => break,
            0xC0 => {
                for c in body[6..].chunks_exact(3) {
                    sampling.push((c[1] >> 4, c[1] & 15));
                }
            }
            0xC1..=0xCF if marker != 0xC4 && marker != 0xC8 && marker != 0xCC => {
                panic!("not a baseline JPEG (SOF marker {marker:#x})")
            }
            // Several 8-bit tables may share one segment: id byte + 64.
            0xDB => tables.extend(body.chunks_exact(65).map(|t| t[1..].to_vec())),
            _ => {}
        }
        at += 2 + len;
    }
    JpegLayout { sampling, tables }
}
