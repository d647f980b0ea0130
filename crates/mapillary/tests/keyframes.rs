//! Keyframes of the recorded Grand Junction sequence; expected values from an
//! independent numpy port of OpenSfM's topocentric conversion (numeric
//! `inv(T)`) and of MIA's keyframe loop.

#![allow(clippy::needless_range_loop)]

mod common;
use common::entities;

use mapit_mapillary::graph::ImageEntity;
use mapit_mapillary::keyframes::{
    group_by_sequence, select_keyframes, sequence_positions, KeyframeOptions,
};
use mapit_mapillary::projection::Projection;

#[test]
fn recorded_sequence() {
    let e = entities();
    let groups = group_by_sequence(&e);
    assert_eq!(groups.len(), 1);
    let idx = &groups["7nfcwfvjdtphz7yj6zat6a"];
    let ordered: Vec<&ImageEntity> = idx.iter().map(|&i| &e[i]).collect();
    let ids: Vec<&str> = ordered.iter().map(|e| e.id.as_str()).collect();
    // Stable sort by captured_at: the two hand-written twins keep listing order.
    assert_eq!(
        ids,
        [
            "148137757289079",
            "311799370533334",
            "4235112816526838",
            "464249047982277",
            "308609047601518",
            "338231874314914",
            "135511895288847",
            "311681117131457"
        ]
    );
    let proj = Projection::mia(39.0675, -108.5708);
    let pos = sequence_positions(&ordered, &proj).unwrap();
    let want = [
        [2.5827, -195.5713, 1397.8866],
        [0.7863, -168.008, 1398.0554],
        [-1.0388, -69.0674, 1398.8668],
        [-1.2961, -15.8788, 1399.2187],
        [-1.6455, 51.0746, 1399.4086],
        [-1.3825, 94.9305, 1399.5036],
        [-1.3825, 94.9305, 1399.5036],
        [0.2621, 188.7699, 1399.4191],
    ];
    for (g, w) in pos.iter().zip(want) {
        for k in 0..3 {
            assert!((g[k] - w[k]).abs() < 6e-5, "{g:?} vs {w:?}");
        }
    }
    let kf = select_keyframes(&pos, &KeyframeOptions::mia());
    assert_eq!(
        kf,
        [0, 1, 2, 3, 4, 5, 7],
        "the zero-distance twin is thinned out"
    );
    assert_eq!(select_keyframes(&pos, &KeyframeOptions::default()), kf);

    // A missing altitude: MIA stops selecting, the default skips it.
    let mut e2 = ordered.iter().map(|e| (*e).clone()).collect::<Vec<_>>();
    e2[2].computed_altitude = None;
    let refs: Vec<&ImageEntity> = e2.iter().collect();
    let pos = sequence_positions(&refs, &proj).unwrap();
    assert_eq!(select_keyframes(&pos, &KeyframeOptions::mia()), [0, 1]);
    assert_eq!(
        select_keyframes(&pos, &KeyframeOptions::default()),
        [0, 1, 3, 4, 5, 7]
    );

    // Outside MIA's 50 km bounds: an error, as MIA raises.
    let far = Projection::mia(40.431, -79.90565);
    assert!(sequence_positions(&ordered, &far).is_err());
}
