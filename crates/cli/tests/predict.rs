//! `mapit predict`, `mapit weights` and `mapit eval` end to end, against the
//! PyTorch reference's golden files (tests/mapper_reference/).

mod common;
use common::{golden, mapit, npy, predict_reference, reference_photo, tmp};

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn predict_matches_the_pytorch_reference_end_to_end() {
    let dir = tmp("predict-e2e");
    let photo = reference_photo(&dir);
    let out = dir.join("out");
    let r = predict_reference(
        &golden("weights.ckpt"),
        &photo,
        &out,
        &["--dump-intermediates"],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let prob = npy(&out.join("lund01_prob.npy"));
    assert_eq!(prob.shape, vec![6, 100, 100]);
    let want = npy(&golden("probabilities.npy")).to_f32().unwrap();
    let d = max_abs_diff(&prob.to_f32().unwrap(), &want);
    assert!(d <= 1e-4, "max |Δp| = {d}");
    let logits = npy(&out.join("lund01_logits.npy")).to_f32().unwrap();
    let d = max_abs_diff(&logits, &npy(&golden("logits.npy")).to_f32().unwrap());
    assert!(d <= 5e-5, "max |Δlogit| = {d}");
    let valid = npy(&out.join("lund01_valid.npy"));
    assert_eq!(valid.data, npy(&golden("valid_bev.npy")).data);
    for f in [
        "lund01_bev.png",
        "lund01_preprocessed.npy",
        "lund01_features.npy",
        "lund01_scales.npy",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
}

/// MIA's released layout: the old confidence head's three tensors beside
/// the state_dict, and OmegaConf `hyper_parameters`. `predict` and
/// `weights convert` take it without a warning and give what they give on
/// the same checkpoint without those tensors; a misshapen tensor is still
/// an error that names it; an unknown tensor is dropped with a warning.
#[test]
fn the_released_layout_with_the_legacy_head_loads_and_predicts_the_same() {
    let dir = tmp("predict-legacy");
    let photo = reference_photo(&dir);
    let mut probs = Vec::new();
    for (i, w) in ["weights_legacy.ckpt", "weights_trained.ckpt"]
        .iter()
        .enumerate()
    {
        let out = dir.join(format!("pred{i}"));
        let r = predict_reference(&golden(w), &photo, &out, &[]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(r.status.success(), "{w}: {stderr}");
        assert!(!stderr.contains("warning"), "{w}: {stderr}");
        probs.push(npy(&out.join("lund01_prob.npy")).data);
    }
    assert_eq!(probs[0], probs[1]);

    let mut converted = Vec::new();
    for w in ["weights_legacy.ckpt", "weights_trained.ckpt"] {
        let st = dir.join(format!("{w}.safetensors"));
        let r = mapit(&[
            "weights",
            "convert",
            golden(w).to_str().unwrap(),
            "-o",
            st.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(
            r.status.success() && !stderr.contains("warning"),
            "{stderr}"
        );
        converted.push(std::fs::read(&st).unwrap());
    }
    assert_eq!(converted[0], converted[1]);

    let out = dir.join("misshapen");
    let r = predict_reference(&golden("weights_legacy_misshapen.ckpt"), &photo, &out, &[]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("weights_legacy_misshapen.ckpt")
            && stderr
                .contains("misshapen: decoder.segmentation_head.4.bias expected [6], found [5]"),
        "{stderr}"
    );

    // An unknown tensor: dropped, with one warning naming it.
    let w = mapit_mapper::Weights::from_bytes(&converted[1]).unwrap();
    let extra = mapit_mapper::Tensor::zeros(vec![3]);
    let tensors = w
        .tensors()
        .iter()
        .map(|(k, t)| (k.as_str(), t))
        .chain([("decoder.extra_head.weight", &extra)]);
    let file = dir.join("extra.safetensors");
    std::fs::write(
        &file,
        mapit_mapper::safetensors::serialize(
            tensors,
            mapit_mapper::StoreAs::F32,
            &Default::default(),
        ),
    )
    .unwrap();
    let out = dir.join("extra");
    let r = predict_reference(&file, &photo, &out, &[]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert_eq!(stderr.matches("warning").count(), 1, "{stderr}");
    assert!(
        stderr.contains("extra.safetensors") && stderr.contains("decoder.extra_head.weight"),
        "{stderr}"
    );
    assert_eq!(npy(&out.join("lund01_prob.npy")).data, probs[1]);
}

/// `-v` prints how long loading the weights took and how much of them the
/// mapped file serves in place: all of an f32 checkpoint, none of an f16
/// safetensors file (converted); the prediction is the same either way.
#[test]
fn predict_verbose_reports_the_weights_load() {
    let dir = tmp("predict-verbose");
    let photo = reference_photo(&dir);
    let mut probs = Vec::new();
    for (w, in_place) in [
        ("weights_trained.ckpt", true),
        ("weights.safetensors", false),
    ] {
        let out = dir.join(w);
        let r = predict_reference(&golden(w), &photo, &out, &["-v"]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(r.status.success(), "{w}: {stderr}");
        let line = stderr
            .lines()
            .find(|l| l.contains("weights loaded in "))
            .unwrap_or_else(|| panic!("{w}: {stderr}"));
        assert!(line.contains(w) && line.contains("MB mapped"), "{line}");
        let nothing = if in_place {
            "0.0 MB copied"
        } else {
            "0.0 MB used in place"
        };
        assert!(line.contains(nothing), "{line}");
        probs.push(npy(&out.join("lund01_prob.npy")).to_f32().unwrap());
        let quiet = predict_reference(&golden(w), &photo, &out, &[]);
        assert!(!String::from_utf8_lossy(&quiet.stderr).contains("weights loaded in "));
    }
    assert_eq!(probs[0], probs[1]);
}

#[test]
fn weights_convert_round_trips_and_eval_scores_a_perfect_prediction() {
    let dir = tmp("predict-conv");
    let st = dir.join("w.safetensors");
    let r = mapit(&[
        "weights",
        "convert",
        golden("weights.ckpt").to_str().unwrap(),
        "-o",
        st.to_str().unwrap(),
        "--f16",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(&std::fs::read(&st).unwrap()[8..9], b"{");
    let r = mapit(&["weights", "inspect", st.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&r.stdout).contains("tensors"));
    // A weights file cut short is an error naming the file, not a panic.
    let cut = dir.join("cut.ckpt");
    let bytes = std::fs::read(golden("weights.ckpt")).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let r = mapit(&["weights", "inspect", cut.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("cut.ckpt"));

    // eval: a prediction that equals the ground truth inside the frustum
    // scores IoU 1 for every class present, and a class predicted where
    // there is none drops to 0.
    let (pred, gt) = (dir.join("pred"), dir.join("gt"));
    std::fs::create_dir_all(&pred).unwrap();
    std::fs::create_dir_all(gt.join("semantic_masks")).unwrap();
    std::fs::create_dir_all(gt.join("flood_fill")).unwrap();
    let mut mask = vec![0u8; 224 * 224 * 9];
    let mut prob = vec![0f32; 6 * 100 * 100];
    for r in 0..100 {
        for c in 0..100 {
            let full = ((12 + r) * 224 + 62 + c) * 9;
            if c < 50 {
                mask[full] = 1; // road on the left half
                prob[r * 100 + c] = 0.9;
            }
            if r < 10 {
                prob[3 * 10_000 + r * 100 + c] = 0.8; // building: never in the truth
            }
        }
    }
    use mapit_core::npy::{encode, encode_f32, Dtype};
    std::fs::write(
        gt.join("semantic_masks/s1.npy"),
        encode(Dtype::Bool, &[224, 224, 9], &mask),
    )
    .unwrap();
    std::fs::write(
        gt.join("flood_fill/s1.npy"),
        encode(Dtype::U8, &[224, 224], &vec![0; 224 * 224]),
    )
    .unwrap();
    std::fs::write(pred.join("s1_prob.npy"), encode_f32(&[6, 100, 100], &prob)).unwrap();
    std::fs::write(
        pred.join("s1_valid.npy"),
        encode(Dtype::Bool, &[100, 100], &vec![1; 10_000]),
    )
    .unwrap();
    let r = mapit(&[
        "eval",
        "--pred",
        pred.to_str().unwrap(),
        "--gt",
        gt.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(pred.join("eval.json")).unwrap()).unwrap();
    let iou = &report["iou"];
    assert!((iou[0][1].as_f64().unwrap() - 1.0).abs() < 1e-6, "{report}");
    assert_eq!(iou[3][1].as_f64().unwrap(), 0.0);
    // Pooled: TP 5000 road; FP 1000 building → 5000 / 6000.
    assert!(
        (report["miou_pooled"].as_f64().unwrap() - 5000.0 / 6000.0).abs() < 1e-9,
        "{report}"
    );
    assert!((report["miou_road_sidewalk"].as_f64().unwrap() - 0.5).abs() < 1e-6);
}

#[test]
fn predict_reads_a_real_jpeg_and_rejects_what_does_not_decode() {
    let dir = tmp("predict-jpeg");
    let photo = mapit_fixtures::path("images/lund/05.jpg");
    let out = dir.join("out");
    // 1024×768, FocalLengthIn35mmFilm 35: f ≈ 0.9722 · 1024 px.
    let r = mapit(&[
        "predict",
        "--weights",
        golden("weights.safetensors").to_str().unwrap(),
        "--image",
        photo.to_str().unwrap(),
        "--camera",
        "995.5,995.5,512,384",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let p = npy(&out.join("05_prob.npy")).to_f32().unwrap();
    assert!(p.iter().all(|v| (0.0..=1.0).contains(v)));
    let valid = npy(&out.join("05_valid.npy")).data;
    // The frustum: open straight ahead far away, closed at the near corners.
    assert_eq!(
        (valid[50], valid[99 * 100], valid[99 * 100 + 99]),
        (1, 0, 0)
    );
    let png = std::fs::read(out.join("05_bev.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");

    let bad = dir.join("bad.jpg");
    std::fs::write(&bad, b"\xFF\xD8 not really a jpeg").unwrap();
    let r = mapit(&[
        "predict",
        "--weights",
        golden("weights.safetensors").to_str().unwrap(),
        "--image",
        bad.to_str().unwrap(),
        "--camera",
        "995.5,995.5,512,384",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad.jpg") && err.contains("does not decode"),
        "{err}"
    );
    let r = mapit(&[
        "predict",
        "--weights",
        "x",
        "--image",
        "y",
        "--camera",
        "1,2,3",
        "--out",
        "z",
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("fx,fy,cx,cy"));
}

/// The GPU backend through the CLI gives the reference's answer too. With
/// no GPU adapter it is skipped, unless MAPIT_REQUIRE_GPU=1 (as in CI,
/// which installs Mesa's lavapipe software adapter).
#[cfg(feature = "wgpu")]
#[test]
fn predict_on_wgpu_matches_the_reference() {
    let dir = tmp("predict-gpu");
    let photo = reference_photo(&dir);
    let out = dir.join("out");
    let r = predict_reference(
        &golden("weights.safetensors"),
        &photo,
        &out,
        &["--backend", "wgpu"],
    );
    let err = String::from_utf8_lossy(&r.stderr);
    if !r.status.success()
        && err.contains("adapter")
        && std::env::var_os("MAPIT_REQUIRE_GPU").is_none()
    {
        eprintln!("no GPU adapter: skipped (set MAPIT_REQUIRE_GPU=1 to require one): {err}");
        return;
    }
    assert!(r.status.success(), "{err}");
    assert!(err.contains("wgpu"), "{err}");
    let prob = npy(&out.join("lund01_prob.npy")).to_f32().unwrap();
    let d = max_abs_diff(&prob, &npy(&golden("probabilities.npy")).to_f32().unwrap());
    assert!(d <= 1e-4, "max |Δp| = {d}");
}
