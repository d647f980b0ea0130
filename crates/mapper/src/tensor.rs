//! A minimal dense, row-major `f32` tensor.
//!
//! The model only needs contiguous storage plus a shape; views, broadcasting
//! and strides are handled by the individual operators, which keeps this type
//! trivially shareable between the weight loader and the backend. The
//! elements are either owned or, for weights stored as aligned
//! little-endian `f32`, the bytes of the file itself ([`SharedBytes`]), so
//! loading a mapped file copies nothing; [`Tensor::data`] reads both alike.

use std::fmt;
use std::ops::Range;

use crate::shared::SharedBytes;

/// A dense row-major `f32` tensor.
#[derive(Clone)]
pub struct Tensor {
    shape: Vec<usize>,
    elements: Elements,
}

/// Where a tensor's elements live.
#[derive(Clone)]
enum Elements {
    Owned(Vec<f32>),
    /// `range` of `bytes`: checked when made to be whole `f32`s, aligned,
    /// on a little-endian target.
    InPlace {
        bytes: SharedBytes,
        range: Range<usize>,
    },
}

impl Tensor {
    /// Wraps `data` with `shape`; `None` if the element counts disagree.
    pub fn new(shape: Vec<usize>, data: Vec<f32>) -> Option<Self> {
        (shape.iter().product::<usize>() == data.len()).then_some(Self {
            shape,
            elements: Elements::Owned(data),
        })
    }

    /// The little-endian `f32` elements at `range` of `bytes`, used where
    /// they lie; `None` when they cannot be (the range is outside the
    /// buffer, not 4-byte aligned in memory, of another element count than
    /// `shape`, or the target is big-endian): the caller converts them.
    pub(crate) fn in_place(
        shape: Vec<usize>,
        bytes: &SharedBytes,
        range: Range<usize>,
    ) -> Option<Self> {
        if cfg!(target_endian = "big") {
            return None;
        }
        let elements: &[f32] =
            bytemuck::try_cast_slice(bytes.as_slice().get(range.clone())?).ok()?;
        (shape.iter().product::<usize>() == elements.len()).then(|| Self {
            shape,
            elements: Elements::InPlace {
                bytes: bytes.clone(),
                range,
            },
        })
    }

    /// A tensor of zeros.
    pub fn zeros(shape: Vec<usize>) -> Self {
        let n = shape.iter().product();
        Self {
            shape,
            elements: Elements::Owned(vec![0.0; n]),
        }
    }

    /// The shape, outermost dimension first.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// The elements in row-major order.
    pub fn data(&self) -> &[f32] {
        match &self.elements {
            Elements::Owned(v) => v,
            // Checked in `in_place`; the owner gives the same bytes each time.
            Elements::InPlace { bytes, range } => {
                bytemuck::cast_slice(&bytes.as_slice()[range.clone()])
            }
        }
    }

    /// Mutable access to the elements in row-major order; elements used in
    /// place are copied first (the shared buffer is never written).
    pub fn data_mut(&mut self) -> &mut [f32] {
        if let Elements::InPlace { .. } = self.elements {
            self.elements = Elements::Owned(self.data().to_vec());
        }
        match &mut self.elements {
            Elements::Owned(v) => v,
            Elements::InPlace { .. } => unreachable!("made owned above"),
        }
    }

    /// Consumes the tensor and returns its elements (a copy of those used
    /// in place).
    pub fn into_data(self) -> Vec<f32> {
        match self.elements {
            Elements::Owned(v) => v,
            Elements::InPlace { .. } => self.data().to_vec(),
        }
    }

    /// Whether the elements are used in place in a [`SharedBytes`] buffer
    /// rather than owned.
    pub fn is_in_place(&self) -> bool {
        matches!(self.elements, Elements::InPlace { .. })
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.data().len()
    }

    /// Whether the tensor has no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Same data, new shape; `None` if the element counts disagree.
    pub fn reshape(self, shape: Vec<usize>) -> Option<Self> {
        (shape.iter().product::<usize>() == self.len()).then_some(Self {
            shape,
            elements: self.elements,
        })
    }
}

/// Equal shapes and elements, wherever the elements live.
impl PartialEq for Tensor {
    fn eq(&self, other: &Self) -> bool {
        self.shape == other.shape && self.data() == other.data()
    }
}

impl fmt::Debug for Tensor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Printing megabytes of weights is never what a debug print wants.
        f.debug_struct("Tensor")
            .field("shape", &self.shape)
            .field("len", &self.len())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An owner whose bytes are 8-byte aligned, whatever the allocator does
    /// for a `Vec<u8>`.
    struct Aligned(Vec<u64>);

    impl AsRef<[u8]> for Aligned {
        fn as_ref(&self) -> &[u8] {
            bytemuck::cast_slice(&self.0)
        }
    }

    fn buffer(values: &[f32]) -> SharedBytes {
        let mut words = vec![0u64; values.len().div_ceil(2) + 1];
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(&mut words);
        for (c, v) in bytes.chunks_exact_mut(4).zip(values) {
            c.copy_from_slice(&v.to_le_bytes());
        }
        SharedBytes::new(Aligned(words))
    }

    #[test]
    fn elements_in_place_read_like_owned_ones_and_copy_on_write() {
        let bytes = buffer(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        let t = Tensor::in_place(vec![2, 2], &bytes, 4..20).unwrap();
        assert!(t.is_in_place());
        assert_eq!(t.data(), [2.0, 3.0, 4.0, 5.0]);
        assert_eq!(
            t.data().as_ptr().cast::<u8>(),
            bytes.as_slice()[4..].as_ptr()
        );
        assert_eq!(
            t,
            Tensor::new(vec![2, 2], vec![2.0, 3.0, 4.0, 5.0]).unwrap()
        );
        assert_eq!(t.clone().into_data(), [2.0, 3.0, 4.0, 5.0]);
        let r = t.clone().reshape(vec![4]).unwrap();
        assert!(r.is_in_place() && r.shape() == [4]);
        let mut w = t.clone();
        w.data_mut()[0] = 9.0;
        assert!(!w.is_in_place());
        assert_eq!(w.data(), [9.0, 3.0, 4.0, 5.0]);
        assert_eq!(t.data()[0], 2.0, "the shared buffer is never written");
    }

    #[test]
    fn misaligned_short_or_outside_ranges_are_not_used_in_place() {
        let bytes = buffer(&[1.0, 2.0, 3.0]);
        assert!(Tensor::in_place(vec![2], &bytes, 1..9).is_none());
        assert!(Tensor::in_place(vec![3], &bytes, 0..8).is_none());
        assert!(Tensor::in_place(vec![2], &bytes, 0..7).is_none());
        assert!(Tensor::in_place(vec![2], &bytes, 100..108).is_none());
    }
}
