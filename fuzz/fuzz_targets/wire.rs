//! The protobuf wire reader: every read is bounds-checked. Walks any bytes as
//! nested messages and packed fields, then re-encodes what it read and checks
//! that reading the re-encoding gives the same fields (a round trip).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_core::wire::{self, Message, Value};

/// Deep enough for PBF (Blob → PrimitiveBlock → group → way) and MVT.
const MAX_DEPTH: usize = 6;

fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push(v as u8 | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn encode(fields: &[(u32, Value<'_>)]) -> Vec<u8> {
    let mut out = Vec::new();
    for &(field, value) in fields {
        let key = u64::from(field) << 3;
        match value {
            Value::Varint(v) => {
                put_varint(&mut out, key);
                put_varint(&mut out, v);
            }
            Value::Fixed64(v) => {
                put_varint(&mut out, key | 1);
                out.extend_from_slice(&v.to_le_bytes());
            }
            Value::Bytes(b) => {
                put_varint(&mut out, key | 2);
                put_varint(&mut out, b.len() as u64);
                out.extend_from_slice(b);
            }
            Value::Fixed32(v) => {
                put_varint(&mut out, key | 5);
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    out
}

/// Reads `buf` as a message; `None` where it is not one.
fn fields(buf: &[u8]) -> Option<Vec<(u32, Value<'_>)>> {
    let mut m = Message::new(buf);
    let mut out = Vec::new();
    loop {
        match m.next_field() {
            Ok(Some(f)) => out.push(f),
            Ok(None) => break,
            Err(e) => {
                // The error names a place inside the message.
                assert!(e.offset <= buf.len(), "{e} past the end ({})", buf.len());
                return None;
            }
        }
    }
    assert!(m.is_at_end());
    Some(out)
}

fn walk(buf: &[u8], depth: usize) {
    let Some(fs) = fields(buf) else { return };
    // Round trip: a canonical re-encoding reads back to the same fields.
    let again = encode(&fs);
    assert_eq!(fields(&again).as_deref(), Some(&fs[..]));
    for &(_, value) in &fs {
        let mut n = 0usize;
        let _ = wire::for_each_varint(value, |_| n += 1);
        let mut deltas = Vec::new();
        let _ = wire::push_delta_sint64(value, &mut deltas);
        let _ = (wire::string(value), wire::float(value), wire::double(value));
        if let (Value::Bytes(b), true) = (value, depth < MAX_DEPTH) {
            walk(b, depth + 1);
        }
    }
}

fuzz_target!(|data: &[u8]| walk(data, 0));
