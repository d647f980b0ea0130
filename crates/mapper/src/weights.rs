//! Loading, validating and converting Mapper weights.
//!
//! Two inputs are understood: a PyTorch Lightning `.ckpt` (torch ZIP archive
//! with a pickled `{"state_dict": …}`) and safetensors (fp32/fp16/bf16). Both
//! end up as [`Weights`]: `f32` tensors keyed by their state-dict name without
//! the `model.` prefix, checked against the tensor list that the derived
//! [`MapperConfig`] needs, because MIA itself loads with `strict=False` and
//! would silently run a model with missing pieces. Tensors the architecture
//! does not read are no error (MIA's released checkpoint holds an old
//! confidence head, [`LEGACY_TENSORS`]): they are dropped before their
//! bytes are read, the legacy ones silently, any other named in
//! [`Weights::ignored`] for the caller to warn about. A checkpoint's
//! `hyper_parameters` are checked too ([`crate::hparams`]).

use std::borrow::Cow;
use std::collections::{BTreeMap, HashSet};
use std::fmt;
use std::rc::Rc;

use crate::config::{MapperConfig, Need, LEGACY_TENSORS};
use crate::dtype;
use crate::hparams::{HyperParameterMismatch, HyperParameters};
use crate::pickle::{self, PickleError, StorageDtype, TensorRef};
use crate::preprocess::PreprocessOptions;
use crate::safetensors::{self, SafetensorsError, StoreAs};
use crate::tensor::Tensor;
use mapit_core::zip::{ZipArchive, ZipError};

/// A tensor whose shape differs from what the architecture needs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Misshapen {
    /// Tensor name (without `model.`).
    pub name: String,
    /// Shape the derived configuration needs.
    pub expected: Vec<usize>,
    /// Shape in the file.
    pub found: Vec<usize>,
}

/// Every way a weights file disagrees with the architecture (tensors it
/// does not read are not among them: see [`Weights::ignored`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Mismatch {
    /// Required tensors that are absent.
    pub missing: Vec<String>,
    /// Tensors with the wrong shape.
    pub misshapen: Vec<Misshapen>,
}

impl Mismatch {
    fn is_empty(&self) -> bool {
        self.missing.is_empty() && self.misshapen.is_empty()
    }
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "weights do not match the Mapper architecture ({} missing, {} misshapen)",
            self.missing.len(),
            self.misshapen.len()
        )?;
        for m in &self.missing {
            write!(f, "\n  missing: {m}")?;
        }
        for m in &self.misshapen {
            write!(
                f,
                "\n  misshapen: {} expected {:?}, found {:?}",
                m.name, m.expected, m.found
            )?;
        }
        Ok(())
    }
}

/// Why weights could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// The bytes are neither a ZIP checkpoint nor safetensors.
    #[error("unrecognised weights format (expected a torch .ckpt/.pt ZIP or safetensors)")]
    UnknownFormat,
    /// The checkpoint's ZIP container is broken.
    #[error(transparent)]
    Zip(#[from] ZipError),
    /// The checkpoint has no `data.pkl`.
    #[error("checkpoint archive has no data.pkl")]
    NoPickle,
    /// The pickle stream is broken or unsupported.
    #[error(transparent)]
    Pickle(#[from] PickleError),
    /// The pickle holds no dict of tensors.
    #[error("checkpoint holds no state_dict")]
    NoStateDict,
    /// A tensor's storage is absent, too short or of a type we cannot read.
    #[error("tensor {name:?}: {reason}")]
    Storage {
        /// Tensor name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// The safetensors container is broken.
    #[error(transparent)]
    Safetensors(#[from] SafetensorsError),
    /// The shapes are consistent but describe a model this crate cannot run.
    #[error("unsupported model: {0}")]
    Unsupported(String),
    /// Names or shapes disagree with the architecture.
    #[error("{0}")]
    Mismatch(Box<Mismatch>),
    /// The checkpoint's `hyper_parameters` disagree with the architecture
    /// or the preprocessing mapit runs.
    #[error("{0}")]
    HyperParameters(HyperParameterMismatch),
    /// A ranged read went wrong: a range not asked for, or answered with
    /// another length.
    #[error("ranged read: {0}")]
    Ranged(String),
}

/// Validated model weights in `f32`.
#[derive(Debug, Clone)]
pub struct Weights {
    config: MapperConfig,
    tensors: BTreeMap<String, Tensor>,
    ignored: Vec<String>,
}

impl Weights {
    /// Loads a checkpoint or safetensors file held in memory (sniffed from
    /// its first bytes).
    pub fn from_bytes(data: &[u8]) -> Result<Self, WeightsError> {
        if data.starts_with(b"PK\x03\x04") {
            Self::from_checkpoint(data)
        } else if data.len() >= 9 && data[8] == b'{' {
            Self::from_safetensors(data)
        } else {
            Err(WeightsError::UnknownFormat)
        }
    }

    /// Loads safetensors bytes.
    pub fn from_safetensors(data: &[u8]) -> Result<Self, WeightsError> {
        let views = safetensors::parse(data)?;
        Self::from_tensors(views.into_iter().map(|(k, v)| (k, v.to_tensor())).collect())
    }

    /// Loads a torch ZIP checkpoint (`torch.save` / Lightning `.ckpt`).
    pub fn from_checkpoint(data: &[u8]) -> Result<Self, WeightsError> {
        let zip = ZipArchive::parse(data)?;
        let (pkl, prefix) = find_pickle(zip.names().iter().map(String::as_str))?;
        let used = Used::of_checkpoint(state_dict_refs(&zip.read(&pkl)?)?)?;
        from_refs(used, |key| {
            zip.read(&format!("{prefix}data/{key}"))
                .map_err(|e| e.to_string())
        })
    }

    /// Validates named tensors (with or without the `model.` prefix);
    /// those the architecture does not read are dropped.
    pub fn from_tensors(tensors: BTreeMap<String, Tensor>) -> Result<Self, WeightsError> {
        let used = Used::sort_out(tensors, |t| t.shape().to_vec());
        Self::validate(used.config, used.tensors, used.ignored)
    }

    /// Checks the tensors the architecture reads (names without `model.`)
    /// against the shapes `config` needs.
    fn validate(
        config: MapperConfig,
        tensors: BTreeMap<String, Tensor>,
        ignored: Vec<String>,
    ) -> Result<Self, WeightsError> {
        let shapes: BTreeMap<&str, &[usize]> = tensors
            .iter()
            .map(|(k, v)| (k.as_str(), v.shape()))
            .collect();
        let expected = config.expected_tensors();
        let mut mismatch = Mismatch::default();
        let known: BTreeMap<&str, (&[usize], Need)> = expected
            .iter()
            .map(|(n, s, need)| (n.as_str(), (s.as_slice(), *need)))
            .collect();
        for (name, shape, need) in &expected {
            match shapes.get(name.as_str()) {
                None if *need == Need::Required => mismatch.missing.push(name.clone()),
                Some(found) if found != shape => mismatch.misshapen.push(Misshapen {
                    name: name.clone(),
                    expected: shape.clone(),
                    found: found.to_vec(),
                }),
                _ => {}
            }
        }
        mismatch.missing.sort();
        mismatch.misshapen.sort_by(|a, b| a.name.cmp(&b.name));
        if !mismatch.is_empty() {
            return Err(WeightsError::Mismatch(Box::new(mismatch)));
        }
        config.check().map_err(WeightsError::Unsupported)?;
        // Unused tensors are dropped so conversion writes only what runs.
        let tensors = tensors
            .into_iter()
            .filter(|(k, _)| {
                known
                    .get(k.as_str())
                    .is_some_and(|(_, n)| *n == Need::Required)
            })
            .collect();
        Ok(Self {
            config,
            tensors,
            ignored,
        })
    }

    /// Tensors of the file that the architecture does not read and that
    /// are not [`LEGACY_TENSORS`], sorted (names without `model.`): dropped,
    /// for the caller to warn about.
    pub fn ignored(&self) -> &[String] {
        &self.ignored
    }

    /// The one warning about [`ignored`](Self::ignored) tensors, naming
    /// them (`None` when there are none), for the CLI's stderr and the
    /// page's model note alike.
    pub fn ignored_warning(&self) -> Option<String> {
        let n = self.ignored.len();
        (n > 0).then(|| {
            format!(
                "{n} tensor{} that the Mapper architecture does not use {} ignored: {}",
                if n == 1 { "" } else { "s" },
                if n == 1 { "was" } else { "were" },
                self.ignored.join(", ")
            )
        })
    }

    /// The configuration derived from the tensor shapes.
    pub fn config(&self) -> &MapperConfig {
        &self.config
    }

    /// A tensor by name (without `model.`).
    pub fn get(&self, name: &str) -> Option<&Tensor> {
        self.tensors.get(name)
    }

    /// All tensors, sorted by name.
    pub fn tensors(&self) -> &BTreeMap<String, Tensor> {
        &self.tensors
    }

    /// Serialises to safetensors (names without `model.`).
    pub fn to_safetensors(&self, store: StoreAs) -> Vec<u8> {
        let mut meta = BTreeMap::new();
        meta.insert("format".to_string(), "mapit-mapper".to_string());
        safetensors::serialize(
            self.tensors.iter().map(|(k, v)| (k.as_str(), v)),
            store,
            &meta,
        )
    }
}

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

/// What `data.pkl` holds that matters: the state_dict's tensor views and
/// the settings of `hyper_parameters`.
pub(crate) struct Pickled {
    refs: Vec<(String, Rc<TensorRef>)>,
    hparams: HyperParameters,
}

/// Reads `data.pkl`; the rest of the pickle is let go (the views hold no
/// containers).
pub(crate) fn state_dict_refs(pkl: &[u8]) -> Result<Pickled, WeightsError> {
    let root = pickle::load(pkl)?;
    let refs = pickle::state_dict_tensors(&root);
    let hparams = HyperParameters::from_checkpoint(&root);
    pickle::unlink(&root);
    match refs {
        Some(refs) if !refs.is_empty() => Ok(Pickled { refs, hparams }),
        _ => Err(WeightsError::NoStateDict),
    }
}

/// A file's tensors (or views of them) sorted out by the architecture their
/// shapes describe: those it reads, by name without `model.`, and the names
/// of those it drops and a caller should warn about.
#[derive(Debug)]
pub(crate) struct Used<T> {
    pub(crate) config: MapperConfig,
    pub(crate) tensors: BTreeMap<String, T>,
    pub(crate) ignored: Vec<String>,
}

impl<T> Used<T> {
    fn sort_out(
        items: impl IntoIterator<Item = (String, T)>,
        shape: impl Fn(&T) -> Vec<usize>,
    ) -> Self {
        let items: BTreeMap<String, T> = items
            .into_iter()
            .map(|(k, v)| (k.strip_prefix("model.").map(str::to_string).unwrap_or(k), v))
            .collect();
        let shapes = items.iter().map(|(k, v)| (k.clone(), shape(v))).collect();
        let config = MapperConfig::from_shapes(&shapes);
        let known: HashSet<String> = config
            .expected_tensors()
            .into_iter()
            .map(|(name, _, _)| name)
            .collect();
        let (tensors, unused): (BTreeMap<_, _>, BTreeMap<_, _>) =
            items.into_iter().partition(|(k, _)| known.contains(k));
        let ignored = unused
            .into_keys()
            .filter(|k| !LEGACY_TENSORS.contains(&k.as_str()))
            .collect();
        Self {
            config,
            tensors,
            ignored,
        }
    }
}

impl Used<Rc<TensorRef>> {
    /// The views of a checkpoint's state_dict that the architecture reads,
    /// once its `hyper_parameters` are found to agree with that
    /// architecture and with the preprocessing mapit runs
    /// ([`PreprocessOptions::default`]).
    pub(crate) fn of_checkpoint(pickled: Pickled) -> Result<Self, WeightsError> {
        let used = Self::sort_out(pickled.refs, |r| {
            r.shape
                .iter()
                .map(|&d| usize::try_from(d).unwrap_or(usize::MAX))
                .collect()
        });
        pickled
            .hparams
            .check(&used.config, &PreprocessOptions::default())
            .map_err(WeightsError::HyperParameters)?;
        Ok(used)
    }
}

/// Validated weights from the state_dict's views, each storage's bytes
/// from `storage(key)` (an error there names the tensor).
pub(crate) fn from_refs<'b>(
    used: Used<Rc<TensorRef>>,
    mut storage: impl FnMut(&str) -> Result<Cow<'b, [u8]>, String>,
) -> Result<Weights, WeightsError> {
    let mut tensors = BTreeMap::new();
    for (name, r) in used.tensors {
        let t = storage(&r.storage.key)
            .and_then(|bytes| materialize(&r, &bytes))
            .map_err(|reason| WeightsError::Storage {
                name: name.clone(),
                reason,
            })?;
        tensors.insert(name, t);
    }
    Weights::validate(used.config, tensors, used.ignored)
}

/// Converts a checkpoint (or safetensors) to validated safetensors bytes:
/// the engine behind `mapit weights convert <ckpt> -o <file> [--f16]`.
pub fn convert(input: &[u8], store: StoreAs) -> Result<Vec<u8>, WeightsError> {
    Ok(Weights::from_bytes(input)?.to_safetensors(store))
}

fn decode_storage(dtype: StorageDtype, bytes: &[u8]) -> Vec<f32> {
    use crate::dtype::DType;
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

/// Gathers a strided view of a storage into a contiguous `f32` tensor.
fn materialize(r: &TensorRef, bytes: &[u8]) -> Result<Tensor, String> {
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
    let window = decode_storage(r.storage.dtype, &bytes[lo..hi]);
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
    let data = if contiguous {
        window[..numel].to_vec()
    } else {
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
        out
    };
    Tensor::new(shape, data).ok_or_else(|| "bad shape".into())
}
