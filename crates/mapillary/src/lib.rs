//! Sans-I/O Mapillary client (placeholder crate doc; rewritten at the end).
#![warn(missing_docs)]

pub mod filters;
pub mod graph;
pub mod mvt;
pub mod request;
pub mod tiles;
pub mod time;
pub mod yaml;
