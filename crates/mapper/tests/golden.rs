//! Golden tests against the independent PyTorch reference
//! (`tests/mapper_reference/reference.py`, see its README): a reduced model
//! with random weights, run on a real Lund street photo with non-zero roll
//! and pitch. No Python is needed to run them.

use std::collections::BTreeMap;

use mapit_mapper::{preprocess, CpuBackend, Prediction, StoreAs, Tensor, Weights, WeightsError};

mod common;
use common::{input, max_abs_diff, meta, npy, read};

#[test]
fn checkpoint_and_safetensors_load_the_same_model() {
    let ckpt = Weights::from_bytes(&read("weights.ckpt")).unwrap();
    let st = Weights::from_bytes(&read("weights.safetensors")).unwrap();
    let c = ckpt.config();
    assert_eq!(
        (
            c.vit.embed_dim,
            c.vit.num_heads,
            c.vit.depth,
            c.vit.mlp_hidden,
            c.vit.num_registers,
            c.vit.pos_grid
        ),
        (128, 2, 2, 128, 4, 37)
    );
    assert_eq!(
        (
            c.latent_dim,
            c.num_scale_bins,
            c.decoder.widths,
            c.decoder.num_classes
        ),
        (16, 32, [8, 16, 32], 6)
    );
    assert_eq!(c, st.config());
    // The reference rounded every value to fp16, so f16, bf16, f32, strided
    // and shared-storage tensors must all decode to identical values.
    assert_eq!(ckpt.tensors().len(), st.tensors().len());
    for (name, t) in st.tensors() {
        assert_eq!(ckpt.get(name), Some(t), "{name}");
    }
}

#[test]
fn preprocessing_matches_reference() {
    let (rgb, w, h, cam, g, opts) = input();
    let p = preprocess(&rgb, w, h, &cam, Some(g), &opts).unwrap();
    let d = max_abs_diff(
        "preprocessed",
        p.image.data(),
        &npy("preprocessed"),
        p.image.shape(),
    );
    assert!(d < 2e-6, "preprocessed image off by {d}");
    let want = npy("preprocessed_valid");
    let mismatches = p
        .valid
        .iter()
        .zip(&want.data)
        .filter(|(a, b)| **a != (**b != 0.0))
        .count();
    assert_eq!(mismatches, 0, "valid-mask mismatches");
    let m = meta();
    let pc: Vec<f64> = m["preprocessed_camera"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let c = p.camera;
    assert_eq!((c.width as f64, c.height as f64), (pc[0], pc[1]));
    for (a, b) in [c.fx, c.fy, c.cx, c.cy].iter().zip(&pc[2..]) {
        assert!((a - b).abs() < 1e-9, "camera {a} vs {b}");
    }
}

fn check_prediction(p: &Prediction, label: &str) -> BTreeMap<&'static str, f32> {
    eprintln!("--- {label}");
    let mut out = BTreeMap::new();
    let bev4 = Tensor::new(
        vec![4, 100, 101],
        p.bev_features.data()[..4 * 100 * 101].to_vec(),
    )
    .unwrap();
    // Tolerances: a few f32 ulps of each tensor's magnitude (the reference
    // sums in different orders), and the brief's 5e-5 on the logits.
    for (name, t, rel, abs) in [
        ("image_features", &p.image_features, 4e-6, 0.0),
        ("scale_logits", &p.scale_logits, 4e-6, 0.0),
        ("polar_features", &p.polar_features, 4e-6, 0.0),
        ("bev_features_c0_4", &bev4, 4e-6, 0.0),
        ("logits", &p.logits, 0.0, 5e-5),
        ("probabilities", &p.probabilities, 0.0, 1e-5),
    ] {
        let want = npy(name);
        let tol = abs + rel * want.data.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
        let d = max_abs_diff(name, t.data(), &want, t.shape());
        assert!(d <= tol, "{label}: {name} off by {d} (tolerance {tol})");
        out.insert(name, d);
    }
    let want = npy("valid_bev");
    let mism = p
        .valid
        .iter()
        .zip(&want.data)
        .filter(|(a, b)| **a != (**b != 0.0))
        .count();
    assert_eq!(mism, 0, "{label}: frustum mismatches");
    out
}

#[test]
fn forward_matches_reference() {
    let weights = Weights::from_bytes(&read("weights.ckpt")).unwrap();
    let model = CpuBackend::new(&weights);
    let m = meta();
    let fc: Vec<f64> = m["feature_camera"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();

    // The network alone, on the reference's own preprocessed image.
    let pre = npy("preprocessed");
    let (rgb, w, h, cam, g, opts) = input();
    let mine = preprocess(&rgb, w, h, &cam, Some(g), &opts).unwrap();
    let image = Tensor::new(pre.shape.clone(), pre.data.clone()).unwrap();
    let p = model.forward(&image, &mine.camera).unwrap();
    let c = p.feature_camera;
    for (a, b) in [c.fx, c.fy, c.cx, c.cy].iter().zip(&fc) {
        assert!((a - b).abs() < 1e-9, "feature camera {a} vs {b}");
    }
    check_prediction(&p, "reference preprocessing");

    // End to end, from the RGB bytes.
    let p = model.predict(&mine).unwrap();
    check_prediction(&p, "Rust preprocessing");
}

#[test]
fn safetensors_roundtrip_and_convert() {
    let ckpt = read("weights.ckpt");
    let reference = Weights::from_bytes(&ckpt).unwrap();
    for store in [StoreAs::F32, StoreAs::F16] {
        let bytes = mapit_mapper::convert(&ckpt, store).unwrap();
        let back = Weights::from_safetensors(&bytes).unwrap();
        assert_eq!(back.tensors(), reference.tensors(), "{store:?}");
    }
}

#[test]
fn partial_or_misshapen_weights_are_listed() {
    let w = Weights::from_bytes(&read("weights.safetensors")).unwrap();
    let mut tensors = w.tensors().clone();
    tensors.remove("image_encoder.backbone_model.blocks.1.mlp.fc2.bias");
    tensors.remove("decoder.layer3.1.bn2.running_var");
    tensors.insert("decoder.extra.weight".into(), Tensor::zeros(vec![2]));
    let bad = Tensor::zeros(vec![16, 8, 3, 3]);
    tensors.insert("decoder.segmentation_head.0.weight".into(), bad);
    let err = Weights::from_tensors(tensors).unwrap_err();
    let WeightsError::Mismatch(m) = &err else {
        panic!("{err}")
    };
    assert_eq!(
        m.missing,
        [
            "decoder.layer3.1.bn2.running_var",
            "image_encoder.backbone_model.blocks.1.mlp.fc2.bias"
        ]
    );
    assert_eq!(m.misshapen.len(), 1);
    assert_eq!(m.misshapen[0].expected, [16, 16, 3, 3]);
    let text = err.to_string();
    assert!(
        text.contains("missing: decoder.layer3.1.bn2.running_var") && text.contains("misshapen"),
        "{text}"
    );

    // Truncated files fail with an error, never a panic.
    for name in ["weights.ckpt", "weights.safetensors"] {
        let bytes = read(name);
        for cut in [1, 100, bytes.len() / 2, bytes.len() - 8] {
            assert!(
                Weights::from_bytes(&bytes[..bytes.len() - cut]).is_err(),
                "{name} cut by {cut}"
            );
        }
    }
    assert!(matches!(
        Weights::from_bytes(b"hello"),
        Err(WeightsError::UnknownFormat)
    ));
}

/// Tensors the architecture does not read are dropped: MIA's legacy
/// confidence head silently, anything else named in `ignored`.
#[test]
fn unused_tensors_are_dropped_and_named() {
    let w = Weights::from_bytes(&read("weights.safetensors")).unwrap();
    assert!(w.ignored().is_empty());
    let mut tensors = w.tensors().clone();
    for name in mapit_mapper::LEGACY_TENSORS {
        tensors.insert(format!("model.{name}"), Tensor::zeros(vec![1]));
    }
    tensors.insert("decoder.extra.weight".into(), Tensor::zeros(vec![2]));
    let loaded = Weights::from_tensors(tensors).unwrap();
    assert_eq!(loaded.ignored(), ["decoder.extra.weight"]);
    assert_eq!(loaded.tensors(), w.tensors());
}

/// Corrupting bytes of the pickle and ZIP records yields errors or a model,
/// never a panic.
#[test]
fn corrupted_checkpoints_do_not_panic() {
    let bytes = read("weights.ckpt");
    let n = bytes.len();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut failures = 0;
    for i in 0..120 {
        let mut b = bytes.clone();
        // Mostly the pickle (stored first), some in the ZIP directory at the end.
        let pos = if i % 4 == 0 {
            n - 1 - (next() as usize % 4096)
        } else {
            next() as usize % 40_000
        };
        b[pos] = next() as u8;
        if Weights::from_bytes(&b).is_err() {
            failures += 1;
        }
    }
    assert!(failures > 0);
}

/// A protocol-4 pickle with two tensors (one float64) parses, then fails
/// validation with the full listing.
#[test]
fn protocol4_partial_checkpoint_is_listed() {
    let err = Weights::from_bytes(&read("partial_protocol4.pt")).unwrap_err();
    let WeightsError::Mismatch(m) = &err else {
        panic!("{err}")
    };
    assert!(m
        .missing
        .contains(&"image_encoder.backbone_model.cls_token".to_string()));
    // 276 tensors, less the 2 present and the 16 optional ones.
    assert_eq!(m.missing.len(), 258);
    assert_eq!(m.misshapen.len(), 1);
    assert_eq!(m.misshapen[0].name, "scale_classifier.weight");
    assert_eq!(
        (
            m.misshapen[0].expected.clone(),
            m.misshapen[0].found.clone()
        ),
        (vec![32, 128], vec![32, 16])
    );
}
