//! A tile that cannot be decoded, or an image feature that cannot be read
//! as a point: each error says which layer, feature or property.

use mapit_core::wire::WireError;

/// A tile that cannot be decoded; each variant says where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MvtError {
    /// The protobuf structure is broken.
    #[error("malformed {what}: {source}")]
    Wire {
        /// Which message (e.g. `layer "image" feature 12`).
        what: String,
        /// The wire-level problem.
        source: WireError,
    },
    /// The bytes are gzip-compressed.
    #[error("the tile is gzip-compressed; decompress it before decoding")]
    Gzip,
    /// The layer violates the MVT spec (missing name, bad version, bad index).
    #[error("layer {layer:?}: {message}")]
    Layer {
        /// Layer name (or `#index` when the name is missing).
        layer: String,
        /// What is wrong.
        message: String,
    },
    /// A feature's geometry commands are invalid.
    #[error("layer {layer:?} feature {feature}: {message}")]
    Geometry {
        /// Layer name.
        layer: String,
        /// Index of the feature in the layer.
        feature: usize,
        /// What is wrong.
        message: String,
    },
    /// An `image` feature lacks a property the image point needs, or has it
    /// with the wrong type.
    #[error("image feature {feature}: property {key:?} {message}")]
    ImageProperty {
        /// Index of the feature in the layer.
        feature: usize,
        /// Property name.
        key: &'static str,
        /// What is wrong (includes the value found).
        message: String,
    },
}
