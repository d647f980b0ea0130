//! Loading, validating and converting Mapper weights.
//!
//! Two inputs are understood: a PyTorch Lightning `.ckpt` (torch ZIP archive
//! with a pickled `{"state_dict": …}`, `checkpoint`) and safetensors
//! (fp32/fp16/bf16). Both end up as [`Weights`]: `f32` tensors keyed by
//! their state-dict name without the `model.` prefix, checked against the
//! [`ModelSpec`] of the configuration their shapes describe, because MIA
//! itself loads with `strict=False` and would silently run a model with
//! missing pieces. Tensors the architecture does not read are no error
//! (MIA's released checkpoint holds an old confidence head,
//! [`LEGACY_TENSORS`]): they are dropped before their bytes are read
//! (`select`), the legacy ones silently, any other named in
//! [`Weights::ignored`] for the caller to warn about. A checkpoint's
//! `hyper_parameters` are checked too ([`crate::hparams`]). The backends
//! take each tensor through [`Weights::fetch`], which checks it against the
//! spec again.
//!
//! Bytes lent for the load ([`Weights::from_bytes`]) are converted into
//! owned tensors. A file handed over as [`SharedBytes`]
//! ([`Weights::from_shared`], a memory mapping in the CLI) keeps its `f32`
//! tensors where they lie and converts only the rest (`source`);
//! [`Weights::footprint`] tells which was which.
//!
//! [`LEGACY_TENSORS`]: crate::spec::LEGACY_TENSORS

use std::collections::{BTreeMap, HashSet};

use crate::config::MapperConfig;
use crate::dtype::{self, DType};
use crate::safetensors::{self, StoreAs};
use crate::shared::SharedBytes;
use crate::spec::{ModelSpec, TensorSpec};
use crate::tensor::Tensor;

pub(crate) mod checkpoint;
mod error;
pub(crate) mod select;
pub(crate) mod source;

pub use error::{FetchError, Mismatch, Misshapen, WeightsError};
use select::Used;
use source::Source;

/// Validated model weights in `f32`, owned or used in place in the file's
/// [`SharedBytes`].
#[derive(Debug, Clone)]
pub struct Weights {
    spec: ModelSpec,
    tensors: BTreeMap<String, Tensor>,
    ignored: Vec<String>,
}

/// How the bytes of the [`Weights`]' elements are held.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Footprint {
    /// Bytes used in place in the file's [`SharedBytes`] (no copy).
    pub in_place: usize,
    /// Bytes of owned elements: converted from another stored type,
    /// gathered from a strided view, misaligned in the file, or loaded from
    /// bytes only lent ([`Weights::from_bytes`]).
    pub copied: usize,
}

impl Weights {
    /// Loads a checkpoint or safetensors file held in memory (sniffed from
    /// its first bytes); every tensor is copied out of `data`.
    pub fn from_bytes(data: &[u8]) -> Result<Self, WeightsError> {
        Self::load(&Source::copied(data))
    }

    /// Loads a checkpoint or safetensors file (sniffed from its first bytes)
    /// whose tensors stored as aligned little-endian `f32` stay where they
    /// lie in `file`, which they keep alive; the others are converted.
    pub fn from_shared(file: &SharedBytes) -> Result<Self, WeightsError> {
        Self::load(&Source::shared(file))
    }

    fn load(file: &Source<'_>) -> Result<Self, WeightsError> {
        let data = file.bytes();
        if data.starts_with(b"PK\x03\x04") {
            Self::validate(checkpoint::read(file)?)
        } else if data.len() >= 9 && data[8] == b'{' {
            Self::safetensors_in(file)
        } else {
            Err(WeightsError::UnknownFormat)
        }
    }

    /// Loads safetensors bytes.
    pub fn from_safetensors(data: &[u8]) -> Result<Self, WeightsError> {
        Self::safetensors_in(&Source::copied(data))
    }

    fn safetensors_in(file: &Source<'_>) -> Result<Self, WeightsError> {
        let views = safetensors::parse(file.bytes())?;
        let used = Used::sort_out(views, |v| v.shape.clone()).try_map(|name, v| {
            let range = v.offset..v.offset + v.bytes.len();
            file.tensor(v.shape, range, v.dtype == DType::F32, |b| {
                dtype::decode_le(v.dtype, b)
            })
            .ok_or_else(|| WeightsError::Storage {
                name: name.to_string(),
                reason: "data disagrees with the header".into(),
            })
        })?;
        Self::validate(used)
    }

    /// Loads a torch ZIP checkpoint (`torch.save` / Lightning `.ckpt`).
    pub fn from_checkpoint(data: &[u8]) -> Result<Self, WeightsError> {
        Self::validate(checkpoint::read(&Source::copied(data))?)
    }

    /// Validates named tensors (with or without the `model.` prefix);
    /// those the architecture does not read are dropped.
    pub fn from_tensors(tensors: BTreeMap<String, Tensor>) -> Result<Self, WeightsError> {
        Self::validate(Used::sort_out(tensors, |t| t.shape().to_vec()))
    }

    /// Checks the tensors the architecture reads (names without `model.`)
    /// against their spec.
    pub(crate) fn validate(used: Used<Tensor>) -> Result<Self, WeightsError> {
        let Used {
            spec,
            tensors,
            ignored,
        } = used;
        let mut mismatch = Mismatch::default();
        let mut read = HashSet::new();
        for t in spec.tensors() {
            match tensors.get(&t.name) {
                None if t.role.is_read() => mismatch.missing.push(t.name.clone()),
                Some(found) if found.shape() != t.shape => mismatch.misshapen.push(Misshapen {
                    name: t.name.clone(),
                    expected: t.shape.clone(),
                    found: found.shape().to_vec(),
                }),
                _ => {}
            }
            if t.role.is_read() {
                read.insert(t.name.as_str());
            }
        }
        mismatch.missing.sort();
        mismatch.misshapen.sort_by(|a, b| a.name.cmp(&b.name));
        if !mismatch.is_empty() {
            return Err(WeightsError::Mismatch(Box::new(mismatch)));
        }
        spec.config().check().map_err(WeightsError::Unsupported)?;
        // Unused tensors are dropped so conversion writes only what runs.
        let tensors = tensors
            .into_iter()
            .filter(|(k, _)| read.contains(k.as_str()))
            .collect();
        Ok(Self {
            spec,
            tensors,
            ignored,
        })
    }

    /// Tensors of the file that the architecture does not read and that
    /// are not [`LEGACY_TENSORS`](crate::spec::LEGACY_TENSORS), sorted
    /// (names without `model.`): dropped, for the caller to warn about.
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
        self.spec.config()
    }

    /// The tensors of that configuration, which these weights were
    /// validated against.
    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// A tensor by name (without `model.`).
    pub fn get(&self, name: &str) -> Option<&Tensor> {
        self.tensors.get(name)
    }

    /// The tensor `t` describes, checked to have its shape.
    pub fn fetch(&self, t: &TensorSpec) -> Result<&Tensor, FetchError> {
        let found = self
            .get(&t.name)
            .ok_or_else(|| FetchError::Missing(t.name.clone()))?;
        if found.shape() != t.shape {
            return Err(FetchError::Misshapen(Misshapen {
                name: t.name.clone(),
                expected: t.shape.clone(),
                found: found.shape().to_vec(),
            }));
        }
        Ok(found)
    }

    /// [`Self::fetch`] for the CPU backend, which builds from weights
    /// validated against this same spec, so a miss is a bug in this crate.
    pub(crate) fn tensor(&self, t: &TensorSpec) -> &Tensor {
        self.fetch(t)
            .unwrap_or_else(|e| panic!("validated weights: {e}"))
    }

    /// All tensors, sorted by name.
    pub fn tensors(&self) -> &BTreeMap<String, Tensor> {
        &self.tensors
    }

    /// How many of the elements' bytes are used in place and how many are
    /// owned copies.
    pub fn footprint(&self) -> Footprint {
        let mut f = Footprint::default();
        for t in self.tensors.values() {
            let bytes = std::mem::size_of_val(t.data());
            if t.is_in_place() {
                f.in_place += bytes;
            } else {
                f.copied += bytes;
            }
        }
        f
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

/// Converts a checkpoint (or safetensors) to validated safetensors bytes:
/// the engine behind `mapit weights convert <ckpt> -o <file> [--f16]`.
pub fn convert(input: &[u8], store: StoreAs) -> Result<Vec<u8>, WeightsError> {
    Ok(Weights::from_bytes(input)?.to_safetensors(store))
}
