//! Packing the left operand `A` of a product into row panels of [`MR`]
//! (`[panel][k][MR]`, zero padded), the layout the tile kernel broadcasts
//! from ([`super::tile`]).
//!
//! Rows come from a [`RowSource`]: a matrix in memory ([`MatRef`]) or rows
//! assembled on the fly, such as a convolution's receptive fields
//! ([`super::conv`]), so no im2col matrix is ever written out. Packing is a
//! transposition of each panel; on x86-64 it runs as 4 × 4 SSE transposes
//! (SSE2 is the baseline there), several times faster than element by
//! element. The same transposition packs `B` operands given by rows of
//! `Bᵀ` ([`super::matmul::PackedB::from_transposed`]).

use super::tile::MR;

/// The left operand of a product, read row segment by row segment while
/// it is packed.
pub trait RowSource: Sync {
    /// Number of rows.
    fn rows(&self) -> usize;
    /// Values `k0..k0 + tmp.len()` of row `i`: borrowed from memory where
    /// they lie there as is, else written into `tmp` and returned.
    fn segment<'a>(&'a self, i: usize, k0: usize, tmp: &'a mut [f32]) -> &'a [f32];
}

/// A row-major view of `A`: `m` rows of `k` values, `stride` apart.
#[derive(Debug, Clone, Copy)]
pub struct MatRef<'a> {
    /// Elements.
    pub data: &'a [f32],
    /// Rows.
    pub m: usize,
    /// Distance between row starts.
    pub stride: usize,
}

impl MatRef<'_> {
    /// Panics unless `data` holds `m` rows of `cols` values (`what` names
    /// the operand in the message).
    pub(crate) fn assert_holds(&self, cols: usize, what: &str) {
        assert!(
            self.m == 0 || self.data.len() >= (self.m - 1) * self.stride + cols,
            "{what} too small"
        );
    }
}

impl RowSource for MatRef<'_> {
    fn rows(&self) -> usize {
        self.m
    }

    #[inline]
    fn segment<'a>(&'a self, i: usize, k0: usize, tmp: &'a mut [f32]) -> &'a [f32] {
        let at = i * self.stride + k0;
        &self.data[at..at + tmp.len()]
    }
}

/// Columns packed per step: a panel's step (`MR × KT`, 12 KB) stays in L1.
const KT: usize = 256;
/// The rows of a panel past the last row of `A`.
static ZEROS: [f32; KT] = [0.0; KT];

/// Packs rows `i0..i0 + rows` (`k` values each) of `a` into `apack`, as
/// `ceil(rows / MR)` panels of `[k][MR]`, the padding rows zero.
pub(crate) fn pack_rows(a: &impl RowSource, i0: usize, rows: usize, k: usize, apack: &mut [f32]) {
    pack_panels::<MR>(a, i0, rows, k, 1.0, apack);
}

/// Packs `scale ·` rows `i0..i0 + rows` (`k` values each) of `a` into
/// `out`, as `ceil(rows / R)` panels of `[k][R]`, the padding rows zero:
/// `A` panels for `R = MR`, `B` panels from rows of `Bᵀ` for `R = NR`.
pub(crate) fn pack_panels<const R: usize>(
    a: &impl RowSource,
    i0: usize,
    rows: usize,
    k: usize,
    scale: f32,
    out: &mut [f32],
) {
    let mut tmp = [[0.0f32; KT]; R];
    for (rp, panel) in out
        .chunks_exact_mut((R * k).max(1))
        .take(rows.div_ceil(R))
        .enumerate()
    {
        let valid = R.min(rows - rp * R);
        for k0 in (0..k).step_by(KT) {
            let kt = KT.min(k - k0);
            let mut segs = [zeros(kt); R];
            for (r, (seg, t)) in segs.iter_mut().zip(tmp.iter_mut()).enumerate().take(valid) {
                *seg = a.segment(i0 + rp * R + r, k0, &mut t[..kt]);
            }
            transpose(&segs, kt, scale, &mut panel[k0 * R..(k0 + kt) * R]);
        }
    }
}

/// `kt ≤ KT` zeros, for the rows of a panel past the last row.
fn zeros(kt: usize) -> &'static [f32] {
    &ZEROS[..kt]
}

/// `dst[kk·R + r] = scale · segs[r][kk]` for `kk < kt`.
fn transpose<const R: usize>(segs: &[&[f32]; R], kt: usize, scale: f32, dst: &mut [f32]) {
    let done = transpose_fours(segs, kt, scale, dst);
    for kk in done..kt {
        for (r, s) in segs.iter().enumerate() {
            dst[kk * R + r] = s[kk] * scale;
        }
    }
}

/// The leading multiple of four columns of [`transpose`], four rows by four
/// columns at a time; returns how many columns it did.
#[cfg(target_arch = "x86_64")]
fn transpose_fours<const R: usize>(
    segs: &[&[f32]; R],
    kt: usize,
    scale: f32,
    dst: &mut [f32],
) -> usize {
    use std::arch::x86_64::*;
    if !R.is_multiple_of(4) {
        return 0;
    }
    let k4 = kt & !3;
    let dst = &mut dst[..kt * R];
    let unit = scale == 1.0;
    for g in 0..R / 4 {
        let rows: [&[f32]; 4] = std::array::from_fn(|j| &segs[4 * g + j][..k4]);
        for kk in (0..k4).step_by(4) {
            // SAFETY: SSE is part of x86-64's baseline; every load reads
            // four values of a row checked above to hold `k4`, every store
            // writes four of `dst`'s `kt · R`.
            unsafe {
                let [mut r0, mut r1, mut r2, mut r3] =
                    rows.map(|s| _mm_loadu_ps(s.as_ptr().add(kk)));
                if !unit {
                    let s = _mm_set1_ps(scale);
                    [r0, r1, r2, r3] = [r0, r1, r2, r3].map(|r| _mm_mul_ps(r, s));
                }
                let t0 = _mm_unpacklo_ps(r0, r1);
                let t1 = _mm_unpacklo_ps(r2, r3);
                let t2 = _mm_unpackhi_ps(r0, r1);
                let t3 = _mm_unpackhi_ps(r2, r3);
                let at = dst.as_mut_ptr().add(kk * R + 4 * g);
                _mm_storeu_ps(at, _mm_movelh_ps(t0, t1));
                _mm_storeu_ps(at.add(R), _mm_movehl_ps(t1, t0));
                _mm_storeu_ps(at.add(2 * R), _mm_movelh_ps(t2, t3));
                _mm_storeu_ps(at.add(3 * R), _mm_movehl_ps(t3, t2));
            }
        }
    }
    k4
}

#[cfg(not(target_arch = "x86_64"))]
fn transpose_fours<const R: usize>(
    _segs: &[&[f32]; R],
    _kt: usize,
    _scale: f32,
    _dst: &mut [f32],
) -> usize {
    0
}

/// Packs the `a.m × k` matrix `a` for
/// [`gemm_packed_seq`](super::matmul::gemm_packed_seq).
pub fn pack_a_rows(a: MatRef<'_>, k: usize) -> Vec<f32> {
    a.assert_holds(k, "A");
    let mut out = vec![0.0f32; a.m.div_ceil(MR) * MR * k];
    pack_rows(&a, 0, a.m, k, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_hold_the_rows_transposed_and_zero_padded() {
        for (m, k, stride) in [
            (1, 1, 1),
            (12, 4, 4),
            (13, 7, 9),
            (30, 300, 301),
            (5, 513, 513),
        ] {
            let data: Vec<f32> = (0..m * stride).map(|i| i as f32 + 0.5).collect();
            let a = MatRef {
                data: &data,
                m,
                stride,
            };
            let got = pack_a_rows(a, k);
            assert_eq!(got.len(), m.div_ceil(MR) * MR * k);
            for (at, &v) in got.iter().enumerate() {
                let (p, kk, r) = (at / (MR * k), at / MR % k, at % MR);
                let i = p * MR + r;
                let want = if i < m { data[i * stride + kk] } else { 0.0 };
                assert_eq!(v, want, "({m},{k}) panel {p} row {r} col {kk}");
            }
        }
    }
}
