//! Rotations as Mapillary and MIA write them: angle-axis vectors
//! (Rodrigues), camera centres of world→camera poses, and MIA's
//! roll/pitch/yaw decomposition.

/// A 3×3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// `exp([r]×)`: the rotation of angle `|r|` about `r/|r|` (identity for 0).
pub fn rodrigues(r: [f64; 3]) -> Mat3 {
    let theta = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    if theta == 0.0 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let k = [r[0] / theta, r[1] / theta, r[2] / theta];
    let (s, c) = theta.sin_cos();
    let v = 1.0 - c;
    [
        [
            c + k[0] * k[0] * v,
            k[0] * k[1] * v - k[2] * s,
            k[0] * k[2] * v + k[1] * s,
        ],
        [
            k[1] * k[0] * v + k[2] * s,
            c + k[1] * k[1] * v,
            k[1] * k[2] * v - k[0] * s,
        ],
        [
            k[2] * k[0] * v - k[1] * s,
            k[2] * k[1] * v + k[0] * s,
            c + k[2] * k[2] * v,
        ],
    ]
}

/// Transpose.
pub fn transpose(m: &Mat3) -> Mat3 {
    let mut t = [[0.0; 3]; 3];
    for (i, row) in m.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            t[j][i] = *v;
        }
    }
    t
}

/// The product `a·b`.
fn matmul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

/// The camera centre `−Rᵀt` of a world→camera pose (angle-axis `rotation`,
/// `translation`), as in OpenSfM reconstructions.
pub fn camera_centre(rotation: [f64; 3], translation: [f64; 3]) -> [f64; 3] {
    let r = rodrigues(rotation);
    let mut c = [0.0; 3];
    for (j, cj) in c.iter_mut().enumerate() {
        *cj = -(0..3).map(|i| r[i][j] * translation[i]).sum::<f64>();
    }
    c
}

/// `(roll, pitch, yaw)` in degrees of a camera→world (ENU) rotation, MIA's
/// `decompose_rotmat`: `M = Rx(−90°)·R_c2wᵀ = Ry(roll)·Rx(pitch)·Rz(yaw)`
/// (scipy `as_euler("YXZ")`). Yaw is the compass heading (east = +90°),
/// positive pitch looks down, roll and yaw in [−180, 180], pitch in [−90, 90].
/// At gimbal lock (pitch ±90°) yaw is set to 0, as scipy does.
pub fn roll_pitch_yaw(r_c2w: &Mat3) -> [f64; 3] {
    let cv2xyz: Mat3 = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]];
    let m = matmul(&cv2xyz, &transpose(r_c2w));
    let sp = (-m[1][2]).clamp(-1.0, 1.0);
    let pitch = sp.asin();
    let (roll, yaw) = if (1.0 - sp.abs()) > 1e-12 {
        (m[0][2].atan2(m[2][2]), m[1][0].atan2(m[1][1]))
    } else {
        // cos(pitch) = 0: only roll ∓ yaw is defined; take yaw = 0.
        ((-m[2][0]).atan2(m[0][0]), 0.0)
    };
    [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()]
}
