//! Dataset statistics, as the paper's tables report them.
//!
//! - [`coverage::union_area`]: the area covered by a dataset, MIA's way —
//!   the union of discs of radius 112 m around every image — computed
//!   exactly (boundary arcs and Green's theorem), not by summing discs or
//!   counting raster cells.
//! - [`classes::ClassStats`]: per-class pixel frequencies over the
//!   observable area of the BEV masks, and the class weights they imply.
//! - [`histogram::Histogram`]: counts by key (camera models, capture years).
//!
//! The `mapit stats` command reads a dataset and feeds these; nothing here
//! does I/O.
#![warn(missing_docs)]

pub mod classes;
pub mod coverage;
pub mod histogram;
