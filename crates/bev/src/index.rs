//! A uniform grid over scene shapes, so a pose touches only what is near it.
//!
//! Cities are a few kilometres across and masks see 80 m around the camera;
//! a flat grid of 64 px (32 m) cells answers "which shapes can reach this
//! disc" with a handful of cell visits and no tree to balance.

use tiny_skia::Rect;

const CELL_PX: f32 = 64.0;

/// Shape indices bucketed by grid cell.
pub struct GridIndex {
    origin: (f32, f32),
    cols: usize,
    rows: usize,
    cells: Vec<Vec<u32>>,
}

impl GridIndex {
    /// Indexes shapes by their bounding boxes.
    pub fn new(bounds: &[Rect]) -> GridIndex {
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for b in bounds {
            x0 = x0.min(b.left());
            y0 = y0.min(b.top());
            x1 = x1.max(b.right());
            y1 = y1.max(b.bottom());
        }
        if bounds.is_empty() {
            (x0, y0, x1, y1) = (0.0, 0.0, 1.0, 1.0);
        }
        let cols = (((x1 - x0) / CELL_PX).ceil() as usize).clamp(1, 1 << 14);
        let rows = (((y1 - y0) / CELL_PX).ceil() as usize).clamp(1, 1 << 14);
        let mut g = GridIndex {
            origin: (x0, y0),
            cols,
            rows,
            cells: vec![Vec::new(); cols * rows],
        };
        for (i, b) in bounds.iter().enumerate() {
            let (c0, r0, c1, r1) = g.cell_range(b.left(), b.top(), b.right(), b.bottom());
            for r in r0..=r1 {
                for c in c0..=c1 {
                    g.cells[r * cols + c].push(i as u32);
                }
            }
        }
        g
    }

    fn cell_range(&self, x0: f32, y0: f32, x1: f32, y1: f32) -> (usize, usize, usize, usize) {
        let cx =
            |x: f32| (((x - self.origin.0) / CELL_PX).floor().max(0.0) as usize).min(self.cols - 1);
        let cy =
            |y: f32| (((y - self.origin.1) / CELL_PX).floor().max(0.0) as usize).min(self.rows - 1);
        (cx(x0), cy(y0), cx(x1), cy(y1))
    }

    /// Indices of shapes whose boxes may intersect the square of half-side
    /// `r` around (x, y), each once, ascending (so drawing order is stable).
    pub fn query(&self, x: f32, y: f32, r: f32, out: &mut Vec<u32>) {
        out.clear();
        let (c0, r0, c1, r1) = self.cell_range(x - r, y - r, x + r, y + r);
        for row in r0..=r1 {
            for col in c0..=c1 {
                out.extend_from_slice(&self.cells[row * self.cols + col]);
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}
