//! Helpers shared by the CLI's integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// The shared fixtures folder (beside the repository).
pub fn fixtures() -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/fixtures");
    assert!(p.is_dir(), "fixtures not found at {}", p.display());
    p
}

/// Runs the `mapit` binary built for these tests.
pub fn mapit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mapit"))
        .args(args)
        .output()
        .expect("run mapit")
}

/// A fresh, empty temporary directory unique to this test process.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mapit-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
