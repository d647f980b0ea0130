//! The names `dump.json` uses, shared by the reader and the writer so that
//! both speak the same format.

/// The key of a sequence's views.
pub const VIEWS: &str = "views";
/// The key of a sequence's cameras.
pub const CAMERAS: &str = "cameras";
/// The key of a view's rank among its sequence's keyframes.
pub const INDEX: &str = "index";
/// The camera model MIA's data module accepts.
pub const PINHOLE: &str = "PINHOLE";
