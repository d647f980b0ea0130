//! `f32` buffers that start on a cache-line boundary.
//!
//! The matrix kernel loads whole 64-byte vectors of packed operands; from a
//! plain `Vec<f32>` (16-byte aligned at best) every such load straddles two
//! cache lines, which costs a second load slot each time. The buffers here
//! over-allocate by one line and start at its first aligned element, so no
//! `unsafe` is needed.

/// Floats per 64-byte cache line.
const LINE: usize = 16;

/// A zero-initialised `f32` buffer of fixed length whose first element is
/// 64-byte aligned.
#[derive(Debug, Default)]
pub struct AlignedVec {
    buf: Vec<f32>,
    off: usize,
    len: usize,
}

impl AlignedVec {
    /// `len` zeros.
    pub fn zeroed(len: usize) -> Self {
        let mut v = Self::default();
        v.grow(len);
        v
    }

    /// Makes the buffer at least `len` long (new elements zero, existing ones
    /// kept only when no reallocation is needed: callers treat the contents
    /// as scratch) and returns its first `len` elements.
    pub fn grow(&mut self, len: usize) -> &mut [f32] {
        if self.buf.len() < self.off + len || self.buf.is_empty() {
            self.buf = vec![0.0; len + LINE];
            self.off = self.buf.as_ptr().align_offset(LINE * 4).min(LINE);
            self.len = len;
        }
        self.len = self.len.max(len);
        &mut self.buf[self.off..self.off + len]
    }

    /// The elements.
    pub fn as_slice(&self) -> &[f32] {
        &self.buf[self.off..self.off + self.len]
    }

    /// The elements, mutably.
    pub fn as_mut_slice(&mut self) -> &mut [f32] {
        &mut self.buf[self.off..self.off + self.len]
    }
}

/// Not derived: a copy of `buf` lies wherever the allocator puts it, so the
/// copy's first element is found again rather than at the same `off`.
impl Clone for AlignedVec {
    fn clone(&self) -> Self {
        let mut v = Self::zeroed(self.len);
        v.as_mut_slice().copy_from_slice(self.as_slice());
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_on_a_line_and_keeps_its_length() {
        for len in [0, 1, 15, 16, 17, 1000] {
            let mut v = AlignedVec::zeroed(len);
            assert_eq!(v.as_slice().len(), len);
            assert!(v.as_slice().iter().all(|&x| x == 0.0));
            assert_eq!(v.as_slice().as_ptr() as usize % 64, 0);
            let g = v.grow(len + 100);
            assert_eq!(g.len(), len + 100);
            assert_eq!(g.as_ptr() as usize % 64, 0);
        }
    }

    #[test]
    fn a_clone_is_aligned_and_equal() {
        // Many live buffers, so that some copies land off the line the
        // original's offset was computed for.
        let originals: Vec<AlignedVec> = (1..64)
            .map(|len| {
                let mut v = AlignedVec::zeroed(len);
                v.as_mut_slice()
                    .iter_mut()
                    .enumerate()
                    .for_each(|(i, x)| *x = i as f32);
                v
            })
            .collect();
        let copies: Vec<AlignedVec> = originals.iter().map(Clone::clone).collect();
        for (o, c) in originals.iter().zip(&copies) {
            assert_eq!(c.as_slice(), o.as_slice());
            assert_eq!(c.as_slice().as_ptr() as usize % 64, 0);
        }
    }
}
