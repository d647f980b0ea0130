//! A torch ZIP checkpoint's state_dict as tensors: `data.pkl` read into
//! views of storages ([`pickle`]), sorted out by the architecture before any
//! storage is read, then each view taken from its `data/<key>` entry. Torch
//! stores (never deflates) those entries, 64-byte aligned, so in a shared
//! buffer a contiguous `f32` view is used where it lies.

use std::rc::Rc;

use crate::dtype::{self, DType};
use crate::hparams::HyperParameters;
use crate::pickle::{self, StorageDtype, TensorRef};
use crate::preprocess::PreprocessOptions;
use crate::tensor::Tensor;
use mapit_core::zip::{ZipArchive, ZipError};

use super::error::WeightsError;
use super::select::Used;
use super::source::Source;

/// The checkpoint's pickle entry (`…/data.pkl`, the first so named) and
/// the prefix of its other entries (`archive/`).
pub(crate) fn find_pickle<'a>(
    mut names: impl Iterator<Item = &'a str>,
) -> Result<(String, String), WeightsError> {
    let pkl = names
        .find(|n| *n == "data.pkl" || n.ends_with("/data.pkl"))
        .ok_or(WeightsError::NoPickle)?;
    let prefix = pkl[..pkl.len() - "data.pkl".len()].to_string();
    Ok((pkl.to_string(), prefix))
}

/// The name of the entry holding storage `key`.
pub(crate) fn storage_entry(prefix: &str, key: &str) -> String {
    format!("{prefix}data/{key}")
}

/// The views of `data.pkl`'s state_dict that the architecture reads, once
/// its `hyper_parameters` are found to agree with that architecture and
/// with the preprocessing mapit runs ([`PreprocessOptions::default`]). The
/// rest of the pickle is let go (the views hold no containers).
pub(crate) fn used_views(pkl: &[u8]) -> Result<Used<Rc<TensorRef>>, WeightsError> {
    let root = pickle::load(pkl)?;
    let refs = pickle::state_dict_tensors(&root);
    let hparams = HyperParameters::from_checkpoint(&root);
    pickle::unlink(&root);
    let refs = match refs {
        Some(refs) if !refs.is_empty() => refs,
        _ => return Err(WeightsError::NoStateDict),
    };
    let used = Used::sort_out(refs, |r| {
        r.shape
            .iter()
            .map(|&d| usize::try_from(d).unwrap_or(usize::MAX))
            .collect()
    });
    hparams
        .check(used.spec.config(), &PreprocessOptions::default())
        .map_err(WeightsError::HyperParameters)?;
    Ok(used)
}

/// The tensors of the views, each storage's bytes from `storage(key)` (an
/// error there names the tensor).
pub(crate) fn tensors<'s>(
    used: Used<Rc<TensorRef>>,
    mut storage: impl FnMut(&str) -> Result<Source<'s>, String>,
) -> Result<Used<Tensor>, WeightsError> {
    used.try_map(|name, r| {
        storage(&r.storage.key)
            .and_then(|bytes| materialize(&r, &bytes))
            .map_err(|reason| WeightsError::Storage {
                name: name.to_string(),
                reason,
            })
    })
}

/// The state_dict of a whole checkpoint archive.
pub(crate) fn read(file: &Source<'_>) -> Result<Used<Tensor>, WeightsError> {
    let zip = ZipArchive::parse(file.bytes())?;
    let (pkl, prefix) = find_pickle(zip.names().iter().map(String::as_str))?;
    let used = used_views(&zip.read(&pkl)?)?;
    tensors(used, |key| {
        entry(file, &zip, &storage_entry(&prefix, key)).map_err(|e| e.to_string())
    })
}

/// Entry `name` of the archive in `file`: in place where `file` is shared
/// and the entry stored, else its (inflated) bytes.
fn entry<'f>(
    file: &'f Source<'_>,
    zip: &ZipArchive<'f>,
    name: &str,
) -> Result<Source<'f>, ZipError> {
    if file.is_shared() {
        if let Some(range) = zip.stored_range(name)? {
            return file
                .part(range)
                .ok_or(ZipError::Corrupt("entry data outside the file"));
        }
    }
    Ok(Source::copied(zip.read(name)?))
}

fn decode_storage(dtype: StorageDtype, bytes: &[u8]) -> Vec<f32> {
    match dtype {
        StorageDtype::F32 => dtype::decode_le(DType::F32, bytes),
        StorageDtype::F16 => dtype::decode_le(DType::F16, bytes),
        StorageDtype::BF16 => dtype::decode_le(DType::BF16, bytes),
        StorageDtype::F64 => dtype::decode_le(DType::F64, bytes),
        StorageDtype::I64 => dtype::decode_le(DType::I64, bytes),
        StorageDtype::I32 => bytes
            .chunks_exact(4)
            .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f32)
            .collect(),
        StorageDtype::I16 => bytes
            .chunks_exact(2)
            .map(|c| f32::from(i16::from_le_bytes([c[0], c[1]])))
            .collect(),
        StorageDtype::I8 => bytes.iter().map(|&b| f32::from(b as i8)).collect(),
        StorageDtype::U8 | StorageDtype::Bool => bytes.iter().map(|&b| f32::from(b)).collect(),
    }
}

/// The tensor a strided view of a storage describes: its elements in place
/// when contiguous `f32` in a shared buffer, else gathered into owned ones.
fn materialize(r: &TensorRef, storage: &Source<'_>) -> Result<Tensor, String> {
    let bytes = storage.bytes();
    let shape: Vec<usize> = r
        .shape
        .iter()
        .map(|&d| usize::try_from(d).map_err(|_| "size overflows".to_string()))
        .collect::<Result<_, _>>()?;
    let numel: usize = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or("size overflows")?;
    let esize = r.storage.dtype.size();
    let available = (bytes.len() / esize) as u64;
    if available < r.storage.numel {
        return Err(format!(
            "storage {} holds {available} elements, needs {}",
            r.storage.key, r.storage.numel
        ));
    }
    if numel == 0 {
        return Tensor::new(shape, Vec::new()).ok_or_else(|| "bad shape".into());
    }
    // Highest element touched: offset + Σ (size_i − 1)·stride_i.
    let span = r
        .shape
        .iter()
        .zip(&r.stride)
        .try_fold(0u64, |a, (&d, &s)| a.checked_add((d - 1).checked_mul(s)?))
        .and_then(|s| s.checked_add(r.offset))
        .ok_or("stride overflows")?;
    if span >= r.storage.numel {
        return Err(format!(
            "view reaches element {span} of a {}-element storage",
            r.storage.numel
        ));
    }
    let lo = r.offset as usize * esize;
    let hi = (span as usize + 1) * esize;
    let contiguous = {
        let mut expect = 1u64;
        let mut ok = true;
        for (&d, &s) in r.shape.iter().zip(&r.stride).rev() {
            if d != 1 && s != expect {
                ok = false;
            }
            expect *= d;
        }
        ok
    };
    let decode = |b: &[u8]| decode_storage(r.storage.dtype, b);
    if contiguous {
        // The view's elements are the storage's from its offset on.
        let is_f32 = r.storage.dtype == StorageDtype::F32;
        return storage
            .tensor(shape, lo..lo + numel * esize, is_f32, decode)
            .ok_or_else(|| "bad shape".into());
    }
    let window = decode(&bytes[lo..hi]);
    let mut out = Vec::with_capacity(numel);
    let mut idx = vec![0usize; shape.len()];
    for _ in 0..numel {
        let at: u64 = idx.iter().zip(&r.stride).map(|(&i, &s)| i as u64 * s).sum();
        out.push(window[at as usize]);
        for d in (0..shape.len()).rev() {
            idx[d] += 1;
            if idx[d] < shape[d] {
                break;
            }
            idx[d] = 0;
        }
    }
    Tensor::new(shape, out).ok_or_else(|| "bad shape".into())
}
