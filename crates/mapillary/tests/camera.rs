//! Cameras and poses on real data. Expected angles come from scipy 1.17
//! (`Rotation.from_rotvec(...).as_matrix()`, `as_euler("YXZ", degrees=True)`
//! of `Rx(−90°)·R_c2wᵀ`), run independently on the same JSON.

#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;

use mapit_mapillary::camera::{
    camera_centre, rodrigues, roll_pitch_yaw, transpose, CameraModel, Pose,
};
use mapit_mapillary::filters::angle_dist;
use mapit_mapillary::graph::{parse_image, parse_image_ids};
use mapit_mapillary::projection::Projection;
use serde_json::Value;

fn fixtures() -> PathBuf {
    mapit_fixtures::dir()
}

#[test]
fn graph_entities_give_poses_whose_yaw_is_the_computed_compass() {
    let dir = fixtures().join("mapillary/graph");
    let ids = parse_image_ids(
        200,
        &std::fs::read(dir.join("image_ids/7nfcwfvjdtphz7yj6zat6a.json")).unwrap(),
    )
    .unwrap();
    let scipy: [(&str, [f64; 3]); 8] = [
        (
            "148137757289079",
            [-3.068634706603509, -10.866783996136279, -0.8191876938441212],
        ),
        (
            "311799370533334",
            [-3.388446064687883, -10.850190902602183, 0.7706336537202083],
        ),
        (
            "338231874314914",
            [1.122705348649958, -11.840784615677778, 1.2865829255370949],
        ),
        (
            "4235112816526838",
            [
                -0.0007408489484265965,
                0.004098335588818282,
                -24.46234297624819,
            ],
        ),
        (
            "464249047982277",
            [
                0.000978994542995345,
                -0.010644346301733863,
                -21.957011201425622,
            ],
        ),
        (
            "308609047601518",
            [-0.6742114865249363, -11.24101728036685, 2.86451350915517],
        ),
        (
            "135511895288847",
            [1.122705348649958, -11.840784615677778, 1.2865829255370949],
        ),
        (
            "311681117131457",
            [
                0.0013078535120133045,
                -0.0025774125800764715,
                -15.055273107006903,
            ],
        ),
    ];
    let proj = Projection::mia(39.0675, -108.5708);
    for (id, (want_id, want)) in ids.iter().zip(scipy) {
        assert_eq!(id, want_id);
        let e = parse_image(
            200,
            &std::fs::read(dir.join(format!("{id}.json"))).unwrap(),
            Some(id),
        )
        .unwrap();
        let cam = CameraModel::from_entity(&e).unwrap();
        assert!(matches!(cam, CameraModel::Perspective { .. }));
        let pose = Pose::from_entity(&e, &proj).unwrap();
        for k in 0..3 {
            assert!(
                (pose.roll_pitch_yaw[k] - want[k]).abs() < 1e-9,
                "{id}: {:?}",
                pose.roll_pitch_yaw
            );
        }
        // Mapillary's data is self-consistent: yaw from computed_rotation is
        // computed_compass_angle (mod 360).
        let yaw_err = angle_dist(pose.roll_pitch_yaw[2], e.computed_compass_angle.unwrap());
        assert!(yaw_err < 1e-6, "{id}: {yaw_err}");
        // R_c2w is a rotation.
        let r = pose.r_c2w;
        let rt = transpose(&r);
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| r[i][k] * rt[k][j]).sum();
                assert!((dot - f64::from(u8::from(i == j))).abs() < 1e-12);
            }
        }
    }
    // A missing rotation is an error naming the image and the field.
    let mut e = parse_image(
        200,
        &std::fs::read(dir.join("148137757289079.json")).unwrap(),
        None,
    )
    .unwrap();
    e.computed_rotation = None;
    let err = Pose::from_entity(&e, &proj).unwrap_err().to_string();
    assert!(
        err.contains("148137757289079") && err.contains("computed_rotation"),
        "{err}"
    );
}

#[test]
fn berlin_reconstruction_centres_and_angles() {
    let text =
        std::fs::read_to_string(fixtures().join("images/berlin/reconstruction.json")).unwrap();
    let rec: Value = serde_json::from_str(&text).unwrap();
    let rec = &rec[0];
    let cam = &rec["cameras"]["v2 apple iphone4,1 3264 2448 perspective 0.9722"];
    let params: Vec<f64> = ["focal", "k1", "k2"]
        .iter()
        .map(|k| cam[k].as_f64().unwrap())
        .collect();
    let model =
        CameraModel::from_mapillary("berlin", cam["projection_type"].as_str().unwrap(), &params)
            .unwrap();
    assert_eq!(model.focal(), Some(0.8696658484855359));
    // scipy: (roll, pitch, yaw) of R_c2w = R_w2cᵀ, and −Rᵀt.
    let want = [
        (
            "01.jpg",
            [0.88030776, -23.20706882, 34.40146031],
            [-2.93984718, -4.57762314, 31.04023772],
        ),
        (
            "02.jpg",
            [1.35153149, -17.89640473, 32.52966163],
            [-0.69612599, -0.90176635, 31.16653236],
        ),
        (
            "03.jpg",
            [-0.90937807, -30.39628746, 34.74417628],
            [2.85063668, 4.31246091, 31.7685222],
        ),
    ];
    for (name, rpy, centre) in want {
        let shot = &rec["shots"][name];
        let v3 = |k: &str| -> [f64; 3] {
            let a = shot[k].as_array().unwrap();
            [
                a[0].as_f64().unwrap(),
                a[1].as_f64().unwrap(),
                a[2].as_f64().unwrap(),
            ]
        };
        let (r, t, gps) = (v3("rotation"), v3("translation"), v3("gps_position"));
        let c = camera_centre(r, t);
        for k in 0..3 {
            assert!((c[k] - centre[k]).abs() < 1e-7, "{name}: {c:?}");
        }
        let got = roll_pitch_yaw(&transpose(&rodrigues(r)));
        for k in 0..3 {
            assert!((got[k] - rpy[k]).abs() < 1e-7, "{name}: {got:?}");
        }
        // −Rᵀt lands within twice the GPS dilution of precision (5 m) of the
        // GPS fix: 4.9, 3.8 and 9.0 m (horizontally 2.7, 3.7, 5.4 m). The
        // fixture README's "~3 m" holds only for 01.jpg horizontally. The
        // other conventions are 30+ m off.
        let dop = shot["gps_dop"].as_f64().unwrap();
        let dist = |p: [f64; 3]| {
            ((p[0] - gps[0]).powi(2) + (p[1] - gps[1]).powi(2) + (p[2] - gps[2]).powi(2)).sqrt()
        };
        assert!(dist(c) <= 2.0 * dop, "{name}: {}", dist(c));
        let wrong = camera_centre([-r[0], -r[1], -r[2]], t); // −R t
        assert!(dist(wrong) > 30.0, "{name}: {}", dist(wrong));
    }
}
