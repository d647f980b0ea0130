//! Decoding photos into RGB8 for the model.

use std::path::Path;

use anyhow::{bail, Context, Result};

/// A decoded image: `width × height` RGB8, row-major.
pub struct Rgb8 {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width·height·3` bytes.
    pub data: Vec<u8>,
}

/// Decodes a JPEG or PNG file (sniffed from its first bytes), naming the
/// file in any error.
pub fn decode(path: &Path) -> Result<Rgb8> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    decode_bytes(&bytes).with_context(|| format!("{} does not decode as an image", path.display()))
}

/// Decodes JPEG or PNG bytes.
pub fn decode_bytes(bytes: &[u8]) -> Result<Rgb8> {
    if bytes.starts_with(&[0xFF, 0xD8]) {
        let img = mapit_mapillary::jpeg::decode_rgb(bytes, 16_384)?;
        Ok(Rgb8 {
            width: img.width as usize,
            height: img.height as usize,
            data: img.data,
        })
    } else if bytes.starts_with(b"\x89PNG") {
        let mut d = png::Decoder::new(std::io::Cursor::new(bytes));
        d.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = d.read_info().map_err(|e| anyhow::anyhow!("PNG: {e}"))?;
        let mut buf = vec![
            0;
            reader
                .output_buffer_size()
                .context("PNG: image too large")?
        ];
        let frame = reader
            .next_frame(&mut buf)
            .map_err(|e| anyhow::anyhow!("PNG: {e}"))?;
        let (width, height) = (frame.width as usize, frame.height as usize);
        let px = &buf[..frame.buffer_size()];
        let data: Vec<u8> = match frame.color_type {
            png::ColorType::Rgb => px.to_vec(),
            png::ColorType::Rgba => px
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect(),
            png::ColorType::Grayscale => px.iter().flat_map(|&g| [g, g, g]).collect(),
            png::ColorType::GrayscaleAlpha => px
                .chunks_exact(2)
                .flat_map(|p| [p[0], p[0], p[0]])
                .collect(),
            other => bail!("PNG: unsupported colour type {other:?}"),
        };
        Ok(Rgb8 {
            width,
            height,
            data,
        })
    } else {
        bail!("not a JPEG or PNG file")
    }
}
