//! The crate's one error type, shared by decoding, orientation and
//! resampling.

/// Why a photo could not be decoded or an image operation refused its input.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
pub enum PhotoError {
    /// Neither a JPEG SOI marker nor a PNG signature.
    #[error("not a JPEG or PNG file")]
    NotAnImage,
    /// A format this build leaves out (PNG without the `png` feature).
    #[error("{0} files are not supported in this build")]
    Unsupported(&'static str),
    /// The header claims a size over the limit.
    #[error("{format} of {width}×{height} is larger than {max} px on a side")]
    TooLarge {
        /// `"JPEG"` or `"PNG"`.
        format: &'static str,
        /// Claimed width.
        width: u32,
        /// Claimed height.
        height: u32,
        /// The limit.
        max: u32,
    },
    /// The decoder refused the data.
    #[error("{format} does not decode: {message}")]
    Corrupt {
        /// `"JPEG"` or `"PNG"`.
        format: &'static str,
        /// The decoder's reason.
        message: String,
    },
    /// A pixel buffer whose length does not match its size.
    #[error("image buffer of {len} bytes does not hold {width}×{height}×3")]
    Buffer {
        /// Bytes given.
        len: usize,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// Sampling maps whose lengths do not match the map's size.
    #[error("sampling map {width}×{height} has {len_x} x and {len_y} y entries")]
    Map {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// `map_x.len()`.
        len_x: usize,
        /// `map_y.len()`.
        len_y: usize,
    },
}
