//! The Thrift compact protocol, just enough of it for Parquet metadata.
//!
//! Parquet serialises its footer (`FileMetaData`) and every page header with
//! Thrift's compact protocol. Pulling in a Thrift runtime and generated code
//! for the ~40 structs of `parquet.thrift` would dwarf the rest of this crate,
//! and we only ever *write* a handful of fields, so the writer here is a
//! streaming [`Encoder`] driven by hand with the field ids of
//! `parquet.thrift`.
//!
//! Reading is the other way round: files from other writers (pyarrow) carry
//! many fields we do not care about (statistics, encoding stats, size
//! statistics, column orders…). Rather than teaching a typed decoder to skip
//! each of them, [`decode_struct`] parses any compact-protocol struct into a
//! small generic [`Value`] tree, and the Parquet reader picks the fields it
//! knows by id. Unknown fields are then skipped for free.
//!
//! The decoder treats its input as hostile: every length is checked against
//! the bytes that remain, container sizes never drive allocation beyond what
//! the input could hold, and nesting depth is bounded so a crafted footer
//! cannot overflow the stack.

use crate::error::TableError;

/// Compact-protocol type codes, as they appear in field headers and list
/// headers. Booleans have two codes in field headers because the value lives
/// in the header itself.
pub(crate) mod ty {
    pub const STOP: u8 = 0;
    pub const BOOL_TRUE: u8 = 1;
    pub const BOOL_FALSE: u8 = 2;
    pub const I8: u8 = 3;
    pub const I16: u8 = 4;
    pub const I32: u8 = 5;
    pub const I64: u8 = 6;
    pub const DOUBLE: u8 = 7;
    pub const BINARY: u8 = 8;
    pub const LIST: u8 = 9;
    pub const SET: u8 = 10;
    pub const MAP: u8 = 11;
    pub const STRUCT: u8 = 12;
}

/// Deep enough for any real Parquet footer (its deepest path is about six
/// structs), shallow enough that recursion cannot exhaust a wasm stack.
const MAX_DEPTH: usize = 32;

fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

fn unzigzag(v: u64) -> i64 {
    ((v >> 1) as i64) ^ -((v & 1) as i64)
}

pub(crate) fn write_uvarint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

/// A streaming compact-protocol writer for one top-level struct.
///
/// The compact protocol encodes each field id as a delta from the previous
/// field of the *same* struct, so the encoder keeps one "last id" per open
/// struct. Callers must emit fields in increasing id order, which is what
/// makes the one-byte short form usable (and what other readers expect).
pub(crate) struct Encoder {
    buf: Vec<u8>,
    last_ids: Vec<i16>,
}

impl Encoder {
    /// Starts encoding a top-level struct.
    pub fn new() -> Self {
        Encoder {
            buf: Vec::new(),
            last_ids: vec![0],
        }
    }

    /// Closes the top-level struct and returns its bytes.
    pub fn finish(mut self) -> Vec<u8> {
        debug_assert_eq!(self.last_ids.len(), 1, "unclosed nested struct");
        self.buf.push(ty::STOP);
        self.buf
    }

    fn field_header(&mut self, id: i16, ty: u8) {
        let last = self.last_ids.last_mut().expect("an open struct");
        let delta = id - *last;
        if (1..=15).contains(&delta) {
            self.buf.push(((delta as u8) << 4) | ty);
        } else {
            self.buf.push(ty);
            write_uvarint(&mut self.buf, zigzag(id as i64));
        }
        *last = id;
    }

    pub fn i32_field(&mut self, id: i16, v: i32) {
        self.field_header(id, ty::I32);
        write_uvarint(&mut self.buf, zigzag(v as i64));
    }

    pub fn i64_field(&mut self, id: i16, v: i64) {
        self.field_header(id, ty::I64);
        write_uvarint(&mut self.buf, zigzag(v));
    }

    pub fn binary_field(&mut self, id: i16, v: &[u8]) {
        self.field_header(id, ty::BINARY);
        self.binary(v);
    }

    /// Opens a nested struct field; close it with [`Encoder::struct_end`].
    pub fn struct_begin(&mut self, id: i16) {
        self.field_header(id, ty::STRUCT);
        self.last_ids.push(0);
    }

    /// Opens a struct that is an element of a list (no field header).
    pub fn elem_struct_begin(&mut self) {
        self.last_ids.push(0);
    }

    /// Closes the innermost struct opened by one of the `*struct_begin`s.
    pub fn struct_end(&mut self) {
        self.buf.push(ty::STOP);
        self.last_ids.pop();
        debug_assert!(!self.last_ids.is_empty(), "closed the top-level struct");
    }

    /// Writes a list field's header; the caller then writes exactly `len`
    /// elements of `elem_ty`.
    pub fn list_begin(&mut self, id: i16, elem_ty: u8, len: usize) {
        self.field_header(id, ty::LIST);
        if len < 15 {
            self.buf.push(((len as u8) << 4) | elem_ty);
        } else {
            self.buf.push(0xF0 | elem_ty);
            write_uvarint(&mut self.buf, len as u64);
        }
    }

    /// A list element of type I32.
    pub fn elem_i32(&mut self, v: i32) {
        write_uvarint(&mut self.buf, zigzag(v as i64));
    }

    /// A list element of type BINARY.
    pub fn binary(&mut self, v: &[u8]) {
        write_uvarint(&mut self.buf, v.len() as u64);
        self.buf.extend_from_slice(v);
    }
}

/// A decoded compact-protocol value. Only what Parquet metadata can contain.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Value {
    Bool(bool),
    I8(i8),
    I16(i16),
    I32(i32),
    I64(i64),
    Double(f64),
    Binary(Vec<u8>),
    /// Lists and sets alike.
    List(Vec<Value>),
    Map(Vec<(Value, Value)>),
    Struct(Struct),
}

/// A decoded struct: its fields by id, in wire order.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Struct {
    fields: Vec<(i16, Value)>,
}

impl Struct {
    /// The field with this id, if present.
    pub fn get(&self, id: i16) -> Option<&Value> {
        self.fields.iter().find(|(i, _)| *i == id).map(|(_, v)| v)
    }

    fn wrong(what: &str) -> TableError {
        TableError::Corrupt(format!("thrift field {what} has the wrong type"))
    }

    fn missing(what: &str) -> TableError {
        TableError::Corrupt(format!("required thrift field {what} is missing"))
    }

    /// An integer field of any width, widened. `what` names the field in
    /// error messages.
    pub fn opt_int(&self, id: i16, what: &str) -> Result<Option<i64>, TableError> {
        match self.get(id) {
            None => Ok(None),
            Some(Value::I8(v)) => Ok(Some(*v as i64)),
            Some(Value::I16(v)) => Ok(Some(*v as i64)),
            Some(Value::I32(v)) => Ok(Some(*v as i64)),
            Some(Value::I64(v)) => Ok(Some(*v)),
            Some(_) => Err(Self::wrong(what)),
        }
    }

    pub fn int(&self, id: i16, what: &str) -> Result<i64, TableError> {
        self.opt_int(id, what)?.ok_or_else(|| Self::missing(what))
    }

    pub fn opt_bool(&self, id: i16, what: &str) -> Result<Option<bool>, TableError> {
        match self.get(id) {
            None => Ok(None),
            Some(Value::Bool(b)) => Ok(Some(*b)),
            Some(_) => Err(Self::wrong(what)),
        }
    }

    pub fn opt_binary(&self, id: i16, what: &str) -> Result<Option<&[u8]>, TableError> {
        match self.get(id) {
            None => Ok(None),
            Some(Value::Binary(b)) => Ok(Some(b)),
            Some(_) => Err(Self::wrong(what)),
        }
    }

    pub fn binary(&self, id: i16, what: &str) -> Result<&[u8], TableError> {
        self.opt_binary(id, what)?
            .ok_or_else(|| Self::missing(what))
    }

    pub fn opt_struct(&self, id: i16, what: &str) -> Result<Option<&Struct>, TableError> {
        match self.get(id) {
            None => Ok(None),
            Some(Value::Struct(s)) => Ok(Some(s)),
            Some(_) => Err(Self::wrong(what)),
        }
    }

    pub fn opt_list(&self, id: i16, what: &str) -> Result<Option<&[Value]>, TableError> {
        match self.get(id) {
            None => Ok(None),
            Some(Value::List(l)) => Ok(Some(l)),
            Some(_) => Err(Self::wrong(what)),
        }
    }

    pub fn list(&self, id: i16, what: &str) -> Result<&[Value], TableError> {
        self.opt_list(id, what)?.ok_or_else(|| Self::missing(what))
    }

    /// The ids of the fields present; used to read unions, where the field
    /// id is the variant.
    pub fn ids(&self) -> impl Iterator<Item = i16> + '_ {
        self.fields.iter().map(|(i, _)| *i)
    }
}

/// Decodes one struct from the start of `bytes`; returns it and the number
/// of bytes it occupied (page headers are followed directly by page data).
pub(crate) fn decode_struct(bytes: &[u8]) -> Result<(Struct, usize), TableError> {
    let mut d = Decoder { bytes, pos: 0 };
    let s = d.read_struct(0)?;
    Ok((s, d.pos))
}

struct Decoder<'a> {
    bytes: &'a [u8],
    pos: usize,
}

fn eof() -> TableError {
    TableError::Truncated("Thrift structure runs past its bytes".into())
}

impl Decoder<'_> {
    fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    fn byte(&mut self) -> Result<u8, TableError> {
        let b = *self.bytes.get(self.pos).ok_or_else(eof)?;
        self.pos += 1;
        Ok(b)
    }

    fn take(&mut self, n: usize) -> Result<&[u8], TableError> {
        if n > self.remaining() {
            return Err(eof());
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn uvarint(&mut self) -> Result<u64, TableError> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.byte()?;
            v |= ((b & 0x7F) as u64) << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(TableError::Corrupt(
            "Thrift varint longer than 10 bytes".into(),
        ))
    }

    fn ivarint(&mut self) -> Result<i64, TableError> {
        Ok(unzigzag(self.uvarint()?))
    }

    fn size(&mut self) -> Result<usize, TableError> {
        let n = self.uvarint()?;
        // Every encoded element takes at least one byte, so a size larger
        // than what remains is a lie; refusing it early also bounds memory.
        if n > self.remaining() as u64 {
            return Err(eof());
        }
        Ok(n as usize)
    }

    fn read_struct(&mut self, depth: usize) -> Result<Struct, TableError> {
        if depth > MAX_DEPTH {
            return Err(TableError::Corrupt("Thrift nesting too deep".into()));
        }
        let mut fields = Vec::new();
        let mut last: i16 = 0;
        loop {
            let header = self.byte()?;
            let ty = header & 0x0F;
            if ty == ty::STOP {
                return Ok(Struct { fields });
            }
            let delta = header >> 4;
            let id = if delta == 0 {
                let v = self.ivarint()?;
                i16::try_from(v)
                    .map_err(|_| TableError::Corrupt("Thrift field id out of range".into()))?
            } else {
                last.checked_add(delta as i16)
                    .ok_or_else(|| TableError::Corrupt("Thrift field id out of range".into()))?
            };
            last = id;
            let value = match ty {
                ty::BOOL_TRUE => Value::Bool(true),
                ty::BOOL_FALSE => Value::Bool(false),
                _ => self.read_value(ty, depth + 1)?,
            };
            fields.push((id, value));
        }
    }

    fn read_value(&mut self, ty: u8, depth: usize) -> Result<Value, TableError> {
        Ok(match ty {
            // Inside containers a bool is a whole byte. Writers disagree on
            // whether false is 0 or 2, so only 1 means true.
            ty::BOOL_TRUE | ty::BOOL_FALSE => Value::Bool(self.byte()? == 1),
            ty::I8 => Value::I8(self.byte()? as i8),
            ty::I16 => Value::I16(
                i16::try_from(self.ivarint()?)
                    .map_err(|_| TableError::Corrupt("Thrift i16 out of range".into()))?,
            ),
            ty::I32 => Value::I32(
                i32::try_from(self.ivarint()?)
                    .map_err(|_| TableError::Corrupt("Thrift i32 out of range".into()))?,
            ),
            ty::I64 => Value::I64(self.ivarint()?),
            ty::DOUBLE => {
                let b = self.take(8)?;
                Value::Double(f64::from_le_bytes(b.try_into().expect("8 bytes")))
            }
            ty::BINARY => {
                let n = self.size()?;
                Value::Binary(self.take(n)?.to_vec())
            }
            ty::LIST | ty::SET => {
                if depth > MAX_DEPTH {
                    return Err(TableError::Corrupt("Thrift nesting too deep".into()));
                }
                let header = self.byte()?;
                let elem_ty = header & 0x0F;
                let n = if header >> 4 == 0x0F {
                    self.size()?
                } else {
                    (header >> 4) as usize
                };
                let mut items = Vec::with_capacity(n.min(self.remaining()));
                for _ in 0..n {
                    items.push(self.read_value(elem_ty, depth + 1)?);
                }
                Value::List(items)
            }
            ty::MAP => {
                if depth > MAX_DEPTH {
                    return Err(TableError::Corrupt("Thrift nesting too deep".into()));
                }
                let n = self.size()?;
                let mut items = Vec::new();
                if n > 0 {
                    let kv = self.byte()?;
                    for _ in 0..n {
                        let k = self.read_value(kv >> 4, depth + 1)?;
                        let v = self.read_value(kv & 0x0F, depth + 1)?;
                        items.push((k, v));
                    }
                }
                Value::Map(items)
            }
            ty::STRUCT => Value::Struct(self.read_struct(depth)?),
            other => {
                return Err(TableError::Corrupt(format!(
                    "unknown Thrift type code {other}"
                )))
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zigzag_matches_the_protocol_examples() {
        for (v, z) in [
            (0i64, 0u64),
            (-1, 1),
            (1, 2),
            (-2, 3),
            (i64::MAX, u64::MAX - 1),
        ] {
            assert_eq!(zigzag(v), z);
            assert_eq!(unzigzag(z), v);
        }
    }

    #[test]
    fn short_and_long_field_headers_round_trip() {
        let mut e = Encoder::new();
        e.i32_field(1, -7);
        e.i64_field(4, 1 << 40);
        // A delta of 16 forces the long form.
        e.binary_field(20, b"abc");
        e.struct_begin(21);
        e.i32_field(1, 5);
        e.struct_end();
        e.list_begin(22, ty::BINARY, 20);
        for i in 0..20 {
            e.binary(format!("{i}").as_bytes());
        }
        // Ids may go down again (long form, negative delta).
        e.i32_field(3, 9);
        let bytes = e.finish();
        let (s, used) = decode_struct(&bytes).unwrap();
        assert_eq!(used, bytes.len());
        assert_eq!(s.int(1, "a").unwrap(), -7);
        assert_eq!(s.int(4, "b").unwrap(), 1 << 40);
        assert_eq!(s.binary(20, "c").unwrap(), b"abc");
        assert_eq!(
            s.opt_struct(21, "d").unwrap().unwrap().int(1, "e").unwrap(),
            5
        );
        assert_eq!(s.list(22, "f").unwrap().len(), 20);
        assert_eq!(s.int(3, "g").unwrap(), 9);
        // Short form: delta 1, type i32, then zigzag(-7) = 13.
        assert_eq!(&bytes[..2], &[0x15, 13]);
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        // Every prefix of a valid struct is truncated.
        let mut e = Encoder::new();
        e.binary_field(1, b"hello");
        e.list_begin(2, ty::I32, 3);
        for i in 0..3 {
            e.elem_i32(i);
        }
        let bytes = e.finish();
        for n in 0..bytes.len() {
            assert!(decode_struct(&bytes[..n]).is_err(), "prefix {n}");
        }
        // A list claiming 2^60 elements.
        assert!(
            decode_struct(&[0x19, 0xF5, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x0F]).is_err()
        );
        // Unknown type code 13.
        assert!(decode_struct(&[0x1D]).is_err());
        // Deep nesting.
        assert!(decode_struct(&[0x1C; 100]).is_err());
        let deep_lists: Vec<u8> = std::iter::once(0x19).chain([0x19; 100]).collect();
        assert!(decode_struct(&deep_lists).is_err());
    }
}
