//! The softmax of attention, one block of keys at a time, on transposed
//! scores: `Sᵀ` (keys × queries) arrives from the matrix product with the
//! queries contiguous, so the maximum and the exponentials vectorise across
//! queries, and the probabilities are written straight into the packed-`A`
//! layout of [`gemm_packed_rows_of`](super::matmul::gemm_packed_rows_of)
//! (`[query panel][key][MR]`) for the product with `V`.
//!
//! The maximum is a running one (the online softmax): each block is
//! exponentiated against the largest score seen so far, and the factor
//! `e^(old max − new max)` by which earlier sums and products must shrink is
//! returned. The sums are kept in `f64` (1301 terms in `f32` could lose
//! ~1e-5 relative). Every instruction-set copy performs the same operations
//! in the same order, so results do not depend on the copy.

use super::exp::exp_nonpositive_many;
use super::lanes::{Lanes, Portable};
use super::matmul::MR;
use super::simd::{isa, Isa};

/// Most queries per block.
pub(crate) const MAX_QUERIES: usize = 96;

/// A running column softmax over the key blocks of `rows` queries.
pub(crate) struct OnlineSoftmax {
    rows: usize,
    max: [f32; MAX_QUERIES],
    sum: [f64; MAX_QUERIES],
}

impl OnlineSoftmax {
    /// Nothing seen yet, for `rows ≤ MAX_QUERIES` queries.
    pub(crate) fn new(rows: usize) -> Self {
        assert!(rows <= MAX_QUERIES, "too many queries");
        Self {
            rows,
            max: [f32::NEG_INFINITY; MAX_QUERIES],
            sum: [0.0; MAX_QUERIES],
        }
    }

    /// Takes the scores `st` of one block of `keys` keys (`keys × rows`,
    /// row-major) and writes `e^(s − max)` into `ppack`, packed as
    /// `[query panel][key][MR]` with the padding queries zero. `alpha[q]`
    /// receives the factor by which query `q`'s earlier accumulations must
    /// be scaled (0 before any finite score, 1 when the maximum stays).
    pub(crate) fn block(&mut self, st: &[f32], keys: usize, ppack: &mut [f32], alpha: &mut [f32]) {
        let rows = self.rows;
        assert!(st.len() >= keys * rows, "scores too short");
        assert!(
            ppack.len() >= rows.div_ceil(MR) * MR * keys,
            "probabilities too short"
        );
        assert!(alpha.len() >= rows, "alpha too short");
        let mut block_sum = [0.0f64; MAX_QUERIES];
        let mut b = Block {
            st,
            keys,
            rows,
            ppack,
            max: &mut self.max,
            alpha,
            sum: &mut block_sum,
        };
        match isa() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `isa()` checked that the CPU has AVX-512F.
            Isa::Avx512 => unsafe { block_avx512(&mut b) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `isa()` checked that the CPU has AVX2.
            Isa::Avx2 => unsafe { block_avx2(&mut b) },
            Isa::Portable => block_lanes::<Portable, 24, 3, 6>(&mut b),
        }
        for q in 0..rows {
            self.sum[q] = self.sum[q] * f64::from(alpha[q]) + block_sum[q];
        }
    }

    /// `1/Σ` of each query, into `inv`: the normalisation to apply to the
    /// products with `V`. A query whose scores were all −inf or NaN gets
    /// NaN, as in PyTorch.
    pub(crate) fn inverse_sums(&self, inv: &mut [f32]) {
        for ((i, &s), &m) in inv.iter_mut().zip(&self.sum).zip(&self.max).take(self.rows) {
            *i = if m.is_finite() {
                (1.0 / s) as f32
            } else {
                f32::NAN
            };
        }
    }
}

/// One block's operands, for the kernel copies.
struct Block<'a> {
    st: &'a [f32],
    keys: usize,
    rows: usize,
    ppack: &'a mut [f32],
    max: &'a mut [f32; MAX_QUERIES],
    alpha: &'a mut [f32],
    sum: &'a mut [f64; MAX_QUERIES],
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn block_avx512(b: &mut Block<'_>) {
    // One key (three registers) per step: with two, LLVM keeps the
    // 16-lane arrays on the stack and the loop runs several times slower.
    block_lanes::<super::lanes::Vector<16>, 48, 3, 3>(b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn block_avx2(b: &mut Block<'_>) {
    block_lanes::<super::lanes::Vector<8>, 24, 3, 6>(b)
}

/// The kernel over `V`: the queries go in chunks of `CHUNK` (whole panels
/// of [`MR`]), `NV` vectors each, and the exponentials of `T` vectors (a
/// whole number of keys' worth) are computed side by side, as independent
/// chains, with the running maxima and the `f64` sums in registers.
#[inline(always)]
fn block_lanes<V: Lanes, const CHUNK: usize, const NV: usize, const T: usize>(b: &mut Block<'_>) {
    debug_assert!(NV * V::N == CHUNK && CHUNK.is_multiple_of(MR) && T.is_multiple_of(NV));
    let keys_per_step = T / NV;
    let (rows, keys) = (b.rows, b.keys);
    let ninf = f32::NEG_INFINITY;
    let panels = rows.div_ceil(MR);
    for q0 in (0..rows).step_by(CHUNK) {
        let w = CHUNK.min(rows - q0);
        // Lanes past the last query load −inf, keep a −inf maximum, and so
        // exponentiate NaN to 0: the zero padding of the packed layout.
        let load = |kk: usize, v: usize| -> V {
            let row = &b.st[kk * rows + q0..kk * rows + q0 + w];
            let from = v * V::N;
            if from + V::N <= w {
                V::load(&row[from..])
            } else {
                V::load_partial(&row[from.min(w)..], w.saturating_sub(from), ninf)
            }
        };
        let old: [V; NV] =
            std::array::from_fn(|v| V::load_partial(&b.max[q0 + v * V::N..], V::N, ninf));
        let mut max = old;
        for kk in 0..keys {
            for (v, m) in max.iter_mut().enumerate() {
                *m = load(kk, v).max_or(*m);
            }
        }
        let alpha = exp_nonpositive_many(std::array::from_fn::<V, NV, _>(|v| old[v].sub(max[v])));
        for v in 0..NV {
            let at = q0 + v * V::N;
            let n = V::N.min(w.saturating_sub(v * V::N));
            max[v].store_prefix(n, &mut b.max[at..]);
            alpha[v].store_prefix(n, &mut b.alpha[at..]);
        }
        let mut sums = [V::wide_zero(); NV];
        let mut kk = 0;
        while kk < keys {
            let step = keys_per_step.min(keys - kk);
            let mut x = [V::splat(ninf); T];
            for h in 0..step {
                for v in 0..NV {
                    x[h * NV + v] = load(kk + h, v).sub(max[v]);
                }
            }
            let e = exp_nonpositive_many(x);
            for h in 0..step {
                for v in 0..NV {
                    let ev = e[h * NV + v];
                    sums[v] = V::wide_add(sums[v], ev);
                    store_packed(ev, q0 + v * V::N, kk + h, keys, panels, b.ppack);
                }
            }
            kk += step;
        }
        let mut wide = [0.0f64; CHUNK];
        for v in 0..NV {
            V::wide_store(sums[v], &mut wide[v * V::N..]);
        }
        b.sum[q0..q0 + w].copy_from_slice(&wide[..w]);
    }
}

/// Writes the probabilities of queries `q..q + V::N` for key `kk` into the
/// packed layout: a vector starts on a multiple of 4 queries and so spans
/// at most two panels of [`MR`].
#[inline(always)]
fn store_packed<V: Lanes>(
    e: V,
    q: usize,
    kk: usize,
    keys: usize,
    panels: usize,
    ppack: &mut [f32],
) {
    let (p, o) = (q / MR, q % MR);
    if p >= panels {
        return;
    }
    let at = p * MR * keys + kk * MR + o;
    let first = (MR - o).min(V::N);
    e.store_prefix(first, &mut ppack[at..]);
    if first < V::N && p + 1 < panels {
        let at = (p + 1) * MR * keys + kk * MR;
        e.store_from(first, &mut ppack[at..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ops::exp::exp_nonpositive;

    /// The definition: softmax over all keys at once, in the packed layout.
    fn reference(st: &[f32], keys: usize, rows: usize) -> (Vec<f32>, Vec<f32>) {
        let mut p = vec![0.0f32; rows.div_ceil(MR) * MR * keys];
        let mut inv = vec![0.0f32; rows];
        for q in 0..rows {
            let m = (0..keys).fold(f32::NEG_INFINITY, |m, kk| {
                let s = st[kk * rows + q];
                if s > m {
                    s
                } else {
                    m
                }
            });
            let mut sum = 0.0f64;
            for kk in 0..keys {
                let e = exp_nonpositive(st[kk * rows + q] - m);
                sum += f64::from(e);
                p[(q / MR) * MR * keys + kk * MR + q % MR] = e;
            }
            inv[q] = if m.is_finite() {
                (1.0 / sum) as f32
            } else {
                f32::NAN
            };
        }
        (p, inv)
    }

    fn scores(keys: usize, rows: usize) -> Vec<f32> {
        (0..keys * rows)
            .map(|i| ((i * 7919) % 1013) as f32 * 0.013 - 6.0)
            .collect()
    }

    #[test]
    fn one_block_is_the_softmax_bit_for_bit() {
        for rows in [1, 5, 12, 13, 47, 48, 53, 95, 96] {
            for keys in [1, 2, 3, 40, 131] {
                let st = scores(keys, rows);
                let (want, want_inv) = reference(&st, keys, rows);
                let mut sm = OnlineSoftmax::new(rows);
                let mut got = vec![f32::NAN; want.len()];
                let mut alpha = [f32::NAN; MAX_QUERIES];
                sm.block(&st, keys, &mut got, &mut alpha);
                let mut inv = vec![0.0f32; rows];
                sm.inverse_sums(&mut inv);
                assert_eq!(got, want, "rows {rows} keys {keys}");
                assert_eq!(inv, want_inv, "rows {rows} keys {keys}");
                assert!(alpha[..rows].iter().all(|&a| a == 0.0));
            }
        }
    }

    #[test]
    fn later_blocks_rescale_by_the_change_of_maximum() {
        let (rows, keys) = (53, 40);
        let mut st = scores(2 * keys, rows);
        // A larger score in the second block for query 7, none for query 8.
        st[(keys + 3) * rows + 7] = 20.0;
        for kk in keys..2 * keys {
            st[kk * rows + 8] = -10.0;
        }
        st[(keys + 3) * rows + 8] = f32::NAN;
        let mut sm = OnlineSoftmax::new(rows);
        let mut p = vec![0.0f32; rows.div_ceil(MR) * MR * keys];
        let mut alpha = [0.0f32; MAX_QUERIES];
        sm.block(&st[..keys * rows], keys, &mut p, &mut alpha);
        let first_max = sm.max;
        sm.block(&st[keys * rows..], keys, &mut p, &mut alpha);
        assert_eq!(alpha[7], exp_nonpositive(first_max[7] - 20.0));
        assert_eq!(alpha[8], 1.0);
        assert_eq!(p[(7 / MR) * MR * keys + 3 * MR + 7 % MR], 1.0);
        assert_eq!(p[(8 / MR) * MR * keys + 3 * MR + 8 % MR], 0.0);
        // The total equals the one-block softmax up to the rescaling's
        // rounding.
        let (_, want_inv) = reference(&st, 2 * keys, rows);
        let mut inv = vec![0.0f32; rows];
        sm.inverse_sums(&mut inv);
        for (g, w) in inv.iter().zip(&want_inv) {
            assert!((g - w).abs() <= 8.0 * f32::EPSILON * w.abs(), "{g} vs {w}");
        }
    }

    #[test]
    fn all_minus_infinity_gives_nan_as_pytorch() {
        let (rows, keys) = (3, 4);
        let st = vec![f32::NEG_INFINITY; rows * keys];
        let mut sm = OnlineSoftmax::new(rows);
        let mut p = vec![1.0f32; MR * keys];
        let mut alpha = [1.0f32; MAX_QUERIES];
        sm.block(&st, keys, &mut p, &mut alpha);
        assert!(p.iter().all(|&v| v == 0.0));
        let mut inv = vec![0.0f32; rows];
        sm.inverse_sums(&mut inv);
        assert!(inv.iter().all(|v| v.is_nan()));
    }
}
