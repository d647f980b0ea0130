//! The safetensors container: an 8-byte little-endian header length, a JSON
//! header `{name: {dtype, shape, data_offsets: [begin, end]}}` and the raw
//! little-endian tensor bytes.

use std::collections::BTreeMap;

use crate::dtype::{self, DType};
use crate::tensor::Tensor;

/// Why a safetensors file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SafetensorsError {
    /// The file is shorter than its header claims.
    #[error("safetensors file truncated")]
    Truncated,
    /// The JSON header is not valid.
    #[error("invalid safetensors header: {0}")]
    Header(String),
    /// A tensor uses a dtype this crate does not read.
    #[error("tensor {name:?} has unsupported dtype {dtype}")]
    UnsupportedDtype {
        /// Tensor name.
        name: String,
        /// The dtype string from the header.
        dtype: String,
    },
}

/// One tensor of a parsed file, borrowing its bytes.
#[derive(Debug, Clone)]
pub struct TensorView<'a> {
    /// Element type.
    pub dtype: DType,
    /// Shape, outermost first.
    pub shape: Vec<usize>,
    /// Little-endian element bytes.
    pub bytes: &'a [u8],
    /// Where `bytes` start in the parsed buffer.
    pub offset: usize,
}

impl TensorView<'_> {
    /// Converts the elements to an `f32` tensor.
    pub fn to_tensor(&self) -> Tensor {
        Tensor::new(self.shape.clone(), dtype::decode_le(self.dtype, self.bytes))
            .expect("validated at parse time")
    }
}

fn dtype_from_str(s: &str) -> Option<DType> {
    Some(match s {
        "F32" => DType::F32,
        "F16" => DType::F16,
        "BF16" => DType::BF16,
        "F64" => DType::F64,
        "I64" => DType::I64,
        _ => return None,
    })
}

fn header_err(msg: impl Into<String>) -> SafetensorsError {
    SafetensorsError::Header(msg.into())
}

/// Parses a whole safetensors file held in memory; tensors come back sorted
/// by name, metadata is ignored.
pub fn parse(data: &[u8]) -> Result<BTreeMap<String, TensorView<'_>>, SafetensorsError> {
    let len_bytes: [u8; 8] = data
        .get(..8)
        .ok_or(SafetensorsError::Truncated)?
        .try_into()
        .expect("8 bytes");
    let n =
        usize::try_from(u64::from_le_bytes(len_bytes)).map_err(|_| SafetensorsError::Truncated)?;
    let header_end = 8usize
        .checked_add(n)
        .filter(|&e| e <= data.len())
        .ok_or(SafetensorsError::Truncated)?;
    let header: serde_json::Value =
        serde_json::from_slice(&data[8..header_end]).map_err(|e| header_err(e.to_string()))?;
    let obj = header
        .as_object()
        .ok_or_else(|| header_err("header is not an object"))?;
    let body = &data[header_end..];
    let mut out = BTreeMap::new();
    for (name, info) in obj {
        if name == "__metadata__" {
            continue;
        }
        let dtype_s = info
            .get("dtype")
            .and_then(|d| d.as_str())
            .ok_or_else(|| header_err(format!("{name}: missing dtype")))?;
        let dtype = dtype_from_str(dtype_s).ok_or_else(|| SafetensorsError::UnsupportedDtype {
            name: name.clone(),
            dtype: dtype_s.to_string(),
        })?;
        let shape = info
            .get("shape")
            .and_then(|s| s.as_array())
            .ok_or_else(|| header_err(format!("{name}: missing shape")))?
            .iter()
            .map(|d| d.as_u64().and_then(|d| usize::try_from(d).ok()))
            .collect::<Option<Vec<usize>>>()
            .ok_or_else(|| header_err(format!("{name}: bad shape")))?;
        let offsets = info
            .get("data_offsets")
            .and_then(|s| s.as_array())
            .filter(|a| a.len() == 2)
            .and_then(|a| {
                Some((
                    usize::try_from(a[0].as_u64()?).ok()?,
                    usize::try_from(a[1].as_u64()?).ok()?,
                ))
            })
            .ok_or_else(|| header_err(format!("{name}: bad data_offsets")))?;
        let numel = shape
            .iter()
            .try_fold(1usize, |a, &d| a.checked_mul(d))
            .ok_or_else(|| header_err(format!("{name}: shape overflows")))?;
        let (begin, end) = offsets;
        if end < begin || end - begin != numel.saturating_mul(dtype.size()) {
            return Err(header_err(format!(
                "{name}: data_offsets disagree with shape and dtype"
            )));
        }
        let bytes = body.get(begin..end).ok_or(SafetensorsError::Truncated)?;
        out.insert(
            name.clone(),
            TensorView {
                dtype,
                shape,
                bytes,
                offset: header_end + begin,
            },
        );
    }
    Ok(out)
}

/// How to store floats when writing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StoreAs {
    /// Keep full precision.
    F32,
    /// Halve the size (round to nearest even).
    F16,
}

/// Serialises named tensors (in the iterator's order) into safetensors bytes.
pub fn serialize<'a>(
    tensors: impl IntoIterator<Item = (&'a str, &'a Tensor)>,
    store: StoreAs,
    metadata: &BTreeMap<String, String>,
) -> Vec<u8> {
    let tensors: Vec<(&str, &Tensor)> = tensors.into_iter().collect();
    let elem = match store {
        StoreAs::F32 => 4,
        StoreAs::F16 => 2,
    };
    let mut header = serde_json::Map::new();
    if !metadata.is_empty() {
        let meta: serde_json::Map<String, serde_json::Value> = metadata
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone())))
            .collect();
        header.insert("__metadata__".into(), serde_json::Value::Object(meta));
    }
    let mut offset = 0usize;
    for (name, t) in &tensors {
        let end = offset + t.len() * elem;
        header.insert(
            (*name).to_string(),
            serde_json::json!({
                "dtype": if store == StoreAs::F32 { "F32" } else { "F16" },
                "shape": t.shape(),
                "data_offsets": [offset, end],
            }),
        );
        offset = end;
    }
    let mut json =
        serde_json::to_vec(&serde_json::Value::Object(header)).expect("JSON of plain values");
    // Pad with spaces so the tensor data starts 8-byte aligned.
    while !json.len().is_multiple_of(8) {
        json.push(b' ');
    }
    let mut out = Vec::with_capacity(8 + json.len() + offset);
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(&json);
    for (_, t) in &tensors {
        match store {
            StoreAs::F32 => t
                .data()
                .iter()
                .for_each(|v| out.extend_from_slice(&v.to_le_bytes())),
            StoreAs::F16 => t
                .data()
                .iter()
                .for_each(|&v| out.extend_from_slice(&dtype::f32_to_f16(v).to_le_bytes())),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip_f32_and_f16() {
        let a = Tensor::new(vec![2, 3], vec![1.0, -2.5, 0.1, 3.0, 4.0, 65504.0]).unwrap();
        let b = Tensor::new(vec![1], vec![0.5]).unwrap();
        for store in [StoreAs::F32, StoreAs::F16] {
            let bytes = serialize([("a", &a), ("b", &b)], store, &BTreeMap::new());
            let parsed = parse(&bytes).unwrap();
            assert_eq!(parsed.len(), 2);
            let a2 = parsed["a"].to_tensor();
            assert_eq!(a2.shape(), [2, 3]);
            let tol = if store == StoreAs::F32 { 0.0 } else { 1e-3 };
            for (x, y) in a.data().iter().zip(a2.data()) {
                assert!((x - y).abs() <= tol * x.abs(), "{x} vs {y}");
            }
        }
    }

    #[test]
    fn known_bytes() {
        // Layout written by hand from the format description.
        let header = br#"{"x":{"dtype":"F16","shape":[2],"data_offsets":[0,4]}}"#;
        let mut f = (header.len() as u64).to_le_bytes().to_vec();
        f.extend_from_slice(header);
        f.extend_from_slice(&[0x00, 0x3c, 0x00, 0xc0]);
        let p = parse(&f).unwrap();
        assert_eq!(p["x"].to_tensor().data(), [1.0, -2.0]);
        assert!(matches!(
            parse(&f[..f.len() - 1]),
            Err(SafetensorsError::Truncated)
        ));
        assert!(parse(&f[..4]).is_err());
    }
}
