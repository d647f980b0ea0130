//! Domain types shared by every mapit crate.
//!
//! mapit turns OpenStreetMap data and street-level photos into bird's-eye-view
//! (BEV) training pairs. This crate holds the vocabulary the other crates
//! speak, and does no I/O at all, so it builds unchanged for native targets and
//! for `wasm32-unknown-unknown`:
//!
//! - [`Pose`]: where a camera stands and which way it looks (degrees clockwise
//!   from north).
//! - [`BevClass`]: the nine semantic channels in MIA's order, the six that the
//!   Mapper model predicts, and the one [palette](BevClass::color) every mask
//!   drawing uses.
//! - [`LocalFrame`]: a local east-north tangent plane on the WGS84 ellipsoid, the
//!   metric space in which geometry is rendered; [`utm`] for the projection MIA
//!   uses to size its crops.
//! - [`BevMask`]: a 224×224×9 boolean mask, and [`npy`] to write it (and the
//!   visibility mask) in NumPy's `.npy` format.
//! - [`metrics`]: MIA's per-class IoU over the observable area, for
//!   `mapit eval` and the browser app alike.
//! - [`wire`]: the protobuf wire-format reader used by OSM PBF and Mapillary
//!   vector tiles.
//! - [`time`]: UTC calendar arithmetic (capture times, dates on the site);
//!   [`url`]: percent-encoding of query values and form bodies. Every client
//!   (data engine, browser app) encodes and dates the same way because there
//!   is one copy of each.
//! - [`fnv`]: the one stable digest (FNV-1a) for fingerprints and names
//!   that must not change between runs or machines.
//! - [`zip`]: the ZIP reader behind PyTorch checkpoints (`mapit-mapper`) and
//!   NumPy's `.npz` masks (`mapit-dataset`); deflate through miniz_oxide,
//!   the one dependency beyond serde and thiserror.
#![warn(missing_docs)]

pub mod class;
pub mod fnv;
pub mod geo;
pub mod mask;
pub mod metrics;
pub mod npy;
pub mod pose;
pub mod time;
pub mod url;
pub mod utm;
pub mod wire;
pub mod zip;

pub use class::BevClass;
pub use geo::{LatLon, LocalFrame};
pub use mask::{BevMask, VisibilityMask};
pub use pose::Pose;
