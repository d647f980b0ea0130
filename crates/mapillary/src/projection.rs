//! MIA's per-city metric frame: OpenSfM's topocentric East-North-Up
//! projection (`geo_opensfm`), with OrienterNet's validity bounds.
//!
//! The origin is the centre of the city's bbox at altitude 0; positions are
//! `[east, north, up]` metres of the tangent plane (so `up` drops with the
//! Earth's curvature, ≈ d²/2R). The ellipsoid uses `b = 6356752.314245`
//! (truncated, as OpenSfM does). Points outside the `±max_extent` square
//! (50 km in MIA) are refused, as MIA's `Projection.project` raises.
//!
//! This is deliberately not [`mapit_core::LocalFrame`] (which projects onto
//! the plane and uses the exact WGS84 `b`): `dump.json` poses must match
//! MIA's numbers.

/// WGS84 semi-major axis, metres.
pub const A: f64 = 6_378_137.0;
/// OpenSfM's (truncated) WGS84 semi-minor axis, metres.
pub const B: f64 = 6_356_752.314245;
/// MIA's `max_extent` (OrienterNet's default is 25 km).
pub const MIA_MAX_EXTENT_M: f64 = 50e3;

/// A position outside the projection's bounds, or not finite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("lat={lat}, lon={lon} is outside the projection bounds (lat {lat_min}..{lat_max}, lon {lon_min}..{lon_max}) or not finite")]
pub struct OutOfBounds {
    /// Latitude given.
    pub lat: f64,
    /// Longitude given.
    pub lon: f64,
    /// Bounds.
    pub lat_min: f64,
    /// Bounds.
    pub lat_max: f64,
    /// Bounds.
    pub lon_min: f64,
    /// Bounds.
    pub lon_max: f64,
}

/// ECEF of a geodetic position (degrees, metres), OpenSfM's `ecef_from_lla`.
pub fn ecef_from_lla(lat: f64, lon: f64, alt: f64) -> [f64; 3] {
    let (sl, cl) = lat.to_radians().sin_cos();
    let (so, co) = lon.to_radians().sin_cos();
    let l = 1.0 / (A * A * cl * cl + B * B * sl * sl).sqrt();
    [
        (A * A * l + alt) * cl * co,
        (A * A * l + alt) * cl * so,
        (B * B * l + alt) * sl,
    ]
}

/// Geodetic `(lat, lon, alt)` of an ECEF point, OpenSfM's non-iterative
/// Bowring formula.
pub fn lla_from_ecef(x: f64, y: f64, z: f64) -> (f64, f64, f64) {
    let ea2 = (A * A - B * B) / (A * A);
    let eb2 = (A * A - B * B) / (B * B);
    let p = (x * x + y * y).sqrt();
    let theta = (z * A).atan2(p * B);
    let lon = y.atan2(x);
    let lat = (z + eb2 * B * theta.sin().powi(3)).atan2(p - ea2 * A * theta.cos().powi(3));
    let n = A / (1.0 - ea2 * lat.sin().powi(2)).sqrt();
    let alt = p / lat.cos() - n;
    (lat.to_degrees(), lon.to_degrees(), alt)
}

/// A topocentric frame at a reference position.
#[derive(Debug, Clone, PartialEq)]
pub struct Projection {
    origin: [f64; 3],
    origin_ecef: [f64; 3],
    /// Rows: east, north, up unit vectors in ECEF.
    axes: [[f64; 3]; 3],
    /// `(lat_min, lon_min, lat_max, lon_max)`.
    bounds: Option<[f64; 4]>,
}

impl Projection {
    /// A frame at `(lat, lon, alt)` whose bounds are the lat/lon of
    /// topocentric `(±max_extent, ±max_extent, 0)`; `None` disables them.
    pub fn new(lat: f64, lon: f64, alt: f64, max_extent: Option<f64>) -> Self {
        let (sl, cl) = lat.to_radians().sin_cos();
        let (so, co) = lon.to_radians().sin_cos();
        let mut p = Projection {
            origin: [lat, lon, alt],
            origin_ecef: ecef_from_lla(lat, lon, alt),
            axes: [
                [-so, co, 0.0],
                [-sl * co, -sl * so, cl],
                [cl * co, cl * so, sl],
            ],
            bounds: None,
        };
        p.bounds = max_extent.map(|m| {
            let (lat0, lon0, _) = p.lla_from_topocentric([-m, -m, 0.0]);
            let (lat1, lon1, _) = p.lla_from_topocentric([m, m, 0.0]);
            [lat0, lon0, lat1, lon1]
        });
        p
    }

    /// MIA's city frame: the bbox centre, altitude 0, 50 km bounds.
    pub fn mia(lat: f64, lon: f64) -> Self {
        Projection::new(lat, lon, 0.0, Some(MIA_MAX_EXTENT_M))
    }

    /// `(lat, lon, alt)` of the origin.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    /// `(lat_min, lon_min, lat_max, lon_max)`, if bounded.
    pub fn bounds(&self) -> Option<[f64; 4]> {
        self.bounds
    }

    /// `[east, north, up]` metres of a geodetic position, without the bounds check.
    pub fn topocentric(&self, lat: f64, lon: f64, alt: f64) -> [f64; 3] {
        let e = ecef_from_lla(lat, lon, alt);
        let d = [
            e[0] - self.origin_ecef[0],
            e[1] - self.origin_ecef[1],
            e[2] - self.origin_ecef[2],
        ];
        self.axes.map(|a| a[0] * d[0] + a[1] * d[1] + a[2] * d[2])
    }

    /// The geodetic position of topocentric `[east, north, up]`.
    pub fn lla_from_topocentric(&self, t: [f64; 3]) -> (f64, f64, f64) {
        let mut e = self.origin_ecef;
        for (k, ek) in e.iter_mut().enumerate() {
            *ek += self.axes[0][k] * t[0] + self.axes[1][k] * t[1] + self.axes[2][k] * t[2];
        }
        lla_from_ecef(e[0], e[1], e[2])
    }

    /// MIA's `project([lat, lon, alt], return_z=True)`: refuses positions
    /// outside the bounds (inclusive) or not finite.
    pub fn project(&self, lat: f64, lon: f64, alt: f64) -> Result<[f64; 3], OutOfBounds> {
        let inside = lat.is_finite()
            && lon.is_finite()
            && self
                .bounds
                .is_none_or(|b| lat >= b[0] && lat <= b[2] && lon >= b[1] && lon <= b[3]);
        if !inside {
            let b = self.bounds.unwrap_or([
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::INFINITY,
            ]);
            return Err(OutOfBounds {
                lat,
                lon,
                lat_min: b[0],
                lat_max: b[2],
                lon_min: b[1],
                lon_max: b[3],
            });
        }
        Ok(self.topocentric(lat, lon, alt))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_vectors_frick_park() {
        // MIA's own result: centre (40.431, −79.90565), alt 0, 50 km bounds.
        let p = Projection::mia(40.431, -79.90565);
        let b = p.bounds().unwrap();
        let want = [
            39.979237550583655,
            -80.49096920882512,
            40.879724126141575,
            -79.31247116706663,
        ];
        for (g, w) in b.iter().zip(want) {
            assert!((g - w).abs() < 1e-9, "{g} vs {w}");
        }
        let t = p.project(40.4300, -79.9050, 250.0).unwrap();
        let want = [55.15843411861319, -111.04707718441205, 249.99879277218133];
        for (g, w) in t.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{g} vs {w}");
        }
        let t = p.project(40.4310, -79.9060, 251.5).unwrap();
        let want = [-29.700262342692763, 5.88e-05, 251.49993094895035];
        for (g, w) in t.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{g} vs {w}");
        }
        assert!(p.project(41.0, -79.9, 0.0).is_err());
        assert!(p.project(f64::NAN, -79.9, 0.0).is_err());
    }

    #[test]
    fn round_trip() {
        let p = Projection::new(55.7, 13.19, 30.0, None);
        let (lat, lon, alt) = p.lla_from_topocentric(p.topocentric(55.71, 13.21, 80.0));
        assert!(
            (lat - 55.71).abs() < 1e-9 && (lon - 13.21).abs() < 1e-9 && (alt - 80.0).abs() < 1e-4
        );
    }
}
