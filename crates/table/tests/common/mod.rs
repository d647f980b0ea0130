//! Helpers shared by the integration tests: temp files and the python3 +
//! pyarrow + pandas (+ polars) oracle.
//!
//! The interop tests are the real check of this crate (its own reader could
//! share a misreading of the format with its writer), so where pyarrow is
//! missing they skip loudly, and under `CI` they fail instead of skipping.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

/// The pip line CI needs for these tests.
pub const PIP: &str = "python3 -m pip install pyarrow pandas";

/// A fresh path under Cargo's per-target temp dir.
pub fn tmp_path(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mapit-table");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Whether python3 with pyarrow and pandas is available. Prints a notice
/// and returns false when it is not; panics instead when `CI` is set.
pub fn have_pyarrow() -> bool {
    static HAVE: OnceLock<bool> = OnceLock::new();
    can_import(&HAVE, "pyarrow, pandas", PIP)
}

/// Whether python3 can also import polars; the same notice or failure
/// (`tests/run.sh` installs it).
pub fn have_polars() -> bool {
    static HAVE: OnceLock<bool> = OnceLock::new();
    can_import(&HAVE, "polars", "python3 -m pip install polars")
}

fn can_import(cache: &OnceLock<bool>, modules: &str, pip: &str) -> bool {
    let have = *cache.get_or_init(|| {
        Command::new("python3")
            .args(["-c", &format!("import {modules}")])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false)
    });
    if !have {
        if std::env::var_os("CI").is_some() {
            panic!("python3 with {modules} is required under CI: {pip}");
        }
        eprintln!("NOTICE: skipping a {modules} interop test; install with `{pip}`");
    }
    have
}

/// Runs `script` with `python3 -c`, passing `args` as `sys.argv[1:]`;
/// panics with its output if it fails, returns its stdout otherwise.
pub fn python(script: &str, args: &[&std::path::Path]) -> String {
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("run python3");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    if !out.status.success() {
        panic!(
            "python check failed\n--- stdout\n{stdout}\n--- stderr\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    stdout
}

use mapit_table::{Column, Table};

pub fn s(v: &str) -> Option<String> {
    Some(v.to_owned())
}

/// One column of every type, with every kind of null the format has (the
/// same five rows `PY_SAMPLE` builds in Python).
pub fn sample() -> Table {
    Table::new(vec![
        Column::utf8(
            "id",
            vec![s("1"), None, s(""), s("Zürich — 東京 🚲"), s("x")],
        ),
        Column::int64(
            "captured_at",
            vec![Some(i64::MIN), Some(-1), None, Some(0), Some(i64::MAX)],
        ),
        Column::float64(
            "compass_angle",
            vec![
                Some(0.5),
                None,
                Some(-0.0),
                Some(f64::INFINITY),
                Some(1e-300),
            ],
        ),
        Column::bool(
            "is_pano",
            vec![Some(true), Some(false), None, Some(true), None],
        ),
        Column::list_f64(
            "geometry.coordinates",
            vec![
                Some(vec![Some(2.35), Some(48.85)]),
                None,
                Some(vec![]),
                Some(vec![None, Some(1.0), None]),
                Some(vec![Some(-1.5)]),
            ],
        ),
    ])
    .unwrap()
}

/// The `n`-row table `PY_BIG` builds in Python: every null pattern, lists of
/// 0..=5 elements, non-ASCII strings.
pub fn big(n: usize) -> Table {
    Table::new(vec![
        Column::utf8(
            "s",
            (0..n)
                .map(|i| (i % 7 != 0).then(|| format!("r{i}é")))
                .collect(),
        ),
        Column::int64(
            "i",
            (0..n)
                .map(|i| (i % 13 != 0).then_some(i as i64 * 1000 - 7))
                .collect(),
        ),
        Column::float64(
            "f",
            (0..n)
                .map(|i| (i % 17 != 0).then_some(i as f64 / 3.0))
                .collect(),
        ),
        Column::bool(
            "b",
            (0..n)
                .map(|i| (i % 11 != 0).then_some(i % 2 == 0))
                .collect(),
        ),
        Column::list_f64(
            "l",
            (0..n)
                .map(|i| {
                    (i % 5 != 0).then(|| {
                        (0..i % 6)
                            .map(|j| ((i + j) % 3 != 0).then_some(i as f64 * 0.25 + j as f64))
                            .collect()
                    })
                })
                .collect(),
        ),
    ])
    .unwrap()
}

pub const PY_BIG: &str = r#"
def big(n):
    return pa.table({
        "s": [None if i % 7 == 0 else f"r{i}é" for i in range(n)],
        "i": [None if i % 13 == 0 else i * 1000 - 7 for i in range(n)],
        "f": [None if i % 17 == 0 else i / 3 for i in range(n)],
        "b": [None if i % 11 == 0 else i % 2 == 0 for i in range(n)],
        "l": pa.array([None if i % 5 == 0 else
                       [None if (i + j) % 3 == 0 else i * 0.25 + j for j in range(i % 6)]
                       for i in range(n)], pa.list_(pa.float64())),
    })
"#;
