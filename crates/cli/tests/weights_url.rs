//! `mapit weights convert --from-url` against the stand-in's Hugging
//! Face-shaped paths: a real `torch.save` checkpoint with Adam's state
//! (`weights_trained.ckpt`), fetched by ranges, by a whole-file fallback
//! when ranges are off, and a 404 that says what to do.

mod common;
use common::{golden, mapit, npy, predict_reference, reference_photo, tmp};

use mapit_standin::{HfMode, Modes, Options, Service, StandIn, TileAuth};

const REPO_PATH: &str = "mapitanywhere/mapper";
const FILE: &str = "weights/mapper-excl-ood/model.ckpt";
/// The same weights with MIA's legacy confidence head and `hyper_parameters`.
const LEGACY_FILE: &str = "weights/mapper-excl-ood/legacy.ckpt";

fn serve(dir: &std::path::Path) -> StandIn {
    let repo = dir.join("hf").join(REPO_PATH);
    std::fs::create_dir_all(repo.join("weights/mapper-excl-ood")).unwrap();
    std::fs::copy(golden("weights_trained.ckpt"), repo.join(FILE)).unwrap();
    std::fs::copy(golden("weights_legacy.ckpt"), repo.join(LEGACY_FILE)).unwrap();
    let mut o = Options::new(common::fixtures());
    o.weights = Some(dir.join("hf"));
    StandIn::start(o).unwrap()
}

fn budget() -> (u64, u64, u64) {
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(golden("weights_trained.json")).unwrap()).unwrap();
    let n = |k: &str| v[k].as_u64().unwrap();
    let needed = n("file_bytes") - n("central_directory_offset")
        + n("data_pkl_bytes")
        + n("state_dict_storage_bytes");
    (needed, n("state_dict_storage_bytes"), n("file_bytes"))
}

/// `weights_trained.ckpt` converted from the local file: what every
/// download of it must give.
fn convert_local(dir: &std::path::Path) -> std::path::PathBuf {
    let out = dir.join("local.safetensors");
    let r = mapit(&[
        "weights",
        "convert",
        golden("weights_trained.ckpt").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    out
}

fn convert(url: &str, out: &std::path::Path) -> std::process::Output {
    mapit(&[
        "weights",
        "convert",
        "--from-url",
        url,
        "-o",
        out.to_str().unwrap(),
    ])
}

#[test]
fn a_checkpoint_by_url_downloads_only_its_state_dict_and_predicts_the_same() {
    let dir = tmp("weights-url");
    let s = serve(&dir);
    let url = format!("{}/{REPO_PATH}/resolve/main/{FILE}", s.urls().weights);
    let (needed, state_dict, file) = budget();

    let ranged = dir.join("ranged.safetensors");
    let r = convert(&url, &ranged);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let sent = s.bytes()[&Service::Weights];
    eprintln!("ranged: {sent} B of a {file} B file (state_dict storages {state_dict} B)");
    assert!(
        sent as f64 <= needed as f64 * 1.01,
        "{sent} B sent, {needed} B needed"
    );
    assert!(sent < file / 2, "the optimizer state was downloaded");
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(stderr.contains("ranges"), "{stderr}");

    // The same file converted locally gives the same bytes.
    let local = convert_local(&dir);
    assert_eq!(
        std::fs::read(&ranged).unwrap(),
        std::fs::read(&local).unwrap()
    );

    // A server that ignores Range: the whole file, the same weights.
    s.set_modes(Modes {
        tile_auth: TileAuth::Either,
        ranges: false,
        ..Modes::default()
    });
    let before = s.bytes()[&Service::Weights];
    let whole = dir.join("whole.safetensors");
    let r = convert(&url, &whole);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(s.bytes()[&Service::Weights] - before, file);
    assert!(String::from_utf8_lossy(&r.stderr).contains("no range support"));
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        std::fs::read(&local).unwrap()
    );

    // Predictions from the ranged download equal `mapit predict` on the
    // checkpoint itself, value for value.
    let photo = reference_photo(&dir);
    let mut probs = Vec::new();
    for (i, w) in [ranged.clone(), golden("weights_trained.ckpt")]
        .iter()
        .enumerate()
    {
        let out = dir.join(format!("pred{i}"));
        let r = predict_reference(w, &photo, &out, &[]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        probs.push(npy(&out.join("lund01_prob.npy")).data);
    }
    assert_eq!(probs[0], probs[1]);
}

/// The released layout by ranges: the legacy head's storages stay on the
/// server, and the converted weights are those of the file without it.
#[test]
fn the_released_layout_by_url_leaves_the_legacy_head_on_the_server() {
    let dir = tmp("weights-url-legacy");
    let s = serve(&dir);
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(golden("weights_legacy.json")).unwrap()).unwrap();
    let n = |k: &str| v[k].as_u64().unwrap();
    let url = format!(
        "{}/{REPO_PATH}/resolve/main/{LEGACY_FILE}",
        s.urls().weights
    );
    let out = dir.join("legacy.safetensors");
    let r = convert(&url, &out);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.success() && !stderr.contains("warning"),
        "{stderr}"
    );
    assert!(stderr.contains("ranges"), "{stderr}");
    // Exactly what Python's zipfile says a reader skipping the legacy head
    // needs: the directory, data.pkl and the other tensors' storages.
    assert!(n("legacy_entry_bytes") > 0);
    assert_eq!(s.bytes()[&Service::Weights], n("ranged_bytes"));
    let plain = convert_local(&dir);
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&plain).unwrap());
}

/// As the Hub answers: `resolve/` is a 302 to a signed CDN URL on another
/// origin. The ranges are read from the CDN, the weights are those of the
/// file; without ranges the whole file comes from the CDN and is checked
/// against the redirect's `X-Linked-ETag` (its SHA-256).
#[test]
fn through_the_hubs_redirect_the_checkpoint_comes_from_the_cdn() {
    let dir = tmp("weights-url-redirect");
    let s = serve(&dir);
    let (needed, _, file) = budget();
    let url = format!("{}/{REPO_PATH}/resolve/main/{FILE}", s.urls().weights);
    let local = convert_local(&dir);
    // What the Hub answers first: a 302 to another origin, with the file's
    // size, SHA-256 and commit; the CDN refuses unsigned URLs, and in the
    // strict mode its preflights.
    s.set_modes(Modes {
        hf: HfMode::Strict,
        ..Modes::default()
    });
    let raw = ureq::Agent::config_builder()
        .max_redirects(0)
        .http_status_as_error(false)
        .build()
        .new_agent();
    let r = raw.head(&url).call().unwrap();
    assert_eq!(r.status().as_u16(), 302);
    let h = |k: &str| r.headers().get(k).unwrap().to_str().unwrap().to_string();
    let location = h("location");
    assert!(
        location.starts_with("http://127.0.0.1:") && !location.starts_with(&s.base_url()),
        "{location}"
    );
    assert_eq!(h("x-linked-size"), file.to_string());
    let sha = h("x-linked-etag");
    assert!(sha.len() == 66 && sha.starts_with('"'), "{sha}");
    assert_eq!(h("x-repo-commit").len(), 40);
    let unsigned = location.split('?').next().unwrap();
    assert_eq!(raw.get(unsigned).call().unwrap().status().as_u16(), 403);
    let pre = raw
        .options(&location)
        .header("Origin", "http://127.0.0.1:1")
        .header("Access-Control-Request-Method", "GET")
        .header("Access-Control-Request-Headers", "range")
        .call()
        .unwrap();
    assert_eq!(pre.status().as_u16(), 403);
    assert!(pre.headers().get("access-control-allow-origin").is_none());
    for (hf, ranges) in [
        (HfMode::Redirect, true),
        (HfMode::Strict, true),
        (HfMode::Redirect, false),
    ] {
        s.set_modes(Modes {
            hf,
            ranges,
            ..Modes::default()
        });
        let before = s.bytes().get(&Service::Weights).copied().unwrap_or(0);
        let out = dir.join(format!("{hf:?}-{ranges}.safetensors"));
        let r = convert(&url, &out);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(r.status.success(), "{hf:?}, ranges {ranges}: {stderr}");
        let sent = s.bytes()[&Service::Weights] - before;
        if ranges {
            assert!(!stderr.contains("no range support"), "{stderr}");
            assert!(
                sent as f64 <= needed as f64 * 1.01,
                "{sent} B sent, {needed} B needed"
            );
        } else {
            assert!(stderr.contains("no range support"), "{stderr}");
            assert_eq!(sent, file);
        }
        assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&local).unwrap());
    }
}

#[test]
fn a_missing_checkpoint_names_the_url_and_how_to_set_another() {
    let dir = tmp("weights-404");
    let s = serve(&dir);
    let url = format!(
        "{}/{REPO_PATH}/resolve/main/weights/nope.ckpt",
        s.urls().weights
    );
    let r = convert(&url, &dir.join("x.safetensors"));
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains(&url) && e.contains("404") && e.contains("--from-url"),
        "{e}"
    );
    assert!(!dir.join("x.safetensors").exists());
}
