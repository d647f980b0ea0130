//! Scaled dot-product attention of one head for one block of queries, as
//! one fused pass over blocks of keys (an online softmax, as in
//! FlashAttention): per key block the scores, their exponentials and the
//! product with `V` all stay in L2, instead of a 1301-key score row going
//! through memory three times. Matches `softmax(q·kᵀ)·v` to a few `f32`
//! ulp (the earlier blocks' sums are rescaled when the maximum grows).
//!
//! The scores are computed transposed, `Sᵀ = K·Qᵀ` (keys × queries): the
//! softmax then runs down the columns, vectorised across the block's
//! queries ([`super::column_softmax`]), and writes the probabilities
//! directly in the packed layout of the product with `V`, so nothing is
//! transposed or repacked.

use super::column_softmax::{OnlineSoftmax, MAX_QUERIES};
use super::matmul::{gemm_packed_rows_of, gemm_packed_seq, pack_a_rows, Bias, MatRef, PackedB, MR};
use super::simd::{with_scratch, Slot};

/// Most queries per call: 3 column panels of `Qᵀ` and 8 row panels of the
/// probabilities.
pub(crate) const QUERY_BLOCK: usize = MAX_QUERIES;
/// Target keys per block (a multiple of [`MR`]): the block's scores and
/// probabilities (2 × 92 KB for 96 queries) stay in L2 next to the keys
/// and values they came from, and the product with `V` is one K block of
/// the matrix kernel.
const KEY_BLOCK: usize = 240;

/// One head's keys and values, packed once and shared by all its query
/// blocks.
#[derive(Debug, Clone)]
pub(crate) struct HeadKv {
    /// `K` (n × d) as the packed left operand of `Sᵀ = K·Qᵀ`.
    keys: Vec<f32>,
    /// `V` (n × d) as the right operand of `P·V`.
    values: PackedB,
    n: usize,
}

impl HeadKv {
    /// Packs `k` and `v` (each `n` rows of `d` values).
    pub(crate) fn new(k: MatRef<'_>, v: MatRef<'_>, d: usize) -> Self {
        assert_eq!(k.m, v.m, "as many keys as values");
        Self {
            keys: pack_a_rows(k, d),
            values: PackedB::from_rows(v, d),
            n: k.m,
        }
    }
}

/// `softmax(q·kᵀ)·v` for the queries of `qt` (`Qᵀ`, `d × rows` with the
/// scale already applied, `rows ≤ QUERY_BLOCK`), written into the `rows ×
/// d` block `out`, with row stride `ldo`.
pub(crate) fn attend(kv: &HeadKv, qt: &PackedB, out: &mut [f32], ldo: usize) {
    let (d, rows, n) = (qt.k(), qt.n(), kv.n);
    assert!(rows <= QUERY_BLOCK, "query block too large");
    assert_eq!(kv.values.n(), d, "head width");
    if rows == 0 {
        return;
    }
    let out = &mut out[..(rows - 1) * ldo + d];
    if n == 0 {
        // An empty sum (the model always has the class token).
        out.fill(0.0);
        return;
    }
    // Equal blocks, each a whole number of row panels of K.
    let blocks = n.div_ceil(KEY_BLOCK);
    let kb = n.div_ceil(blocks).div_ceil(MR) * MR;
    let ppack_len = rows.div_ceil(MR) * MR * kb;
    with_scratch(Slot::Scores, kb * rows + ppack_len, |buf| {
        let (st, ppack) = buf.split_at_mut(kb * rows);
        let mut softmax = OnlineSoftmax::new(rows);
        let mut alpha = [0.0f32; QUERY_BLOCK];
        for k0 in (0..n).step_by(kb) {
            let keys = kb.min(n - k0);
            gemm_packed_seq(&kv.keys[k0 * d..], keys, qt, Bias::None, st, rows);
            softmax.block(st, keys, ppack, &mut alpha);
            let first = k0 == 0;
            if !first {
                for (o, &a) in out.chunks_mut(ldo).zip(&alpha[..rows]) {
                    if a != 1.0 {
                        o[..d].iter_mut().for_each(|v| *v *= a);
                    }
                }
            }
            gemm_packed_rows_of(ppack, rows, &kv.values, k0..k0 + keys, !first, out, ldo);
        }
        // The softmax's normalisation, applied to the d products instead of
        // the n probabilities of each query.
        let mut inv = [0.0f32; QUERY_BLOCK];
        softmax.inverse_sums(&mut inv);
        for (o, &i) in out.chunks_mut(ldo).zip(&inv[..rows]) {
            o[..d].iter_mut().for_each(|v| *v *= i);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `softmax(q·kᵀ)·v` in `f64`, row by row.
    fn reference(q: &[f32], k: &[f32], v: &[f32], m: usize, n: usize, d: usize) -> Vec<f64> {
        let mut out = vec![0.0f64; m * d];
        for i in 0..m {
            let s: Vec<f64> = (0..n)
                .map(|j| {
                    (0..d)
                        .map(|c| f64::from(q[i * d + c]) * f64::from(k[j * d + c]))
                        .sum()
                })
                .collect();
            let mx = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let e: Vec<f64> = s.iter().map(|x| (x - mx).exp()).collect();
            let z: f64 = e.iter().sum();
            for j in 0..n {
                for c in 0..d {
                    out[i * d + c] += e[j] / z * f64::from(v[j * d + c]);
                }
            }
        }
        out
    }

    #[test]
    fn matches_softmax_attention_across_key_blocks() {
        let d = 16;
        for (m, n) in [(1, 1), (5, 7), (96, 241), (53, 1301), (13, 480)] {
            let val = |i: usize, s: usize| ((i * s) % 101) as f32 * 0.02 - 1.0;
            let q: Vec<f32> = (0..m * d).map(|i| val(i, 7919)).collect();
            let k: Vec<f32> = (0..n * d).map(|i| val(i, 104_729)).collect();
            let v: Vec<f32> = (0..n * d).map(|i| val(i, 1_299_709)).collect();
            let kv = HeadKv::new(
                MatRef {
                    data: &k,
                    m: n,
                    stride: d,
                },
                MatRef {
                    data: &v,
                    m: n,
                    stride: d,
                },
                d,
            );
            let qt = PackedB::from_fn(d, m, |c, i| q[i * d + c]);
            let ldo = d + 3;
            let mut out = vec![f32::NAN; m * ldo];
            attend(&kv, &qt, &mut out, ldo);
            let want = reference(&q, &k, &v, m, n, d);
            for i in 0..m {
                for c in 0..d {
                    let (g, w) = (f64::from(out[i * ldo + c]), want[i * d + c]);
                    assert!((g - w).abs() < 2e-6, "({m},{n}) [{i}][{c}]: {g} vs {w}");
                }
            }
        }
    }
}
