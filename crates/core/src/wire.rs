//! The protobuf wire-format reader used by OSM PBF and Mapillary vector tiles.
//!
//! Both formats have small, stable schemas, so a few dozen lines that walk
//! `(field number, value)` pairs replace a code generator and keep every crate
//! light enough for wasm. [`Message`] yields the fields of one message in
//! order; the free functions interpret one [`Value`] as the type the schema
//! says it has (a varint, packed varints, delta-coded `sint64`, bytes,
//! `float`, `double`). Every read is bounds-checked and reports the offset
//! where the message broke; nothing here can panic on bad bytes.
//!
//! ```
//! use mapit_core::wire::{self, Message};
//! // field 1 = varint 150, field 2 = bytes "hi"
//! let buf = [0x08, 0x96, 0x01, 0x12, 0x02, b'h', b'i'];
//! let mut m = Message::new(&buf);
//! let (field, value) = m.next_field().unwrap().unwrap();
//! assert_eq!((field, wire::varint(value).unwrap()), (1, 150));
//! let (field, value) = m.next_field().unwrap().unwrap();
//! assert_eq!((field, wire::bytes(value).unwrap()), (2, &b"hi"[..]));
//! assert!(m.next_field().unwrap().is_none());
//! ```

use std::fmt;

/// A wire-format problem at `offset` (relative to the message being read).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireError {
    /// Byte offset inside the message where the problem was found.
    pub offset: usize,
    /// What went wrong.
    pub message: &'static str,
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at offset {}", self.message, self.offset)
    }
}

impl std::error::Error for WireError {}

/// The result of a wire-format read.
pub type WireResult<T> = Result<T, WireError>;

/// One field value, as the wire type carries it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Value<'a> {
    /// Wire type 0: `int32`, `int64`, `uint*`, `sint*` (zigzag), `bool`, `enum`.
    Varint(u64),
    /// Wire type 1: `fixed64`, `sfixed64`, `double` (little-endian bits).
    Fixed64(u64),
    /// Wire type 2: strings, bytes, sub-messages and packed repeated fields.
    Bytes(&'a [u8]),
    /// Wire type 5: `fixed32`, `sfixed32`, `float` (little-endian bits).
    Fixed32(u32),
}

/// Reads the fields of one message in order.
#[derive(Debug, Clone)]
pub struct Message<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Message<'a> {
    /// A reader positioned at the start of `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Message { buf, pos: 0 }
    }

    /// The current byte offset inside the message.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Whether every byte has been read.
    pub fn is_at_end(&self) -> bool {
        self.pos >= self.buf.len()
    }

    fn err<T>(&self, message: &'static str) -> WireResult<T> {
        Err(WireError {
            offset: self.pos,
            message,
        })
    }

    /// Reads one base-128 varint (at most 10 bytes).
    pub fn read_varint(&mut self) -> WireResult<u64> {
        let mut value = 0u64;
        for shift in (0..64).step_by(7) {
            let Some(&b) = self.buf.get(self.pos) else {
                return self.err("truncated varint");
            };
            self.pos += 1;
            value |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(value);
            }
        }
        self.err("varint longer than 10 bytes")
    }

    fn take(&mut self, n: usize) -> WireResult<&'a [u8]> {
        let end = match self.pos.checked_add(n) {
            Some(end) if end <= self.buf.len() => end,
            _ => return self.err("field length runs past the end of the message"),
        };
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    /// The next field as `(field number, value)`, or `None` at the end of the
    /// message. Groups (wire types 3 and 4, deprecated) are rejected.
    pub fn next_field(&mut self) -> WireResult<Option<(u32, Value<'a>)>> {
        if self.pos >= self.buf.len() {
            return Ok(None);
        }
        let key = self.read_varint()?;
        let field = key >> 3;
        if field == 0 || field > u64::from(u32::MAX >> 3) {
            return self.err("invalid field number");
        }
        let value = match key & 7 {
            0 => Value::Varint(self.read_varint()?),
            1 => {
                let b = self.take(8)?;
                let mut a = [0u8; 8];
                a.copy_from_slice(b);
                Value::Fixed64(u64::from_le_bytes(a))
            }
            2 => {
                let len = self.read_varint()?;
                let len = usize::try_from(len).unwrap_or(usize::MAX);
                Value::Bytes(self.take(len)?)
            }
            5 => {
                let b = self.take(4)?;
                let mut a = [0u8; 4];
                a.copy_from_slice(b);
                Value::Fixed32(u32::from_le_bytes(a))
            }
            _ => return self.err("unsupported wire type (groups are not supported)"),
        };
        Ok(Some((field as u32, value)))
    }
}

/// Decodes a zigzag-encoded `sint64` (or `sint32`, widened).
pub const fn zigzag(v: u64) -> i64 {
    ((v >> 1) as i64) ^ -((v & 1) as i64)
}

/// Calls `f` with each value of a repeated varint field, whether packed (one
/// length-delimited run) or not (one varint per occurrence).
pub fn for_each_varint(value: Value<'_>, mut f: impl FnMut(u64)) -> WireResult<()> {
    match value {
        Value::Varint(v) => {
            f(v);
            Ok(())
        }
        Value::Bytes(b) => {
            let mut m = Message::new(b);
            while !m.is_at_end() {
                f(m.read_varint()?);
            }
            Ok(())
        }
        _ => Err(WireError {
            offset: 0,
            message: "expected a varint or packed varints",
        }),
    }
}

/// Appends the values of a repeated varint field (packed or not).
pub fn push_varints(value: Value<'_>, out: &mut Vec<u64>) -> WireResult<()> {
    if let Value::Bytes(b) = value {
        // A packed run holds at least one byte per value.
        out.reserve(b.len() / 2);
    }
    for_each_varint(value, |v| out.push(v))
}

/// Appends a repeated `sint64` that is delta-coded (as OSM PBF codes ids,
/// refs and coordinates), continuing the running sum from `out`'s last value.
pub fn push_delta_sint64(value: Value<'_>, out: &mut Vec<i64>) -> WireResult<()> {
    if let Value::Bytes(b) = value {
        out.reserve(b.len() / 2);
    }
    let mut acc = out.last().copied().unwrap_or(0);
    for_each_varint(value, |v| {
        acc = acc.wrapping_add(zigzag(v));
        out.push(acc);
    })
}

/// A length-delimited field as bytes.
pub fn bytes(value: Value<'_>) -> WireResult<&[u8]> {
    match value {
        Value::Bytes(b) => Ok(b),
        _ => Err(WireError {
            offset: 0,
            message: "expected a length-delimited field",
        }),
    }
}

/// A length-delimited field as UTF-8 text.
pub fn string(value: Value<'_>) -> WireResult<&str> {
    std::str::from_utf8(bytes(value)?).map_err(|e| WireError {
        offset: e.valid_up_to(),
        message: "string field is not valid UTF-8",
    })
}

/// A varint field.
pub fn varint(value: Value<'_>) -> WireResult<u64> {
    match value {
        Value::Varint(v) => Ok(v),
        _ => Err(WireError {
            offset: 0,
            message: "expected a varint field",
        }),
    }
}

/// A `float` field (wire type 5).
pub fn float(value: Value<'_>) -> WireResult<f32> {
    match value {
        Value::Fixed32(v) => Ok(f32::from_bits(v)),
        _ => Err(WireError {
            offset: 0,
            message: "expected a 32-bit (float) field",
        }),
    }
}

/// A `double` field (wire type 1).
pub fn double(value: Value<'_>) -> WireResult<f64> {
    match value {
        Value::Fixed64(v) => Ok(f64::from_bits(v)),
        _ => Err(WireError {
            offset: 0,
            message: "expected a 64-bit (double) field",
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_fields() {
        // field 1 varint 150, field 2 bytes "hi", field 3 packed [1, 300]
        let buf = [
            0x08, 0x96, 0x01, 0x12, 0x02, b'h', b'i', 0x1a, 0x03, 0x01, 0xac, 0x02,
        ];
        let mut m = Message::new(&buf);
        let (f, v) = m.next_field().unwrap().unwrap();
        assert_eq!((f, varint(v).unwrap()), (1, 150));
        let (f, v) = m.next_field().unwrap().unwrap();
        assert_eq!((f, bytes(v).unwrap()), (2, &b"hi"[..]));
        let (f, v) = m.next_field().unwrap().unwrap();
        let mut out = Vec::new();
        push_varints(v, &mut out).unwrap();
        assert_eq!((f, out), (3, vec![1, 300]));
        assert!(m.next_field().unwrap().is_none());
        assert!(m.is_at_end());
    }

    #[test]
    fn fixed_width_fields() {
        // field 1 float 1.5 (0x3fc00000), field 2 double -2.25
        let mut buf = vec![0x0d];
        buf.extend_from_slice(&1.5f32.to_le_bytes());
        buf.push(0x11);
        buf.extend_from_slice(&(-2.25f64).to_le_bytes());
        let mut m = Message::new(&buf);
        let (f, v) = m.next_field().unwrap().unwrap();
        assert_eq!((f, float(v).unwrap()), (1, 1.5));
        let (f, v) = m.next_field().unwrap().unwrap();
        assert_eq!((f, double(v).unwrap()), (2, -2.25));
        assert!(float(Value::Varint(1)).is_err());
        assert!(double(Value::Fixed32(1)).is_err());
    }

    #[test]
    fn zigzag_and_deltas() {
        assert_eq!(zigzag(0), 0);
        assert_eq!(zigzag(1), -1);
        assert_eq!(zigzag(2), 1);
        assert_eq!(zigzag(u64::MAX), i64::MIN);
        let packed = [0x04, 0x03, 0x04]; // +2, -2, +2
        let mut out = Vec::new();
        push_delta_sint64(Value::Bytes(&packed), &mut out).unwrap();
        assert_eq!(out, vec![2, 0, 2]);
    }

    #[test]
    fn truncation_is_an_error() {
        for buf in [
            &[0x08][..],
            &[0x08, 0x96],
            &[0x12, 0x05, 1],
            &[0x0b],
            &[0x0d, 1],
        ] {
            let mut m = Message::new(buf);
            assert!(m.next_field().is_err(), "{buf:?}");
        }
        assert!(string(Value::Bytes(&[0xff])).is_err());
    }
}
