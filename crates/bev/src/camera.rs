//! Where a pose puts the world in the mask: the affine map from scene
//! pixels to mask pixels.
//!
//! Both styles rotate the world by the heading about the camera so that the
//! camera looks up the mask. They differ in where the camera lands and in
//! the scale: `mapit` puts it exactly at the centre of pixel (112, 112) at
//! 2 px per metre; `mia-2024` reproduces MIA's chain: a UTM
//! square of ±129.25 m, turned into a lat/lon box from two corners, drawn on
//! a Web-Mercator canvas whose pixels are 0.5 *spherical* metres, rotated
//! about the canvas centre and centre-cropped twice with Python's rounding.

use mapit_core::geo::radii_of_curvature;
use mapit_core::utm::{self, UtmZone};
use mapit_core::{LatLon, LocalFrame};
use tiny_skia::Transform;

use crate::style::CameraPlacement;

/// Side of the output mask.
pub const SIZE: f64 = 224.0;
/// The half-extent of MIA's UTM box: (ceil(224·√2)·0.5/2 + 50) metres.
pub const MIA_HALF_EXTENT_M: f64 = 129.25;
/// MapMachine's equator length, metres.
const MM_EQUATOR: f64 = 40_075_017.0;

/// The canvas MIA draws one image's BEV on, before rotation and cropping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MiaCanvas {
    /// Width in pixels (truncated, as MapMachine does).
    pub width: f64,
    /// Height in pixels (truncated).
    pub height: f64,
    /// The camera's position on the canvas.
    pub camera: [f64; 2],
    /// Central latitude of the lat/lon box, which sets the zoom.
    pub lat_c: f64,
}

impl MiaCanvas {
    /// The canvas for a camera at `p` in UTM `zone`: a UTM square of
    /// ±129.25 m, converted to a lat/lon box from its SW and NE corners only,
    /// drawn in Web Mercator at 0.5 m (of MapMachine's sphere) per pixel.
    pub fn new(p: LatLon, zone: UtmZone) -> MiaCanvas {
        let [e, n] = utm::forward(zone, p);
        let h = MIA_HALF_EXTENT_M;
        let sw = utm::inverse(zone, [e - h, n - h]);
        let ne = utm::inverse(zone, [e + h, n + h]);
        let (left, bottom, right, top) = (sw.lon, sw.lat, ne.lon, ne.lat);
        let lat_c = (top + bottom) / 2.0;
        // MapMachine's zoom makes one canvas pixel 0.5 m of a sphere whose
        // circumference is MM_EQUATOR, at the box's central latitude.
        let ratio = MM_EQUATOR * lat_c.to_radians().cos() / (0.5 * 360.0);
        let merc = |lat: f64| {
            (std::f64::consts::FRAC_PI_4 + lat.to_radians() / 2.0)
                .tan()
                .ln()
                .to_degrees()
        };
        let width = (ratio * (right - left)).trunc();
        let height = (ratio * (merc(top) - merc(bottom))).trunc();
        let camera = [
            ratio * (p.lon - left),
            height - ratio * (merc(p.lat) - merc(bottom)),
        ];
        MiaCanvas {
            width,
            height,
            camera,
            lat_c,
        }
    }
}

/// The pose-specific placement of the world in a mask.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Mask coordinates (continuous; pixel (r, c) spans [c, c+1]×[r, r+1])
    /// of the camera.
    pub camera_px: [f64; 2],
    /// Mask pixels per local metre east and north.
    pub px_per_m: [f64; 2],
}

impl Placement {
    /// The exact placement: camera at the centre of pixel (112, 112).
    pub fn exact() -> Placement {
        Placement {
            camera_px: [112.5, 112.5],
            px_per_m: [2.0, 2.0],
        }
    }

    /// MIA's placement for a camera at `p` looking `heading` degrees
    /// clockwise from north, with the city's UTM `zone`.
    pub fn mia(p: LatLon, heading: f64, zone: UtmZone) -> Placement {
        let MiaCanvas {
            width: w,
            height: hh,
            camera: cam,
            lat_c,
        } = MiaCanvas::new(p, zone);
        let pivot = [w / 2.0, hh / 2.0];
        let (s, c) = (-heading).to_radians().sin_cos();
        let d = [cam[0] - pivot[0], cam[1] - pivot[1]];
        let q = [
            pivot[0] + c * d[0] - s * d[1],
            pivot[1] + s * d[0] + c * d[1],
        ];
        let side = w.min(hh);
        let off =
            |len: f64| round_half_even((len - side) / 2.0) + round_half_even((side - SIZE) / 2.0);
        let (m, nn) = radii_of_curvature(p.lat);
        let sphere_r = MM_EQUATOR / (2.0 * std::f64::consts::PI);
        let k = 2.0 * sphere_r * lat_c.to_radians().cos() / p.lat.to_radians().cos();
        Placement {
            camera_px: [q[0] - off(w), q[1] - off(hh)],
            px_per_m: [k / nn, k / m],
        }
    }

    /// The placement a style asks for.
    pub fn for_style(
        placement: CameraPlacement,
        p: LatLon,
        heading: f64,
        zone: UtmZone,
    ) -> Placement {
        match placement {
            CameraPlacement::Exact => Placement::exact(),
            CameraPlacement::MiaCrop => Placement::mia(p, heading, zone),
        }
    }

    /// The map from scene pixels (of `frame`) to mask pixels, for a camera at
    /// scene point `cam_scene` and geographic position `p`.
    pub fn transform(
        &self,
        frame: &LocalFrame,
        p: LatLon,
        cam_scene: [f64; 2],
        heading: f64,
    ) -> Transform {
        // Scene px → frame metres: (x/2, −y/2). Frame metres → pose-local
        // metres: the inverse of the frame's Jacobian at p. Local metres →
        // unrotated mask px: (kx·east, −ky·north). Then the heading rotation
        // (clockwise on screen by −heading).
        let j = frame.local_basis(p);
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        let a = [
            [j[1][1] / det, -j[0][1] / det],
            [-j[1][0] / det, j[0][0] / det],
        ];
        let s = [[0.5, 0.0], [0.0, -0.5]];
        let k = [[self.px_per_m[0], 0.0], [0.0, -self.px_per_m[1]]];
        let (sn, cs) = (-heading).to_radians().sin_cos();
        let r = [[cs, -sn], [sn, cs]];
        let m = mul(r, mul(k, mul(a, s)));
        let tx = self.camera_px[0] - (m[0][0] * cam_scene[0] + m[0][1] * cam_scene[1]);
        let ty = self.camera_px[1] - (m[1][0] * cam_scene[0] + m[1][1] * cam_scene[1]);
        Transform::from_row(
            m[0][0] as f32,
            m[1][0] as f32,
            m[0][1] as f32,
            m[1][1] as f32,
            tx as f32,
            ty as f32,
        )
    }
}

fn mul(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    [
        [
            a[0][0] * b[0][0] + a[0][1] * b[1][0],
            a[0][0] * b[0][1] + a[0][1] * b[1][1],
        ],
        [
            a[1][0] * b[0][0] + a[1][1] * b[1][0],
            a[1][0] * b[0][1] + a[1][1] * b[1][1],
        ],
    ]
}

/// Python 3's `round()`: halves go to the even neighbour.
pub fn round_half_even(x: f64) -> f64 {
    let r = x.round();
    if (x - x.trunc()).abs() == 0.5 {
        2.0 * (x / 2.0).round()
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_rounding() {
        assert_eq!(round_half_even(0.5), 0.0);
        assert_eq!(round_half_even(1.5), 2.0);
        assert_eq!(round_half_even(2.5), 2.0);
        assert_eq!(round_half_even(146.5), 146.0);
        assert_eq!(round_half_even(-0.5), 0.0);
        assert_eq!(round_half_even(2.6), 3.0);
    }

    #[test]
    fn mia_camera_lands_within_a_pixel_of_the_centre() {
        for (lat, lon) in [
            (40.44, -79.99),
            (43.73, 7.42),
            (40.78, -73.97),
            (60.17, 24.94),
        ] {
            let p = LatLon::new(lat, lon);
            for heading in [0.0, 37.0, 90.0, 211.0] {
                let pl = Placement::mia(p, heading, UtmZone::containing(p));
                for v in pl.camera_px {
                    assert!((v - 112.0).abs() <= 1.0, "{lat},{lon} h{heading}: {pl:?}");
                }
                for k in pl.px_per_m {
                    assert!((k - 2.0).abs() < 0.01, "{pl:?}");
                }
            }
        }
    }

    #[test]
    fn mia_canvases_are_skewed_by_utm_convergence() {
        // The spec reports canvases of 506×527 in Monaco and 522×512 in
        // Manhattan from running MIA's pipeline; 517×517 would be the
        // square without convergence.
        let monaco = LatLon::new(43.7384, 7.4246);
        let c = MiaCanvas::new(monaco, UtmZone::containing(monaco));
        assert_eq!((c.width, c.height), (506.0, 527.0), "{c:?}");
        let manhattan = LatLon::new(40.7831, -73.9712);
        let c = MiaCanvas::new(manhattan, UtmZone::containing(manhattan));
        assert_eq!((c.width, c.height), (522.0, 512.0), "{c:?}");
    }

    #[test]
    fn heading_east_maps_east_to_up() {
        let frame = LocalFrame::new(LatLon::new(60.0, 25.0));
        let p = LatLon::new(60.001, 25.002);
        let c = frame.to_local(p);
        let cam = [c[0] * 2.0, -c[1] * 2.0];
        let t = Placement::exact().transform(&frame, p, cam, 90.0);
        // A point 10 m east of the camera, in scene px.
        let mut pt = [tiny_skia::Point::from_xy(
            (cam[0] + 20.0) as f32,
            cam[1] as f32,
        )];
        t.map_points(&mut pt);
        assert!(
            (pt[0].x - 112.5).abs() < 0.05 && (pt[0].y - 92.5).abs() < 0.05,
            "{:?}",
            pt[0]
        );
    }
}
