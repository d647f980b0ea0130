//! Helpers shared by the CLI's integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub use mapit_fixtures::Scratch;

/// The repository's fixtures folder.
pub fn fixtures() -> PathBuf {
    mapit_fixtures::dir()
}

/// Runs the `mapit` binary built for these tests.
pub fn mapit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mapit"))
        .args(args)
        .output()
        .expect("run mapit")
}

/// A fresh, empty temporary directory unique to this test process,
/// removed when the test passes.
pub fn tmp(name: &str) -> Scratch {
    Scratch::new(&format!("cli-{name}"))
}

/// Runs `tests/site/check-site.mjs` in headless Chromium when Node, the
/// test's npm packages and Chromium are installed (CI installs them; see
/// tests/site/README.md); elsewhere the check is skipped with a note.
pub fn browser_check(site: &Path) {
    browser_check_served(site, None)
}

/// [`browser_check`] of a site that links its dataset (`mapit site
/// --link-dataset`): `root`, which holds both, is served, so the links to
/// the dataset's files are followed too.
pub fn browser_check_served(site: &Path, root: Option<&Path>) {
    let repo = PathBuf::from(&*std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("../..");
    let script = repo.join("tests/site/check-site.mjs");
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let ready = repo
        .join("tests/site/node_modules/playwright-core")
        .is_dir()
        && Path::new(&chromium).exists()
        && Command::new("node")
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success());
    if !ready {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must run the browser check: apt-get install chromium; npm ci --prefix tests/site"
        );
        eprintln!(
            "skipped the browser check: needs node, `npm ci --prefix tests/site` and {chromium}"
        );
        return;
    }
    // Screenshots are kept as test artefacts in the target directory.
    let shots = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .unwrap()
        .join("site-screenshots");
    let mut cmd = Command::new("node");
    cmd.arg(&script).arg("--site").arg(site);
    if let Some(r) = root {
        cmd.arg("--root").arg(r);
    }
    let o = cmd
        .arg("--screenshots")
        .arg(&shots)
        .env("CHROMIUM", &chromium)
        .output()
        .expect("run node");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    eprintln!("{text}");
    assert!(o.status.success(), "browser check failed:\n{text}");
}

/// A golden file of the PyTorch reference (tests/mapper_reference/).
pub fn golden(name: &str) -> PathBuf {
    PathBuf::from(&*std::env::var("CARGO_MANIFEST_DIR").unwrap())
        .join("../mapper/tests/golden")
        .join(name)
}

pub fn npy(path: &Path) -> mapit_core::npy::Array {
    mapit_core::npy::decode(&std::fs::read(path).unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The reference's input photo (Lund 01, 224×168) as a PNG file.
pub fn reference_photo(dir: &Path) -> PathBuf {
    let rgb = npy(&golden("input_rgb.npy"));
    assert_eq!(rgb.shape, vec![168, 224, 3]);
    let path = dir.join("lund01.png");
    let f = std::fs::File::create(&path).unwrap();
    let mut enc = png::Encoder::new(f, 224, 168);
    enc.set_color(png::ColorType::Rgb);
    enc.write_header()
        .unwrap()
        .write_image_data(&rgb.data)
        .unwrap();
    path
}

/// `mapit predict` on the reference photo with the reference's camera,
/// angles and size (golden/meta.json), plus `extra` arguments.
pub fn predict_reference(
    weights: &Path,
    photo: &Path,
    out: &Path,
    extra: &[&str],
) -> std::process::Output {
    let (weights, photo, out) = (
        weights.to_path_buf(),
        photo.to_str().unwrap().to_string(),
        out.to_str().unwrap().to_string(),
    );
    let mut args = vec![
        "predict",
        "--weights",
        weights.to_str().unwrap(),
        "--image",
        &photo,
        "--camera",
        "217.77777777777777,217.77777777777777,112,84",
        "--roll",
        "3",
        "--pitch",
        "-4",
        "--resize",
        "160",
        "--out",
        &out,
    ];
    args.extend_from_slice(extra);
    mapit(&args)
}
