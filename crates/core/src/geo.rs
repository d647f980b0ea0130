//! Local metric frames on the WGS84 ellipsoid.
//!
//! Masks are drawn in metres, so every coordinate goes through a local
//! east-north-up tangent plane. A city is projected once into one
//! [`LocalFrame`]; far from the frame's origin the plane's axes drift away
//! from local east and north (meridian convergence) and its scale changes
//! slightly, so each pose also gets [`LocalFrame::local_basis`], the exact
//! Jacobian that maps city-frame metres back into the pose's own east/north.
//! With that correction a 300 m neighbourhood is placed to well under a
//! centimetre anywhere in a city (see the tests).

use serde::{Deserialize, Serialize};

/// WGS84 semi-major axis in metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 first eccentricity squared.
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// A position in degrees (WGS84): the one position type of every crate.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct LatLon {
    /// Latitude in degrees, −90..=90.
    pub lat: f64,
    /// Longitude in degrees, −180..=180.
    pub lon: f64,
}

impl LatLon {
    /// A position from latitude and longitude in degrees.
    pub const fn new(lat: f64, lon: f64) -> Self {
        LatLon { lat, lon }
    }

    /// Whether both components are finite and inside the WGS84 range.
    pub fn is_valid(&self) -> bool {
        self.lat.is_finite()
            && self.lon.is_finite()
            && (-90.0..=90.0).contains(&self.lat)
            && (-180.0..=180.0).contains(&self.lon)
    }
}

/// The mean Earth radius (IUGG, metres): the sphere for distances where
/// nobody else's radius must be matched.
pub const MEAN_EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Great-circle distance in metres between two positions on a sphere of
/// `radius_m` (the haversine formula; callers that must reproduce someone's
/// numbers pass that someone's radius).
pub fn haversine_m(a: LatLon, b: LatLon, radius_m: f64) -> f64 {
    let (p1, p2) = (a.lat.to_radians(), b.lat.to_radians());
    let dp = p2 - p1;
    let dl = (b.lon - a.lon).to_radians();
    let h = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * h.sqrt().min(1.0).asin() * radius_m
}

/// Earth-centred, earth-fixed coordinates of a point on the ellipsoid surface.
fn ecef(p: LatLon) -> [f64; 3] {
    let (sl, cl) = p.lat.to_radians().sin_cos();
    let (so, co) = p.lon.to_radians().sin_cos();
    let n = WGS84_A / (1.0 - WGS84_E2 * sl * sl).sqrt();
    [n * cl * co, n * cl * so, n * (1.0 - WGS84_E2) * sl]
}

/// The local east and north unit vectors at a position, in ECEF.
fn east_north(p: LatLon) -> ([f64; 3], [f64; 3]) {
    let (sl, cl) = p.lat.to_radians().sin_cos();
    let (so, co) = p.lon.to_radians().sin_cos();
    ([-so, co, 0.0], [-sl * co, -sl * so, cl])
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Radii of curvature at a latitude: (meridional M, prime vertical N), metres.
pub fn radii_of_curvature(lat_deg: f64) -> (f64, f64) {
    let s = lat_deg.to_radians().sin();
    let w = 1.0 - WGS84_E2 * s * s;
    let n = WGS84_A / w.sqrt();
    let m = WGS84_A * (1.0 - WGS84_E2) / (w * w.sqrt());
    (m, n)
}

/// A tangent plane to the ellipsoid at an origin: x east, y north, metres.
///
/// Points are projected orthographically onto the plane (the "up" part is
/// dropped), which is exact at the origin and distorts lengths by about
/// `(d/R)²/2`: 1 µm per metre at 10 km.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    origin: LatLon,
    origin_ecef: [f64; 3],
    east: [f64; 3],
    north: [f64; 3],
    up: [f64; 3],
}

impl LocalFrame {
    /// A frame whose origin is `origin`.
    pub fn new(origin: LatLon) -> Self {
        let (east, north) = east_north(origin);
        let (sl, cl) = origin.lat.to_radians().sin_cos();
        let (so, co) = origin.lon.to_radians().sin_cos();
        LocalFrame {
            origin,
            origin_ecef: ecef(origin),
            east,
            north,
            up: [cl * co, cl * so, sl],
        }
    }

    /// The frame's origin.
    pub fn origin(&self) -> LatLon {
        self.origin
    }

    /// Projects a position to (east, north) metres in this frame.
    pub fn to_local(&self, p: LatLon) -> [f64; 2] {
        let e = ecef(p);
        let d = [
            e[0] - self.origin_ecef[0],
            e[1] - self.origin_ecef[1],
            e[2] - self.origin_ecef[2],
        ];
        [dot(d, self.east), dot(d, self.north)]
    }

    /// Inverse of [`LocalFrame::to_local`] for points on the ellipsoid.
    ///
    /// Newton iterations on the forward map; converges to sub-millimetre in
    /// two or three steps for points within tens of kilometres.
    pub fn to_latlon(&self, xy: [f64; 2]) -> LatLon {
        let (m, n) = radii_of_curvature(self.origin.lat);
        let mut p = LatLon::new(
            self.origin.lat + (xy[1] / m).to_degrees(),
            self.origin.lon + (xy[0] / (n * self.origin.lat.to_radians().cos())).to_degrees(),
        );
        for _ in 0..6 {
            let f = self.to_local(p);
            let r = [xy[0] - f[0], xy[1] - f[1]];
            if r[0].abs() < 1e-7 && r[1].abs() < 1e-7 {
                break;
            }
            let j = self.local_basis(p);
            // Solve J · d = r for d = (east, north) metres at p.
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            let de = (r[0] * j[1][1] - r[1] * j[0][1]) / det;
            let dn = (j[0][0] * r[1] - j[1][0] * r[0]) / det;
            let (m, n) = radii_of_curvature(p.lat);
            p = LatLon::new(
                p.lat + (dn / m).to_degrees(),
                p.lon + (de / (n * p.lat.to_radians().cos())).to_degrees(),
            );
        }
        p
    }

    /// The Jacobian of [`LocalFrame::to_local`] at `p` with respect to metres
    /// east and north *at p*: column 0 is where one metre east of `p` goes in
    /// this frame, column 1 where one metre north goes.
    ///
    /// Returned row-major: `[[dx/de, dx/dn], [dy/de, dy/dn]]`.
    pub fn local_basis(&self, p: LatLon) -> [[f64; 2]; 2] {
        let (e, n) = east_north(p);
        [
            [dot(self.east, e), dot(self.east, n)],
            [dot(self.north, e), dot(self.north, n)],
        ]
    }

    /// Height of a surface point above this frame's plane, metres (negative:
    /// the Earth curves away). Only used to bound projection errors.
    pub fn height_above_plane(&self, p: LatLon) -> f64 {
        let e = ecef(p);
        let d = [
            e[0] - self.origin_ecef[0],
            e[1] - self.origin_ecef[1],
            e[2] - self.origin_ecef[2],
        ];
        dot(d, self.up)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Vincenty's inverse formula on WGS84: an independent geodesic distance.
    fn vincenty(a: LatLon, b: LatLon) -> f64 {
        let f = WGS84_F;
        let bb = WGS84_A * (1.0 - f);
        let l = (b.lon - a.lon).to_radians();
        let u1 = ((1.0 - f) * a.lat.to_radians().tan()).atan();
        let u2 = ((1.0 - f) * b.lat.to_radians().tan()).atan();
        let (su1, cu1) = u1.sin_cos();
        let (su2, cu2) = u2.sin_cos();
        let mut lambda = l;
        let (mut s_sig, mut c_sig, mut sig, mut c2a, mut c2sm);
        loop {
            let (sl, cl) = lambda.sin_cos();
            s_sig = ((cu2 * sl).powi(2) + (cu1 * su2 - su1 * cu2 * cl).powi(2)).sqrt();
            c_sig = su1 * su2 + cu1 * cu2 * cl;
            sig = s_sig.atan2(c_sig);
            let sa = cu1 * cu2 * sl / s_sig;
            c2a = 1.0 - sa * sa;
            c2sm = c_sig - 2.0 * su1 * su2 / c2a;
            let c = f / 16.0 * c2a * (4.0 + f * (4.0 - 3.0 * c2a));
            let prev = lambda;
            lambda = l
                + (1.0 - c)
                    * f
                    * sa
                    * (sig + c * s_sig * (c2sm + c * c_sig * (-1.0 + 2.0 * c2sm * c2sm)));
            if (lambda - prev).abs() < 1e-13 {
                break;
            }
        }
        let u2_ = c2a * (WGS84_A * WGS84_A - bb * bb) / (bb * bb);
        let aa = 1.0 + u2_ / 16384.0 * (4096.0 + u2_ * (-768.0 + u2_ * (320.0 - 175.0 * u2_)));
        let bcoef = u2_ / 1024.0 * (256.0 + u2_ * (-128.0 + u2_ * (74.0 - 47.0 * u2_)));
        let ds = bcoef
            * s_sig
            * (c2sm
                + bcoef / 4.0
                    * (c_sig * (-1.0 + 2.0 * c2sm * c2sm)
                        - bcoef / 6.0
                            * c2sm
                            * (-3.0 + 4.0 * s_sig * s_sig)
                            * (-3.0 + 4.0 * c2sm * c2sm)));
        bb * aa * (sig - ds)
    }

    #[test]
    fn distances_within_300m_match_geodesics_to_a_centimetre() {
        // Helsinki, a pose 6 km from the city frame's origin, and points up to
        // 300 m from the pose in every direction.
        let city = LocalFrame::new(LatLon::new(60.17, 24.94));
        let pose = LatLon::new(60.20, 25.03);
        let pc = city.to_local(pose);
        let jac = city.local_basis(pose);
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        let pose_frame = LocalFrame::new(pose);
        for k in 0..36 {
            let az = (k as f64 * 10.0).to_radians();
            let target_local = [300.0 * az.sin(), 300.0 * az.cos()];
            let q = pose_frame.to_latlon(target_local);
            // Pose-local metres recovered through the city frame.
            let qc = city.to_local(q);
            let d = [qc[0] - pc[0], qc[1] - pc[1]];
            let e = (d[0] * jac[1][1] - d[1] * jac[0][1]) / det;
            let n = (jac[0][0] * d[1] - jac[1][0] * d[0]) / det;
            let planar = (e * e + n * n).sqrt();
            let geodesic = vincenty(pose, q);
            assert!(
                (planar - geodesic).abs() < 0.01,
                "az {k}: planar {planar} geodesic {geodesic}"
            );
            assert!((e - target_local[0]).abs() < 0.01 && (n - target_local[1]).abs() < 0.01);
        }
    }

    #[test]
    fn inverse_round_trips() {
        let f = LocalFrame::new(LatLon::new(-33.9, 151.2));
        for xy in [[0.0, 0.0], [1234.5, -987.0], [-20_000.0, 15_000.0]] {
            let back = f.to_local(f.to_latlon(xy));
            assert!((back[0] - xy[0]).abs() < 1e-6 && (back[1] - xy[1]).abs() < 1e-6);
        }
    }

    #[test]
    fn one_degree_of_latitude_is_about_111_km() {
        let f = LocalFrame::new(LatLon::new(45.0, 0.0));
        let d = f.to_local(LatLon::new(45.5, 0.0))[1] - f.to_local(LatLon::new(44.5, 0.0))[1];
        // 111.132 km per degree at 45° (meridian arc tables), chord slightly shorter.
        assert!((d - 111_132.0).abs() < 50.0, "{d}");
    }
}
