//! Typed errors for every reader.
//!
//! Bad input is an ordinary outcome for a reader that takes bytes from the
//! network or disk, so every failure is a value, never a panic. Each error
//! says where it happened: the element (`way 123`) when one is known, and the
//! byte offset in the input when one is known, so a broken download can be
//! diagnosed from the message alone.

use std::fmt;

use crate::model::MemberType;

/// The input formats this crate reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// OSM XML: OSM API 0.6 `/map` answers and Overpass XML.
    OsmXml,
    /// Overpass JSON (and OSM API 0.6 `map.json`, same shape).
    OverpassJson,
    /// OSM PBF.
    Pbf,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::OsmXml => "OSM XML",
            Format::OverpassJson => "OSM JSON",
            Format::Pbf => "OSM PBF",
        })
    }
}

/// Where in the input an error happened.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Location {
    /// The element being read, if its kind and id were known.
    pub element: Option<(MemberType, i64)>,
    /// Byte offset in the input (for PBF: of the enclosing blob), if known.
    pub offset: Option<u64>,
}

impl Location {
    pub(crate) fn at(offset: u64) -> Self {
        Location {
            element: None,
            offset: Some(offset),
        }
    }

    pub(crate) fn element(kind: MemberType, id: i64, offset: Option<u64>) -> Self {
        Location {
            element: Some((kind, id)),
            offset,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.element, self.offset) {
            (Some((k, id)), Some(o)) => write!(f, "{k} {id} at byte {o}"),
            (Some((k, id)), None) => write!(f, "{k} {id}"),
            (None, Some(o)) => write!(f, "byte {o}"),
            (None, None) => f.write_str("unknown position"),
        }
    }
}

/// Why a reader rejected its input.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum OsmError {
    /// The bytes are not well-formed XML/JSON/protobuf.
    #[error("{format} syntax error at byte {offset}: {message}")]
    Syntax {
        /// Input format.
        format: Format,
        /// Byte offset of the problem.
        offset: u64,
        /// What is wrong.
        message: String,
    },
    /// The input ends in the middle of something.
    #[error("{format} input is truncated at byte {offset}: {message}")]
    Truncated {
        /// Input format.
        format: Format,
        /// Where the input ended (or where the unfinished part started).
        offset: u64,
        /// What was left unfinished.
        message: String,
    },
    /// Well-formed, but not valid OSM data (bad id, coordinate, reference…).
    #[error("invalid {format} data: {location}: {message}")]
    Invalid {
        /// Input format.
        format: Format,
        /// The element and/or offset.
        location: Location,
        /// What is wrong.
        message: String,
    },
    /// The input uses something this crate does not implement (a PBF
    /// compression other than zlib, a required PBF feature, …).
    #[error("unsupported {format} input at byte {offset}: {message}")]
    Unsupported {
        /// Input format.
        format: Format,
        /// Byte offset of the unsupported part.
        offset: u64,
        /// What is unsupported.
        message: String,
    },
    /// Overpass answered with a runtime-error remark instead of (complete)
    /// data, e.g. a query timeout. The text is the remark.
    #[error("Overpass API returned an error instead of data: {0}")]
    OverpassRemark(String),
    /// The bytes look like none of the supported formats.
    #[error("unrecognised input: not OSM XML, OSM JSON or OSM PBF ({0})")]
    UnknownFormat(String),
}

impl OsmError {
    /// The byte offset the error refers to, if any.
    pub fn offset(&self) -> Option<u64> {
        match self {
            OsmError::Syntax { offset, .. }
            | OsmError::Truncated { offset, .. }
            | OsmError::Unsupported { offset, .. } => Some(*offset),
            OsmError::Invalid { location, .. } => location.offset,
            OsmError::OverpassRemark(_) | OsmError::UnknownFormat(_) => None,
        }
    }

    /// The element the error refers to, if known.
    pub fn element(&self) -> Option<(MemberType, i64)> {
        match self {
            OsmError::Invalid { location, .. } => location.element,
            _ => None,
        }
    }

    pub(crate) fn invalid(format: Format, location: Location, message: impl Into<String>) -> Self {
        OsmError::Invalid {
            format,
            location,
            message: message.into(),
        }
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = OsmError> = std::result::Result<T, E>;

/// A short printable preview of the first bytes, for [`OsmError::UnknownFormat`].
pub(crate) fn preview(bytes: &[u8]) -> String {
    if bytes.is_empty() {
        return "the input is empty".to_owned();
    }
    let head = &bytes[..bytes.len().min(16)];
    let hex: Vec<String> = head.iter().map(|b| format!("{b:02x}")).collect();
    format!("it starts with bytes {}", hex.join(" "))
}
