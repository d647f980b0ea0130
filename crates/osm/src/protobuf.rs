//! A minimal protobuf wire-format reader.
//!
//! The OSM PBF schema is small and stable, so a few dozen lines that walk
//! `(field, wire type, value)` triples replace a codegen dependency and keep
//! the crate light for wasm. Every read is bounds-checked and reports the
//! offset where the message broke; nothing here can panic on bad bytes.

/// A wire-format problem at `offset` (relative to the message being read).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct WireError {
    pub offset: usize,
    pub message: &'static str,
}

pub(crate) type WireResult<T> = Result<T, WireError>;

/// One field value. OSM PBF uses no fixed-width fields, but they are
/// decoded so unknown fields of those types can be skipped.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Value<'a> {
    Varint(u64),
    #[allow(dead_code)]
    Fixed64(u64),
    Bytes(&'a [u8]),
    #[allow(dead_code)]
    Fixed32(u32),
}

/// Reads fields of one message in order.
pub(crate) struct Message<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Message<'a> {
    pub fn new(buf: &'a [u8]) -> Self {
        Message { buf, pos: 0 }
    }

    fn err<T>(&self, message: &'static str) -> WireResult<T> {
        Err(WireError {
            offset: self.pos,
            message,
        })
    }

    fn varint(&mut self) -> WireResult<u64> {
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

    /// The next field, or `None` at the end of the message.
    pub fn next_field(&mut self) -> WireResult<Option<(u32, Value<'a>)>> {
        if self.pos >= self.buf.len() {
            return Ok(None);
        }
        let key = self.varint()?;
        let field = key >> 3;
        if field == 0 || field > u64::from(u32::MAX >> 3) {
            return self.err("invalid field number");
        }
        let value = match key & 7 {
            0 => Value::Varint(self.varint()?),
            1 => {
                let b = self.take(8)?;
                Value::Fixed64(u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
            }
            2 => {
                let len = self.varint()?;
                let len = usize::try_from(len).unwrap_or(usize::MAX);
                Value::Bytes(self.take(len)?)
            }
            5 => {
                let b = self.take(4)?;
                Value::Fixed32(u32::from_le_bytes(b.try_into().unwrap_or([0; 4])))
            }
            _ => return self.err("unsupported wire type (groups are not used by OSM PBF)"),
        };
        Ok(Some((field as u32, value)))
    }
}

/// Decodes zigzag-encoded `sint64`.
pub(crate) const fn zigzag(v: u64) -> i64 {
    ((v >> 1) as i64) ^ -((v & 1) as i64)
}

/// Calls `f` with each value of a repeated varint field, whether packed (one
/// length-delimited run) or not (one varint per occurrence).
pub(crate) fn for_each_varint(value: Value<'_>, mut f: impl FnMut(u64)) -> WireResult<()> {
    match value {
        Value::Varint(v) => {
            f(v);
            Ok(())
        }
        Value::Bytes(b) => {
            let mut m = Message::new(b);
            while m.pos < b.len() {
                f(m.varint()?);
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
pub(crate) fn push_varints(value: Value<'_>, out: &mut Vec<u64>) -> WireResult<()> {
    if let Value::Bytes(b) = value {
        // A packed run holds at least one byte per value.
        out.reserve(b.len() / 2);
    }
    for_each_varint(value, |v| out.push(v))
}

/// Appends a repeated `sint64` that is delta-coded (as OSM PBF codes ids,
/// refs and coordinates), continuing the running sum from `out`'s last value.
pub(crate) fn push_delta_sint64(value: Value<'_>, out: &mut Vec<i64>) -> WireResult<()> {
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
pub(crate) fn bytes<'a>(value: Value<'a>) -> WireResult<&'a [u8]> {
    match value {
        Value::Bytes(b) => Ok(b),
        _ => Err(WireError {
            offset: 0,
            message: "expected a length-delimited field",
        }),
    }
}

/// A varint field.
pub(crate) fn varint(value: Value<'_>) -> WireResult<u64> {
    match value {
        Value::Varint(v) => Ok(v),
        _ => Err(WireError {
            offset: 0,
            message: "expected a varint field",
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
        for buf in [&[0x08][..], &[0x08, 0x96], &[0x12, 0x05, 1], &[0x0b]] {
            let mut m = Message::new(buf);
            assert!(m.next_field().is_err(), "{buf:?}");
        }
    }
}
