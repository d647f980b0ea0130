//! Why weights could not be loaded ([`WeightsError`]) or a tensor fetched
//! ([`FetchError`]), and the listing of every disagreement with the
//! architecture ([`Mismatch`]) that MIA's `strict=False` would have hidden.

use std::fmt;

use crate::hparams::HyperParameterMismatch;
use crate::pickle::PickleError;
use crate::safetensors::SafetensorsError;
use mapit_core::zip::ZipError;

/// A tensor whose shape differs from what the architecture needs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Misshapen {
    /// Tensor name (without `model.`).
    pub name: String,
    /// Shape the spec of the derived configuration needs.
    pub expected: Vec<usize>,
    /// Shape in the file.
    pub found: Vec<usize>,
}

/// Every way a weights file disagrees with the architecture (tensors it
/// does not read are not among them: see
/// [`Weights::ignored`](super::Weights::ignored)).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Mismatch {
    /// Required tensors that are absent.
    pub missing: Vec<String>,
    /// Tensors with the wrong shape.
    pub misshapen: Vec<Misshapen>,
}

impl Mismatch {
    pub(crate) fn is_empty(&self) -> bool {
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

/// Why [`Weights::fetch`](super::Weights::fetch) has no tensor for a
/// [`TensorSpec`](crate::spec::TensorSpec).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FetchError {
    /// No tensor of that name is kept (not in the file, or not one this
    /// architecture reads).
    #[error("weights lack {0}")]
    Missing(String),
    /// The tensor kept under that name has another shape.
    #[error("{} has shape {:?}, expected {:?}", .0.name, .0.found, .0.expected)]
    Misshapen(Misshapen),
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
