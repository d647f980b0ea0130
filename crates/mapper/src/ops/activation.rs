//! Element-wise functions: exact-erf GELU, sigmoid and softmax.
//!
//! DINOv2 uses `nn.GELU()` (the erf form); the common tanh approximation is
//! ~1e-3 off, far more than the golden tolerances allow. `erf` is not in
//! Rust's stable standard library, so it is evaluated here in `f64` from
//! Chebyshev expansions fitted for this crate (`tests/mapper_reference/
//! fit_erf.py`): erf(z)/z in z² on |z| < 2 (error < 2e-14) and the scaled
//! complementary function erfc(t)·e^{t²} on 2 ≤ t < 6 (relative error
//! < 3e-13); a continued fraction covers the far tail. That is far below
//! `f32` resolution and ~15× faster than a series, which matters because the
//! ViT-B MLPs evaluate GELU 48 million times per image.

use super::exp::{exp_nonpositive, exp_nonpositive_lanes};

/// Chebyshev coefficients of erf(z)/z in s = z²/2 − 1, for |z| < 2.
const ERF_SMALL: [f64; 15] = [
    0.741_555_282_042_401_6,
    -0.301_071_073_386_595,
    0.068_994_830_689_831_48,
    -0.013_916_271_264_722_27,
    0.002_420_799_522_433_471_4,
    -0.000_365_863_968_584_762_1,
    4.862_098_443_239_301e-5,
    -5.749_256_558_022_314_6e-6,
    6.113_243_578_186_41e-7,
    -5.899_101_539_120_947_6e-8,
    5.207_009_128_902_248e-9,
    -4.232_975_836_935_881e-10,
    3.188_116_139_429_802_7e-11,
    -2.236_165_706_635_757_7e-12,
    1.467_422_431_676_567_2e-13,
];

/// Chebyshev coefficients of erfc(t)·exp(t²) in s = (t − 4)/2, for 2 ≤ t < 6.
const ERFCX_MID: [f64; 19] = [
    0.154_548_932_544_114_2,
    -0.076_740_060_348_214_86,
    0.018_494_874_169_701_983,
    -0.004_337_233_595_514_181,
    0.000_991_683_907_723_805_1,
    -0.000_221_448_907_030_886_74,
    4.836_760_032_122_601e-5,
    -1.034_609_832_665_372_3e-5,
    2.169_871_943_176_304e-6,
    -4.466_493_754_971_409e-7,
    9.031_674_383_942_189e-8,
    -1.795_533_949_277_089_6e-8,
    3.512_080_056_221_724e-9,
    -6.763_532_430_041_171e-10,
    1.283_184_868_338_034_5e-10,
    -2.399_700_821_220_082_3e-11,
    4.425_945_165_581_447e-12,
    -8.054_665_830_348_286e-13,
    1.446_987_000_601_579_1e-13,
];

/// Σ c_k T_k(s) by Clenshaw's recurrence.
#[inline(always)]
fn chebyshev(c: &[f64], s: f64) -> f64 {
    let (mut b1, mut b2) = (0.0f64, 0.0f64);
    for &ck in c[1..].iter().rev() {
        let b0 = ck + 2.0 * s * b1 - b2;
        b2 = b1;
        b1 = b0;
    }
    c[0] + s * b1 - b2
}

/// erfc(t) for t ≥ 6 from the continued fraction
/// `erfc t = e^{-t²}/√π · 1/(t + (1/2)/(t + 1/(t + (3/2)/(t + …))))`.
fn erfc_far(t: f64) -> f64 {
    let mut f = t;
    for n in (1..=120).rev() {
        f = t + (f64::from(n) * 0.5) / f;
    }
    (-t * t).exp() / (std::f64::consts::PI.sqrt() * f)
}

/// erfc(t) for 2 ≤ t < 6 (branch-free, so GELU's tail vectorises too).
#[inline(always)]
fn erfc_mid(t: f64) -> f64 {
    exp_mid(-t * t) * chebyshev(&ERFCX_MID, (t - 4.0) * 0.5)
}

/// erfc(t) for t ≥ 2.
fn erfc_tail(t: f64) -> f64 {
    if t < 6.0 {
        erfc_mid(t)
    } else {
        erfc_far(t)
    }
}

/// `e^x` for −36 ≤ x ≤ 0 (the −t² of [`erfc_mid`]), within a few `f64`
/// ulp: `x = n·ln2 + r` with |r| ≤ ln2/2 (ln2 split as in fdlibm, so
/// `n·LN2_HI` is exact), a degree-12 Taylor polynomial for e^r (truncation
/// < 2e-16) and 2^n built in the exponent bits. Unlike `f64::exp`, a
/// library call, it vectorises.
#[inline(always)]
fn exp_mid(x: f64) -> f64 {
    // fdlibm's ln2_hi (6.93147180369123816490e-01, low 21 bits zero) and
    // ln2_lo (1.90821492927058770002e-10).
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    // 1.5 · 2^52.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    // 1/k! for k = 12 down to 0.
    const INV_FACT: [f64; 13] = [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ];
    let shifted = x * std::f64::consts::LOG2_E + ROUND;
    let n = shifted - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let mut p = INV_FACT[0];
    for &c in &INV_FACT[1..] {
        p = p * r + c;
    }
    // n as an integer, read from the mantissa (no saturating cast).
    let ni = shifted.to_bits() as i64 - ROUND.to_bits() as i64;
    p * f64::from_bits(((ni + 1023) as u64) << 52)
}

/// The error function.
pub fn erf(x: f64) -> f64 {
    if x.is_nan() {
        x
    } else if x.abs() < 2.0 {
        x * chebyshev(&ERF_SMALL, x * x * 0.5 - 1.0)
    } else if x > 0.0 {
        1.0 - erfc_tail(x)
    } else {
        erfc_tail(-x) - 1.0
    }
}

/// The complementary error function, accurate in the upper tail.
pub fn erfc(x: f64) -> f64 {
    if x >= 2.0 {
        erfc_tail(x)
    } else {
        1.0 - erf(x)
    }
}

/// GELU with the exact erf: `x/2 · (1 + erf(x/√2))`.
#[inline]
pub fn gelu(x: f32) -> f32 {
    let x = f64::from(x);
    let z = x * std::f64::consts::FRAC_1_SQRT_2;
    // 1 + erf(z) = erfc(−z): the tail form keeps precision for very
    // negative x, where 1 + erf(z) would cancel.
    let phi2 = if z.abs() < 2.0 {
        gelu_phi2_small(z)
    } else if z.abs() < 6.0 {
        gelu_phi2_mid(z)
    } else if z > 0.0 {
        2.0 - erfc_far(z)
    } else {
        erfc_far(-z)
    };
    let y = (0.5 * x * phi2) as f32;
    // Flush the far negative tail (|y| < 1e-30, x < −11.3) to zero: tiny
    // values there would turn subnormal downstream and stall the fc2 GEMM.
    // PyTorch's own float GELU is already exactly 0 from x ≈ −5.5 on.
    if y.abs() < 1e-30 {
        0.0
    } else {
        y
    }
}

/// `1 + erf(z)` for |z| < 2.
#[inline(always)]
fn gelu_phi2_small(z: f64) -> f64 {
    1.0 + z * chebyshev(&ERF_SMALL, z * z * 0.5 - 1.0)
}

/// `1 + erf(z)` for 2 ≤ |z| < 6, as `2 − erfc(z)` or `erfc(−z)`.
#[inline(always)]
fn gelu_phi2_mid(z: f64) -> f64 {
    let e = erfc_mid(z.abs());
    if z > 0.0 {
        2.0 - e
    } else {
        e
    }
}

/// |z| ≥ 6 or NaN: the lanes [`gelu_lanes`] leaves to [`gelu`].
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must answer true
fn beyond_mid(z: f64) -> bool {
    !(z.abs() < 6.0)
}

/// Applies [`gelu`] in place.
pub fn gelu_inplace(xs: &mut [f32]) {
    super::par::for_each_chunk(xs, 1 << 14, |_, chunk| {
        super::simd::dispatch(
            #[inline(always)]
            || gelu_block(chunk),
        )
    });
}

/// Values evaluated together by [`gelu_lanes`].
const GELU_LANES: usize = 64;

/// [`gelu`] of a slice in place, vectorisable: runs of [`GELU_LANES`]
/// values are evaluated with [`gelu_lanes`]. Also the fused epilogue of the
/// MLP's first matrix product.
#[inline(always)]
pub(crate) fn gelu_block(block: &mut [f32]) {
    let mut chunks = block.chunks_exact_mut(GELU_LANES);
    for c in &mut chunks {
        gelu_lanes(c.try_into().expect("chunks of GELU_LANES"));
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let mut pad = [0.0f32; GELU_LANES];
        pad[..rest.len()].copy_from_slice(rest);
        gelu_lanes(&mut pad);
        rest.copy_from_slice(&pad[..rest.len()]);
    }
}

/// [`gelu`] of [`GELU_LANES`] values, bit for bit. 64 values are eight
/// AVX-512 registers of `f64`: the polynomial's Clenshaw recurrence is a
/// serial chain of dependent operations per register, so it takes that
/// many independent chains to keep the vector units busy. Most activations fall in |z| < 2,
/// where GELU is one polynomial: that form runs on all lanes (in `f64`,
/// eight lanes per AVX-512 register, so the exact-erf polynomial costs
/// little). Only when some lane lies beyond it is the erfc form of
/// 2 ≤ |z| < 6 evaluated, again on all lanes and selected, and only lanes
/// beyond |z| = 6 (|x| > 8.4, or NaN) take the scalar path. The branches and
/// formulas are [`gelu`]'s, so results do not depend on the path.
#[inline(always)]
fn gelu_lanes(v: &mut [f32; GELU_LANES]) {
    const L: usize = GELU_LANES;
    let x: [f64; L] = v.map(f64::from);
    let z = x.map(|x| x * std::f64::consts::FRAC_1_SQRT_2);
    let mut y = [0.0f32; L];
    let (mut mid, mut far) = (false, false);
    // Clamped so that the unused result of a tail lane stays finite.
    let zc = z.map(|z| z.clamp(-2.0, 2.0));
    let sc = zc.map(|z| z * z * 0.5 - 1.0);
    // [`chebyshev`] with the loops interchanged: each step of the
    // recurrence updates all lanes, so eight independent vector chains run
    // side by side instead of one long dependent chain per vector. The
    // operations per lane are exactly those of `chebyshev`.
    let (mut b1, mut b2) = ([0.0f64; L], [0.0f64; L]);
    for &ck in ERF_SMALL[1..].iter().rev() {
        for i in 0..L {
            let b0 = ck + 2.0 * sc[i] * b1[i] - b2[i];
            b2[i] = b1[i];
            b1[i] = b0;
        }
    }
    for i in 0..L {
        let cheb = ERF_SMALL[0] + sc[i] * b1[i] - b2[i];
        y[i] = (0.5 * x[i] * (1.0 + zc[i] * cheb)) as f32;
        // `|` rather than `||`: no branch inside the vector loop.
        mid |= z[i].abs() >= 2.0;
        far |= beyond_mid(z[i]);
    }
    if mid {
        for i in 0..L {
            let zc = if z[i] > 0.0 {
                z[i].clamp(2.0, 6.0)
            } else {
                z[i].clamp(-6.0, -2.0)
            };
            let ym = (0.5 * x[i] * gelu_phi2_mid(zc)) as f32;
            let a = z[i].abs();
            y[i] = if (2.0..6.0).contains(&a) { ym } else { y[i] };
        }
    }
    // [`gelu`]'s flush of |y| < 1e-30 (which also turns −0 into +0).
    for yi in y.iter_mut() {
        *yi = if yi.abs() < 1e-30 { 0.0 } else { *yi };
    }
    if far {
        for i in 0..L {
            if beyond_mid(z[i]) {
                y[i] = gelu(v[i]);
            }
        }
    }
    *v = y;
}

/// The logistic function.
pub fn sigmoid(x: f32) -> f32 {
    (1.0 / (1.0 + (-f64::from(x)).exp())) as f32
}

/// Numerically stable softmax of a slice, in place.
pub fn softmax_inplace(xs: &mut [f32]) {
    super::simd::dispatch(
        #[inline(always)]
        || {
            let inv = exp_shifted(xs);
            xs.iter_mut().for_each(|v| *v *= inv);
        },
    );
}

/// Replaces each `x` by `e^(x − max)` and returns `1 / Σ`.
#[inline(always)]
fn exp_shifted(xs: &mut [f32]) -> f32 {
    // Sixteen independent lanes (one AVX-512 register): a single running
    // maximum or sum is a serial chain that LLVM may not reorder.
    const L: usize = 16;
    let mut lane_max = [f32::NEG_INFINITY; L];
    let mut chunks = xs.chunks_exact(L);
    for c in &mut chunks {
        for j in 0..L {
            // Compare-and-select: vectorises, unlike `f32::max`.
            lane_max[j] = if c[j] > lane_max[j] {
                c[j]
            } else {
                lane_max[j]
            };
        }
    }
    let max = chunks
        .remainder()
        .iter()
        .chain(&lane_max)
        .copied()
        .fold(f32::NEG_INFINITY, f32::max);
    if !max.is_finite() {
        // All −inf (or NaN, or +inf): fall back to the plain definition.
        let sum: f32 = xs.iter().map(|v| (v - max).exp()).sum();
        xs.iter_mut().for_each(|v| *v = (*v - max).exp());
        return 1.0 / sum;
    }
    let mut lanes = [0.0f32; L];
    let mut chunks = xs.chunks_exact_mut(L);
    for c in &mut chunks {
        // A fixed-size view lets LLVM vectorise the lanes.
        let c: &mut [f32; L] = c.try_into().expect("chunks of L");
        c.iter_mut().for_each(|v| *v -= max);
        exp_nonpositive_lanes(c);
        for j in 0..L {
            lanes[j] += c[j];
        }
    }
    for v in chunks.into_remainder() {
        *v = exp_nonpositive(*v - max);
        lanes[0] += *v;
    }
    let sum: f64 = lanes.iter().map(|&l| f64::from(l)).sum();
    (1.0 / sum) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAC_2_SQRT_PI: f64 = std::f64::consts::FRAC_2_SQRT_PI;

    #[test]
    fn erf_reference_values() {
        // Reference values from CPython's math.erf / math.erfc.
        for (x, want) in [
            (0.0, 0.0),
            (0.1, 0.112_462_916_018_284_9),
            (0.5, 0.520_499_877_813_046_5),
            (1.0, 0.842_700_792_949_714_9),
            (2.0, 0.995_322_265_018_952_7),
            (2.4999, 0.999_592_830_099_666_6),
            (3.0, 0.999_977_909_503_001_4),
            (-1.5, -0.966_105_146_475_310_7),
        ] {
            assert!(
                (erf(x) - want).abs() < 2e-14,
                "erf({x}) = {} want {want}",
                erf(x)
            );
        }
        for (x, want) in [
            (2.5, 4.069_520_174_449_59e-4),
            (3.0, 2.209_049_699_858_544e-5),
            (5.0, 1.537_459_794_428_035e-12),
        ] {
            assert!(
                ((erfc(x) - want) / want).abs() < 5e-13,
                "erfc({x}) = {} want {want}",
                erfc(x)
            );
        }
    }

    #[test]
    fn gelu_values() {
        // gelu(1) = 0.5·(1 + erf(1/√2)) = 0.841344746…
        assert!((f64::from(gelu(1.0)) - 0.841_344_746_068_543).abs() < 1e-7);
        assert!((f64::from(gelu(-3.0)) + 0.004_049_694_094_890_287).abs() < 1e-9);
        assert_eq!(gelu(0.0), 0.0);
        assert_eq!(gelu(10.0), 10.0);
    }

    #[test]
    fn fast_exp_within_two_ulp() {
        let mut x = 0.0f32;
        while x > -90.0 {
            let (got, want) = (exp_nonpositive(x), f64::from(x).exp());
            if x >= -75.0 {
                let ulp = f64::from(f32::EPSILON) * want;
                assert!(
                    (f64::from(got) - want).abs() <= 2.0 * ulp,
                    "exp({x}) = {got}, want {want}"
                );
            }
            x -= 0.000_731;
        }
        assert_eq!(exp_nonpositive(-100.0), 0.0);
        assert_eq!(exp_nonpositive(-75.5), 0.0);
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }

    #[test]
    fn gelu_matches_erf_definition_densely() {
        // The fitted expansions against the slow but simple Taylor series /
        // continued fraction definitions, across all three regions.
        let mut x = -12.0f64;
        while x < 12.0 {
            // Exactly the f32 argument, so only the function is compared.
            let x32 = x as f32;
            let xe = f64::from(x32);
            let want = 0.5 * xe * slow_erfc(-xe / std::f64::consts::SQRT_2);
            let got = f64::from(gelu(x32));
            let tol = f64::from(f32::EPSILON) * want.abs().max(1e-30)
                + if want.abs() < 1e-30 { 1e-30 } else { 0.0 };
            assert!(
                (got - want).abs() <= tol,
                "gelu({x32}) = {got}, want {want}"
            );
            x += 0.001_37;
        }
    }

    /// Reference erfc: Taylor series below 2.5, continued fraction above.
    fn slow_erfc(x: f64) -> f64 {
        if x.abs() < 2.5 {
            let (x2, mut term, mut sum, mut n) = (x * x, x, x, 0.0f64);
            loop {
                n += 1.0;
                term *= -x2 / n;
                let add = term / (2.0 * n + 1.0);
                sum += add;
                if add.abs() <= 1e-17 * sum.abs() {
                    break;
                }
            }
            1.0 - sum * FRAC_2_SQRT_PI
        } else if x > 0.0 {
            let mut f = x;
            for n in (1..=200).rev() {
                f = x + (f64::from(n) * 0.5) / f;
            }
            (-x * x).exp() / (std::f64::consts::PI.sqrt() * f)
        } else {
            2.0 - slow_erfc(-x)
        }
    }

    #[test]
    fn gelu_inplace_agrees_with_scalar() {
        let mut xs: Vec<f32> = (0..5000).map(|i| (i as f32 - 2500.0) * 0.0071).collect();
        xs.extend([
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            2.828_427,
            -2.828_427,
        ]);
        let want: Vec<f32> = xs.iter().map(|&x| gelu(x)).collect();
        gelu_inplace(&mut xs);
        for (g, w) in xs.iter().zip(&want) {
            assert!(
                g == w || (g.is_nan() && w.is_nan()) || (g - w).abs() <= 1e-7 * w.abs(),
                "{g} vs {w}"
            );
        }
    }

    #[test]
    fn vector_paths_are_bitwise_the_scalar_functions() {
        // All of GELU's regions (polynomial, erfc form, far tail, flushed),
        // their boundaries, a length that is not a multiple of the lanes, and
        // the portable copy as well as the dispatched one.
        let mut xs: Vec<f32> = (0..20_011)
            .map(|i| (i as f32 - 10_000.0) * 0.001_31)
            .collect();
        for b in [2.0f32, 6.0] {
            let x = b * std::f32::consts::SQRT_2;
            let mut u = x;
            for _ in 0..4 {
                xs.extend([u, -u]);
                u = f32::from_bits(u.to_bits() - 1);
            }
        }
        xs.extend([f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, -0.0, 1e-35]);
        let want: Vec<u32> = xs.iter().map(|&x| gelu(x).to_bits()).collect();
        let mut fast = xs.clone();
        gelu_inplace(&mut fast);
        let mut portable = xs.clone();
        gelu_block(&mut portable);
        for (i, &w) in want.iter().enumerate() {
            let nan = f32::from_bits(w).is_nan();
            for (name, got) in [("dispatched", fast[i]), ("portable", portable[i])] {
                assert!(
                    got.to_bits() == w || (nan && got.is_nan()),
                    "{name} gelu({}) = {got}, scalar {}",
                    xs[i],
                    f32::from_bits(w)
                );
            }
        }

        let mut lanes = [0.0f32; 96];
        let mut x = 0.0f32;
        while x > -90.0 {
            for (j, l) in lanes.iter_mut().enumerate() {
                *l = x - j as f32 * 0.01;
            }
            let want = lanes.map(exp_nonpositive);
            exp_nonpositive_lanes(&mut lanes);
            assert_eq!(lanes, want, "from {x}");
            x -= 0.37;
        }
    }

    #[test]
    fn softmax_sums_to_one() {
        let mut v = [1000.0f32, 1000.0, 999.0];
        softmax_inplace(&mut v);
        assert!((v.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert!((v[0] - v[1]).abs() < 1e-9);
    }
}
