//! `e^x` for arguments ≤ 0, the exponential of every softmax here (after
//! subtracting the maximum), written once over [`Lanes`] so the scalar,
//! baseline and AVX copies perform the same operations.
//!
//! Within 2 ulp of the exact value: `x = n·ln2 + r` with |r| ≤ ln2/2 (ln2
//! split Cody–Waite style), a degree-7 Taylor polynomial for e^r
//! (truncation 6e-9, below `f32` resolution) and 2^n assembled in the
//! exponent bits. Branch-free; rounding uses the 1.5·2^23 trick because
//! x86-64's baseline has no vector round instruction.
//!
//! Results below e^-75 (3e-33) are returned as 0: after normalisation they
//! would otherwise become subnormal, and one subnormal operand makes a
//! vector FMA ~100× slower (it cost ~40% of the ViT-B run time). Their
//! contribution to any attention output is below 1e-30.

use super::lanes::Lanes;

/// Arguments below this give 0 (NaN too).
const FLOOR: f32 = -75.0;
/// ln 2 in two parts, the first with trailing zero bits so that `n·LN2_HI`
/// is exact.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// 1.5 · 2^23: adding it rounds to an integer held in the mantissa.
const ROUND: f32 = 12_582_912.0;
/// e^r's Taylor coefficients in Horner order after the leading 1/7!.
const POLY: [f32; 7] = [
    1.0 / 720.0,
    1.0 / 120.0,
    1.0 / 24.0,
    1.0 / 6.0,
    0.5,
    1.0,
    1.0,
];
const POLY_LEAD: f32 = 1.0 / 5040.0;

/// `e^x` of `K` vectors, computed stage by stage across them: the
/// polynomial is a chain of dependent steps, and running the vectors'
/// chains side by side keeps the units busy where one vector at a time
/// would wait on each step's latency.
#[inline(always)]
pub(crate) fn exp_nonpositive_many<V: Lanes, const K: usize>(x: [V; K]) -> [V; K] {
    let floor = V::splat(FLOOR);
    let round = V::splat(ROUND);
    let mut xc = x;
    let mut shifted = x;
    let mut r = x;
    for i in 0..K {
        xc[i] = x[i].max_or(floor);
        shifted[i] = xc[i].mul(V::splat(std::f32::consts::LOG2_E)).add(round);
        let n = shifted[i].sub(round);
        r[i] = xc[i]
            .sub(n.mul(V::splat(LN2_HI)))
            .sub(n.mul(V::splat(LN2_LO)));
    }
    let mut p = [V::splat(POLY_LEAD); K];
    for &c in &POLY {
        for i in 0..K {
            p[i] = V::splat(c).add(r[i].mul(p[i]));
        }
    }
    let mut out = x;
    for i in 0..K {
        out[i] = p[i]
            .mul(V::pow2_of_rounded(shifted[i], round))
            .zero_unless_ge(x[i], floor);
    }
    out
}

/// `e^x` for `x ≤ 0` (module docs).
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f32) -> f32 {
    exp_nonpositive_many([x])[0]
}

/// [`exp_nonpositive`] of `L` values in place, computed stage by stage
/// across the lanes (the same operations per lane).
#[inline(always)]
pub(crate) fn exp_nonpositive_lanes<const L: usize>(x: &mut [f32; L]) {
    *x = exp_nonpositive_many(*x);
}

#[cfg(test)]
mod tests {
    use super::super::lanes::{Lanes, Vector};
    use super::super::simd::dispatch;
    use super::*;

    /// [`exp_nonpositive_many`] of `x` as `K` vectors of `N` lanes.
    #[inline(always)]
    fn vector_exp<const N: usize, const K: usize>(x: &[f32]) -> Vec<f32> {
        let v: [Vector<N>; K] = std::array::from_fn(|i| Vector::load(&x[i * N..]));
        let mut out = vec![0.0f32; N * K];
        for (i, e) in exp_nonpositive_many(v).into_iter().enumerate() {
            e.store_prefix(N, &mut out[i * N..]);
        }
        out
    }

    #[test]
    fn every_lane_type_is_the_scalar_exp_bit_for_bit() {
        // 0 down past the floor, and the values at its edge.
        let mut xs: Vec<f32> = (0..48 * 400).map(|i| i as f32 * -0.012_3).collect();
        let below = f32::from_bits(FLOOR.to_bits() + 1);
        xs[..6].copy_from_slice(&[FLOOR, below, -0.0, f32::NAN, f32::NEG_INFINITY, -1e-30]);
        for c in xs.chunks_exact(48) {
            let want: Vec<u32> = c.iter().map(|&x| exp_nonpositive(x).to_bits()).collect();
            for (name, got) in [
                ("16 × 3", vector_exp::<16, 3>(c)),
                ("8 × 6", vector_exp::<8, 6>(c)),
                (
                    "16 × 3 dispatched",
                    dispatch(
                        #[inline(always)]
                        || vector_exp::<16, 3>(c),
                    ),
                ),
                (
                    "8 × 6 dispatched",
                    dispatch(
                        #[inline(always)]
                        || vector_exp::<8, 6>(c),
                    ),
                ),
            ] {
                let got: Vec<u32> = got.iter().map(|v| v.to_bits()).collect();
                assert_eq!(got, want, "{name} from {}", c[0]);
            }
        }
    }
}
