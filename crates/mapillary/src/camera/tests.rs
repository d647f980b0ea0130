//! The camera module's vectors: MIA's own results for poses, intrinsics
//! and undistortion maps, and the models' round trips.

use super::*;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn pose_vectors() {
    // MIA's own result: R_c2w of computed_rotation [1.240568, −1.231937, 1.200077].
    let r = rodrigues([-1.240568, 1.231937, -1.200077]);
    let want = [
        [-0.0014409110, -0.0349136712, 0.9993892932],
        [-0.9999609273, -0.0086660625, -0.0017444842],
        [0.0087216764, -0.9993527580, -0.0348998200],
    ];
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                close(r[i][j], want[i][j], 1e-9),
                "{i}{j}: {} vs {}",
                r[i][j],
                want[i][j]
            );
        }
    }
    let rpy = roll_pitch_yaw(&r);
    for (g, w) in rpy.iter().zip([0.50003, 2.00002, 90.10001]) {
        assert!(close(*g, w, 1e-5), "{rpy:?}");
    }
    let rpy = roll_pitch_yaw(&rodrigues([-1.5, -0.1, 0.2]));
    for (g, w) in rpy
        .iter()
        .zip([-3.3060156919, -4.0509463891, -10.9341653605])
    {
        assert!(close(*g, w, 1e-9), "{rpy:?}");
    }
}

#[test]
fn rpy_conventions() {
    // A level camera looking north: x east, y down, z north (columns of R_c2w).
    let north: Mat3 = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]];
    let rpy = roll_pitch_yaw(&north);
    assert!(rpy.iter().all(|v| v.abs() < 1e-12), "{rpy:?}");
    // Looking east: x south, y down, z east.
    let east: Mat3 = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]];
    assert!(close(roll_pitch_yaw(&east)[2], 90.0, 1e-12));
    // Looking straight down (gimbal lock): pitch +90.
    let down: Mat3 = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
    let rpy = roll_pitch_yaw(&down);
    assert!(close(rpy[1], 90.0, 1e-9) && rpy[2] == 0.0, "{rpy:?}");
}

#[test]
fn intrinsics_and_sizes() {
    // MIA's own result: focal 0.7708, 2048×1536 → 512×384, [394.6496, 394.6496, 256, 192].
    assert_eq!(scaled_size(2048, 1536, 512), (512, 384));
    assert_eq!(scaled_size(2048, 1152, 512), (512, 288));
    assert_eq!(scaled_size(2048, 1365, 512), (512, 341));
    assert_eq!(scaled_size(400, 300, 512), (400, 300));
    // Python round: 340.5 → 340, 341.5 → 342 (factor 0.25 on 1362 and 1366).
    assert_eq!(scaled_size(2048, 1362, 512), (512, 340));
    assert_eq!(scaled_size(2048, 1366, 512), (512, 342));
    assert_eq!(scaled_size(2048, 1365, 512).1, 341);
    let k = PinholeCamera::new(0.7708, 512, 384);
    assert!(close(k.params[0], 394.6496, 1e-9) && k.params[0] == k.params[1]);
    assert_eq!((k.params[2], k.params[3]), (256.0, 192.0));
    assert_eq!(k.model, "PINHOLE");
}

#[test]
fn undistortion_map_vectors() {
    // MIA's own result (numpy port of ComputeCameraMapping).
    let m = CameraModel::Perspective {
        focal: 0.7708,
        k1: -0.0357,
        k2: 0.0051,
    };
    let map = undistortion_map(&m, 2048, 1536).unwrap();
    let at = |u: usize, v: usize| {
        (
            map.map_x[v * 2048 + u] as f64,
            map.map_y[v * 2048 + u] as f64,
        )
    };
    for ((u, v), (x, y)) in [
        ((0, 0), (21.777559796, 16.333169847)),
        ((1024, 768), (1024.0, 768.0)),
        ((2047, 1535), (2025.286352808, 1518.720070971)),
        ((100, 700), (110.803673343, 700.795075527)),
    ] {
        let (gx, gy) = at(u, v);
        assert!(
            close(gx, x, 2e-4) && close(gy, y, 2e-4),
            "({u},{v}): {gx},{gy}"
        );
    }
    let f = CameraModel::Fisheye {
        focal: 0.55,
        k1: 0.03,
        k2: -0.01,
    };
    let map = undistortion_map(&f, 2048, 1536).unwrap();
    let at = |u: usize, v: usize| {
        (
            map.map_x[v * 2048 + u] as f64,
            map.map_y[v * 2048 + u] as f64,
        )
    };
    for ((u, v), (x, y)) in [
        ((0, 0), (246.248044308, 184.686033231)),
        ((2047, 1535), (1801.335011306, 1350.811293912)),
        ((100, 700), (241.502197210, 710.413581613)),
    ] {
        let (gx, gy) = at(u, v);
        assert!(
            close(gx, x, 2e-4) && close(gy, y, 2e-4),
            "({u},{v}): {gx},{gy}"
        );
    }
    assert!(undistortion_map(&CameraModel::Spherical, 8, 4).is_err());
}

#[test]
fn project_bearing_round_trip() {
    for m in [
        CameraModel::Perspective {
            focal: 0.85,
            k1: -0.03,
            k2: 0.005,
        },
        CameraModel::Fisheye {
            focal: 0.55,
            k1: 0.03,
            k2: -0.01,
        },
        CameraModel::Spherical,
    ] {
        for x in [[0.1, -0.2, 1.0], [0.0, 0.0, 1.0], [-0.3, 0.25, 0.9]] {
            let n = m.project(x).unwrap();
            let b = m.bearing(n).unwrap();
            let l = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            for k in 0..3 {
                assert!(close(b[k], x[k] / l, 1e-9), "{m:?} {x:?} → {b:?}");
            }
        }
    }
    let p = CameraModel::Perspective {
        focal: 1.0,
        k1: 0.0,
        k2: 0.0,
    };
    assert_eq!(p.project([0.0, 0.0, -1.0]), None);
    assert_eq!(normalized_from_pixel(0.0, 0.0, 4, 2), [-0.375, -0.125]);
}

#[test]
fn model_parsing_errors() {
    assert!(matches!(
        CameraModel::from_mapillary("7", "perspective", &[0.8, 0.0]),
        Err(CameraError::Field {
            field: "camera_parameters",
            ..
        })
    ));
    assert!(CameraModel::from_mapillary("7", "perspective", &[0.0, 0.0, 0.0]).is_err());
    assert!(CameraModel::from_mapillary("7", "perspective", &[f64::NAN, 0.0, 0.0]).is_err());
    let e = CameraModel::from_mapillary("7", "brown", &[]).unwrap_err();
    assert!(
        e.to_string().contains("image 7") && e.to_string().contains("brown"),
        "{e}"
    );
    assert_eq!(
        CameraModel::from_mapillary("7", "equirectangular", &[]),
        Ok(CameraModel::Spherical)
    );
}
