//! The plain pixel buffer that the crate's operations take and give
//! (rather than an `image` crate type), checked against its size.

use crate::error::PhotoError;

/// An 8-bit, 3-channel image, row-major, interleaved (RGB or BGR: every
/// operation here is per channel).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rgb8Image {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `width·height·3` bytes.
    pub data: Vec<u8>,
}

impl Rgb8Image {
    /// An image from its bytes, checked against its size.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self, PhotoError> {
        let img = Rgb8Image {
            width,
            height,
            data,
        };
        img.check()?;
        Ok(img)
    }

    /// Checks that the buffer holds exactly `width·height·3` bytes (the
    /// fields are public, so an image can be built without [`Rgb8Image::new`]).
    pub fn check(&self) -> Result<(), PhotoError> {
        if self.data.len() as u64 != u64::from(self.width) * u64::from(self.height) * 3 {
            return Err(PhotoError::Buffer {
                len: self.data.len(),
                width: self.width,
                height: self.height,
            });
        }
        Ok(())
    }
}
