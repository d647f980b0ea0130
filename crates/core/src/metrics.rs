//! MIA's BEV metrics, shared by `mapit eval`
//! and the browser app so that the IoU a visitor sees for one pair is
//! computed exactly as the dataset evaluation computes it.
//!
//! Predictions live on Mapper's 100×100 grid (row 0 is 50 m ahead), which
//! is the window rows 12..112, columns 62..162 of a 224×224 [`BevMask`].
//! Per class, a pixel is predicted when p > 0.5; true and false positives
//! and false negatives are pooled over the observable area: inside the
//! camera frustum, where the visibility mask, min–max normalised over the
//! window as MIA's loader does, is 0.

use crate::mask::MASK_SIZE;
use crate::{BevClass, BevMask};

/// Side of Mapper's output grid in cells.
pub const GRID: usize = 100;
/// First mask row of Mapper's window.
pub const ROW0: usize = 12;
/// First mask column of Mapper's window.
pub const COL0: usize = 62;

/// Index into a 224×224 plane of grid cell `i` (row-major on the grid).
pub fn mask_index(i: usize) -> usize {
    (ROW0 + i / GRID) * MASK_SIZE + COL0 + i % GRID
}

/// Pixel counts of one class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Confusion {
    /// Predicted and true.
    pub tp: u64,
    /// Predicted, not true.
    pub fp: u64,
    /// True, not predicted.
    pub fn_: u64,
}

impl Confusion {
    /// `tp / (tp + fp + fn + 1e-6)`, MIA's form (0 for an empty class).
    pub fn iou(&self) -> f64 {
        self.tp as f64 / ((self.tp + self.fp + self.fn_) as f64 + 1e-6)
    }
}

/// Counts of Mapper's six classes, in [`BevClass::MAPPER`] order, pooled
/// over any number of pairs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scores {
    /// One per Mapper class.
    pub classes: [Confusion; 6],
    /// Observable grid cells counted so far.
    pub observable: u64,
    /// Pairs added.
    pub samples: usize,
}

/// Which grid cells are observable: `valid` (the frustum, one per cell)
/// and, when there is one, the 224×224 visibility plane (`flood`, MIA's
/// `flood_fill`) normalised over the window as MIA's loader does.
pub fn observable(valid: &[bool], flood: Option<&[u8]>) -> Vec<bool> {
    let conf: Vec<f64> = match flood {
        Some(f) => {
            let vals: Vec<f64> = (0..GRID * GRID).map(|i| f[mask_index(i)] as f64).collect();
            let (lo, hi) = vals
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
            vals.iter().map(|x| (x - lo) / (hi - lo + 1e-6)).collect()
        }
        None => vec![0.0; GRID * GRID],
    };
    valid
        .iter()
        .zip(conf)
        .map(|(&v, c)| v && c == 0.0)
        .collect()
}

impl Scores {
    /// Adds one pair: `prob` is `(6, 100, 100)` in Mapper's class order,
    /// `observable` one flag per grid cell (see [`observable`]), `mask` the
    /// pair's ground truth.
    ///
    /// # Panics
    /// If `prob` or `observable` have the wrong length (a caller bug: both
    /// come from the model or from files whose shapes were checked).
    pub fn add(&mut self, prob: &[f32], observable: &[bool], mask: &BevMask) {
        assert_eq!(prob.len(), 6 * GRID * GRID, "prob must be (6, 100, 100)");
        assert_eq!(
            observable.len(),
            GRID * GRID,
            "observable must be (100, 100)"
        );
        self.samples += 1;
        let bytes = mask.as_bytes();
        for (i, _) in observable.iter().enumerate().filter(|(_, &o)| o) {
            self.observable += 1;
            let full = mask_index(i);
            for (k, class) in BevClass::MAPPER.iter().enumerate() {
                let y = bytes[full * crate::mask::NUM_CLASSES + class.channel()] != 0;
                let p = prob[k * GRID * GRID + i] > 0.5;
                let c = &mut self.classes[k];
                match (p, y) {
                    (true, true) => c.tp += 1,
                    (true, false) => c.fp += 1,
                    (false, true) => c.fn_ += 1,
                    (false, false) => {}
                }
            }
        }
    }

    /// Per-class IoU in [`BevClass::MAPPER`] order.
    pub fn iou(&self) -> [f64; 6] {
        self.classes.map(|c| c.iou())
    }

    /// The macro mean of the six IoUs.
    pub fn miou_macro(&self) -> f64 {
        self.iou().iter().sum::<f64>() / 6.0
    }

    /// The mean of road and sidewalk.
    pub fn miou_road_sidewalk(&self) -> f64 {
        let iou = self.iou();
        (iou[0] + iou[2]) / 2.0
    }

    /// MIA's `miou_observable`: counts pooled over classes.
    pub fn miou_pooled(&self) -> f64 {
        let (tp, all) = self
            .classes
            .iter()
            .fold((0, 0), |(a, b), c| (a + c.tp, b + c.tp + c.fp + c.fn_));
        if all > 0 {
            tp as f64 / all as f64
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_one_road_stripe() {
        // Road on grid columns 40..60 of every row; the prediction says road
        // on columns 50..70: 10 true, 10 missed, 10 false per row.
        let mut mask = BevMask::new();
        for r in 0..MASK_SIZE {
            for c in COL0 + 40..COL0 + 60 {
                mask.set(r, c, BevClass::Road, true);
            }
        }
        let mut prob = vec![0.0f32; 6 * GRID * GRID];
        for r in 0..GRID {
            for c in 50..70 {
                prob[r * GRID + c] = 0.9;
            }
        }
        let valid = vec![true; GRID * GRID];
        let mut s = Scores::default();
        s.add(&prob, &observable(&valid, None), &mask);
        let road = s.classes[0];
        assert_eq!((road.tp, road.fp, road.fn_), (1000, 1000, 1000));
        assert!((s.iou()[0] - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(s.classes[1], Confusion::default());
        assert!((s.miou_pooled() - 1.0 / 3.0).abs() < 1e-9);
    }

    #[test]
    fn hidden_cells_and_cells_outside_the_frustum_do_not_count() {
        let mut flood = vec![0u8; MASK_SIZE * MASK_SIZE];
        // Hide grid row 0 entirely.
        for c in 0..GRID {
            flood[mask_index(c)] = 127;
        }
        let mut valid = vec![true; GRID * GRID];
        valid[GRID + 5] = false;
        let o = observable(&valid, Some(&flood));
        assert_eq!(o.iter().filter(|&&x| x).count(), GRID * GRID - GRID - 1);
        assert!(!o[3] && !o[GRID + 5] && o[GRID + 6]);
    }
}
