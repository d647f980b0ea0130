//! Where in a PBF file an error is: file offsets for the framing, the
//! blob (its offset and index) for what is inside a decompressed block.

use mapit_core::wire::WireError;

use crate::error::{Format, Location, OsmError};
use crate::model::MemberType;

/// Every error of this reader names the PBF format.
pub(super) const FMT: Format = Format::Pbf;

/// The file ends (at `offset`) where more was promised.
pub(super) fn truncated(offset: usize, message: impl Into<String>) -> OsmError {
    OsmError::Truncated {
        format: FMT,
        offset: offset as u64,
        message: message.into(),
    }
}

/// A wire error in the file's own framing, `base` being the offset of
/// the message it is in.
pub(super) fn wire(base: usize, what: &str, e: &WireError) -> OsmError {
    OsmError::Syntax {
        format: FMT,
        offset: (base + e.offset) as u64,
        message: format!("in {what}: {}", e.message),
    }
}

/// Which blob is being decoded, for errors.
pub(super) struct Ctx {
    /// File offset of the blob body.
    pub(super) offset: u64,
    /// Position of the blob in the file, from 0.
    pub(super) index: usize,
}

impl Ctx {
    /// A message that decodes but whose content is wrong, in this blob.
    pub(super) fn invalid(
        &self,
        element: Option<(MemberType, i64)>,
        msg: impl std::fmt::Display,
    ) -> OsmError {
        OsmError::invalid(
            FMT,
            Location {
                element,
                offset: Some(self.offset),
            },
            format!("{msg} (blob #{})", self.index),
        )
    }

    /// A wire error inside decompressed block data (its offset is not a file
    /// offset, so it goes into the message).
    pub(super) fn wire(
        &self,
        element: Option<(MemberType, i64)>,
        what: &str,
        e: &WireError,
    ) -> OsmError {
        self.invalid(
            element,
            format!(
                "malformed {what}: {} at offset {} of the message",
                e.message, e.offset
            ),
        )
    }
}
