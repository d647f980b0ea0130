//! EXIF Orientation: the stored pixels turned upright, and the pinhole
//! intrinsics turned with them so the camera still describes the image.
//!
//! A phone stores the sensor's pixels as read out and records how to show
//! them; a portrait photo is a landscape buffer with Orientation 6 (turn
//! 90° clockwise) or 8. The camera's calibration belongs to the stored
//! buffer. After turning the pixels, a point that was at `(u, v)` in a
//! `W`×`H` buffer is at, in continuous pixel coordinates (origin at the
//! top-left corner):
//!
//! | EXIF | shown as                      | `(u', v')`      | size  |
//! |------|-------------------------------|-----------------|-------|
//! | 1    | as stored                     | `(u, v)`        | W×H   |
//! | 2    | mirrored left–right           | `(W−u, v)`      | W×H   |
//! | 3    | turned 180°                   | `(W−u, H−v)`    | W×H   |
//! | 4    | mirrored top–bottom           | `(u, H−v)`      | W×H   |
//! | 5    | transposed                    | `(v, u)`        | H×W   |
//! | 6    | turned 90° clockwise          | `(H−v, u)`      | H×W   |
//! | 7    | transposed the other way      | `(H−v, W−u)`    | H×W   |
//! | 8    | turned 90° counter-clockwise  | `(v, W−u)`      | H×W   |
//!
//! so the principal point moves the same way, and where the axes swap
//! (5–8) so do `fx` and `fy`. The mirrored cases (2, 4, 5, 7) keep positive
//! focal lengths: the result is the pinhole camera of the mirrored picture.

use image::metadata::Orientation;
use image::{DynamicImage, RgbImage};

use crate::error::PhotoError;
use crate::rgb8::Rgb8Image;

/// The pixels of `image` (as stored) turned upright by `orientation`.
pub fn orient_image(image: Rgb8Image, orientation: Orientation) -> Result<Rgb8Image, PhotoError> {
    image.check()?;
    if orientation == Orientation::NoTransforms {
        return Ok(image);
    }
    let Rgb8Image {
        width,
        height,
        data,
    } = image;
    let buffer = RgbImage::from_raw(width, height, data).ok_or(PhotoError::Buffer {
        len: 0,
        width,
        height,
    })?;
    let mut img = DynamicImage::ImageRgb8(buffer);
    img.apply_orientation(orientation);
    let rgb = img.into_rgb8();
    let (width, height) = rgb.dimensions();
    Ok(Rgb8Image {
        width,
        height,
        data: rgb.into_raw(),
    })
}

/// The size and `[fx, fy, cx, cy]` (COLMAP convention) of a `width`×`height`
/// stored image's camera after `orientation` is applied (see the module
/// doc's table).
pub fn orient_pinhole(
    orientation: Orientation,
    (width, height): (u32, u32),
    [fx, fy, cx, cy]: [f64; 4],
) -> ((u32, u32), [f64; 4]) {
    let (w, h) = (f64::from(width), f64::from(height));
    let swapped = (height, width);
    match orientation {
        Orientation::NoTransforms => ((width, height), [fx, fy, cx, cy]),
        Orientation::FlipHorizontal => ((width, height), [fx, fy, w - cx, cy]),
        Orientation::Rotate180 => ((width, height), [fx, fy, w - cx, h - cy]),
        Orientation::FlipVertical => ((width, height), [fx, fy, cx, h - cy]),
        Orientation::Rotate90FlipH => (swapped, [fy, fx, cy, cx]),
        Orientation::Rotate90 => (swapped, [fy, fx, h - cy, cx]),
        Orientation::Rotate270FlipH => (swapped, [fy, fx, h - cy, w - cx]),
        Orientation::Rotate270 => (swapped, [fy, fx, cy, w - cx]),
    }
}

/// The stored `image` turned upright by `orientation`, with the intrinsics
/// `[fx, fy, cx, cy]` of the stored image turned to match.
pub fn orient(
    image: Rgb8Image,
    orientation: Orientation,
    pinhole: [f64; 4],
) -> Result<(Rgb8Image, [f64; 4]), PhotoError> {
    let (_, k) = orient_pinhole(orientation, (image.width, image.height), pinhole);
    Ok((orient_image(image, orientation)?, k))
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [Orientation; 8] = [
        Orientation::NoTransforms,
        Orientation::FlipHorizontal,
        Orientation::Rotate180,
        Orientation::FlipVertical,
        Orientation::Rotate90FlipH,
        Orientation::Rotate90,
        Orientation::Rotate270FlipH,
        Orientation::Rotate270,
    ];

    /// A 5×3 image whose pixel (x, y) holds (x, y, 7).
    fn coords() -> Rgb8Image {
        let (w, h) = (5u32, 3u32);
        let data = (0..h)
            .flat_map(|y| (0..w).flat_map(move |x| [x as u8, y as u8, 7]))
            .collect();
        Rgb8Image::new(w, h, data).unwrap()
    }

    #[test]
    fn pixels_and_intrinsics_move_together() {
        // An off-centre camera with fx ≠ fy, so every swap and flip shows.
        let k = [100.0, 120.0, 1.5, 1.0];
        for o in ALL {
            let (img, k2) = orient(coords(), o, k).unwrap();
            let ((w, h), _) = orient_pinhole(o, (5, 3), k);
            assert_eq!((img.width, img.height), (w, h), "{o:?}");
            for y in 0..h {
                for x in 0..w {
                    let p = &img.data[((y * w + x) * 3) as usize..][..3];
                    let (sx, sy) = (f64::from(p[0]) + 0.5, f64::from(p[1]) + 0.5);
                    let (dx, dy) = (f64::from(x) + 0.5, f64::from(y) + 0.5);
                    // The ray through the stored pixel's centre, in the
                    // stored camera and in the turned one: the same ray up
                    // to the turn, so the same pair of offsets over focal
                    // lengths, possibly swapped and negated.
                    let stored = [(sx - k[2]) / k[0], (sy - k[3]) / k[1]];
                    let shown = [(dx - k2[2]) / k2[0], (dy - k2[3]) / k2[1]];
                    let want = match o {
                        Orientation::NoTransforms => stored,
                        Orientation::FlipHorizontal => [-stored[0], stored[1]],
                        Orientation::Rotate180 => [-stored[0], -stored[1]],
                        Orientation::FlipVertical => [stored[0], -stored[1]],
                        Orientation::Rotate90FlipH => [stored[1], stored[0]],
                        Orientation::Rotate90 => [-stored[1], stored[0]],
                        Orientation::Rotate270FlipH => [-stored[1], -stored[0]],
                        Orientation::Rotate270 => [stored[1], -stored[0]],
                    };
                    assert!(
                        (shown[0] - want[0]).abs() < 1e-12 && (shown[1] - want[1]).abs() < 1e-12,
                        "{o:?} at ({x}, {y}): {shown:?} vs {want:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn rotate90_is_a_clockwise_turn() {
        // EXIF 6: the stored top row becomes the right-hand column.
        let img = orient_image(coords(), Orientation::from_exif(6).unwrap()).unwrap();
        assert_eq!((img.width, img.height), (3, 5));
        let at = |x: u32, y: u32| &img.data[((y * 3 + x) * 3) as usize..][..2];
        assert_eq!(at(2, 0), [0, 0]);
        assert_eq!(at(2, 4), [4, 0]);
        assert_eq!(at(0, 0), [0, 2]);
        let bad = Rgb8Image {
            width: 2,
            height: 2,
            data: vec![0; 5],
        };
        assert!(matches!(
            orient_image(bad, Orientation::Rotate90),
            Err(PhotoError::Buffer { len: 5, .. })
        ));
    }
}
