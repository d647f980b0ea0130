//! The `OSMHeader` block: the extract's bounding box, and the features a
//! reader must implement to read the file at all.

use mapit_core::wire::{self as protobuf, zigzag, Message};

use crate::builder::Builder;
use crate::error::{OsmError, Result};
use crate::model::{Bounds, LatLon};

use super::context::{Ctx, FMT};

/// Required features this reader implements.
const SUPPORTED_FEATURES: &[&str] = &["OsmSchema-V0.6", "DenseNodes"];

/// The `OSMHeader` block: the bounding box, and the required features,
/// refused when this reader lacks one.
pub(super) fn parse_header_block(data: &[u8], ctx: &Ctx, b: &mut Builder) -> Result<()> {
    let mut m = Message::new(data);
    while let Some((field, v)) = m
        .next_field()
        .map_err(|e| ctx.wire(None, "HeaderBlock", &e))?
    {
        match field {
            1 => {
                let bbox = protobuf::bytes(v).map_err(|e| ctx.wire(None, "HeaderBlock", &e))?;
                let mut bm = Message::new(bbox);
                let mut v4 = [0i64; 4]; // left, right, top, bottom
                while let Some((f, v)) = bm
                    .next_field()
                    .map_err(|e| ctx.wire(None, "HeaderBBox", &e))?
                {
                    if (1..=4).contains(&f) {
                        let x =
                            protobuf::varint(v).map_err(|e| ctx.wire(None, "HeaderBBox", &e))?;
                        v4[f as usize - 1] = zigzag(x);
                    }
                }
                let deg = |n: i64| n as f64 / 1e9;
                let bounds = Bounds {
                    min: LatLon::new(deg(v4[3]), deg(v4[0])),
                    max: LatLon::new(deg(v4[2]), deg(v4[1])),
                };
                if !bounds.min.is_valid() || !bounds.max.is_valid() {
                    return Err(ctx.invalid(None, "header bbox out of range"));
                }
                b.bounds = Some(bounds);
            }
            4 => {
                let f = protobuf::bytes(v).map_err(|e| ctx.wire(None, "HeaderBlock", &e))?;
                let f = String::from_utf8_lossy(f);
                if !SUPPORTED_FEATURES.contains(&f.as_ref()) {
                    return Err(OsmError::Unsupported {
                        format: FMT,
                        offset: ctx.offset,
                        message: format!("required feature {f:?}"),
                    });
                }
            }
            _ => {}
        }
    }
    Ok(())
}
