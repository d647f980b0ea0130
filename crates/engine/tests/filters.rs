//! MIA's filter-pipeline files, read by the engine into `mapit-mapillary`'s
//! typed filters, on the recorded Graph entities.
//!
//! The YAML below has the exact shape of MIA's `mia/fpv/filter_pipelines/*.yaml`
//! (block mappings, `- function:` items, quoted strings, Python-style
//! `True`/`False`, trailing spaces after `keys:`/`lst:`), with the stages and
//! values of MIA's shipped `mia.yaml`. Expected yields were computed
//! independently with numpy from the same JSON files.

#![allow(clippy::needless_range_loop)]

use mapit_engine::config::{builtin_pipeline, pipeline_from_yaml};
use mapit_mapillary::filters::{mia_pipeline, Column, FilterFn, Scalar, StageYield};
use mapit_mapillary::graph::ImageEntity;

// The recorded entities, read as the Mapillary crate's own tests read them.
#[path = "../../mapillary/tests/common/mod.rs"]
mod mapillary_common;
use mapillary_common::entities;

/// The camera models of MIA's urban pipeline, as `mapit-mapillary` holds
/// them (typed once there, from MIA's `mia.yaml`).
fn mia_camera_models() -> Vec<String> {
    let p = mia_pipeline();
    let f = p
        .filters
        .iter()
        .find(|f| f.name.as_deref() == Some("camera_model_filter"))
        .expect("MIA's pipeline filters camera models");
    let FilterFn::ValueInList { list, .. } = &f.function else {
        panic!("camera_model_filter is a value_in_list_filter")
    };
    list.iter()
        .map(|m| match m {
            Scalar::Str(m) => m.clone(),
            other => panic!("camera model {other:?} is not a string"),
        })
        .collect()
}

fn mia_yaml(with_models: bool) -> String {
    let mut y = String::from(
        "filter_pipeline:\n  name: \"mia\"\n  filters:\n    - value_missing_filter:\n        name: \"required_fields_filter\"\n        keys: \n          - \"thumb_2048_url\"\n          - \"computed_geometry.coordinates\"\n          - \"sfm_cluster.id\"\n    - date_filter:\n        from_year: 2017\n",
    );
    if with_models {
        y.push_str("    - value_in_list_filter:\n        name: \"camera_model_filter\"\n        key: \"model\"\n        exclude: False\n        lst: \n");
        for m in mia_camera_models() {
            y.push_str(&format!("          - \"{m}\"\n"));
        }
    }
    y.push_str("    - value_in_list_filter:\n        name: \"camera_type_filter\"\n        key: \"camera_type\"\n        exclude: False\n        lst: \n          - \"perspective\"\n          - \"fisheye\"\n    - angle_discrip_filter:\n        thresh: 20\n        less_than: True\n    - loc_discrip_filter:\n        thresh: 3\n        less_than: True\n    - value_range_filter:\n        name: \"exif_filter\"\n        key: \"exif_orientation\"\n        from_v: 1\n        to_v: 1");
    y
}

fn stage(filter: &str, input: usize, kept: usize) -> StageYield {
    StageYield {
        filter: filter.into(),
        input,
        kept,
    }
}

#[test]
fn mia_yaml_parses_to_the_spec_pipeline() {
    let p = pipeline_from_yaml(&mia_yaml(true)).unwrap();
    assert_eq!(p.name, "mia");
    assert!(p.sequential);
    let names: Vec<String> = p.filters.iter().map(|f| f.to_string()).collect();
    assert_eq!(
        names,
        [
            "value_missing_filter:required_fields_filter",
            "date_filter",
            "value_in_list_filter:camera_model_filter",
            "value_in_list_filter:camera_type_filter",
            "angle_discrip_filter",
            "loc_discrip_filter",
            "value_range_filter:exif_filter"
        ]
    );
    assert_eq!(
        p.filters[0].function,
        FilterFn::ValueMissing {
            keys: vec![
                Column::Thumb2048Url,
                Column::ComputedGeometryCoordinates,
                Column::SfmClusterId
            ]
        }
    );
    assert_eq!(
        p.filters[1].function,
        FilterFn::Date {
            from_year: Some(2017),
            to_year: None
        }
    );
    let FilterFn::ValueInList { key, list, exclude } = &p.filters[2].function else {
        panic!()
    };
    assert_eq!((*key, *exclude, list.len()), (Column::Model, false, 20));
    assert_eq!(list[5], Scalar::Str("goprofusionfs1.04.01.80.00".into()));
    assert_eq!(
        p.filters[4].function,
        FilterFn::AngleDiscrepancy {
            thresh: 20.0,
            less_than: true
        }
    );
    assert_eq!(
        p.filters[5].function,
        FilterFn::LocationDiscrepancy {
            thresh: 3.0,
            less_than: true
        }
    );
    assert_eq!(
        p.filters[6].function,
        FilterFn::ValueRange {
            key: Column::ExifOrientation,
            from: Some(1.0),
            to: Some(1.0)
        }
    );
    let rural = pipeline_from_yaml(&mia_yaml(false)).unwrap();
    assert_eq!(rural.filters.len(), 6);
    // The engine's built-in copies are these pipelines.
    assert_eq!(
        pipeline_from_yaml(builtin_pipeline("mia").unwrap()).unwrap(),
        p
    );
    assert_eq!(
        pipeline_from_yaml(builtin_pipeline("mia_rural").unwrap()).unwrap(),
        rural
    );
}

#[test]
fn mia_pipeline_on_recordings_stops_at_the_camera_models() {
    // The recordings have no make/model, so MIA's camera_model_filter keeps none.
    let e = entities();
    let p = pipeline_from_yaml(&mia_yaml(true)).unwrap();
    let (kept, report) = p.apply(&e);
    assert!(kept.is_empty());
    assert!(report.stopped_early);
    assert_eq!(
        report.stages,
        [
            stage("value_missing_filter:required_fields_filter", 8, 8),
            stage("date_filter", 8, 8),
            stage("value_in_list_filter:camera_model_filter", 8, 0),
        ]
    );
}

#[test]
fn rural_pipeline_yields_per_stage() {
    let e = entities();
    let p = pipeline_from_yaml(&mia_yaml(false)).unwrap();
    let (kept, report) = p.filter(&e);
    // numpy: angle discrepancies 24.55, 31.60, 24.55 (twice), 28.58 fail 20°;
    // every location discrepancy is < 0.04 m.
    assert_eq!(
        report.stages,
        [
            stage("value_missing_filter:required_fields_filter", 8, 8),
            stage("date_filter", 8, 8),
            stage("value_in_list_filter:camera_type_filter", 8, 8),
            stage("angle_discrip_filter", 8, 4),
            stage("loc_discrip_filter", 4, 4),
            stage("value_range_filter:exif_filter", 4, 4),
        ]
    );
    let ids: Vec<&str> = kept.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "311799370533334",
            "4235112816526838",
            "464249047982277",
            "311681117131457"
        ]
    );
    assert_eq!((report.input, report.kept), (8, 4));
    let text = report.to_string();
    assert!(
        text.contains("angle_discrip_filter keeps 4/8 (50.0%) of the images"),
        "{text}"
    );
    assert!(
        text.ends_with("Filter Pipeline mia kept 4/8 (50.0%)"),
        "{text}"
    );

    // Non-sequential: every stage sees all 8, masks ANDed.
    let mut p2 = p.clone();
    p2.sequential = false;
    let (kept2, r2) = p2.apply(&e);
    assert_eq!(kept2.len(), 4);
    assert!(r2.stages.iter().all(|s| s.input == 8));
    assert_eq!(r2.stages[4], stage("loc_discrip_filter", 8, 8));
    // Zero records: a report, not a division by zero.
    let (none, r0) = p2.apply::<ImageEntity>(&[]);
    assert!(none.is_empty() && r0.to_string().contains("kept 0/0"));
}

#[test]
fn camera_models_match_after_normalisation() {
    let mut e = entities();
    e[0].model = Some("iPhone 12 Pro".into());
    e[1].model = Some("iPhone_12".into());
    e[2].model = Some("Pixel 5".into());
    let p = pipeline_from_yaml(&mia_yaml(true)).unwrap();
    let (_, report) = p.apply(&e);
    assert_eq!(
        report.stages[2],
        stage("value_in_list_filter:camera_model_filter", 8, 2)
    );
}

#[test]
fn missing_values_and_exclude() {
    let mut e = entities();
    e[0].thumb_2048_url = None;
    e[1].sfm_cluster = None;
    e[2].computed_geometry = None;
    e[3].compass_angle = None;
    e[4].exif_orientation = Some(6);
    let p = pipeline_from_yaml(&mia_yaml(false)).unwrap();
    let (_, report) = p.apply(&e);
    assert_eq!(
        report.stages[0],
        stage("value_missing_filter:required_fields_filter", 8, 5)
    );
    // Excluding a list keeps records without the value (pandas ~isin on NaN).
    let ex = pipeline_from_yaml(
        "filter_pipeline:\n  name: x\n  filters:\n    - value_in_list_filter:\n        key: model\n        lst: [pixel5]\n        exclude: true\n",
    )
    .unwrap();
    e[5].model = Some("Pixel 5".into());
    let (kept, _) = ex.apply(&e);
    assert_eq!(kept.len(), 7);
}

#[test]
fn processing_fields_filter_protects_stage_5() {
    let mut e = entities();
    e[0].computed_rotation = None;
    e[1].computed_altitude = Some(f64::NAN);
    e[2].camera_parameters = Some(vec![0.85]);
    let p = pipeline_from_yaml(
        "filter_pipeline:\n  name: p\n  filters:\n    - processing_fields_filter:\n",
    )
    .unwrap();
    let (kept, _) = p.apply(&e);
    assert_eq!(kept, [3, 4, 5, 6, 7]);
}

#[test]
fn date_filter_is_utc_and_inclusive() {
    let mut e = entities();
    e[0].captured_at = Some(1_483_228_800_000); // 2017-01-01T00:00:00Z exactly
    e[1].captured_at = Some(1_483_228_799_999);
    e[2].captured_at = None;
    let p = pipeline_from_yaml(
        "filter_pipeline:\n  name: d\n  filters:\n    - date_filter:\n        from_year: 2017\n",
    )
    .unwrap();
    let (kept, _) = p.apply(&e);
    assert!(kept.contains(&0) && !kept.contains(&1) && !kept.contains(&2));
    assert_eq!(kept.len(), 6);
}

#[test]
fn bad_pipelines_are_rejected_at_load() {
    let wrap = |f: &str| format!("filter_pipeline:\n  name: x\n  filters:\n{f}");
    for (yaml, needle) in [
        (
            wrap("    - value_missing_filter:\n        keys: [thumb_2048]\n"),
            "unknown column \"thumb_2048\"",
        ),
        (
            wrap("    - sequence_sparsity_filter:\n        dist_thresh: 4\n"),
            "stub",
        ),
        (
            wrap("    - angle_discrip_filter:\n        thres: 20\n"),
            "missing `thresh`",
        ),
        (
            wrap("    - angle_discrip_filter:\n        thresh: 20\n        less: 1\n"),
            "unexpected argument `less`",
        ),
        (
            wrap("    - value_range_filter:\n        key: exif_orientation\n"),
            "from_v",
        ),
        (
            wrap("    - date_filter:\n        from_year: \"2017\"\n"),
            "expected a number",
        ),
        (wrap("    - no_such_filter:\n"), "unknown filter function"),
        ("filters: []\n".to_string(), "filter_pipeline"),
    ] {
        let e = pipeline_from_yaml(&yaml).unwrap_err().to_string();
        assert!(e.contains(needle), "{yaml:?}: {e}");
    }
}
