//! Stage 8 against MIA's rules for a split file, checked here on the files
//! on disk (not with the engine's own checker): all three stages, every
//! list non-empty, integer ids, every id with its photo and both masks, no
//! id twice; and a place too small to split stops with a message that says
//! why, leaving no split file behind.

mod common;

use std::collections::BTreeSet;
use std::path::Path;

use common::*;
use serde_json::Value;

/// Every rule of MIA's data module on `file` for `scene` of `place`.
fn assert_loads_in_mia(file: &Path, scene: &str, place: &Path) -> usize {
    let v: Value = serde_json::from_slice(&std::fs::read(file).unwrap()).unwrap();
    let mut seen = BTreeSet::new();
    for stage in ["train", "val", "test"] {
        let ids = v[stage][scene]
            .as_array()
            .unwrap_or_else(|| panic!("{}: no {stage}/{scene}: {v}", file.display()));
        assert!(
            !ids.is_empty(),
            "{}: {stage}/{scene} is empty",
            file.display()
        );
        for id in ids {
            let id = id
                .as_u64()
                .unwrap_or_else(|| panic!("{stage}: {id} is not an integer"))
                .to_string();
            for f in [
                format!("images/{id}_undistorted.jpg"),
                format!("semantic_masks/{id}.npy"),
                format!("flood_fill/{id}.npy"),
            ] {
                assert!(place.join(&f).is_file(), "{stage} lists {id}: no {f}");
            }
            assert!(seen.insert(id.clone()), "{id} in two stages");
        }
    }
    seen.len()
}

#[test]
fn every_split_is_filled_and_mia_loads_the_files() {
    let s = standin();
    let out = out_dir("split-rules");
    let report = run(&config(&s), &out);
    assert!(report.all_ok(), "{:?}", report.places);
    let place = out.join("grand_junction");
    let listed = assert_loads_in_mia(&place.join("split.json"), "grand_junction", &place);
    assert_loads_in_mia(&out.join("splits.json"), "grand_junction", &place);
    assert_eq!(listed, report.kept_pairs(), "buffer 0: every pair listed");
}

#[test]
fn a_place_too_small_to_split_stops_with_the_reason() {
    let s = standin();
    let mut c = config(&s);
    // One block for the whole place, and the recording is one sequence.
    c.split.block_m = 100_000.0;
    let out = out_dir("split-too-small");
    let report = engine(&c, &out)
        .run(&mapit_engine::RunOptions::default(), &Capture::default())
        .expect("a place error does not stop the run");
    let p = &report.places[0];
    let msg = p.error.as_deref().expect("the place reports an error");
    assert!(
        msg.contains("1 sequence and 1 block of 100000 m")
            && msg.contains("train, val and test")
            && msg.contains("at least 3"),
        "{msg}"
    );
    let place = out.join("grand_junction");
    assert!(place.join("dump.json").is_file(), "earlier stages ran");
    assert!(!place.join("split.json").exists());
    assert!(!out.join("splits.json").exists());
}
