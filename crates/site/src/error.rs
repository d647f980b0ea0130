//! What can go wrong making the site's bytes from a dataset's: one error
//! type for the pictures and pages, apart from publishing's
//! ([`crate::publish::PublishError`]), which names the files.

/// What can go wrong turning a dataset's bytes into a site. None of these
/// names a file: the caller knows which file it passed in and says so.
#[derive(Debug, thiserror::Error)]
pub enum SiteError {
    /// A JPEG that does not decode.
    #[error("JPEG does not decode: {0}")]
    JpegDecode(String),
    /// A picture whose size cannot be right (zero, or data of the wrong
    /// length).
    #[error("image of {width}×{height} pixels with {bytes} bytes of RGB data")]
    ImageSize {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// Bytes of pixel data.
        bytes: usize,
    },
    /// The JPEG encoder refused the picture.
    #[error("JPEG encoding failed: {0}")]
    JpegEncode(String),
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    PngEncode(String),
    /// A mask of the wrong size for its picture.
    #[error("mask: {0}")]
    Mask(String),
    /// The resampler refused the picture.
    #[error("resampling failed: {0}")]
    Resample(#[from] mapit_photo::PhotoError),
}
