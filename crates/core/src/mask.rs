//! BEV masks as stored on disk and consumed by Mapper.

use crate::class::BevClass;

/// Side of a BEV mask in pixels (MIA's `map_length`).
pub const MASK_SIZE: usize = 224;
/// Metres per pixel of a BEV mask (MIA's `meters_per_pixel`).
pub const METERS_PER_PIXEL: f64 = 0.5;
/// Number of channels of a full mask.
pub const NUM_CLASSES: usize = 9;

/// A 224×224×9 multi-label semantic mask, row-major, channels last (MIA's
/// `(H, W, C)` layout), one byte per value (0 or 1).
///
/// Row 0 is 56 m ahead of the camera; the camera looks up the image.
#[derive(Clone, PartialEq, Eq)]
pub struct BevMask {
    data: Vec<u8>,
}

impl Default for BevMask {
    fn default() -> Self {
        BevMask {
            data: vec![0; MASK_SIZE * MASK_SIZE * NUM_CLASSES],
        }
    }
}

impl std::fmt::Debug for BevMask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let counts: Vec<(&str, usize)> = BevClass::ALL
            .iter()
            .map(|c| (c.name(), self.count(*c)))
            .collect();
        f.debug_struct("BevMask").field("pixels", &counts).finish()
    }
}

impl BevMask {
    /// An all-false mask.
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds a mask from per-class planes (224×224 each, non-zero = set).
    pub fn from_planes(planes: &[Vec<u8>; NUM_CLASSES]) -> Self {
        let mut m = BevMask::new();
        for (c, plane) in planes.iter().enumerate() {
            for (i, &v) in plane.iter().enumerate().take(MASK_SIZE * MASK_SIZE) {
                m.data[i * NUM_CLASSES + c] = (v != 0) as u8;
            }
        }
        m
    }

    /// Whether `class` is set at (row, col).
    pub fn get(&self, row: usize, col: usize, class: BevClass) -> bool {
        self.data[(row * MASK_SIZE + col) * NUM_CLASSES + class.channel()] != 0
    }

    /// Sets or clears `class` at (row, col).
    pub fn set(&mut self, row: usize, col: usize, class: BevClass, on: bool) {
        self.data[(row * MASK_SIZE + col) * NUM_CLASSES + class.channel()] = on as u8;
    }

    /// The raw `(224, 224, 9)` bytes, each 0 or 1.
    pub fn as_bytes(&self) -> &[u8] {
        &self.data
    }

    /// The raw bytes for writing. Callers must store only 0 or 1.
    pub fn as_bytes_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// Takes raw `(224, 224, 9)` bytes; `None` if the length is wrong.
    pub fn from_bytes(data: Vec<u8>) -> Option<Self> {
        (data.len() == MASK_SIZE * MASK_SIZE * NUM_CLASSES).then(|| BevMask {
            data: data.into_iter().map(|v| (v != 0) as u8).collect(),
        })
    }

    /// Number of pixels where `class` is set.
    pub fn count(&self, class: BevClass) -> usize {
        self.data
            .iter()
            .skip(class.channel())
            .step_by(NUM_CLASSES)
            .filter(|&&v| v != 0)
            .count()
    }

    /// One channel as a 224×224 plane of 0/1 bytes.
    pub fn plane(&self, class: BevClass) -> Vec<u8> {
        self.data
            .iter()
            .skip(class.channel())
            .step_by(NUM_CLASSES)
            .copied()
            .collect()
    }

    /// The six Mapper channels `(224, 224, 6)`, in Mapper's class order.
    pub fn mapper_view(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(MASK_SIZE * MASK_SIZE * 6);
        for px in self.data.chunks_exact(NUM_CLASSES) {
            out.extend(BevClass::MAPPER.iter().map(|c| px[c.channel()]));
        }
        out
    }

    /// An RGB picture of the mask in the shared palette on a white ground,
    /// classes painted in [`BevClass::PAINT_ORDER`].
    pub fn to_rgb(&self) -> Vec<u8> {
        let mut rgb = vec![255u8; MASK_SIZE * MASK_SIZE * 3];
        for (i, px) in self.data.chunks_exact(NUM_CLASSES).enumerate() {
            for c in BevClass::PAINT_ORDER {
                if px[c.channel()] != 0 {
                    rgb[i * 3..i * 3 + 3].copy_from_slice(&c.color());
                }
            }
        }
        rgb
    }
}

/// Value of a visible pixel in a visibility ("flood") mask.
pub const VISIBLE: u8 = 0;
/// Value of a hidden pixel in a visibility mask (MIA's 0.5 × 255 cast).
pub const HIDDEN: u8 = 127;

/// A 224×224 visibility mask: [`VISIBLE`] (0) or [`HIDDEN`] (127) per pixel.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct VisibilityMask {
    /// Row-major pixel values.
    pub data: Vec<u8>,
}

impl VisibilityMask {
    /// Whether (row, col) is visible.
    pub fn is_visible(&self, row: usize, col: usize) -> bool {
        self.data[row * MASK_SIZE + col] == VISIBLE
    }

    /// Number of visible pixels.
    pub fn visible_count(&self) -> usize {
        self.data.iter().filter(|&&v| v == VISIBLE).count()
    }
}
