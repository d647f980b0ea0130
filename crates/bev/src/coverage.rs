//! Exact-area coverage accumulation: the fast fill behind every mask.
//!
//! MIA keeps every pixel a shape touches at all (cairo's anti-aliased
//! alpha ≠ 0). The cheapest way to know, per pixel, how much of it a set of
//! outlines covers is the signed-area accumulation used by font
//! rasterisers: every edge deposits, in the cells of the rows it crosses,
//! the change in covered area it causes to its right; a running sum along
//! each row then gives the winding-weighted coverage of every pixel. It
//! costs one pass over the edges plus one over the pixels, with no sorting
//! and no per-shape set-up, which is what makes a mask take well under a
//! millisecond.
//!
//! Shapes are stored with positive winding (see `scene`), so overlapping
//! shapes of a class add up and the union is `coverage > 0`. tiny-skia's
//! own anti-aliased fill (4× supersampled) is kept as the reference the
//! tests compare against ([`crate::render::Rasterizer::TinySkia`]).

use tiny_skia::{Point, Transform};

use crate::geometry::Polygons;

/// Coverage of `C` classes over a `w × h` pixel grid, accumulated in one
/// buffer with the classes interleaved per cell, so that resolving all of
/// them into a channels-last mask is one contiguous pass. Each cell holds
/// `L ≥ C` lanes (a multiple of 4) so the row sums vectorise.
pub struct Coverage<const C: usize, const L: usize> {
    w: usize,
    h: usize,
    /// Row-major, `w + 2` cells a row, `L` values a cell: area deltas,
    /// summed along rows.
    acc: Vec<f32>,
    touched: bool,
}

impl<const C: usize, const L: usize> Coverage<C, L> {
    /// An empty grid.
    pub fn new(w: usize, h: usize) -> Self {
        assert!(
            L >= C && L.is_multiple_of(4),
            "lanes must cover the classes"
        );
        Coverage {
            w,
            h,
            acc: vec![0.0; (w + 2) * h * L],
            touched: false,
        }
    }

    /// Adds closed polygons, mapped through `ts`, to class `class`.
    pub fn add_polygons(&mut self, class: usize, polys: &Polygons, ts: &Transform) {
        let map = |p: &Point| {
            (
                ts.sx * p.x + ts.kx * p.y + ts.tx,
                ts.ky * p.x + ts.sy * p.y + ts.ty,
            )
        };
        for contour in polys.contours() {
            let Some(first) = contour.first() else {
                continue;
            };
            let first = map(first);
            let mut last = first;
            for p in &contour[1..] {
                let p = map(p);
                self.line(class, last, p);
                last = p;
            }
            self.line(class, last, first);
        }
    }

    /// Writes `out[(row·w + col)·C + class] = 1` where the class's coverage
    /// exceeds `threshold` (else 0), then clears the grid for the next use.
    pub fn resolve(&mut self, threshold: f32, out: &mut [u8]) {
        assert_eq!(out.len(), self.w * self.h * C, "output size");
        if !self.touched {
            out.iter_mut().for_each(|v| *v = 0);
            return;
        }
        let stride = (self.w + 2) * L;
        for (r, out_row) in out.chunks_exact_mut(self.w * C).enumerate() {
            let acc_row = &mut self.acc[r * stride..(r + 1) * stride];
            let mut sum = [0.0f32; L];
            let mut bits = [0u8; L];
            for (o, a) in out_row.chunks_exact_mut(C).zip(acc_row.chunks_exact_mut(L)) {
                for l in 0..L {
                    sum[l] += a[l];
                    a[l] = 0.0;
                    bits[l] = (sum[l].abs() > threshold) as u8;
                }
                o.copy_from_slice(&bits[..C]);
            }
            // The two spare cells past the last column only ever hold area
            // of edges right of the grid; clear them too.
            acc_row[self.w * L..].iter_mut().for_each(|v| *v = 0.0);
        }
        self.touched = false;
    }

    /// Deposits the area change of the directed edge a → b.
    fn line(&mut self, class: usize, a: (f32, f32), b: (f32, f32)) {
        if a.1 == b.1 || !(a.0.is_finite() && a.1.is_finite() && b.0.is_finite() && b.1.is_finite())
        {
            return;
        }
        // Downward edges add coverage to their right, upward ones remove it.
        let (sign, top, bot) = if a.1 < b.1 { (1.0, a, b) } else { (-1.0, b, a) };
        let h = self.h as f32;
        if bot.1 <= 0.0 || top.1 >= h {
            return;
        }
        self.touched = true;
        let dxdy = (bot.0 - top.0) / (bot.1 - top.1);
        let y_start = top.1.max(0.0);
        let y_end = bot.1.min(h);
        let wmax = self.w as f32;
        let stride = (self.w + 2) * L;
        let mut row = y_start as usize; // y_start ≥ 0: truncation is floor
        let mut y = y_start;
        while y < y_end && row < self.h {
            let y_next = ((row + 1) as f32).min(y_end);
            let dy = y_next - y;
            // x where the edge enters and leaves this row, clamped to the
            // grid: area left of column 0 lands in column 0, which the row
            // sum then carries across; area right of the grid is not seen.
            let xa = (top.0 + (y - top.1) * dxdy).clamp(0.0, wmax);
            let xb = (top.0 + (y_next - top.1) * dxdy).clamp(0.0, wmax);
            let d = sign * dy;
            let base = row * stride + class;
            deposit::<L>(
                &mut self.acc[base..base + stride - class],
                xa.min(xb),
                xa.max(xb),
                d,
            );
            y = y_next;
            row += 1;
        }
    }
}

/// Spreads one row crossing of signed height `d`, whose x runs between
/// `x0 ≤ x1`, over the row's cells so that their running sum is, per pixel,
/// `d` times the part of the pixel lying right of the edge.
/// `cells[k·L]` is the cell of column k (one class of an interleaved row).
fn deposit<const L: usize>(cells: &mut [f32], x0: f32, x1: f32, d: f32) {
    // a(X): area (per unit height) right of the edge and left of the
    // vertical line X. The edge's x is uniform in [x0, x1] over the height.
    let span = x1 - x0;
    let mean = 0.5 * (x0 + x1);
    let a = |x: f32| -> f32 {
        if x <= x0 {
            0.0
        } else if x >= x1 {
            x - mean
        } else {
            0.5 * (x - x0) * (x - x0) / span
        }
    };
    // x0, x1 ≥ 0 here, so truncation is floor (and avoids libm calls).
    let c0 = x0 as usize;
    let x1_ceil = x1 as usize + (x1.fract() > 0.0) as usize;
    let c_last = x1_ceil.max(c0 + 1) - 1;
    // Pixel c's coverage is a(c+1) − a(c); the cells hold its differences.
    let (mut prev_cov, mut prev_a) = (0.0, a(c0 as f32));
    for c in c0..=c_last {
        let next_a = a((c + 1) as f32);
        let cov = next_a - prev_a;
        cells[c * L] += d * (cov - prev_cov);
        prev_cov = cov;
        prev_a = next_a;
    }
    cells[(c_last + 1) * L] += d * (1.0 - prev_cov);
}

#[cfg(test)]
mod tests {
    use super::*;
    use tiny_skia::{Path, PathBuilder};

    fn rect(x0: f32, y0: f32, x1: f32, y1: f32) -> Path {
        let mut pb = PathBuilder::new();
        pb.push_rect(tiny_skia::Rect::from_ltrb(x0, y0, x1, y1).unwrap());
        pb.finish().unwrap()
    }

    /// Pixels set at a threshold, for a 1-class 32×32 grid.
    fn set_at(path: &Path, threshold: f32) -> Vec<u8> {
        let mut c: Coverage<1, 4> = Coverage::new(32, 32);
        c.add_polygons(0, &Polygons::from_path(path), &Transform::identity());
        let mut out = vec![0; 32 * 32];
        c.resolve(threshold, &mut out);
        out
    }

    #[test]
    fn partial_pixels_have_their_exact_area() {
        // Columns 10 and 19 are half covered, rows 5 and 14 a quarter.
        let p = rect(10.5, 5.75, 19.5, 14.25);
        let at = |v: &Vec<u8>, r: usize, c: usize| v[r * 32 + c];
        let lo = set_at(&p, 0.1);
        let mid = set_at(&p, 0.2);
        let hi = set_at(&p, 0.4);
        assert_eq!(
            (
                at(&lo, 10, 10),
                at(&hi, 10, 10),
                at(&set_at(&p, 0.6), 10, 10)
            ),
            (1, 1, 0)
        );
        assert_eq!((at(&lo, 5, 15), at(&mid, 5, 15), at(&hi, 5, 15)), (1, 1, 0));
        // The corner pixel: 0.5 × 0.25 = 0.125.
        assert_eq!((at(&lo, 5, 10), at(&mid, 5, 10)), (1, 0));
        assert_eq!(
            at(&lo, 4, 15) + at(&lo, 15, 15) + at(&lo, 10, 9) + at(&lo, 10, 20),
            0
        );
        assert_eq!(lo.iter().filter(|&&v| v == 1).count(), 10 * 10);
    }

    #[test]
    fn slanted_edges_and_shapes_beyond_the_grid() {
        // A triangle with a long shallow edge, and a square hanging over
        // the left and top borders.
        let mut pb = PathBuilder::new();
        pb.move_to(-5.0, -5.0);
        pb.line_to(40.0, 3.0);
        pb.line_to(-5.0, 3.0);
        pb.close();
        let tri = pb.finish().unwrap();
        let v = set_at(&tri, 1e-4);
        // Row 0 at x = 20: the edge is at y ≈ −1.4, so the pixel is covered.
        assert_eq!(v[20], 1);
        // Row 2 at x = 31: the edge crosses y = 2..3 around x ≈ 29.4..35,
        // so the pixel is partly covered; row 3 is empty.
        assert_eq!(v[2 * 32 + 31], 1);
        assert_eq!(v[3 * 32..4 * 32].iter().sum::<u8>(), 0);
        let sq = set_at(&rect(-10.0, -10.0, 2.0, 2.0), 0.5);
        assert_eq!((sq[0], sq[1], sq[2], sq[32 * 2]), (1, 1, 0, 0));
    }

    #[test]
    fn opposite_windings_cancel_and_equal_ones_add() {
        let outer = rect(2.0, 2.0, 12.0, 12.0);
        let mut pb = PathBuilder::new();
        // The hole, drawn the other way round.
        pb.move_to(5.0, 5.0);
        pb.line_to(5.0, 9.0);
        pb.line_to(9.0, 9.0);
        pb.line_to(9.0, 5.0);
        pb.close();
        pb.push_path(&outer);
        let v = set_at(&pb.finish().unwrap(), 0.5);
        assert_eq!((v[3 * 32 + 3], v[6 * 32 + 6]), (1, 0));
    }
}
