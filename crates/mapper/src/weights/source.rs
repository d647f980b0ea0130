//! The bytes a weights file's tensors are taken from, and the one choice
//! loading makes for each tensor: use its elements where they lie (in a
//! [`SharedBytes`] buffer, stored as `f32` little-endian and aligned) or
//! convert them into owned `f32`s (f16/bf16 or integers stored, a strided
//! view, misaligned, a big-endian target, or bytes only lent for the load).

use std::borrow::Cow;
use std::ops::Range;

use crate::shared::SharedBytes;
use crate::tensor::Tensor;

/// A file, or one entry of it, being loaded.
pub(crate) struct Source<'a> {
    bytes: Cow<'a, [u8]>,
    /// The shared buffer that `bytes` lie in, and where they start in it.
    shared: Option<(&'a SharedBytes, usize)>,
}

impl<'a> Source<'a> {
    /// Bytes lent for the load only: every tensor is converted.
    pub(crate) fn copied(bytes: impl Into<Cow<'a, [u8]>>) -> Self {
        Self {
            bytes: bytes.into(),
            shared: None,
        }
    }

    /// All of a shared buffer.
    pub(crate) fn shared(bytes: &'a SharedBytes) -> Self {
        Self {
            bytes: Cow::Borrowed(bytes.as_slice()),
            shared: Some((bytes, 0)),
        }
    }

    /// The bytes.
    pub(crate) fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// Whether tensors may be used in place in these bytes.
    pub(crate) fn is_shared(&self) -> bool {
        self.shared.is_some()
    }

    /// `range` of these bytes (an archive's entry), still shared where
    /// these are; `None` when it reaches past them.
    pub(crate) fn part(&self, range: Range<usize>) -> Option<Source<'_>> {
        let bytes = self.bytes.get(range.clone())?;
        Some(Source {
            bytes: Cow::Borrowed(bytes),
            shared: self.shared.map(|(s, at)| (s, at + range.start)),
        })
    }

    /// The elements at `range` of these bytes as a `shape` tensor: in place
    /// when they are `f32` (`is_f32`) in a shared buffer and aligned, else
    /// `decode`d into owned ones. `None` when `range` reaches past the
    /// bytes or holds another element count than `shape`.
    pub(crate) fn tensor(
        &self,
        shape: Vec<usize>,
        range: Range<usize>,
        is_f32: bool,
        decode: impl FnOnce(&[u8]) -> Vec<f32>,
    ) -> Option<Tensor> {
        let bytes = self.bytes.get(range.clone())?;
        if let (true, Some((shared, at))) = (is_f32, self.shared) {
            let in_place = at + range.start..at + range.end;
            if let Some(t) = Tensor::in_place(shape.clone(), shared, in_place) {
                return Some(t);
            }
        }
        Tensor::new(shape, decode(bytes))
    }
}
