//! Reading a photo file for the model: mapit-photo decodes it (JPEG or PNG)
//! and turns it upright by its EXIF Orientation; this names the file in any
//! error.

use std::path::Path;

use anyhow::{Context, Result};

/// Largest photo side accepted, pixels (a 200-megapixel phone photo is
/// 16,320 px wide).
const MAX_SIDE: u32 = 16_384;

/// Decodes a JPEG or PNG file (sniffed from its first bytes), upright.
pub fn decode(path: &Path) -> Result<mapit_photo::Photo> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    mapit_photo::decode(&bytes, MAX_SIDE)
        .with_context(|| format!("{} does not decode as an image", path.display()))
}
