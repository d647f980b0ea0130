//! Bytes → pixels (and EXIF) with the `image` crate, size-checked before
//! anything is allocated for the pixels.

use std::io::Cursor;

use image::metadata::Orientation;
use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader, Limits};

use crate::error::PhotoError;
use crate::exif::{Exif, ExifError};
use crate::orient;
use crate::rgb8::Rgb8Image;

/// A decoded photo, upright.
#[derive(Debug, Clone, PartialEq)]
pub struct Photo {
    /// The pixels turned upright by [`Photo::orientation`].
    pub image: Rgb8Image,
    /// `(width, height)` as stored in the file, before the orientation; the
    /// size that intrinsics from the camera (and EXIF's focal-plane
    /// resolution) refer to.
    pub stored_size: (u32, u32),
    /// The EXIF Orientation the file asked for, already applied to
    /// [`Photo::image`] (`NoTransforms` when the file has none).
    pub orientation: Orientation,
    /// What the EXIF says about the camera; every field `None` when the file
    /// has no EXIF or it could not be read.
    pub exif: Exif,
    /// Why the EXIF block could not be read, when the file has one that is
    /// broken beyond what the parser tolerates (the pixels are still fine).
    pub exif_error: Option<ExifError>,
}

fn sniff(bytes: &[u8]) -> Result<(ImageFormat, &'static str), PhotoError> {
    if bytes.starts_with(&[0xFF, 0xD8]) {
        Ok((ImageFormat::Jpeg, "JPEG"))
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        if cfg!(feature = "png") {
            Ok((ImageFormat::Png, "PNG"))
        } else {
            Err(PhotoError::Unsupported("PNG"))
        }
    } else {
        Err(PhotoError::NotAnImage)
    }
}

/// The decoder for `bytes`, refusing images over `max_side` px on a side
/// from the header alone.
fn open(bytes: &[u8], max_side: u32) -> Result<(impl ImageDecoder + '_, &'static str), PhotoError> {
    let (format, name) = sniff(bytes)?;
    let corrupt = |e: image::ImageError| PhotoError::Corrupt {
        format: name,
        message: e.to_string(),
    };
    let mut decoder = ImageReader::with_format(Cursor::new(bytes), format)
        .into_decoder()
        .map_err(corrupt)?;
    let (width, height) = decoder.dimensions();
    if width > max_side || height > max_side {
        return Err(PhotoError::TooLarge {
            format: name,
            width,
            height,
            max: max_side,
        });
    }
    let mut limits = Limits::default();
    limits.max_image_width = Some(max_side);
    limits.max_image_height = Some(max_side);
    // The size is already bounded; the pixels of a 16-bit RGBA PNG at the
    // limit must still fit.
    limits.max_alloc = Some(u64::from(max_side) * u64::from(max_side) * 8 + (1 << 20));
    decoder.set_limits(limits).map_err(corrupt)?;
    Ok((decoder, name))
}

fn pixels(decoder: impl ImageDecoder, name: &'static str) -> Result<Rgb8Image, PhotoError> {
    let img = DynamicImage::from_decoder(decoder).map_err(|e| PhotoError::Corrupt {
        format: name,
        message: e.to_string(),
    })?;
    let rgb = img.into_rgb8();
    let (width, height) = rgb.dimensions();
    Rgb8Image::new(width, height, rgb.into_raw())
}

/// Decodes a JPEG or PNG into RGB8 as stored (greyscale, CMYK, alpha and
/// 16-bit converted; EXIF Orientation not applied), refusing images over
/// `max_side` pixels on a side before allocating for them.
pub fn decode_rgb(bytes: &[u8], max_side: u32) -> Result<Rgb8Image, PhotoError> {
    let (decoder, name) = open(bytes, max_side)?;
    pixels(decoder, name)
}

/// Decodes a JPEG or PNG, reads its EXIF and turns the image upright (see
/// [`Photo`]); images over `max_side` pixels on a side are refused before
/// allocating for them. A broken EXIF block does not fail the decoding: it
/// is reported in [`Photo::exif_error`].
pub fn decode(bytes: &[u8], max_side: u32) -> Result<Photo, PhotoError> {
    let (mut decoder, name) = open(bytes, max_side)?;
    let stored_size = decoder.dimensions();
    // A block the decoder cannot even locate counts as absent, like a block
    // without an orientation entry.
    let raw = decoder.exif_metadata().ok().flatten();
    let orientation = decoder.orientation().unwrap_or(Orientation::NoTransforms);
    let (exif, exif_error) = match raw {
        None => (Exif::default(), None),
        Some(raw) => match Exif::from_tiff(raw) {
            Ok(e) => (e, None),
            Err(e) => (Exif::default(), Some(e)),
        },
    };
    let image = orient::orient_image(pixels(decoder, name)?, orientation)?;
    Ok(Photo {
        image,
        stored_size,
        orientation,
        exif,
        exif_error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture(name: &str) -> Vec<u8> {
        let p = mapit_fixtures::path(name);
        std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }

    #[test]
    fn refuses_what_is_not_a_reasonable_image() {
        assert_eq!(decode_rgb(b"GIF89a", 4096), Err(PhotoError::NotAnImage));
        assert!(matches!(
            decode_rgb(&fixture("images/lund/01.jpg"), 512),
            Err(PhotoError::TooLarge {
                width: 1024,
                height: 768,
                max: 512,
                ..
            })
        ));
        assert!(matches!(
            decode(&fixture("images/lund/20.jpg"), 512),
            Err(PhotoError::TooLarge { .. })
        ));
        assert!(matches!(
            decode_rgb(b"\xFF\xD8garbage", 4096),
            Err(PhotoError::Corrupt { format: "JPEG", .. })
        ));
        assert!(matches!(
            decode_rgb(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 4096),
            Err(PhotoError::Corrupt { format: "PNG", .. })
        ));
    }
}
