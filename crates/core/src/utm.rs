//! Universal Transverse Mercator, used only to reproduce MIA's crop.
//!
//! MIA sizes each BEV canvas from a square built in UTM and converted back to
//! latitude/longitude from two corners, so grid convergence makes the canvas
//! a few pixels wider or taller than it is high, and that moves the camera by
//! up to half a pixel in the final crop. The `mia-2024` style reproduces it,
//! which needs UTM forward and inverse; mapit's own style does not use this.
//!
//! Krüger's series to third order in the third flattening `n`: forward agrees
//! with PROJ to 0.1 mm, the inverse round-trips to about 1 mm.

use crate::geo::{LatLon, WGS84_A, WGS84_F};

const K0: f64 = 0.9996;
const FALSE_EASTING: f64 = 500_000.0;
const FALSE_NORTHING_SOUTH: f64 = 10_000_000.0;

/// A UTM zone: number 1–60 and hemisphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UtmZone {
    /// Zone number, 1 to 60.
    pub number: u8,
    /// Whether northings are measured from the equator (north) or from
    /// 10,000 km south of it.
    pub north: bool,
}

impl UtmZone {
    /// The standard zone of a position: 6° bands from 180°W, with the
    /// hemisphere from the latitude. (The Norway/Svalbard exceptions are not
    /// applied, as EPSG's areas of use for the WGS84 UTM zones do not apply
    /// them either.)
    pub fn containing(p: LatLon) -> Self {
        let number = (((p.lon + 180.0) / 6.0).floor() as i32).clamp(0, 59) as u8 + 1;
        UtmZone {
            number,
            north: p.lat >= 0.0,
        }
    }

    fn central_meridian(self) -> f64 {
        (self.number as f64 - 1.0) * 6.0 - 180.0 + 3.0
    }
}

struct Series {
    a_rect: f64,
    alpha: [f64; 3],
    beta: [f64; 3],
    delta: [f64; 3],
    n: f64,
}

fn series() -> Series {
    let n = WGS84_F / (2.0 - WGS84_F);
    let (n2, n3) = (n * n, n * n * n);
    Series {
        a_rect: WGS84_A / (1.0 + n) * (1.0 + n2 / 4.0 + n2 * n2 / 64.0),
        alpha: [
            n / 2.0 - 2.0 * n2 / 3.0 + 5.0 * n3 / 16.0,
            13.0 * n2 / 48.0 - 3.0 * n3 / 5.0,
            61.0 * n3 / 240.0,
        ],
        beta: [
            n / 2.0 - 2.0 * n2 / 3.0 + 37.0 * n3 / 96.0,
            n2 / 48.0 + n3 / 15.0,
            17.0 * n3 / 480.0,
        ],
        delta: [
            2.0 * n - 2.0 * n2 / 3.0 - 2.0 * n3,
            7.0 * n2 / 3.0 - 8.0 * n3 / 5.0,
            56.0 * n3 / 15.0,
        ],
        n,
    }
}

/// Projects a position to (easting, northing) metres in `zone`.
pub fn forward(zone: UtmZone, p: LatLon) -> [f64; 2] {
    let s = series();
    let phi = p.lat.to_radians();
    let dl = (p.lon - zone.central_meridian()).to_radians();
    let c = 2.0 * s.n.sqrt() / (1.0 + s.n);
    let t = (phi.sin().atanh() - c * (c * phi.sin()).atanh()).sinh();
    let xi_p = t.atan2(dl.cos());
    let eta_p = (dl.sin() / (1.0 + t * t).sqrt()).atanh();
    let mut e = eta_p;
    let mut nn = xi_p;
    for (j, a) in s.alpha.iter().enumerate() {
        let k = 2.0 * (j as f64 + 1.0);
        e += a * (k * xi_p).cos() * (k * eta_p).sinh();
        nn += a * (k * xi_p).sin() * (k * eta_p).cosh();
    }
    let false_n = if zone.north {
        0.0
    } else {
        FALSE_NORTHING_SOUTH
    };
    [
        FALSE_EASTING + K0 * s.a_rect * e,
        false_n + K0 * s.a_rect * nn,
    ]
}

/// Inverse of [`forward`].
pub fn inverse(zone: UtmZone, en: [f64; 2]) -> LatLon {
    let s = series();
    let false_n = if zone.north {
        0.0
    } else {
        FALSE_NORTHING_SOUTH
    };
    let xi = (en[1] - false_n) / (K0 * s.a_rect);
    let eta = (en[0] - FALSE_EASTING) / (K0 * s.a_rect);
    let mut xi_p = xi;
    let mut eta_p = eta;
    for (j, b) in s.beta.iter().enumerate() {
        let k = 2.0 * (j as f64 + 1.0);
        xi_p -= b * (k * xi).sin() * (k * eta).cosh();
        eta_p -= b * (k * xi).cos() * (k * eta).sinh();
    }
    let chi = (xi_p.sin() / eta_p.cosh()).asin();
    let mut phi = chi;
    for (j, d) in s.delta.iter().enumerate() {
        phi += d * (2.0 * (j as f64 + 1.0) * chi).sin();
    }
    let lon = zone.central_meridian() + eta_p.sinh().atan2(xi_p.cos()).to_degrees();
    LatLon::new(phi.to_degrees(), lon)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_points_from_published_tables() {
        // The origin of a zone's central meridian at the equator.
        let z = UtmZone {
            number: 31,
            north: true,
        };
        let en = forward(z, LatLon::new(0.0, 3.0));
        assert!((en[0] - 500_000.0).abs() < 1e-6 && en[1].abs() < 1e-6);
        // 1° of latitude along the central meridian from the equator is the
        // meridian arc (110,574.4 m on WGS84) scaled by k0.
        let en = forward(z, LatLon::new(1.0, 3.0));
        assert!((en[1] - 0.9996 * 110_574.389).abs() < 0.01, "{}", en[1]);
        // Reference values from PROJ (pyproj 3, EPSG:32631 and EPSG:32756).
        let en = forward(z, LatLon::new(48.858370, 2.294481));
        assert!(
            (en[0] - 448_250.576_820).abs() < 1e-3 && (en[1] - 5_411_951.588_030).abs() < 1e-3,
            "{en:?}"
        );
        let s56 = UtmZone {
            number: 56,
            north: false,
        };
        let en = forward(s56, LatLon::new(-33.8688, 151.2093));
        assert!(
            (en[0] - 334_368.633_648).abs() < 1e-3 && (en[1] - 6_250_948.345_385).abs() < 1e-3,
            "{en:?}"
        );
    }

    #[test]
    fn zone_and_round_trip() {
        let p = LatLon::new(-33.8688, 151.2093);
        let z = UtmZone::containing(p);
        assert_eq!(
            z,
            UtmZone {
                number: 56,
                north: false
            }
        );
        let back = inverse(z, forward(z, p));
        assert!(
            (back.lat - p.lat).abs() < 1e-8 && (back.lon - p.lon).abs() < 1e-8,
            "{back:?}"
        );
        let p = LatLon::new(60.17, 24.94);
        assert_eq!(UtmZone::containing(p).number, 35);
        let z = UtmZone::containing(p);
        let back = inverse(z, forward(z, p));
        assert!((back.lat - p.lat).abs() < 1e-8 && (back.lon - p.lon).abs() < 1e-8);
    }
}
