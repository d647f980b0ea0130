//! A PBF file's framing: each blob is a length-prefixed `BlobHeader` (its
//! type and size) and a `Blob` holding its block raw or zlib-compressed,
//! within the spec's size caps.

use mapit_core::wire::{self as protobuf, Message, WireError};

use crate::error::{OsmError, Result};

use super::context::{wire, Ctx, FMT};

/// The PBF spec caps a BlobHeader at 64 KiB and a Blob at 32 MiB.
pub(super) const MAX_HEADER: usize = 64 * 1024;
pub(super) const MAX_BLOB: usize = 32 * 1024 * 1024;

/// A BlobHeader's `type` and `datasize`.
pub(super) fn parse_blob_header(buf: &[u8]) -> protobuf::WireResult<(&str, usize)> {
    let mut m = Message::new(buf);
    let (mut kind, mut size) = (None, None);
    while let Some((field, v)) = m.next_field()? {
        match field {
            1 => {
                kind = Some(
                    std::str::from_utf8(protobuf::bytes(v)?).map_err(|_| WireError {
                        offset: 0,
                        message: "blob type is not UTF-8",
                    })?,
                )
            }
            3 => size = Some(protobuf::varint(v)?),
            _ => {}
        }
    }
    match (kind, size) {
        (Some(k), Some(s)) => Ok((k, usize::try_from(s).unwrap_or(usize::MAX))),
        _ => Err(WireError {
            offset: buf.len(),
            message: "BlobHeader lacks type or datasize",
        }),
    }
}

/// The decoded block bytes: `blob`'s raw data, or its zlib data inflated
/// into `buf` (reused across blobs to avoid fresh allocations).
pub(super) fn decode_blob<'a>(blob: &'a [u8], ctx: &Ctx, buf: &'a mut Vec<u8>) -> Result<&'a [u8]> {
    let mut m = Message::new(blob);
    let (mut raw, mut raw_size, mut zlib, mut other) = (None, None, None, None);
    while let Some((field, v)) = m
        .next_field()
        .map_err(|e| wire(ctx.offset as usize, "Blob", &e))?
    {
        let as_bytes = |v| protobuf::bytes(v).map_err(|e| wire(ctx.offset as usize, "Blob", &e));
        match field {
            1 => raw = Some(as_bytes(v)?),
            2 => {
                raw_size =
                    Some(protobuf::varint(v).map_err(|e| wire(ctx.offset as usize, "Blob", &e))?)
            }
            3 => zlib = Some(as_bytes(v)?),
            4 => other = Some("lzma"),
            5 => other = Some("bzip2"),
            6 => other = Some("lz4"),
            7 => other = Some("zstd"),
            _ => {}
        }
    }
    if let Some(raw) = raw {
        return Ok(raw);
    }
    if let Some(z) = zlib {
        match raw_size {
            Some(size) => {
                let size = usize::try_from(size).unwrap_or(usize::MAX);
                if size > MAX_BLOB {
                    return Err(
                        ctx.invalid(None, format!("raw_size {size} exceeds the 32 MiB limit"))
                    );
                }
                buf.clear();
                buf.resize(size, 0);
                match miniz_oxide::inflate::decompress_slice_iter_to_slice(
                    buf,
                    std::iter::once(z),
                    true,
                    false,
                ) {
                    Ok(n) if n == size => {}
                    Ok(n) => {
                        return Err(ctx.invalid(
                            None,
                            format!("zlib data inflated to {n} bytes, raw_size says {size}"),
                        ))
                    }
                    Err(status) => {
                        return Err(ctx.invalid(None, format!("bad zlib data ({status:?})")));
                    }
                }
            }
            None => {
                *buf = miniz_oxide::inflate::decompress_to_vec_zlib_with_limit(z, MAX_BLOB)
                    .map_err(|e| ctx.invalid(None, format!("bad zlib data ({:?})", e.status)))?;
            }
        }
        return Ok(buf);
    }
    match other {
        Some(name) => Err(OsmError::Unsupported {
            format: FMT,
            offset: ctx.offset,
            message: format!("{name}-compressed blob (only raw and zlib are supported)"),
        }),
        None => Err(ctx.invalid(None, "blob without data")),
    }
}

/// Whether `bytes` starts like an OSM PBF file: a plausible big-endian
/// BlobHeader length, then field 1 (`type`) = `"OSMHeader"`.
pub(crate) fn looks_like_pbf(bytes: &[u8]) -> bool {
    let Some(len) = bytes.get(..4) else {
        return false;
    };
    let len = u32::from_be_bytes([len[0], len[1], len[2], len[3]]) as usize;
    (1..=MAX_HEADER).contains(&len)
        && bytes.get(4..6) == Some(&[0x0a, 9][..])
        && bytes.get(6..15) == Some(&b"OSMHeader"[..])
}
