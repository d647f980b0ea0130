//! A byte buffer that tensors share instead of copying: the weights file as
//! its caller holds it (a memory mapping in the CLI), so `f32` tensors
//! stored little-endian and aligned are used where they lie. The crate
//! does no I/O; whoever opens the file owns the buffer and hands it over
//! through [`SharedBytes::new`].

use std::fmt;
use std::sync::Arc;

/// An immutable, cheaply cloned byte buffer owned by something the caller
/// chose (`memmap2::Mmap`, `Vec<u8>`, …).
///
/// The owner's [`AsRef`] must give the same bytes every time: tensors
/// check their alignment once, when they are made, and a later call that
/// answered other bytes would make [`Tensor::data`](crate::Tensor::data)
/// panic.
#[derive(Clone)]
pub struct SharedBytes {
    owner: Arc<dyn AsRef<[u8]> + Send + Sync>,
}

impl SharedBytes {
    /// Shares `owner`'s bytes.
    pub fn new(owner: impl AsRef<[u8]> + Send + Sync + 'static) -> Self {
        Self {
            owner: Arc::new(owner),
        }
    }

    /// The bytes.
    pub fn as_slice(&self) -> &[u8] {
        (*self.owner).as_ref()
    }

    /// Number of bytes.
    pub fn len(&self) -> usize {
        self.as_slice().len()
    }

    /// Whether there are no bytes.
    pub fn is_empty(&self) -> bool {
        self.as_slice().is_empty()
    }
}

impl From<Vec<u8>> for SharedBytes {
    fn from(bytes: Vec<u8>) -> Self {
        Self::new(bytes)
    }
}

impl AsRef<[u8]> for SharedBytes {
    fn as_ref(&self) -> &[u8] {
        self.as_slice()
    }
}

impl fmt::Debug for SharedBytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SharedBytes")
            .field("len", &self.len())
            .finish()
    }
}
