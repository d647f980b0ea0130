//! A PBF file as a sequence of blobs: each framed and checked, the
//! `OSMHeader` first, then the `OSMData` blocks into one model; blobs of
//! other types are skipped and counted.

use crate::builder::Builder;
use crate::error::{OsmError, Result};
use crate::model::{OsmData, ReadOptions};

use super::blob::{decode_blob, parse_blob_header, MAX_BLOB, MAX_HEADER};
use super::context::{truncated, wire, Ctx, FMT};
use super::header::parse_header_block;
use super::primitives::{parse_primitive_block, Scratch};

/// Reads OSM PBF with default [`ReadOptions`].
pub fn read_pbf(bytes: &[u8]) -> Result<OsmData> {
    read_pbf_with(bytes, &ReadOptions::default())
}

/// Reads OSM PBF.
pub fn read_pbf_with(bytes: &[u8], options: &ReadOptions) -> Result<OsmData> {
    let mut b = Builder::new();
    let mut scratch = Scratch::default();
    let mut inflated = Vec::new();
    let mut pos = 0usize;
    let mut blob_index = 0usize;
    let mut seen_header = false;
    while pos < bytes.len() {
        let blob_start = pos;
        let Some(len_bytes) = bytes.get(pos..pos + 4) else {
            return Err(truncated(pos, "in the 4-byte blob header length"));
        };
        let header_len =
            u32::from_be_bytes([len_bytes[0], len_bytes[1], len_bytes[2], len_bytes[3]]) as usize;
        pos += 4;
        if header_len == 0 || header_len > MAX_HEADER {
            return Err(OsmError::Syntax {
                format: FMT,
                offset: blob_start as u64,
                message: format!("blob header length {header_len} is not plausible (1..=65536)"),
            });
        }
        let Some(header) = bytes.get(pos..pos + header_len) else {
            return Err(truncated(
                pos,
                format!("in a {header_len}-byte blob header"),
            ));
        };
        let (kind, data_size) =
            parse_blob_header(header).map_err(|e| wire(pos, "BlobHeader", &e))?;
        pos += header_len;
        if data_size > MAX_BLOB {
            return Err(OsmError::Syntax {
                format: FMT,
                offset: blob_start as u64,
                message: format!("blob size {data_size} exceeds the 32 MiB limit"),
            });
        }
        let Some(blob) = bytes.get(pos..pos + data_size) else {
            return Err(truncated(pos, format!("in a {data_size}-byte {kind} blob")));
        };
        let ctx = Ctx {
            offset: pos as u64,
            index: blob_index,
        };
        pos += data_size;
        blob_index += 1;
        match kind {
            "OSMHeader" => {
                let data = decode_blob(blob, &ctx, &mut inflated)?;
                parse_header_block(data, &ctx, &mut b)?;
                seen_header = true;
            }
            "OSMData" => {
                if !seen_header {
                    return Err(ctx.invalid(None, "OSMData blob before the OSMHeader blob"));
                }
                let data = decode_blob(blob, &ctx, &mut inflated)?;
                parse_primitive_block(data, &ctx, &mut b, &mut scratch)?;
            }
            _ => b.stats.skipped_elements += 1,
        }
    }
    if !seen_header {
        return Err(truncated(pos, "no OSMHeader blob"));
    }
    Ok(b.finish(options))
}
