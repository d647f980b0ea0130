//! NumPy `.npy` files (format version 1.0), written and read without NumPy.
//!
//! MIA's Mapper loader reads masks with `numpy.load` and expects plain arrays,
//! so every mask mapit writes is a C-ordered `.npy` with a little-endian
//! dtype. The reader exists for tests and for `mapit eval`; it accepts only
//! what this module writes plus NumPy's own output of the same dtypes.

use thiserror::Error;

/// Element types mapit stores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    /// `|b1`, one byte per boolean.
    Bool,
    /// `|u1`.
    U8,
    /// `<f4`.
    F32,
}

impl Dtype {
    fn descr(self) -> &'static str {
        match self {
            Dtype::Bool => "|b1",
            Dtype::U8 => "|u1",
            Dtype::F32 => "<f4",
        }
    }
    fn size(self) -> usize {
        match self {
            Dtype::Bool | Dtype::U8 => 1,
            Dtype::F32 => 4,
        }
    }
}

/// Why a `.npy` file could not be read.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum NpyError {
    /// The file does not start with the `\x93NUMPY` magic.
    #[error("not a .npy file (bad magic)")]
    BadMagic,
    /// The header is cut short or is not the dictionary NumPy writes.
    #[error("malformed .npy header: {0}")]
    BadHeader(String),
    /// The dtype is one mapit does not read.
    #[error("unsupported dtype {0:?}")]
    UnsupportedDtype(String),
    /// Fortran order is not supported.
    #[error("fortran-ordered arrays are not supported")]
    FortranOrder,
    /// The data is shorter or longer than the shape says.
    #[error("data length {actual} does not match shape {shape:?} ({expected} bytes)")]
    Length {
        /// Bytes present.
        actual: usize,
        /// Bytes the shape needs.
        expected: usize,
        /// The shape in the header.
        shape: Vec<usize>,
    },
}

/// Encodes raw little-endian element bytes with `shape` into a `.npy` file.
///
/// # Panics
/// If `data` does not hold exactly `shape`'s number of elements: that is a
/// bug in the caller, not bad input.
pub fn encode(dtype: Dtype, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let n: usize = shape.iter().product();
    assert_eq!(
        n * dtype.size(),
        data.len(),
        "npy: data does not match shape"
    );
    let mut out = header(dtype, shape);
    out.extend_from_slice(data);
    out
}

/// The header of a `.npy` file for `shape`; the element bytes follow it.
/// Writing header and data separately saves copying large arrays.
pub fn header(dtype: Dtype, shape: &[usize]) -> Vec<u8> {
    let shape_txt = match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
        dtype.descr(),
        shape_txt
    );
    // Magic (6) + version (2) + header length (2) + header + '\n' is padded
    // to a multiple of 64 bytes, as NumPy does.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out
}

/// Encodes `f32` values.
pub fn encode_f32(shape: &[usize], values: &[f32]) -> Vec<u8> {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    encode(Dtype::F32, shape, &bytes)
}

/// A decoded array: dtype, shape and raw little-endian element bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Element type.
    pub dtype: Dtype,
    /// Shape, C order.
    pub shape: Vec<usize>,
    /// Element bytes.
    pub data: Vec<u8>,
}

impl Array {
    /// The elements as `f32` (only for [`Dtype::F32`]).
    pub fn to_f32(&self) -> Option<Vec<f32>> {
        (self.dtype == Dtype::F32).then(|| {
            self.data
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        })
    }
}

/// Decodes a `.npy` file of one of the [`Dtype`]s.
pub fn decode(bytes: &[u8]) -> Result<Array, NpyError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(NpyError::BadMagic);
    }
    let (hlen, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(NpyError::BadHeader(format!("version {v}"))),
    };
    let header = bytes
        .get(start..start + hlen)
        .ok_or_else(|| NpyError::BadHeader("header cut short".into()))?;
    let header = std::str::from_utf8(header).map_err(|_| NpyError::BadHeader("not text".into()))?;
    let field = |key: &str| -> Result<&str, NpyError> {
        let k = format!("'{key}':");
        let at = header
            .find(&k)
            .ok_or_else(|| NpyError::BadHeader(format!("no {key}")))?;
        Ok(header[at + k.len()..].trim_start())
    };
    let descr = field("descr")?;
    let descr = descr
        .strip_prefix('\'')
        .and_then(|d| d.split('\'').next())
        .ok_or_else(|| NpyError::BadHeader("descr".into()))?;
    let dtype = match descr {
        "|b1" => Dtype::Bool,
        "|u1" => Dtype::U8,
        "<f4" => Dtype::F32,
        other => return Err(NpyError::UnsupportedDtype(other.to_string())),
    };
    if field("fortran_order")?.starts_with("True") {
        return Err(NpyError::FortranOrder);
    }
    let shape_txt = field("shape")?;
    let shape_txt = shape_txt
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| NpyError::BadHeader("shape".into()))?;
    let shape = shape_txt
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| NpyError::BadHeader(format!("shape {s:?}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let data = &bytes[start + hlen..];
    // A shape whose size overflows cannot match any data: report it as the
    // largest size rather than wrapping around.
    let expected = shape
        .iter()
        .try_fold(dtype.size(), |n, &d| n.checked_mul(d))
        .unwrap_or(usize::MAX);
    if data.len() != expected {
        return Err(NpyError::Length {
            actual: data.len(),
            expected,
            shape,
        });
    }
    Ok(Array {
        dtype,
        shape,
        data: data.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_64_byte_aligned_and_round_trips() {
        let data: Vec<u8> = (0..224 * 224 * 9).map(|i| (i % 3 == 0) as u8).collect();
        let bytes = encode(Dtype::Bool, &[224, 224, 9], &data);
        let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        assert!(std::str::from_utf8(&bytes[10..10 + hlen])
            .unwrap()
            .starts_with("{'descr': '|b1', 'fortran_order': False, 'shape': (224, 224, 9), }"));
        let a = decode(&bytes).unwrap();
        assert_eq!(a.shape, vec![224, 224, 9]);
        assert_eq!(a.data, data);
    }

    #[test]
    fn one_dimensional_shape_has_trailing_comma() {
        let bytes = encode_f32(&[3], &[1.0, 2.0, 3.0]);
        let a = decode(&bytes).unwrap();
        assert_eq!(a.shape, vec![3]);
        assert_eq!(a.to_f32().unwrap(), vec![1.0, 2.0, 3.0]);
        assert!(String::from_utf8_lossy(&bytes).contains("(3,)"));
    }

    #[test]
    fn a_shape_too_large_to_count_is_an_error() {
        let mut bytes = header(Dtype::F32, &[1 << 40, 1 << 40]);
        bytes.extend_from_slice(&[0; 16]);
        assert!(matches!(decode(&bytes), Err(NpyError::Length { .. })));
    }

    #[test]
    fn truncated_files_are_errors() {
        let bytes = encode(Dtype::U8, &[4, 4], &[0; 16]);
        for cut in [0, 5, 9, 20, bytes.len() - 1] {
            assert!(decode(&bytes[..cut]).is_err(), "cut at {cut}");
        }
    }
}
