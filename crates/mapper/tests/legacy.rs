//! Checkpoints laid out as MIA's released one: the state_dict with the
//! three tensors of the old confidence head that the current decoder no
//! longer has, and the training config as OmegaConf pickles it in
//! `hyper_parameters`. Written by torch (`reference.py legacy`).

mod common;

use std::ops::Range;

use common::{assert_same, input, read, read_ranged};
use mapit_core::zip::{self, Tail, ZipArchive};
use mapit_mapper::pickle;
use mapit_mapper::{
    preprocess, CpuBackend, RangedCheckpoint, Weights, WeightsError, LEGACY_TENSORS,
};

/// A checkpoint's unpickled `data.pkl` and the prefix of its entries.
fn unpickle(file: &[u8]) -> (pickle::Value, String) {
    let archive = ZipArchive::parse(file).unwrap();
    let pkl = archive
        .names()
        .iter()
        .find(|n| n.ends_with("/data.pkl"))
        .unwrap()
        .clone();
    let root = pickle::load(&archive.read(&pkl).unwrap()).unwrap();
    (root, pkl[..pkl.len() - "data.pkl".len()].to_string())
}

/// The file spans (local header to the next entry) of the storages that
/// the legacy tensors use.
fn legacy_spans(file: &[u8]) -> Vec<Range<u64>> {
    let (root, prefix) = unpickle(file);
    let refs = pickle::state_dict_tensors(&root).unwrap();
    pickle::unlink(&root);
    let keys: Vec<String> = refs
        .iter()
        .filter(|(n, _)| LEGACY_TENSORS.iter().any(|l| n == &format!("model.{l}")))
        .map(|(_, r)| format!("{prefix}data/{}", r.storage.key))
        .collect();
    assert_eq!(keys.len(), 3, "the file holds the three legacy tensors");
    let Tail::Directory(dir) = zip::read_tail(file, file.len() as u64).unwrap() else {
        panic!("the whole file holds the directory")
    };
    let mut starts: Vec<u64> = dir.entries.iter().map(|e| e.local_header).collect();
    starts.push(dir.start);
    starts.sort_unstable();
    dir.entries
        .iter()
        .filter(|e| keys.contains(&e.name))
        .map(|e| {
            let next = starts[starts.partition_point(|&s| s <= e.local_header)];
            e.local_header..next
        })
        .collect()
}

#[test]
fn the_legacy_head_is_dropped_silently_and_the_prediction_is_unchanged() {
    let legacy = Weights::from_bytes(&read("weights_legacy.ckpt")).unwrap();
    let plain = Weights::from_bytes(&read("weights_trained.ckpt")).unwrap();
    assert!(legacy.ignored().is_empty(), "{:?}", legacy.ignored());
    assert_same(&legacy, &plain, "with and without the legacy head");

    let (rgb, w, h, cam, gravity, opts) = input();
    let x = preprocess(&rgb, w, h, &cam, Some(gravity), &opts).unwrap();
    let a = CpuBackend::new(&legacy).predict(&x).unwrap();
    let b = CpuBackend::new(&plain).predict(&x).unwrap();
    assert_eq!(a.probabilities.data(), b.probabilities.data());
    assert_eq!(a.valid, b.valid);
}

#[test]
fn the_ranged_reader_never_fetches_the_legacy_storages() {
    let file = read("weights_legacy.ckpt");
    let spans = legacy_spans(&file);
    let (ranged, asked, transferred, _) = read_ranged(&file);
    // Exactly what Python's zipfile counts for a reader that skips the
    // legacy head (`weights_legacy.json`).
    let budget: serde_json::Value = serde_json::from_slice(&read("weights_legacy.json")).unwrap();
    assert_eq!(Some(transferred), budget["ranged_bytes"].as_u64());
    assert_same(
        &ranged,
        &Weights::from_bytes(&file).unwrap(),
        "ranged vs whole file",
    );
    for s in &spans {
        for a in &asked {
            assert!(
                a.end <= s.start || a.start >= s.end,
                "asked for {a:?}, which overlaps the legacy storage at {s:?}"
            );
        }
    }
}

#[test]
fn a_misshapen_tensor_still_fails_naming_it() {
    let file = read("weights_legacy_misshapen.ckpt");
    let err = Weights::from_bytes(&file).unwrap_err();
    let WeightsError::Mismatch(m) = &err else {
        panic!("{err}")
    };
    assert!(m.missing.is_empty(), "{err}");
    assert_eq!(m.misshapen.len(), 1, "{err}");
    assert_eq!(m.misshapen[0].name, "decoder.segmentation_head.4.bias");
    assert_eq!(
        (
            m.misshapen[0].expected.as_slice(),
            m.misshapen[0].found.as_slice()
        ),
        (&[6][..], &[5][..])
    );
    assert!(
        err.to_string()
            .contains("misshapen: decoder.segmentation_head.4.bias expected [6], found [5]"),
        "{err}"
    );
    // By ranges: the same error once the storages are in.
    let mut r = RangedCheckpoint::new(file.len() as u64);
    while !r.is_complete() {
        for w in r.wanted().to_vec() {
            r.supply(w.clone(), file[w.start as usize..w.end as usize].to_vec())
                .unwrap();
        }
    }
    assert_eq!(r.finish().unwrap_err().to_string(), err.to_string());
}

#[test]
fn hyper_parameters_that_disagree_are_named_with_both_values() {
    let file = read("hparams_mismatch.pt");
    let err = Weights::from_bytes(&file).unwrap_err();
    let WeightsError::HyperParameters(m) = &err else {
        panic!("{err}")
    };
    let found: Vec<(&str, &str, &str)> =
        m.0.iter()
            .map(|d| (d.setting.as_str(), d.checkpoint.as_str(), d.mapit.as_str()))
            .collect();
    assert_eq!(
        found,
        [
            ("model.latent_dim", "64", "16"),
            ("data.resize_image", "384", "512"),
            ("data.gravity_align", "false", "true"),
        ]
    );
    assert!(
        err.to_string()
            .contains("model.latent_dim: 64 in the checkpoint, 16 in mapit"),
        "{err}"
    );
    // By ranges it fails as soon as data.pkl is in, before any storage.
    let mut r = RangedCheckpoint::new(file.len() as u64);
    let mut failed = None;
    'drive: while !r.is_complete() {
        for w in r.wanted().to_vec() {
            if let Err(e) = r.supply(w.clone(), file[w.start as usize..w.end as usize].to_vec()) {
                failed = Some(e);
                break 'drive;
            }
        }
    }
    assert_eq!(failed.unwrap().to_string(), err.to_string());
}

/// The hyper-parameters of the legacy checkpoint, as OmegaConf pickled
/// them, agree with the golden model and with mapit's preprocessing.
#[test]
fn omegaconf_hyper_parameters_are_read() {
    let file = read("weights_legacy.ckpt");
    let (root, _) = unpickle(&file);
    let hp = mapit_mapper::HyperParameters::from_checkpoint(&root);
    pickle::unlink(&root);
    assert!(!hp.is_empty());
    let w = Weights::from_bytes(&file).unwrap();
    hp.check(w.config(), &Default::default()).unwrap();
    let mut other = w.config().clone();
    other.bev.z_max = 40.0;
    let err = hp.check(&other, &Default::default()).unwrap_err();
    assert_eq!(
        err.0,
        [mapit_mapper::Disagreement {
            setting: "model.z_max".into(),
            checkpoint: "50".into(),
            mapit: "40".into(),
        }]
    );
}
