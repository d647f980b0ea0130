//! A photo file's bytes → an upright RGB image and what the file says about
//! the camera that took it.
//!
//! Every place in mapit that reads a photo goes through this crate: the data
//! engine's thumbnails, `mapit predict`, the dataset site and the browser
//! app (a Mapillary thumbnail, the bundled sample, or a visitor's own phone
//! photo). So they all accept the same files and see the same pixels. No
//! I/O; builds for `wasm32-unknown-unknown`.
//!
//! - [`decode`]: JPEG or PNG (sniffed from the first bytes; PNG with the
//!   default `png` feature, which the browser app leaves out) → [`Photo`]:
//!   the image turned upright by its EXIF Orientation, the orientation that
//!   was applied, and the [`Exif`] fields about the camera (GPS position and
//!   altitude, GPSImgDirection, FocalLength, FocalLengthIn35mmFilm, the
//!   focal-plane resolution that gives the sensor size).
//! - [`decode_rgb`]: the pixels as stored, orientation ignored — for images
//!   whose camera model describes the stored pixels (Mapillary thumbnails:
//!   MIA keeps only `exif_orientation == 1`).
//! - [`orient::orient`]: stored image + orientation + pinhole intrinsics →
//!   upright image + the intrinsics of the upright image.
//! - [`resample`]: OpenCV's bilinear `remap` and `INTER_AREA` resize,
//!   bit-exact, which the undistortion in `mapit-mapillary` is built on.
//! - `rgb8` ([`Rgb8Image`], the pixels all of these take and give) and
//!   `error` ([`PhotoError`]), which the others share.
//!
//! # Why these libraries
//! Decoding and orientation use the `image` crate (JPEG through zune-jpeg
//! 0.5, which reads every fixture photo, including the ones with an Adobe
//! APP14 segment that zune-jpeg 0.4 refused, and from 0.5.19 gives exactly
//! libjpeg-turbo's pixels, the ones MIA's OpenCV decodes; PNG through
//! `png`), with only
//! those two formats compiled in. In wasm32 (release, size-optimised), JPEG
//! decoding with orientation through `image` takes about 80 KB more than
//! zune-jpeg called directly; that buys one maintained decoding and
//! orientation path for both formats. PNG adds about 130 KB. `image` hands over the raw EXIF block but
//! parses only the orientation out of it, so the other tags are read by
//! `kamadak-exif`: a maintained, dependency-light, pure-Rust EXIF/TIFF
//! parser that tolerates the slightly broken EXIF phones write
//! (`continue_on_error`), and builds for wasm32.
//!
//! # Conventions
//! Intrinsics are `[fx, fy, cx, cy]` in pixels with COLMAP's origin (the
//! top-left corner of the top-left pixel), as `dump.json` and
//! `mapit predict --camera` give them. The normalised focal
//! ([`Exif::focal_ratio`]) is the focal length over the image's longer
//! side, the unit of Mapillary's `camera_parameters`; from a 35 mm
//! equivalent it is `f35 / 36` (the longer side of the 36×24 mm frame), the
//! convention OpenSfM and Mapillary use.
//!
//! ```
//! let png = {
//!     // A 2×1 PNG, red then blue.
//!     let mut out = Vec::new();
//!     let img = image::RgbImage::from_raw(2, 1, vec![255, 0, 0, 0, 0, 255]).unwrap();
//!     img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
//!     out
//! };
//! let photo = mapit_photo::decode(&png, 4096).unwrap();
//! assert_eq!((photo.image.width, photo.image.height), (2, 1));
//! assert_eq!(photo.orientation, mapit_photo::Orientation::NoTransforms);
//! assert_eq!(photo.exif, mapit_photo::Exif::default());
//! ```
#![warn(missing_docs)]

mod decode;
mod error;
pub mod exif;
pub mod orient;
pub mod resample;
mod rgb8;

pub use decode::{decode, decode_rgb, Photo};
pub use error::PhotoError;
pub use exif::Exif;
pub use image::metadata::Orientation;
pub use rgb8::Rgb8Image;
