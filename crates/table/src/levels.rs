//! The RLE / bit-packed hybrid encoding of repetition and definition levels.
//!
//! Nullability and list structure are not stored in the values: every leaf
//! entry carries a *definition level* (how much of its optional path is
//! present) and, inside lists, a *repetition level* (0 = starts a new row).
//! Both are small integers, so Parquet stores them with the hybrid encoding:
//! a sequence of runs, each either one value repeated (RLE) or groups of 8
//! values packed at a fixed bit width.
//!
//! Columns of real data are dominated by long runs (no nulls at all, lists of
//! the same length), so the encoder switches to RLE for any run of 8 or more
//! equal levels and bit-packs the rest. Bit-packed runs are capped at 63
//! groups so each header fits one byte, which every reader handles.
//!
//! The decoder is written for untrusted input: it errors instead of reading
//! past its slice, and it never produces more than the requested count.

use crate::error::TableError;
use crate::thrift::write_uvarint;

/// Runs at least this long are worth an RLE run (2 bytes) instead of
/// `bit_width` bytes of packed values.
const MIN_RLE_RUN: usize = 8;

/// The most groups of 8 one bit-packed run holds, so its header is one byte.
const MAX_PACKED_GROUPS: usize = 63;

/// Bits needed for levels `0..=max_level`.
pub(crate) fn bit_width(max_level: u8) -> u8 {
    (u8::BITS - max_level.leading_zeros()) as u8
}

/// Appends `levels` in the hybrid encoding (no length prefix).
pub(crate) fn encode(levels: &[u8], bit_width: u8, out: &mut Vec<u8>) {
    debug_assert!((1..=8).contains(&bit_width));
    let mut pending: Vec<u8> = Vec::new();
    let mut i = 0;
    while i < levels.len() {
        let v = levels[i];
        let run = levels[i..].iter().take_while(|&&l| l == v).count();
        if run >= MIN_RLE_RUN {
            // A bit-packed run must hold whole groups of 8 unless it is the
            // last one, so top up the literals from this run first.
            let fill = (8 - pending.len() % 8) % 8;
            pending.extend(std::iter::repeat_n(v, fill));
            flush_packed(&pending, bit_width, out);
            pending.clear();
            write_uvarint(out, ((run - fill) as u64) << 1);
            out.push(v);
        } else {
            pending.extend_from_slice(&levels[i..i + run]);
        }
        i += run;
    }
    flush_packed(&pending, bit_width, out);
}

fn flush_packed(values: &[u8], bit_width: u8, out: &mut Vec<u8>) {
    for chunk in values.chunks(MAX_PACKED_GROUPS * 8) {
        let groups = chunk.len().div_ceil(8);
        write_uvarint(out, ((groups as u64) << 1) | 1);
        let start = out.len();
        // Padding values past the end are zeros; readers stop at num_values.
        out.resize(start + groups * bit_width as usize, 0);
        for (j, &v) in chunk.iter().enumerate() {
            let bit = j * bit_width as usize;
            let (byte, shift) = (start + bit / 8, bit % 8);
            let wide = (v as u16) << shift;
            out[byte] |= wide as u8;
            if shift + bit_width as usize > 8 {
                out[byte + 1] |= (wide >> 8) as u8;
            }
        }
    }
}

/// Decodes `count` levels of `bit_width` bits from `data`.
pub(crate) fn decode(data: &[u8], bit_width: u8, count: usize) -> Result<Vec<u8>, TableError> {
    if bit_width > 8 {
        return Err(TableError::Unsupported(format!(
            "levels of {bit_width} bits"
        )));
    }
    let corrupt = |what: &str| TableError::Corrupt(format!("level data: {what}"));
    let mut out: Vec<u8> = Vec::with_capacity(count.min(1 << 16));
    let mut pos = 0;
    while out.len() < count {
        let header = read_uvarint(data, &mut pos).ok_or_else(|| corrupt("truncated run header"))?;
        let need = count - out.len();
        if header & 1 == 0 {
            let run = usize::try_from(header >> 1).unwrap_or(usize::MAX);
            if run == 0 {
                return Err(corrupt("empty RLE run"));
            }
            let v = if bit_width == 0 {
                0
            } else {
                let v = *data
                    .get(pos)
                    .ok_or_else(|| corrupt("truncated RLE value"))?;
                pos += 1;
                v
            };
            if bit_width < 8 && v >> bit_width != 0 {
                return Err(corrupt("RLE value wider than the bit width"));
            }
            out.resize(out.len() + run.min(need), v);
        } else {
            let groups = usize::try_from(header >> 1).unwrap_or(usize::MAX);
            if groups == 0 {
                return Err(corrupt("empty bit-packed run"));
            }
            let n_bytes = groups.saturating_mul(bit_width as usize);
            // Some writers drop the padding bytes of a final run; accept a
            // short run as long as the values we need are there.
            let avail = &data[pos..data.len().min(pos.saturating_add(n_bytes))];
            let values = groups.saturating_mul(8).min(need);
            if bit_width == 0 {
                out.resize(out.len() + values, 0);
            } else {
                if avail.len() * 8 < values * bit_width as usize {
                    return Err(corrupt("truncated bit-packed run"));
                }
                let mask = (1u16 << bit_width) - 1;
                for j in 0..values {
                    let bit = j * bit_width as usize;
                    let (byte, shift) = (bit / 8, bit % 8);
                    let lo = avail[byte] as u16;
                    let hi = avail.get(byte + 1).copied().unwrap_or(0) as u16;
                    out.push((((lo | (hi << 8)) >> shift) & mask) as u8);
                }
            }
            pos += avail.len();
        }
    }
    Ok(out)
}

fn read_uvarint(data: &[u8], pos: &mut usize) -> Option<u64> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let b = *data.get(*pos)?;
        *pos += 1;
        v |= ((b & 0x7F) as u64) << shift;
        if b & 0x80 == 0 {
            return Some(v);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(levels: &[u8], bw: u8) -> Vec<u8> {
        let mut buf = Vec::new();
        encode(levels, bw, &mut buf);
        assert_eq!(decode(&buf, bw, levels.len()).unwrap(), levels);
        buf
    }

    #[test]
    fn bit_widths() {
        assert_eq!(bit_width(0), 0);
        assert_eq!(bit_width(1), 1);
        assert_eq!(bit_width(2), 2);
        assert_eq!(bit_width(3), 2);
        assert_eq!(bit_width(4), 3);
    }

    #[test]
    fn long_runs_become_rle() {
        let buf = round_trip(&[1; 1000], 1);
        // One RLE run: varint(1000 << 1) is two bytes, then the value.
        assert_eq!(buf, vec![0xD0, 0x0F, 1]);
    }

    #[test]
    fn mixed_runs_round_trip() {
        let mut levels = Vec::new();
        for i in 0..5000u32 {
            levels.push(match i % 97 {
                0..=40 => 3,
                41..=43 => (i % 4) as u8,
                _ => (i * 7 % 4) as u8,
            });
        }
        for bw in [2, 3, 8] {
            round_trip(&levels, bw);
        }
        round_trip(&[], 1);
        round_trip(&[1, 0, 1], 1);
        round_trip(&[0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0], 1);
    }

    #[test]
    fn bit_packing_is_lsb_first() {
        // The example from the Parquet encoding docs: 0..=7 at 3 bits.
        let mut buf = Vec::new();
        encode(&[0, 1, 2, 3, 4, 5, 6, 7], 3, &mut buf);
        assert_eq!(buf, vec![0x03, 0b1000_1000, 0b1100_0110, 0b1111_1010]);
    }

    #[test]
    fn bad_level_data_errors() {
        assert!(decode(&[], 1, 1).is_err());
        assert!(decode(&[0x00], 1, 1).is_err());
        assert!(decode(&[0x02], 1, 1).is_err());
        assert!(decode(&[0x03], 2, 8).is_err());
        assert!(decode(&[0x02, 0x05], 1, 1).is_err());
        assert!(decode(&[0xFF; 20], 1, 5).is_err());
    }
}
