//! OSM PBF reader.
//!
//! City extracts ship as PBF: a sequence of length-prefixed blobs
//! (`BlobHeader` + `Blob`, raw or zlib), an `OSMHeader` block first, then
//! `OSMData` primitive blocks with a string table and groups of nodes,
//! DenseNodes, ways and relations, all delta-coded. This module decodes that
//! schema by hand on top of [`mapit_core::wire`], into the common model.
//!
//! One module per job, each using only those listed after it: `reader`
//! (the file as a sequence of blobs), `blob` (a blob's framing and
//! decompression), `header` (the `OSMHeader` block), `primitives` (the
//! `OSMData` blocks' nodes, dense nodes, ways and relations), `block` (a
//! block's string table and coordinate scaling) and `context` (where in
//! the file an error is).

mod blob;
mod block;
mod context;
mod header;
mod primitives;
mod reader;

pub(crate) use blob::looks_like_pbf;
pub use reader::{read_pbf, read_pbf_with};
