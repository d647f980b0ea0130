//! Class frequencies over the observable area of BEV masks, and the class
//! weights they imply.
//!
//! Only Mapper's 100 × 100 window of each mask is counted (rows 12..112,
//! columns 62..162 of the 224 × 224 mask), where the visibility mask says
//! visible and, when the camera is known, inside its horizontal field of
//! view: the area Mapper is trained and evaluated on.

use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
use mapit_core::{BevClass, BevMask, VisibilityMask};
use serde::{Deserialize, Serialize};

const ROW0: usize = 12;
const COL0: usize = 62;
const GRID: usize = 100;

/// Accumulated counts over many masks.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ClassStats {
    /// Masks counted.
    pub masks: u64,
    /// Observable pixels counted.
    pub observable_pixels: u64,
    /// Per class (MIA channel order), observable pixels where it is set.
    pub pixels: [u64; NUM_CLASSES],
    /// Per class, masks where it is set somewhere in the observable area.
    pub present: [u64; NUM_CLASSES],
}

impl ClassStats {
    /// Counts one mask. `half_fov_tan` is tan(half the horizontal field of
    /// view) of the camera, if known (`cx / fx` for a centred PINHOLE).
    pub fn add(&mut self, mask: &BevMask, vis: Option<&VisibilityMask>, half_fov_tan: Option<f64>) {
        self.masks += 1;
        let mut seen = [false; NUM_CLASSES];
        for r in 0..GRID {
            // Cell centres: z = 50 − 0.5·r metres ahead, x = −25 + 0.5·(c + ½)…
            let z = (GRID - r) as f64 * 0.5 - 0.25;
            for c in 0..GRID {
                let x = (c as f64 - 50.0) * 0.5 + 0.25;
                if half_fov_tan.is_some_and(|t| x.abs() > z * t) {
                    continue;
                }
                let (mr, mc) = (ROW0 + r, COL0 + c);
                if vis.is_some_and(|v| !v.is_visible(mr, mc)) {
                    continue;
                }
                self.observable_pixels += 1;
                let px = &mask.as_bytes()[(mr * MASK_SIZE + mc) * NUM_CLASSES..][..NUM_CLASSES];
                for (k, &v) in px.iter().enumerate() {
                    if v != 0 {
                        self.pixels[k] += 1;
                        seen[k] = true;
                    }
                }
            }
        }
        for (k, s) in seen.iter().enumerate() {
            self.present[k] += *s as u64;
        }
    }

    /// Adds another accumulation.
    pub fn merge(&mut self, o: &ClassStats) {
        self.masks += o.masks;
        self.observable_pixels += o.observable_pixels;
        for k in 0..NUM_CLASSES {
            self.pixels[k] += o.pixels[k];
            self.present[k] += o.present[k];
        }
    }

    /// Fraction of observable pixels where each class is set.
    pub fn pixel_frequency(&self) -> [f64; NUM_CLASSES] {
        let n = self.observable_pixels.max(1) as f64;
        self.pixels.map(|p| p as f64 / n)
    }

    /// Weights for Mapper's six classes. `inverse_frequency`: 1/frequency,
    /// scaled so the most frequent class weighs 1. `presence`: 1 / the
    /// fraction of masks in which the class appears at all, which is the
    /// form MIA's released weights take (road 1.0035, crossing 4.35,
    /// terrain 6.70, parking 7.56).
    pub fn mapper_weights(&self) -> MapperWeights {
        let f = self.pixel_frequency();
        let freq: Vec<f64> = BevClass::MAPPER.iter().map(|c| f[c.channel()]).collect();
        let max = freq.iter().cloned().fold(0.0, f64::max);
        let masks = self.masks.max(1) as f64;
        MapperWeights {
            classes: BevClass::MAPPER
                .iter()
                .map(|c| c.name().to_string())
                .collect(),
            inverse_frequency: freq
                .iter()
                .map(|&x| if x > 0.0 { max / x } else { 0.0 })
                .collect(),
            presence: BevClass::MAPPER
                .iter()
                .map(|c| {
                    let p = self.present[c.channel()] as f64 / masks;
                    if p > 0.0 {
                        1.0 / p
                    } else {
                        0.0
                    }
                })
                .collect(),
        }
    }
}

/// Class weights for Mapper's six classes, two ways.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapperWeights {
    /// Class names in Mapper's order.
    pub classes: Vec<String>,
    /// Most frequent class / class frequency.
    pub inverse_frequency: Vec<f64>,
    /// 1 / fraction of masks with the class present.
    pub presence: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_only_the_observable_window() {
        let mut m = BevMask::new();
        // Road everywhere in the left half of the full mask.
        for r in 0..MASK_SIZE {
            for c in 0..112 {
                m.set(r, c, BevClass::Road, true);
            }
        }
        let mut s = ClassStats::default();
        s.add(&m, None, None);
        assert_eq!(s.observable_pixels, 10_000);
        // Columns 62..112 of the window: 50 of 100.
        assert_eq!(s.pixels[0], 5_000);
        assert_eq!(s.present[0], 1);
        // A 90° field of view keeps the cells with |x| ≤ z.
        let mut s = ClassStats::default();
        s.add(&m, None, Some(1.0));
        let expected = (0..GRID)
            .map(|r| {
                let z = (GRID - r) as f64 * 0.5 - 0.25;
                (0..GRID)
                    .filter(|&c| ((c as f64 - 50.0) * 0.5 + 0.25).abs() <= z)
                    .count() as u64
            })
            .sum::<u64>();
        assert_eq!(s.observable_pixels, expected);
        assert!(expected < 10_000 && expected > 5_000);
        let w = s.mapper_weights();
        assert_eq!(w.presence[0], 1.0);
        assert_eq!(w.inverse_frequency[0], 1.0);
        assert_eq!(w.presence[1], 0.0);
    }
}
