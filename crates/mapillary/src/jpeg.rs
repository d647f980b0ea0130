//! Decoding street photos into RGB8, robustly.
//!
//! zune-jpeg is fast but rejects some real photos (the Lund fixtures 18–29
//! carry an Adobe APP14 segment it calls corrupt); jpeg-decoder reads them.
//! Every decoder in mapit (engine thumbnails, `mapit predict`, the dataset
//! site) goes through [`decode_rgb`], so they all accept the same files.

use thiserror::Error;

use crate::camera::Rgb8Image;

/// Why a JPEG could not be decoded.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum JpegError {
    /// The bytes do not start with a JPEG SOI marker.
    #[error("not a JPEG (no SOI marker)")]
    NotJpeg,
    /// The header claims a size over the limit.
    #[error("JPEG of {width}×{height} is larger than {max} px on a side")]
    TooLarge {
        /// Claimed width.
        width: u32,
        /// Claimed height.
        height: u32,
        /// The limit.
        max: u32,
    },
    /// Neither decoder could read it; both reasons.
    #[error("JPEG does not decode: {0}")]
    Corrupt(String),
}

/// Decodes `bytes` into RGB8, refusing images over `max_side` pixels on a
/// side before allocating for them.
pub fn decode_rgb(bytes: &[u8], max_side: u32) -> Result<Rgb8Image, JpegError> {
    if !bytes.starts_with(&[0xFF, 0xD8]) {
        return Err(JpegError::NotJpeg);
    }
    let fast = {
        use zune_core::colorspace::ColorSpace;
        use zune_core::options::DecoderOptions;
        let options = DecoderOptions::default()
            .jpeg_set_out_colorspace(ColorSpace::RGB)
            .set_max_width(max_side as usize)
            .set_max_height(max_side as usize);
        let mut d = zune_jpeg::JpegDecoder::new_with_options(bytes, options);
        d.decode().map_err(|e| format!("{e:?}")).and_then(|data| {
            let info = d.info().ok_or_else(|| "no header".to_string())?;
            Rgb8Image::new(u32::from(info.width), u32::from(info.height), data)
                .map_err(|e| e.to_string())
        })
    };
    let first = match fast {
        Ok(img) => return Ok(img),
        Err(e) => e,
    };
    let mut d = jpeg_decoder::Decoder::new(std::io::Cursor::new(bytes));
    d.read_info()
        .map_err(|e| JpegError::Corrupt(format!("{first}; {e}")))?;
    let info = d.info().ok_or_else(|| JpegError::Corrupt(first.clone()))?;
    let (w, h) = (u32::from(info.width), u32::from(info.height));
    if w > max_side || h > max_side {
        return Err(JpegError::TooLarge {
            width: w,
            height: h,
            max: max_side,
        });
    }
    let px = d
        .decode()
        .map_err(|e| JpegError::Corrupt(format!("{first}; {e}")))?;
    let data = match info.pixel_format {
        jpeg_decoder::PixelFormat::RGB24 => px,
        jpeg_decoder::PixelFormat::L8 => px.iter().flat_map(|&g| [g, g, g]).collect(),
        jpeg_decoder::PixelFormat::L16 => px
            .chunks_exact(2)
            .flat_map(|g| [g[0], g[0], g[0]])
            .collect(),
        jpeg_decoder::PixelFormat::CMYK32 => px
            .chunks_exact(4)
            .flat_map(|p| {
                // Adobe CMYK JPEGs store inverted values.
                let k = p[3] as u16;
                [p[0], p[1], p[2]].map(|c| ((c as u16 * k) / 255) as u8)
            })
            .collect(),
    };
    Rgb8Image::new(w, h, data).map_err(|e| JpegError::Corrupt(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lund(n: u32) -> Vec<u8> {
        let p = format!(
            "{}/../../../shared/fixtures/images/lund/{n:02}.jpg",
            env!("CARGO_MANIFEST_DIR")
        );
        std::fs::read(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
    }

    #[test]
    fn every_lund_photo_decodes_to_its_size() {
        // The fixture README: 1024×768. Photos 18–29 carry an Adobe APP14
        // segment that the fast decoder rejects.
        for n in 1..=29 {
            let img = decode_rgb(&lund(n), 4096).unwrap_or_else(|e| panic!("lund {n}: {e}"));
            assert_eq!((img.width, img.height), (1024, 768), "lund {n}");
            // A street photo is not one flat colour.
            let first = &img.data[..3];
            assert!(img.data.chunks_exact(3).any(|p| p != first), "lund {n}");
        }
    }

    #[test]
    fn refuses_what_is_not_a_reasonable_jpeg() {
        assert_eq!(decode_rgb(b"GIF89a", 4096), Err(JpegError::NotJpeg));
        let b = lund(1);
        assert!(decode_rgb(&b, 512).is_err(), "over the size limit");
        assert!(
            decode_rgb(&lund(20), 512).is_err(),
            "over the limit on the fallback path too"
        );
        assert!(matches!(
            decode_rgb(b"\xFF\xD8garbage", 4096),
            Err(JpegError::Corrupt(_))
        ));
    }
}
